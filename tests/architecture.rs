//! The module layers of ARCHITECTURE.md ("Layers") hold in the code: every `crate::`
//! path in `src/` outside test code names a module of a lower layer, so the module
//! graph has no cycle and only the top layer imports the loop.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    common::root().to_owned()
}

/// `module → layer` from the "Layers" table of ARCHITECTURE.md.
fn layers() -> BTreeMap<String, u32> {
    let text = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let section = text
        .split("## Layers")
        .nth(1)
        .expect("ARCHITECTURE.md has a Layers section");
    let mut out = BTreeMap::new();
    for line in section.lines().take_while(|l| !l.starts_with("## ")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(layer) = cells.get(1).and_then(|c| c.parse::<u32>().ok()) else {
            continue;
        };
        for m in cells[2].split(',').map(str::trim).filter(|m| !m.is_empty()) {
            assert!(
                out.insert(m.to_owned(), layer).is_none(),
                "{m} listed twice"
            );
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a file of `src/` belongs to (`None`: the crate root or the
/// binary).
fn module_of(file: &Path) -> Option<String> {
    let rel = file.strip_prefix(root().join("src")).unwrap();
    let first = rel.components().next()?.as_os_str().to_string_lossy();
    let name = first.trim_end_matches(".rs");
    (!matches!(name, "lib" | "main")).then(|| name.to_owned())
}

/// `(line number, used module)` for every `crate::<module>` in the file's code: not in
/// comments, not in a file of tests, not after the file's `#[cfg(test)]`.
fn uses(file: &Path) -> Vec<(usize, String)> {
    if file.file_name().is_some_and(|n| n == "tests.rs") {
        return Vec::new();
    }
    let text = std::fs::read_to_string(file).unwrap();
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            rest = &rest[at + "crate::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                out.push((i + 1, name));
            }
        }
    }
    out
}

#[test]
fn every_module_uses_only_lower_layers() {
    let layers = layers();
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    files.sort();
    let mut modules: Vec<String> = files.iter().filter_map(|f| module_of(f)).collect();
    modules.sort();
    modules.dedup();
    for m in &modules {
        assert!(
            layers.contains_key(m),
            "module `{m}` is not in ARCHITECTURE.md's Layers table"
        );
    }
    let mut violations = Vec::new();
    for file in &files {
        let Some(m) = module_of(file) else { continue };
        let own = layers[&m];
        for (line, used) in uses(file) {
            if used == m {
                continue;
            }
            match layers.get(&used) {
                Some(&l) if l < own => {}
                Some(&l) => violations.push(format!(
                    "{}:{line}: `{m}` (layer {own}) uses `{used}` (layer {l})",
                    file.strip_prefix(root()).unwrap().display()
                )),
                None => violations.push(format!(
                    "{}:{line}: `{used}` is not a module in the Layers table",
                    file.strip_prefix(root()).unwrap().display()
                )),
            }
        }
    }
    assert!(
        violations.is_empty(),
        "{} uses against ARCHITECTURE.md's layers:\n{}",
        violations.len(),
        violations.join("\n")
    );
}

#[test]
fn the_layers_table_lists_only_modules_that_exist() {
    for m in layers().keys() {
        let file = root().join("src").join(format!("{m}.rs"));
        let dir = root().join("src").join(m).join("mod.rs");
        assert!(
            file.exists() || dir.exists(),
            "ARCHITECTURE.md lists `{m}`, which src/ does not have"
        );
    }
}

/// Doc comments cite the repository's own documents, never the founding brief.
#[test]
fn no_source_cites_a_document_outside_the_repository() {
    let mut files = Vec::new();
    rust_files(&root().join("src"), &mut files);
    rust_files(&root().join("tests"), &mut files);
    for file in files {
        if file.ends_with("architecture.rs") {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            !text.contains("DESIGN.md"),
            "{} cites DESIGN.md (ARCHITECTURE.md is the project's design)",
            file.display()
        );
    }
}
