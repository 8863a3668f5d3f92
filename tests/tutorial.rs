//! docs/tutorial.md is true: its scenario files, saved under a `mywork/` folder as it
//! says, validate and run with the outcomes it states (statuses, the collision of the
//! first try on the arm, the final errors it quotes within a tolerance, the chosen
//! auxiliary view).

mod common;

use std::path::{Path, PathBuf};

use servocell::outcome::Status;
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions};

/// The tutorial's fenced blocks tagged `toml PATH` (a whole file) or `toml PATH [TABLE]`
/// (a table that replaces the file's own), in order.
fn blocks(doc: &str) -> Vec<(String, Option<String>, String)> {
    let mut out = Vec::new();
    let mut lines = doc.lines();
    while let Some(line) = lines.next() {
        let Some(info) = line.strip_prefix("```toml ") else {
            continue;
        };
        let (path, table) = match info.split_once(' ') {
            Some((p, t)) => (p.to_owned(), Some(t.to_owned())),
            None => (info.to_owned(), None),
        };
        let body: Vec<&str> = lines.by_ref().take_while(|l| *l != "```").collect();
        out.push((path, table, body.join("\n") + "\n"));
    }
    out
}

/// `text` with its table `table` (up to the next table) replaced by `replacement`.
fn replace_table(text: &str, table: &str, replacement: &str) -> String {
    let start = text
        .find(&format!("{table}\n"))
        .expect("the table to replace");
    let end = text[start + 1..]
        .find("\n[")
        .map_or(text.len(), |e| start + 1 + e + 1);
    format!(
        "{}{}\n{}",
        &text[..start],
        replacement.trim_end(),
        &text[end..]
    )
}

/// The number after `before` in `doc` (e.g. the `0.31` of "|e_p| = 0.31 mm").
fn quoted(doc: &str, before: &str, nth: usize) -> f64 {
    let at = doc
        .match_indices(before)
        .nth(nth)
        .unwrap_or_else(|| panic!("no {nth}th `{before}`"))
        .0
        + before.len();
    let n: String = doc[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    n.parse().unwrap()
}

/// Save `text` as the tutorial's `path` under `dir` (its `../assets/` then resolved to
/// the repository's, as from a `mywork/` folder at the root) and load it.
fn save_and_load(dir: &Path, path: &str, text: &str) -> Scenario {
    let file: PathBuf = dir.join(path);
    std::fs::create_dir_all(file.parent().unwrap()).unwrap();
    let assets = common::root().join("assets");
    let text = text.replace("\"../assets/", &format!("\"{}/", assets.display()));
    std::fs::write(&file, &text).unwrap();
    Scenario::load(&file).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_tutorial_scenarios_run_as_it_says() {
    let doc = std::fs::read_to_string(common::root().join("docs/tutorial.md")).unwrap();
    let blocks = blocks(&doc);
    assert_eq!(
        blocks.len(),
        3,
        "the free camera, the arm's first try, its fix"
    );
    let dir = common::tmpdir("tutorial");

    // The free camera.
    let (path, table, text) = &blocks[0];
    assert!(table.is_none());
    let s = save_and_load(&dir, path, text);
    let aux = s
        .auxiliary_choice
        .as_ref()
        .expect("an auxiliary view chosen");
    assert_eq!(aux.turn_deg, quoted(&doc, "the goal camera turned ", 0));
    let margin = aux.margin_deg.unwrap();
    assert!((margin - quoted(&doc, "separates the two decompositions by ", 0)).abs() < 0.01);
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    let e = &sm.final_error;
    let (mm, deg) = (quoted(&doc, "|e_p| = ", 0), quoted(&doc, "mm and ", 0));
    assert!(
        (e.translation_norm_mm - mm).abs() < 0.5 * mm,
        "{} mm",
        e.translation_norm_mm
    );
    assert!(
        (e.rotation_angle_deg - deg).abs() < 0.5 * deg,
        "{}°",
        e.rotation_angle_deg
    );
    assert!((sm.sim_time_s - quoted(&doc, "converges after ", 0)).abs() < 1.0);

    // The arm, first try: refused before it moves, on the collision the page names.
    let (path, table, first) = &blocks[1];
    assert!(table.is_none());
    let s = save_and_load(&dir, path, first);
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::PlanInfeasible, "{}", sm.status_detail);
    assert!(
        sm.status_detail
            .contains("collision of link `link_4` and link `link_6`"),
        "{}",
        sm.status_detail
    );
    assert_eq!(sm.steps, 0);

    // The fix: the initial view turned the other way.
    let (fix_path, table, fix) = &blocks[2];
    assert_eq!(fix_path, path);
    let table = table.as_deref().expect("a table to replace");
    let s = save_and_load(&dir, path, &replace_table(first, table, fix));
    let sm = run(&s, &RunOptions::default()).summary;
    assert_eq!(sm.status, Status::Converged, "{}", sm.status_detail);
    let e = &sm.final_error;
    let (mm, deg) = (quoted(&doc, "|e_p| = ", 1), quoted(&doc, "mm and ", 1));
    assert!(e.translation_norm_mm < 1.0 && (e.translation_norm_mm - mm).abs() < 0.5 * mm);
    assert!(
        (e.rotation_angle_deg - deg).abs() < 0.5 * deg,
        "{}°",
        e.rotation_angle_deg
    );
    for k in 0..3 {
        assert!(e.rotation_deg[k].abs() < 0.1, "{:?}", e.rotation_deg);
    }
}
