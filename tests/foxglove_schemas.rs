//! Every `foxglove.*` channel of a recording against Foxglove's published JSON
//! schemas (`tests/data/foxglove_schemas/`, vendored from the Foxglove SDK with its
//! licence): the schema embedded in the MCAP equals the published one without its
//! descriptions, and every message validates against the published one.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;
use servocell::record::mcap_recorder::topics;
use servocell::scenario::Scenario;
use servocell::servo::RunOptions;
use servocell::session::{record_run, OutputOptions};

use common::json_schema::validate;
use common::{scenario_path, tmpdir};

/// The published schema of `name` (`foxglove.SceneUpdate` → `SceneUpdate.json`).
fn published(name: &str) -> Value {
    let file = name.strip_prefix("foxglove.").expect("a foxglove schema");
    let path = common::root()
        .join("tests/data/foxglove_schemas")
        .join(format!("{file}.json"));
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (a schema not vendored?)", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The schema without what only documents it.
fn without_descriptions(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| k.as_str() != "description" && k.as_str() != "$comment")
                .map(|(k, x)| (k.clone(), without_descriptions(x)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_descriptions).collect()),
        _ => v.clone(),
    }
}

/// The first difference between two JSON values, by path.
fn first_difference(a: &Value, b: &Value, at: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for k in x.keys().chain(y.keys()) {
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => {
                        if let Some(d) = first_difference(p, q, &format!("{at}/{k}")) {
                            return Some(d);
                        }
                    }
                    (p, q) => return Some(format!("{at}/{k}: {p:?} vs {q:?}")),
                }
            }
            None
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (p, q))| first_difference(p, q, &format!("{at}[{i}]"))),
        _ => (a != b).then(|| format!("{at}: {a} vs {b}")),
    }
}

/// Check every foxglove channel of `path`; returns the messages per topic checked.
fn check_file(path: &Path) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let mut published_of: BTreeMap<String, Value> = BTreeMap::new();
    let mut checked: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        if !schema.name.starts_with("foxglove.") {
            continue;
        }
        assert_eq!(schema.encoding, "jsonschema");
        let reference = published_of.entry(schema.name.clone()).or_insert_with(|| {
            let p = published(&schema.name);
            let embedded: Value = serde_json::from_slice(&schema.data).unwrap();
            if let Some(d) = first_difference(&embedded, &without_descriptions(&p), "") {
                panic!(
                    "{} on {}: the embedded schema differs from the published one at {d}",
                    schema.name, m.channel.topic
                );
            }
            p
        });
        let value: Value = serde_json::from_slice(&m.data).unwrap();
        if let Err(e) = validate(reference, &value, &m.channel.topic) {
            panic!("{} ({}): {e}", m.channel.topic, schema.name);
        }
        *checked.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    checked
}

fn record(name: &str, tag: &str) -> std::path::PathBuf {
    let s = Scenario::load(&scenario_path(name)).unwrap();
    let dir = tmpdir(tag);
    let mut out = OutputOptions::in_dir(&dir);
    out.quiet = true;
    out.plots = false;
    let (_, files) = record_run(&s, &RunOptions::default(), &out).unwrap();
    files.mcap.unwrap().0
}

#[test]
fn the_validator_refuses_what_the_published_schemas_refuse() {
    let s = published("foxglove.ImageAnnotations");
    let ok = serde_json::json!({"circles": [], "points": [], "texts": []});
    assert!(validate(&s, &ok, "m").is_ok());
    let bad_type = serde_json::json!({"circles": [], "texts": [], "points": [{
        "timestamp": {"sec": 0, "nsec": 0}, "type": 7, "points": [],
        "outline_color": {"r": 0, "g": 0, "b": 0, "a": 1}, "outline_colors": [],
        "fill_color": {"r": 0, "g": 0, "b": 0, "a": 1}, "thickness": 1}]});
    assert!(validate(&s, &bad_type, "m").unwrap_err().contains("oneOf"));
    let extra = serde_json::json!({"circles": [], "points": [], "texts": [], "x": 1});
    assert!(validate(&s, &extra, "m").is_err());
    let missing = serde_json::json!({"circles": [], "points": []});
    assert!(validate(&s, &missing, "m").is_err());
    let tf = published("foxglove.FrameTransform");
    let nsec = serde_json::json!({"timestamp": {"sec": 0, "nsec": 1_000_000_000u64},
        "parent_frame_id": "a", "child_frame_id": "b",
        "translation": {"x": 0, "y": 0, "z": 0},
        "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}});
    assert!(validate(&tf, &nsec, "m").is_err());
}

/// The free camera (sim1): images, calibration, annotations and the plan's, frames,
/// the planned and actual paths, the scene.
#[test]
fn a_free_camera_recording_has_the_published_schemas() {
    let checked = check_file(&record("sim1_planar.toml", "sim1"));
    for topic in [
        topics::IMAGE,
        topics::CALIBRATION,
        topics::ANNOTATIONS,
        topics::PLAN_ANNOTATIONS,
        topics::TF,
        topics::PLANNED_PATH,
        topics::ACTUAL_PATH,
        topics::SCENE,
    ] {
        assert!(checked.get(topic).is_some_and(|&n| n > 0), "{topic}");
    }
}

/// The robot's scene carries cylinders (its links) and its frame chain.
#[test]
fn a_robot_recording_has_the_published_schemas() {
    let path = record("robot_exp02.toml", "robot");
    let checked = check_file(&path);
    assert!(checked[topics::SCENE] > 0 && checked[topics::TF] > 0);
    let bytes = std::fs::read(&path).unwrap();
    let scene = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == topics::SCENE)
        .unwrap();
    let v: Value = serde_json::from_slice(&scene.data).unwrap();
    let cylinders: usize = v["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["cylinders"].as_array().unwrap().len())
        .sum();
    assert!(
        cylinders > 0,
        "the arm's links and the board's dots are cylinders"
    );
}

/// A coaxial target (chapter 5) with its fitted ellipses.
#[test]
fn a_coaxial_recording_has_the_published_schemas() {
    let checked = check_file(&record("coaxial_axis_target.toml", "coaxial"));
    assert!(checked[topics::ANNOTATIONS] > 0);
}
