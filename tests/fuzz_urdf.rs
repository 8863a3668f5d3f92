//! The URDF loading path under generated input: parsing and chain extraction
//! (`RobotModel::from_str`), and for every model that loads, the rapier multibody
//! (`RobotWorld::new`) and the kinematics — never a panic, and every error names the
//! file. Two generators: byte-level mutations of the shipped arm (XML punctuation,
//! tags, numbers), and hostile attribute values (NaN, ±inf, 0, negatives, huge) put
//! into every numeric attribute. `PROPTEST_CASES` raises the count; the default runs
//! 100 000 cases in total.

use std::path::Path;

mod common;

use common::mutation::{apply, cases, edit};
use proptest::prelude::*;
use servocell::robot::kinematics::Kinematics;
use servocell::robot::model::RobotModel;
use servocell::robot::world::RobotWorld;

fn urdf() -> String {
    std::fs::read_to_string(common::root().join("assets/robots/kr16.urdf")).unwrap()
}

const TOKENS: &[&str] = &[
    "<",
    ">",
    "/>",
    "</link>",
    "</joint>",
    "\"",
    "=",
    " ",
    "<joint name=\"j\" type=\"revolute\">",
    "<link name=\"x\"/>",
    "type=\"prismatic\"",
    "type=\"floating\"",
    "<mesh filename=\"none.stl\"/>",
    "nan",
    "inf",
    "-1",
    "0",
    "1e308",
    "<!--",
    "-->",
    "&amp;",
    "&bogus;",
];

/// Load, and when the model loads, build its multibody and evaluate its kinematics.
fn load_all_the_way(text: &str) -> Result<(), String> {
    let file = Path::new("fuzz.urdf");
    let model = RobotModel::from_str(text, file, Path::new("/nonexistent"), "world", "flange")
        .map_err(|e| e.to_string())?;
    let kin = Kinematics::new(&model);
    let n = model.joints.len();
    let q = nalgebra::DVector::from_fn(n, |i, _| [0.1, -0.5, 0.4, 0.2, 0.3, -0.1][i % 6]);
    let _ = kin.forward(&q);
    let _ = kin.jacobian(&q);
    let armature = nalgebra::DVector::repeat(n, 0.01);
    RobotWorld::new(&model, &armature, 1000.0).map_err(|e| e.to_string())?;
    Ok(())
}

const VALUES: &[&str] = &[
    "nan", "inf", "-inf", "0", "-1", "1e308", "-1e308", "1e-320", "", "x", "1 2",
];

/// Replace the `k`-th number inside an attribute value by a hostile one.
fn replace_number(text: &str, k: usize, v: &str) -> String {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    let mut in_attr = false;
    while i < bytes.len() {
        if bytes[i] == b'"' {
            in_attr = !in_attr;
            i += 1;
            continue;
        }
        let c = bytes[i];
        if in_attr && (c.is_ascii_digit() || c == b'-' || c == b'.') {
            let s = i;
            while i < bytes.len()
                && (bytes[i].is_ascii_digit() || matches!(bytes[i], b'-' | b'.' | b'e' | b'E'))
            {
                i += 1;
            }
            spans.push((s, i));
            continue;
        }
        i += 1;
    }
    if spans.is_empty() {
        return text.to_owned();
    }
    let (a, b) = spans[k % spans.len()];
    format!("{}{}{}", &text[..a], v, &text[b..])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(70_000), failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn mutated_urdfs_never_panic(edits in prop::collection::vec(edit(TOKENS.len(), 60), 1..5)) {
        let text = apply(&urdf(), &edits, TOKENS);
        if let Err(msg) = load_all_the_way(&text) {
            prop_assert!(msg.contains("fuzz.urdf"), "message does not name the file: {msg}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(30_000), failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn hostile_numbers_never_panic_and_are_named(k in any::<usize>(), v in 0..VALUES.len()) {
        let text = replace_number(&urdf(), k, VALUES[v]);
        if let Err(msg) = load_all_the_way(&text) {
            prop_assert!(msg.contains("fuzz.urdf"), "message does not name the file: {msg}");
        }
    }
}

/// The case the fuzzer found: a negative cylinder radius reached the physics engine's
/// assertion. It is now refused, naming the file, the element and the reason.
#[test]
fn a_negative_cylinder_radius_is_refused_by_name() {
    let text = urdf().replacen("radius=\"0.25\"", "radius=\"-0.25\"", 1);
    let err = load_all_the_way(&text).unwrap_err();
    assert!(
        err.starts_with("fuzz.urdf: <link name=\"base_link\"> <visual> <cylinder>"),
        "{err}"
    );
    assert!(err.contains("finite and positive"), "{err}");
}
