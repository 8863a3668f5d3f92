//! Every field of `summary.json` is documented in docs/scenarios.md ("The summary"):
//! the summaries of runs that between them fill every section (planar, non-planar and
//! coaxial targets, the arm, rendered sensing, a run that ends away from the goal, a
//! scenario with warnings) are walked field by field, and each field must be named in
//! the table, by its dotted path or by a documented parent whose row names it.

mod common;

use std::collections::{BTreeMap, BTreeSet};

use serde_json::Value;
use servocell::scenario::Scenario;
use servocell::servo::{run, RunOptions};

/// The leaf fields of `v`: dotted paths, arrays of objects walked through.
fn leaves(v: &Value, prefix: &mut Vec<String>, out: &mut BTreeSet<Vec<String>>) {
    match v {
        Value::Object(m) if !m.is_empty() => {
            for (k, x) in m {
                prefix.push(k.clone());
                let nested = match x {
                    Value::Object(o) => !o.is_empty(),
                    Value::Array(a) => a.iter().any(Value::is_object),
                    _ => false,
                };
                if nested {
                    leaves(x, prefix, out);
                } else {
                    out.insert(prefix.clone());
                }
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for x in a.iter().filter(|x| x.is_object()) {
                leaves(x, prefix, out);
            }
        }
        _ => {}
    }
}

/// One row of the summary table: the names of its first cell and every backticked word
/// of the row (dotted names split too).
struct Row {
    names: Vec<String>,
    words: BTreeSet<String>,
}

fn backticked(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_owned)
        .collect()
}

fn summary_rows() -> Vec<Row> {
    let docs = std::fs::read_to_string(common::root().join("docs/scenarios.md")).unwrap();
    let start = docs
        .find("## The summary (`summary.json`)")
        .expect("docs/scenarios.md has the summary section");
    let section = &docs[start..];
    let end = section[3..].find("\n## ").map_or(section.len(), |e| e + 3);
    section[..end]
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.split(" | ").collect();
            let names = backticked(cells[0]);
            let mut words = BTreeSet::new();
            for t in backticked(l) {
                for w in t.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
                    if !w.is_empty() {
                        words.insert(w.to_owned());
                    }
                }
                words.insert(t);
            }
            Row { names, words }
        })
        .collect()
}

fn documented(path: &[String], rows: &[Row]) -> bool {
    (1..=path.len()).rev().any(|i| {
        let prefix = path[..i].join(".");
        rows.iter().any(|r| {
            r.names.iter().any(|n| n == &prefix) && path[i..].iter().all(|k| r.words.contains(k))
        })
    })
}

fn summary_of(s: &Scenario, options: &RunOptions) -> Value {
    let out = run(s, options);
    serde_json::to_value(&out.summary).unwrap()
}

#[test]
fn every_summary_field_is_documented() {
    let load = |name: &str| common::load(name);
    let mut summaries = Vec::new();
    for name in [
        "sim1_planar.toml",
        "sim_nonplanar.toml",
        "coaxial_online_noise.toml",
        "robot_exp02.toml",
    ] {
        summaries.push((
            name.to_owned(),
            summary_of(&load(name), &RunOptions::default()),
        ));
    }
    let no_plan = RunOptions {
        no_plan: true,
        ..RunOptions::default()
    };
    summaries.push((
        "sim_nonplanar --no-plan".into(),
        summary_of(&load("sim_nonplanar.toml"), &no_plan),
    ));
    let mut rendered = load("sim1_planar.toml");
    rendered.file.sensing.kind = servocell::sensing::SensingKind::Rendered;
    let path = common::scenario_path("sim1_planar.toml");
    let rendered = Scenario::from_file(rendered.file, &path).unwrap();
    summaries.push((
        "sim1 rendered".into(),
        summary_of(&rendered, &RunOptions::default()),
    ));
    let gripper = Scenario::load(&common::root().join("tests/data/gripper_arm.toml")).unwrap();
    assert!(!gripper.warnings.is_empty());
    summaries.push((
        "gripper_arm".into(),
        summary_of(&gripper, &RunOptions::default()),
    ));

    let rows = summary_rows();
    let mut missing = BTreeMap::new();
    for (name, v) in &summaries {
        let mut paths = BTreeSet::new();
        leaves(v, &mut Vec::new(), &mut paths);
        assert!(paths.len() > 20, "{name}: {} fields", paths.len());
        for p in paths {
            if !documented(&p, &rows) {
                missing.entry(p.join(".")).or_insert_with(|| name.clone());
            }
        }
    }
    assert!(
        missing.is_empty(),
        "summary fields not in docs/scenarios.md's summary table:\n{}",
        missing
            .iter()
            .map(|(p, n)| format!("{p} (in {n})"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}
