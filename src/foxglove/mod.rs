//! Foxglove's well-known message types as servocell writes them, in both of their
//! encodings: JSON (MCAP schema encoding `jsonschema`, message encoding `json`) with
//! the JSON schemas that describe them, and protobuf ([`protobuf`]: the Foxglove SDK's
//! prost types and descriptors).
//!
//! The JSON schemas are written here from Foxglove's published schema definitions
//! (`foxglove-sdk`, `schemas/jsonschema/<Name>.json`): same schema names
//! (`foxglove.FrameTransform`, …), same titles, field names, types, required lists,
//! nesting and enumerations (named constants under `oneOf`); only the descriptions
//! are left out. `tests/foxglove_schemas.rs` compares each with the published file
//! (vendored in `tests/data/foxglove_schemas/`), and the protobuf descriptors'
//! fields with the same files.
//!
//! Conventions: a `Timestamp` is simulation time since the start of the run; colours
//! are RGBA in [0, 1]; image coordinates are pixels with the origin at the top-left
//! *corner* of the top-left pixel (Foxglove's convention; servocell's pixel centres are
//! at integer coordinates, so annotations are shifted by +0.5 px).

mod protobuf;

pub use protobuf::{compressed_image, descriptor, encode_into, WellKnown};

use nalgebra::{Isometry3, Vector2};
use serde::Serialize;
use serde_json::{json, Value};

/// How a recording encodes Foxglove's well-known messages (servocell's own time series
/// are JSON in both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Encoding {
    /// The Foxglove SDK's protobuf messages and descriptors (smaller, faster to write).
    #[default]
    Protobuf,
    /// JSON with the published JSON schemas (readable with any JSON tool).
    Json,
}

impl Encoding {
    /// `protobuf` or `json`: the MCAP message encoding.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Protobuf => "protobuf",
            Encoding::Json => "json",
        }
    }

    /// The MCAP schema encoding that goes with it.
    pub fn schema_encoding(self) -> &'static str {
        match self {
            Encoding::Protobuf => "protobuf",
            Encoding::Json => "jsonschema",
        }
    }
}

impl std::str::FromStr for Encoding {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "protobuf" => Ok(Encoding::Protobuf),
            "json" => Ok(Encoding::Json),
            _ => Err(format!("{s:?} is not an MCAP encoding (protobuf or json)")),
        }
    }
}

/// A channel's schema as a recording declares it: name, encoding and data (a JSON
/// schema, or a protobuf `FileDescriptorSet`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSchema {
    pub name: &'static str,
    pub encoding: Encoding,
    pub data: std::borrow::Cow<'static, [u8]>,
}

impl ChannelSchema {
    /// A well-known schema servocell writes, by its exact name, in `encoding`; `None`
    /// for another name.
    pub fn well_known(name: &str, encoding: Encoding) -> Option<Self> {
        let name = *SCHEMA_NAMES.iter().find(|n| **n == name)?;
        let data = match encoding {
            Encoding::Json => serde_json::to_vec(&schema(name)?).ok()?.into(),
            Encoding::Protobuf => descriptor(name)?,
        };
        Some(Self {
            name,
            encoding,
            data,
        })
    }
}

/// Foxglove's `time` (seconds and nanoseconds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Timestamp {
    pub sec: u64,
    pub nsec: u32,
}

