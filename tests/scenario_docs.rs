//! Every field of a scenario file is documented in docs/scenarios.md: for each table of
//! the format (coaxial targets, the arm and the nested tables included) an unknown field
//! is written into a shipped scenario, the parser's refusal lists the fields the table
//! takes, and each must be named in a table row (first cell) of that table's section, or,
//! for the nested tables, in backticks anywhere in it.

mod common;

use std::collections::BTreeSet;

use servocell::scenario::Scenario;

/// The fields the parser expects where `probe` (a line `zz_unknown = 1` placed by
/// `edit`) is refused.
fn expected_fields(table: &str, base: &str, edit: &dyn Fn(&str) -> String) -> Vec<String> {
    let (text, path) = common::scenario_text(base);
    let text = edit(&text);
    assert!(text.contains("zz_unknown"), "the probe was not placed");
    let e = Scenario::from_toml(&text, &path).unwrap_err().to_string();
    let list = e
        .split("expected one of ")
        .nth(1)
        .or_else(|| e.split("expected ").nth(1))
        .unwrap_or_else(|| panic!("{table}: no field list in: {e}"));
    assert!(e.contains("unknown field `zz_unknown`"), "{table}: {e}");
    let list = list.lines().next().unwrap();
    list.split(", ")
        .flat_map(|f| f.split(" or "))
        .map(|f| f.trim().trim_matches('`').to_owned())
        .filter(|f| !f.is_empty())
        .collect()
}

/// The section of docs/scenarios.md under the heading that starts with `heading`.
fn section(heading: &str) -> String {
    let docs = std::fs::read_to_string(common::root().join("docs/scenarios.md")).unwrap();
    let start = docs
        .find(heading)
        .unwrap_or_else(|| panic!("no section `{heading}`"));
    let rest = &docs[start + heading.len()..];
    let end = rest.find("\n## ").unwrap_or(rest.len());
    rest[..end].to_owned()
}

