//! Every `foxglove.*` channel of a recording against Foxglove's published JSON
//! schemas (`tests/data/foxglove_schemas/`, vendored from the Foxglove SDK with its
//! licence), in both encodings. JSON: the schema embedded in the MCAP equals the
//! published one without its descriptions. Protobuf: the embedded descriptor has the
//! published schema's fields, types and enumeration numbers. In both, every message
//! (protobuf decoded by the embedded descriptor) validates against the published one.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;
use servocell::foxglove::Encoding;
use servocell::record::mcap_recorder::topics;
use servocell::record::McapOptions;
use servocell::scenario::Scenario;
use servocell::servo::RunOptions;
use servocell::session::{record_run, OutputOptions};

use common::json_schema::{published, validate};
use common::protobuf::{message_json, Descriptors};
use common::{scenario_path, tmpdir};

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

/// Check every foxglove channel of `path`, all in `encoding`; returns the messages per
/// topic checked.
fn check_file(path: &Path, encoding: Encoding) -> BTreeMap<String, usize> {
    let bytes = std::fs::read(path).unwrap();
    let mut published_of: BTreeMap<String, Value> = BTreeMap::new();
    let mut checked: BTreeMap<String, usize> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        if !schema.name.starts_with("foxglove.") {
            continue;
        }
        assert_eq!(schema.encoding, encoding.schema_encoding());
        assert_eq!(m.channel.message_encoding, encoding.name());
        let reference = published_of.entry(schema.name.clone()).or_insert_with(|| {
            let p = published(&schema.name);
            match encoding {
                Encoding::Json => {
                    let embedded: Value = serde_json::from_slice(&schema.data).unwrap();
                    if let Some(d) = first_difference(&embedded, &without_descriptions(&p), "")
                    {
                        panic!(
                            "{} on {}: the embedded schema differs from the published one at {d}",
                            schema.name, m.channel.topic
                        );
                    }
                }
                Encoding::Protobuf => {
                    let d = Descriptors::parse(&schema.data).unwrap();
                    if let Err(e) = d.conforms(&schema.name, &p) {
                        panic!(
                            "{} on {}: the embedded descriptor differs from the published schema: {e}",
                            schema.name, m.channel.topic
                        );
                    }
                }
            }
            p
        });
        let value = message_json(schema, &m.channel.message_encoding, &m.data);
        if let Err(e) = validate(reference, &value, &m.channel.topic) {
            panic!("{} ({}): {e}", m.channel.topic, schema.name);
        }
        *checked.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    checked
}

fn record(name: &str, tag: &str, encoding: Encoding) -> std::path::PathBuf {
    let s = Scenario::load(&scenario_path(name)).unwrap();
    let dir = tmpdir(tag);
    let mut out = OutputOptions::in_dir(&dir);
    out.quiet = true;
    out.plots = false;
    out.mcap_options = McapOptions::default().encoded(encoding);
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
/// the planned and actual paths, the scene; in both encodings, with the same messages.
#[test]
fn a_free_camera_recording_has_the_published_schemas() {
    let json = record("sim1_planar.toml", "sim1-json", Encoding::Json);
    let checked = check_file(&json, Encoding::Json);
    let protobuf = record("sim1_planar.toml", "sim1-protobuf", Encoding::Protobuf);
    assert_eq!(check_file(&protobuf, Encoding::Protobuf), checked);
    let (a, b) = (
        std::fs::read(&json).unwrap(),
        std::fs::read(&protobuf).unwrap(),
    );
    let (a, b) = (mcap_messages(&a), mcap_messages(&b));
    assert_eq!(a.len(), b.len());
    for ((ta, va), (tb, vb)) in a.iter().zip(&b) {
        assert_eq!(ta, tb);
        // The SDK's ImageAnnotations has a message-level timestamp and metadata the
        // JSON form leaves out (both optional in the published schema).
        let mut vb = vb.clone();
        let annotations = [topics::ANNOTATIONS, topics::PLAN_ANNOTATIONS].contains(&tb.as_str());
        if let Some(o) = vb.as_object_mut().filter(|_| annotations) {
            o.remove("timestamp");
            o.remove("metadata");
        }
        assert!(same_numbers(va, &vb), "{ta}: the two encodings differ");
    }
    assert!(
        b.len() > 1000 && b.iter().any(|(t, _)| t == topics::IMAGE),
        "{} messages",
        b.len()
    );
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
    let path = record("robot_exp02.toml", "robot", Encoding::Protobuf);
    let checked = check_file(&path, Encoding::Protobuf);
    assert!(checked[topics::SCENE] > 0 && checked[topics::TF] > 0);
    let bytes = std::fs::read(&path).unwrap();
    let scene = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == topics::SCENE)
        .unwrap();
    let v = message_json(
        scene.channel.schema.as_ref().unwrap(),
        &scene.channel.message_encoding,
        &scene.data,
    );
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
    let checked = check_file(
        &record("coaxial_axis_target.toml", "coaxial", Encoding::Protobuf),
        Encoding::Protobuf,
    );
    assert!(checked[topics::ANNOTATIONS] > 0);
}

/// Every message of a file, in order, as (topic, JSON).
fn mcap_messages(bytes: &[u8]) -> Vec<(String, Value)> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(Result::unwrap)
        .map(|m| {
            let v = message_json(
                m.channel.schema.as_ref().unwrap(),
                &m.channel.message_encoding,
                &m.data,
            );
            (m.channel.topic.clone(), v)
        })
        .collect()
}

/// Equal JSON values, numbers compared by value (`1` and `1.0` alike) to the last
/// bits of a double (serde_json's default float parsing is not correctly rounded: the
/// JSON text of a double can read back one ulp away).
fn same_numbers(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            (x - y).abs() <= 1e-14 * x.abs().max(1.0)
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| same_numbers(v, w)))
        }
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(v, w)| same_numbers(v, w))
        }
        _ => a == b,
    }
}

/// A descriptor that differs from the published schema is caught: a field renamed, an
/// enumeration number changed.
#[test]
fn the_descriptor_check_refuses_what_differs_from_the_published_schema() {
    let schema = servocell::foxglove::descriptor("foxglove.ImageAnnotations").unwrap();
    let d = Descriptors::parse(&schema).unwrap();
    let p = published("foxglove.ImageAnnotations");
    d.conforms("foxglove.ImageAnnotations", &p).unwrap();
    let mut renamed = p.clone();
    let circles = renamed["properties"]["circles"].take();
    renamed["properties"]["rings"] = circles;
    renamed["properties"]
        .as_object_mut()
        .unwrap()
        .remove("circles");
    assert!(d
        .conforms("foxglove.ImageAnnotations", &renamed)
        .unwrap_err()
        .contains("rings"));
    let mut renumbered = p;
    let kinds = &mut renumbered["properties"]["points"]["items"]["properties"]["type"]["oneOf"];
    kinds[0]["const"] = Value::from(9);
    assert!(d
        .conforms("foxglove.ImageAnnotations", &renumbered)
        .unwrap_err()
        .contains("values"));
}
