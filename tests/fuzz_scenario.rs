//! The scenario parser and validator under generated input: never a panic.
//!
//! Two generators: byte-level mutations of the shipped scenarios (flips, deletions,
//! insertions of TOML punctuation and numbers), and structured variations that keep the
//! TOML valid but put hostile values (NaN, ±inf, 0, negatives, huge numbers, empty or
//! wrong-typed arrays) into every numeric field. `PROPTEST_CASES` raises the count; the
//! default runs 100 000 cases in total.

use std::path::Path;

mod common;

use common::mutation::{apply, cases, edit};
use proptest::prelude::*;
use servocell::scenario::Scenario;

fn shipped() -> Vec<String> {
    let dir = common::root().join("scenarios");
    let mut texts: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let p = e.ok()?.path();
            (p.extension()? == "toml").then(|| std::fs::read_to_string(p).unwrap())
        })
        .collect();
    texts.sort();
    texts
}

const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    ",",
    "\"",
    "#",
    "\n",
    ".",
    "nan",
    "inf",
    "-inf",
    "-",
    "0",
    "1e308",
    "-1e308",
    "1e-320",
    "true",
    "\"zyz\"",
    "\"rpy\"",
    "[]",
    "[[]]",
    "[0.0, 0.0]",
];

const VALUES: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "0.0",
    "-1.0",
    "1e308",
    "-1e308",
    "1e-320",
    "3",
    "[]",
    "\"x\"",
    "[nan, nan, nan]",
    "[1.0, 2.0]",
    "[0.0, 0.0, 0.0]",
    "true",
];

/// Replace the value of the `k`-th `key = value` line by a hostile value.
fn replace_value(text: &str, k: usize, v: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let assignments: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| !l.trim_start().starts_with('#') && l.contains(" = "))
        .map(|(i, _)| i)
        .collect();
    if assignments.is_empty() {
        return text.to_owned();
    }
    let i = assignments[k % assignments.len()];
    let key = lines[i].split(" = ").next().unwrap();
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    out[i] = format!("{key} = {v}");
    out.join("\n")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(80_000), failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn mutated_files_never_panic(which in any::<usize>(), edits in prop::collection::vec(edit(TOKENS.len(), 40), 1..6)) {
        let texts = shipped();
        let text = apply(&texts[which % texts.len()], &edits, TOKENS);
        let _ = Scenario::from_toml(&text, Path::new("fuzz.toml"));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(20_000), failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn hostile_values_never_panic_and_are_named(which in any::<usize>(), k in any::<usize>(), v in 0..VALUES.len()) {
        let texts = shipped();
        let text = replace_value(&texts[which % texts.len()], k, VALUES[v]);
        if let Err(e) = Scenario::from_toml(&text, Path::new("fuzz.toml")) {
            let msg = e.to_string();
            prop_assert!(msg.starts_with("fuzz.toml: "), "message does not name the file: {msg}");
        }
    }
}