/// Names in the first cell of the section's table rows.
fn row_names(section: &str) -> BTreeSet<String> {
    section
        .lines()
        .filter_map(|l| l.strip_prefix("| "))
        .filter_map(|l| l.split(" |").next())
        .flat_map(|cell| {
            cell.split('`')
                .skip(1)
                .step_by(2)
                // `[[target.boxes]]` names `boxes`; `target.pose_in_world`, `pose_in_world`.
                .map(|n| {
                    let n = n.trim_matches(|c| c == '[' || c == ']');
                    n.rsplit('.').next().unwrap_or(n).to_owned()
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Whether `name` occurs in `text` as a whole word (not inside a longer identifier).
fn names(text: &str, name: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    text.match_indices(name).any(|(i, _)| {
        let before = text[..i].chars().next_back().is_none_or(|c| !ident(c));
        let after = text[i + name.len()..]
            .chars()
            .next()
            .is_none_or(|c| !ident(c));
        before && after
    })
}

/// `text` with `zz_unknown = 1` in its table `header` (a line `[x]` or `[[x]]`, comments
/// after it allowed), appended with the table when the file has none.
fn probed(text: &str, header: &str) -> String {
    let mut out = String::new();
    let mut placed = false;
    for line in text.lines() {
        out.push_str(line);
        out.push('\n');
        let bare = line.split('#').next().unwrap_or("").trim();
        if !placed && bare == header {
            out.push_str("zz_unknown = 1\n");
            placed = true;
        }
    }
    if !placed {
        out.push_str(&format!("\n{header}\nzz_unknown = 1\n"));
    }
    out
}

#[test]
fn every_scenario_field_is_documented() {
    let probe = "zz_unknown = 1";
    // (table, base scenario, where to probe, docs section, nested: named anywhere)
    type Edit = Box<dyn Fn(&str) -> String>;
    let cases: Vec<(&str, &str, Edit, &str, bool)> = vec![
        (
            "top level",
            "sim1_planar.toml",
            Box::new(move |t: &str| format!("{probe}\n{t}")),
            "## Top level",
            false,
        ),
        (
            "camera",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[camera]")),
            "## `[camera]`",
            false,
        ),
        (
            "camera.controller_intrinsics",
            "robot_calib_20.toml",
            Box::new(|t: &str| probed(t, "[camera.controller_intrinsics]")),
            "## `[camera]`",
            true,
        ),
        (
            "camera.distortion",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[camera.distortion]")),
            "## `[camera]`",
            true,
        ),
        (
            "target",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[target]")),
            "## `[target]`",
            false,
        ),
        (
            "target (coaxial)",
            "coaxial_axis_target.toml",
            Box::new(|t: &str| probed(t, "[target]")),
            "## `[target]`",
            false,
        ),
        (
            "target.circles",
            "coaxial_axis_target.toml",
            Box::new(|t: &str| t.replacen("radius", "zz_unknown = 1, radius", 1)),
            "## `[target]`",
            true,
        ),
        (
            "target.boxes",
            "sim_nonplanar.toml",
            Box::new(|t: &str| probed(t, "[[target.boxes]]")),
            "## `[target]`",
            true,
        ),
        (
            "poses.goal",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[poses.goal]")),
            "## `[poses]`",
            false,
        ),
        (
            "look_at",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[poses.goal.look_at]")),
            "## `[poses]`",
            true,
        ),
        (
            "robot",
            "robot_exp02.toml",
            Box::new(|t: &str| probed(t, "[robot]")),
            "## `[robot]`",
            false,
        ),
        (
            "robot.plan_check",
            "robot_exp02.toml",
            Box::new(|t: &str| probed(t, "[robot.plan_check]")),
            "## `[robot]`",
            false,
        ),
        (
            "robot.obstacles",
            "robot_exp02.toml",
            Box::new(|t: &str| probed(t, "[[robot.obstacles]]")),
            "## `[robot]`",
            true,
        ),
        (
            "sensing",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[sensing]")),
            "## `[sensing]`",
            false,
        ),
        (
            "self_calibration",
            "coaxial_axis_target.toml",
            Box::new(|t: &str| probed(t, "[self_calibration]")),
            "## `[self_calibration]`",
            false,
        ),
        (
            "occluder",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[occluder]")),
            "## `[occluder]`",
            false,
        ),
        (
            "render",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[render]")),
            "## `[render]`",
            false,
        ),
        (
            "record",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[record]")),
            "## `[record]`",
            false,
        ),
        (
            "planner",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[planner]")),
            "## `[planner]`",
            false,
        ),
        (
            "control",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[control]")),
            "## `[control]`",
            false,
        ),
        (
            "control.gain",
            "sim1_planar.toml",
            Box::new(|t: &str| {
                let without: Vec<&str> = t.lines().filter(|l| !l.starts_with("gain =")).collect();
                probed(&without.join("\n"), "[control.gain]")
            }),
            "## `[control]`",
            true,
        ),
        (
            "depth",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[depth]")),
            "## `[depth]`",
            false,
        ),
        (
            "stop",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[stop]")),
            "## `[stop]`",
            false,
        ),
        (
            "expect",
            "sim1_planar.toml",
            Box::new(|t: &str| probed(t, "[expect]")),
            "## `[expect]`",
            false,
        ),
    ];
    let mut missing = Vec::new();
    let mut checked = 0;
    for (table, base, edit, heading, nested) in &cases {
        let fields = expected_fields(table, base, edit.as_ref());
        assert!(!fields.is_empty(), "{table}: no fields");
        let text = section(heading);
        let rows = row_names(&text);
        for f in fields {
            checked += 1;
            // A top-level table is named by its own section.
            let own_section = *table == "top level"
                && std::fs::read_to_string(common::root().join("docs/scenarios.md"))
                    .unwrap()
                    .contains(&format!("\n## `[{f}]`"));
            let named = own_section || rows.contains(&f) || (*nested && names(&text, &f));
            if !named {
                missing.push(format!("{table}.{f} (in {heading})"));
            }
        }
    }
    assert!(checked > 100, "only {checked} fields probed");
    assert!(
        missing.is_empty(),
        "undocumented fields:\n{}",
        missing.join("\n")
    );
}