impl Timestamp {
    /// From nanoseconds.
    pub fn from_nanos(ns: u64) -> Self {
        Self {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// Simulation time (s) → MCAP log time (ns). Negative or non-finite times map to 0.
pub fn nanos(t_s: f64) -> u64 {
    if t_s.is_finite() && t_s > 0.0 {
        (t_s * 1e9).round() as u64
    } else {
        0
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl Pose {
    /// The pose of frame b in frame a, from `a_from_b`.
    pub fn from_isometry(a_from_b: &Isometry3<f64>) -> Self {
        let t = a_from_b.translation.vector;
        let q = a_from_b.rotation;
        Self {
            position: Vector3 {
                x: t.x,
                y: t.y,
                z: t.z,
            },
            orientation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        }
    }

    /// A position with identity orientation.
    pub fn at(p: &nalgebra::Point3<f64>) -> Self {
        Self::from_isometry(&Isometry3::translation(p.x, p.y, p.z))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

impl Color {
    pub const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Self {
        Self { r, g, b, a }
    }
    pub const TRANSPARENT: Color = Color::rgba(0.0, 0.0, 0.0, 0.0);
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point2 {
    pub x: f64,
    pub y: f64,
}

impl Point2 {
    /// From servocell pixel coordinates (pixel centres at integers) to Foxglove's
    /// (origin at the top-left corner of the top-left pixel).
    pub fn from_pixel(p: [f64; 2]) -> Self {
        Self {
            x: p[0] + 0.5,
            y: p[1] + 0.5,
        }
    }
    pub fn from_vector(p: &Vector2<f64>) -> Self {
        Self::from_pixel([p.x, p.y])
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

/// `foxglove.FrameTransform`: the pose of `child_frame_id` in `parent_frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransform {
    pub timestamp: Timestamp,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

impl FrameTransform {
    pub fn new(
        timestamp: Timestamp,
        parent: &str,
        child: &str,
        parent_from_child: &Isometry3<f64>,
    ) -> Self {
        let p = Pose::from_isometry(parent_from_child);
        Self {
            timestamp,
            parent_frame_id: parent.to_owned(),
            child_frame_id: child.to_owned(),
            translation: p.position,
            rotation: p.orientation,
        }
    }
}

/// `foxglove.PosesInFrame`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PosesInFrame {
    pub timestamp: Timestamp,
    pub frame_id: String,
    pub poses: Vec<Pose>,
}

/// `foxglove.CameraCalibration` (`K`, `R` row-major 3×3, `P` row-major 3×4).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraCalibration {
    pub timestamp: Timestamp,
    pub frame_id: String,
    pub width: u32,
    pub height: u32,
    pub distortion_model: String,
    #[serde(rename = "D")]
    pub d: Vec<f64>,
    #[serde(rename = "K")]
    pub k: [f64; 9],
    #[serde(rename = "R")]
    pub r: [f64; 9],
    #[serde(rename = "P")]
    pub p: [f64; 12],
}

impl CameraCalibration {
    /// From servocell's camera model. K carries the skew `f s_θ` of (2.26); the
    /// plumb-bob coefficients `c1, c2, c3, p1, p2` of (2.29) map to OpenCV's
    /// `(k1, k2, p1, p2, k3)`.
    pub fn from_camera(
        timestamp: Timestamp,
        frame_id: &str,
        camera: &crate::geometry::Camera,
    ) -> Self {
        let k = camera.intrinsics.matrix();
        let km = [
            k[(0, 0)],
            k[(0, 1)],
            k[(0, 2)],
            k[(1, 0)],
            k[(1, 1)],
            k[(1, 2)],
            k[(2, 0)],
            k[(2, 1)],
            k[(2, 2)],
        ];
        let d = match &camera.distortion {
            Some(pb) => vec![pb.c1, pb.c2, pb.p1, pb.p2, pb.c3],
            None => vec![0.0; 5],
        };
        Self {
            timestamp,
            frame_id: frame_id.to_owned(),
            width: camera.width,
            height: camera.height,
            distortion_model: "plumb_bob".to_owned(),
            d,
            k: km,
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                km[0], km[1], km[2], 0.0, km[3], km[4], km[5], 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
        }
    }
}

/// `foxglove.CompressedImage` (`data` base64 in JSON).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompressedImage {
    pub timestamp: Timestamp,
    pub frame_id: String,
    pub data: String,
    pub format: String,
}

/// `foxglove.CircleAnnotation`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CircleAnnotation {
    pub timestamp: Timestamp,
    pub position: Point2,
    pub diameter: f64,
    pub thickness: f64,
    pub fill_color: Color,
    pub outline_color: Color,
    pub metadata: Vec<KeyValuePair>,
}

/// `foxglove.PointsAnnotationType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointsType {
    Points = 1,
    LineLoop = 2,
    LineStrip = 3,
    LineList = 4,
}

impl Serialize for PointsType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.PointsAnnotation`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointsAnnotation {
    pub timestamp: Timestamp,
    #[serde(rename = "type")]
    pub kind: PointsType,
    pub points: Vec<Point2>,
    pub outline_color: Color,
    pub outline_colors: Vec<Color>,
    pub fill_color: Color,
    pub thickness: f64,
    pub metadata: Vec<KeyValuePair>,
}

/// `foxglove.TextAnnotation`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextAnnotation {
    pub timestamp: Timestamp,
    pub position: Point2,
    pub text: String,
    pub font_size: f64,
    pub text_color: Color,
    pub background_color: Color,
    pub metadata: Vec<KeyValuePair>,
}

/// `foxglove.ImageAnnotations`.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct ImageAnnotations {
    pub circles: Vec<CircleAnnotation>,
    pub points: Vec<PointsAnnotation>,
    pub texts: Vec<TextAnnotation>,
}

/// `foxglove.SpherePrimitive` (`size` = diameters).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpherePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

/// `foxglove.CylinderPrimitive`: axis along z of its pose, `size` = bounding box
/// (diameters in x and y, length in z), the faces' diameters scaled by
/// `bottom_scale` / `top_scale`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CylinderPrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

/// `foxglove.Point3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Point3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `foxglove.LineType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineType {
    LineStrip = 0,
    LineLoop = 1,
    LineList = 2,
}

impl Serialize for LineType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinePrimitive {
    #[serde(rename = "type")]
    pub kind: LineType,
    pub pose: Pose,
    pub thickness: f64,
    pub scale_invariant: bool,
    pub points: Vec<Point3>,
    pub color: Color,
    pub colors: Vec<Color>,
    pub indices: Vec<u32>,
}

/// `foxglove.SceneEntity`. servocell writes cubes, spheres, lines and (robot links)
/// cylinders; the other primitive lists stay empty but present.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    pub timestamp: Timestamp,
    pub frame_id: String,
    pub id: String,
    pub lifetime: Timestamp,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Vec<Value>,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Vec<SpherePrimitive>,
    pub cylinders: Vec<CylinderPrimitive>,
    pub lines: Vec<LinePrimitive>,
    pub triangles: Vec<Value>,
    pub texts: Vec<Value>,
    pub models: Vec<Value>,
}

impl SceneEntity {
    /// An empty entity that stays until replaced, locked to `frame_id`.
    pub fn new(timestamp: Timestamp, frame_id: &str, id: &str) -> Self {
        Self {
            timestamp,
            frame_id: frame_id.to_owned(),
            id: id.to_owned(),
            lifetime: Timestamp { sec: 0, nsec: 0 },
            frame_locked: true,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }

    /// Add a cylinder.
    pub fn push_cylinder(&mut self, c: &CylinderPrimitive) {
        self.cylinders.push(c.clone());
    }
}

/// `foxglove.SceneEntityDeletionType`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeletionType {
    MatchingId = 0,
    All = 1,
}

impl Serialize for DeletionType {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntityDeletion {
    pub timestamp: Timestamp,
    #[serde(rename = "type")]
    pub kind: DeletionType,
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

// ---------------------------------------------------------------------------------
// JSON schemas, as published (descriptions left out).

fn number() -> Value {
    json!({"type": "number"})
}
fn integer() -> Value {
    json!({"type": "integer", "minimum": 0})
}
fn string() -> Value {
    json!({"type": "string"})
}
fn boolean() -> Value {
    json!({"type": "boolean"})
}
fn bytes() -> Value {
    json!({"type": "string", "contentEncoding": "base64"})
}
fn array(items: Value) -> Value {
    json!({"type": "array", "items": items})
}
fn fixed_array(items: Value, n: usize) -> Value {
    json!({"type": "array", "items": items, "minItems": n, "maxItems": n})
}
/// An object whose every property is required.
fn object(title: &str, props: &[(&str, Value)]) -> Value {
    let optional: [&str; 0] = [];
    object_with_optional(title, props, &optional)
}
/// An object whose properties are required except `optional`.
fn object_with_optional(title: &str, props: &[(&str, Value)], optional: &[&str]) -> Value {
    let mut properties = serde_json::Map::new();
    for (k, v) in props {
        properties.insert((*k).to_owned(), v.clone());
    }
    let required: Vec<&str> = props
        .iter()
        .map(|(k, _)| *k)
        .filter(|k| !optional.contains(k))
        .collect();
    json!({"title": title, "type": "object", "properties": properties, "required": required})
}
/// An enumeration in the published form: `oneOf` named constants.
fn enumeration(title: &str, values: &[(&str, u8)]) -> Value {
    let one_of: Vec<Value> = values
        .iter()
        .map(|(name, v)| json!({"title": name, "const": v}))
        .collect();
    json!({"title": title, "oneOf": one_of})
}
/// `time` and `duration`: seconds and nanoseconds, neither required.
fn time_like(title: &str, sec: Value) -> Value {
    json!({
        "type": "object",
        "title": title,
        "properties": {
            "sec": sec,
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
    })
}
fn time() -> Value {
    time_like("time", integer())
}
fn duration() -> Value {
    time_like("duration", json!({"type": "integer"}))
}
fn xyz(title: &str) -> Value {
    object(title, &[("x", number()), ("y", number()), ("z", number())])
}
fn vector3() -> Value {
    xyz("foxglove.Vector3")
}
fn point3() -> Value {
    xyz("foxglove.Point3")
}
fn quaternion() -> Value {
    object(
        "foxglove.Quaternion",
        &[
            ("x", number()),
            ("y", number()),
            ("z", number()),
            ("w", number()),
        ],
    )
}
fn pose() -> Value {
    object(
        "foxglove.Pose",
        &[("position", vector3()), ("orientation", quaternion())],
    )
}
fn color() -> Value {
    object(
        "foxglove.Color",
        &[
            ("r", number()),
            ("g", number()),
            ("b", number()),
            ("a", number()),
        ],
    )
}
fn point2() -> Value {
    object("foxglove.Point2", &[("x", number()), ("y", number())])
}
fn metadata() -> Value {
    array(object(
        "foxglove.KeyValuePair",
        &[("key", string()), ("value", string())],
    ))
}

fn image_annotations(name: &str) -> Value {
    let circle = object_with_optional(
        "foxglove.CircleAnnotation",
        &[
            ("timestamp", time()),
            ("position", point2()),
            ("diameter", number()),
            ("thickness", number()),
            ("fill_color", color()),
            ("outline_color", color()),
            ("metadata", metadata()),
        ],
        &["metadata"],
    );
    let kind = enumeration(
        "foxglove.PointsAnnotationType",
        &[
            ("UNKNOWN", 0),
            ("POINTS", 1),
            ("LINE_LOOP", 2),
            ("LINE_STRIP", 3),
            ("LINE_LIST", 4),
        ],
    );
    let points = object_with_optional(
        "foxglove.PointsAnnotation",
        &[
            ("timestamp", time()),
            ("type", kind),
            ("points", array(point2())),
            ("outline_color", color()),
            ("outline_colors", array(color())),
            ("fill_color", color()),
            ("thickness", number()),
            ("metadata", metadata()),
        ],
        &["metadata"],
    );
    let text = object_with_optional(
        "foxglove.TextAnnotation",
        &[
            ("timestamp", time()),
            ("position", point2()),
            ("text", string()),
            ("font_size", number()),
            ("text_color", color()),
            ("background_color", color()),
            ("metadata", metadata()),
        ],
        &["metadata"],
    );
    object_with_optional(
        name,
        &[
            ("timestamp", time()),
            ("circles", array(circle)),
            ("points", array(points)),
            ("texts", array(text)),
            ("metadata", metadata()),
        ],
        &["timestamp", "metadata"],
    )
}

fn scene_update(name: &str) -> Value {
    let posed = |title: &str, fields: &[(&str, Value)]| {
        let mut props = vec![("pose", pose())];
        props.extend(fields.iter().cloned());
        object(title, &props)
    };
    let arrow = posed(
        "foxglove.ArrowPrimitive",
        &[
            ("shaft_length", number()),
            ("shaft_diameter", number()),
            ("head_length", number()),
            ("head_diameter", number()),
            ("color", color()),
        ],
    );
    let cube = posed(
        "foxglove.CubePrimitive",
        &[("size", vector3()), ("color", color())],
    );
    let sphere = posed(
        "foxglove.SpherePrimitive",
        &[("size", vector3()), ("color", color())],
    );
    let cylinder = posed(
        "foxglove.CylinderPrimitive",
        &[
            ("size", vector3()),
            ("bottom_scale", number()),
            ("top_scale", number()),
            ("color", color()),
        ],
    );
    let line_type = enumeration(
        "foxglove.LineType",
        &[("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)],
    );
    let line = object(
        "foxglove.LinePrimitive",
        &[
            ("type", line_type),
            ("pose", pose()),
            ("thickness", number()),
            ("scale_invariant", boolean()),
            ("points", array(point3())),
            ("color", color()),
            ("colors", array(color())),
            ("indices", array(integer())),
        ],
    );
    let triangles = posed(
        "foxglove.TriangleListPrimitive",
        &[
            ("points", array(point3())),
            ("color", color()),
            ("colors", array(color())),
            ("indices", array(integer())),
        ],
    );
    let text = posed(
        "foxglove.TextPrimitive",
        &[
            ("billboard", boolean()),
            ("font_size", number()),
            ("scale_invariant", boolean()),
            ("color", color()),
            ("text", string()),
        ],
    );
    let model = posed(
        "foxglove.ModelPrimitive",
        &[
            ("scale", vector3()),
            ("color", color()),
            ("override_color", boolean()),
            ("url", string()),
            ("media_type", string()),
            ("data", bytes()),
        ],
    );
    let entity = object(
        "foxglove.SceneEntity",
        &[
            ("timestamp", time()),
            ("frame_id", string()),
            ("id", string()),
            ("lifetime", duration()),
            ("frame_locked", boolean()),
            ("metadata", metadata()),
            ("arrows", array(arrow)),
            ("cubes", array(cube)),
            ("spheres", array(sphere)),
            ("cylinders", array(cylinder)),
            ("lines", array(line)),
            ("triangles", array(triangles)),
            ("texts", array(text)),
            ("models", array(model)),
        ],
    );
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        &[
            ("timestamp", time()),
            (
                "type",
                enumeration(
                    "foxglove.SceneEntityDeletionType",
                    &[("MATCHING_ID", 0), ("ALL", 1)],
                ),
            ),
            ("id", string()),
        ],
    );
    object(
        name,
        &[("deletions", array(deletion)), ("entities", array(entity))],
    )
}

/// The JSON schema of a Foxglove well-known schema, by its exact name; `None` for a
/// name servocell does not write.
pub fn schema(name: &str) -> Option<Value> {
    let v = match name {
        "foxglove.FrameTransform" => object(
            name,
            &[
                ("timestamp", time()),
                ("parent_frame_id", string()),
                ("child_frame_id", string()),
                ("translation", vector3()),
                ("rotation", quaternion()),
            ],
        ),
        "foxglove.PosesInFrame" => object(
            name,
            &[
                ("timestamp", time()),
                ("frame_id", string()),
                ("poses", array(pose())),
            ],
        ),
        "foxglove.CameraCalibration" => object(
            name,
            &[
                ("timestamp", time()),
                ("frame_id", string()),
                ("width", integer()),
                ("height", integer()),
                ("distortion_model", string()),
                ("D", array(number())),
                ("K", fixed_array(number(), 9)),
                ("R", fixed_array(number(), 9)),
                ("P", fixed_array(number(), 12)),
            ],
        ),
        "foxglove.CompressedImage" => object(
            name,
            &[
                ("timestamp", time()),
                ("frame_id", string()),
                ("data", bytes()),
                ("format", string()),
            ],
        ),
        "foxglove.ImageAnnotations" => image_annotations(name),
        "foxglove.SceneUpdate" => scene_update(name),
        _ => return None,
    };
    Some(v)
}

/// The Foxglove schemas servocell writes.
pub const SCHEMA_NAMES: [&str; 6] = [
    "foxglove.FrameTransform",
    "foxglove.PosesInFrame",
    "foxglove.CameraCalibration",
    "foxglove.CompressedImage",
    "foxglove.ImageAnnotations",
    "foxglove.SceneUpdate",
];

/// A JSON schema for servocell's own time-series messages: an object with a
/// `timestamp` and the given fields (each `"number"` or an array of numbers, by its
/// JSON schema fragment).
pub fn series_schema(title: &str, fields: &[(&str, Value)]) -> Value {
    let mut props = vec![("timestamp", time()), ("t_s", number())];
    props.extend(fields.iter().cloned());
    object(title, &props)
}

/// Fragment: an array of numbers.
pub fn numbers() -> Value {
    array(number())
}
/// Fragment: an array of strings.
pub fn strings() -> Value {
    array(string())
}
/// Fragment: a number.
pub fn scalar() -> Value {
    number()
}
/// Fragment: an array of `[u, v]` pairs.
pub fn pairs() -> Value {
    array(fixed_array(number(), 2))
}

/// Standard base64 (RFC 4648, with padding), as Foxglove expects for `bytes` fields in
/// JSON messages.
pub fn base64_encode(bytes: &[u8]) -> String {
    let mut out = Vec::with_capacity(bytes.len().div_ceil(3) * 4);
    base64_encode_into(bytes, &mut out);
    String::from_utf8(out).expect("base64 is ASCII")
}

/// [`base64_encode`], appended to `out`.
pub fn base64_encode_into(bytes: &[u8], out: &mut Vec<u8>) {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    out.reserve(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(A[(n >> 18) as usize & 63]);
        out.push(A[(n >> 12) as usize & 63]);
        out.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63]
        } else {
            b'='
        });
        out.push(if c.len() > 2 {
            A[n as usize & 63]
        } else {
            b'='
        });
    }
}

/// Inverse of [`base64_encode`]; `None` on a malformed string.
pub fn base64_decode(text: &str) -> Option<Vec<u8>> {
    fn val(c: u8) -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    }
    let s = text.as_bytes();
    if s.len() % 4 != 0 {
        return None;
    }
    let mut out = Vec::with_capacity(s.len() / 4 * 3);
    for c in s.chunks(4) {
        let pad = c.iter().rev().take_while(|&&b| b == b'=').count();
        if pad > 2 {
            return None;
        }
        let mut n = 0u32;
        for &b in &c[..4 - pad] {
            n = (n << 6) | val(b)?;
        }
        n <<= 6 * pad as u32;
        let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&bytes[..3 - pad]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip_and_known_vectors() {
        assert_eq!(base64_encode(b"foobar"), "Zm9vYmFy");
        assert_eq!(base64_encode(b"fooba"), "Zm9vYmE=");
        assert_eq!(base64_encode(b"foob"), "Zm9vYg==");
        for n in 0..40u8 {
            let data: Vec<u8> = (0..n).map(|i| i.wrapping_mul(37).wrapping_add(n)).collect();
            assert_eq!(base64_decode(&base64_encode(&data)).unwrap(), data);
        }
        assert!(base64_decode("Zm9").is_none());
    }

    #[test]
    fn every_written_schema_has_its_name_as_title() {
        for name in SCHEMA_NAMES {
            let s = schema(name).unwrap();
            assert_eq!(s["title"], name);
            assert!(!s["required"].as_array().unwrap().is_empty());
        }
        assert!(schema("foxglove.Unknown").is_none());
    }

    #[test]
    fn calibration_carries_k_with_skew_and_plumb_bob_order() {
        use crate::geometry::{Camera, Intrinsics, PlumbBob};
        let cam = Camera {
            intrinsics: Intrinsics::THESIS_6_1,
            width: 640,
            height: 480,
            distortion: Some(PlumbBob {
                c1: 0.1,
                c2: 0.2,
                c3: 0.3,
                p1: 0.01,
                p2: 0.02,
            }),
        };
        let c = CameraCalibration::from_camera(Timestamp::from_nanos(1_500_000_000), "cam", &cam);
        assert_eq!(c.k, [458.0, 0.01, 323.0, 0.0, 462.0, 237.0, 0.0, 0.0, 1.0]);
        assert_eq!(c.d, vec![0.1, 0.2, 0.01, 0.02, 0.3]);
        assert_eq!(
            c.timestamp,
            Timestamp {
                sec: 1,
                nsec: 500_000_000
            }
        );
        let v = serde_json::to_value(&c).unwrap();
        assert!(v.get("K").is_some() && v.get("D").is_some() && v.get("P").is_some());
    }
}
