//! `run.mcap`: the whole run for Foxglove, written as the run goes (mcap crate, zstd
//! chunks). Log time = publish time = simulation time in ns since the start of the
//! on-line loop; the off-line products (scene, planned paths) are logged at t = 0.
//! Foxglove's well-known schemas are used under their exact names and in their
//! published form, encoded as protobuf (the Foxglove SDK's messages and descriptors,
//! the default) or as JSON ([`McapOptions::encoding`], see [`crate::foxglove`]); the
//! time series have servocell's own JSON schemas.
//!
//! What does not change is written once or at a low rate, what changes every step is
//! written every step, and the camera image (the one heavy message) at
//! [`McapOptions::image_period_s`] (default [`DEFAULT_IMAGE_RATE_HZ`]):
//!
//! | topic | schema | messages |
//! |---|---|---|
//! | `/camera/image` | `foxglove.CompressedImage` (PNG, RGB when the image is in colour) | one per image frame |
//! | `/camera/calibration` | `foxglove.CameraCalibration` | one per image frame (K with skew, plumb-bob D) |
//! | `/camera/annotations` | `foxglove.ImageAnnotations` | one per image frame: measured features with their numbers, planned `x_d`, fitted ellipses |
//! | `/camera/plan` | `foxglove.ImageAnnotations` | at t = 0 and every [`STATIC_EVERY_S`] s: the planned image paths, numbered at their start |
//! | `/tf` | `foxglove.FrameTransform` | world → target at t = 0 and every [`STATIC_EVERY_S`] s; per step world → camera_optical (or the platform's chain) |
//! | `/camera_path/planned` | `foxglove.PosesInFrame` | at t = 0 and every [`STATIC_EVERY_S`] s: the planned path, scaled by the true `d_i` |
//! | `/camera_path/actual` | `foxglove.PosesInFrame` | the path so far, at most [`ACTUAL_PATH_POSES`] poses (decimated by 2 when full); every [`ACTUAL_PATH_EVERY_S`] s × the decimation, and at the end |
//! | `/scene` | `foxglove.SceneUpdate` | at t = 0 and every [`STATIC_EVERY_S`] s: the target as rendered (board, dots, marker) and any robot geometry |
//! | `/servo/image_error` | `servocell.ImageError` | one per step: `e = p − p_d` (px) per point, norms, RMS |
//! | `/servo/twist` | `servocell.CameraTwist` | one per step: `v` (m/s), `w` (rad/s), camera frame |
//! | `/servo/depth` | `servocell.Depths` | one per step: estimated, true, error (m) |
//! | `/servo/planner` | `servocell.PlannerProgress` | one per step: `s(t)` |
//! | `/robot/joints` | `servocell.JointStates` | one per step that has joint data |
//!
//! The file is finalized by [`McapRecorder::finish`], by `on_end`, and by `Drop`, so a
//! run that ends early (or unwinds) still leaves a readable file. While the run goes,
//! the open chunk is closed and handed to the OS on the
//! [`crate::record::flush::FlushSchedule`] (about every second): a process killed
//! without warning (SIGKILL, out of memory) leaves a file whose chunks up to the last
//! flush are whole, with their CRCs, readable without its summary and footer
//! (`docs/scenarios.md`, "Recovering an unfinished recording").

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::Serialize;
use serde_json::Value;

use super::camera_view::{encode_png_gray, encode_png_rgb, synthetic_view};
use super::live::LiveServer;
use crate::foxglove::{self as fg, nanos, Color, Encoding, Point2, Pose, Timestamp, WellKnown};
use crate::geometry::Camera;
use crate::observe::{
    CameraImage, RunContext, RunObserver, StepExtras, CAMERA_FRAME, TARGET_FRAME, WORLD_FRAME,
};
use crate::outcome::{StepRecord, Summary};
use crate::output_file::OutputFile;
use crate::scenario::scenario_scene;

/// A time-series channel: topic, schema name and the schema's properties.
type SeriesChannel<'a> = (&'static str, &'a str, Vec<(&'a str, Value)>);

/// Default rate (Hz, simulated time) of the camera image and its annotations.
pub const DEFAULT_IMAGE_RATE_HZ: f64 = 10.0;
/// Period (simulated s) of what does not change: the plan's annotations, the scene,
/// the planned camera path and world → target (resent so that a player that seeks
/// finds them).
pub const STATIC_EVERY_S: f64 = 1.0;
/// Period (simulated s) of the `/camera_path/actual` messages while the path is not
/// decimated; doubles at every decimation.
pub const ACTUAL_PATH_EVERY_S: f64 = 0.5;
/// The most poses a `/camera_path/actual` message carries.
pub const ACTUAL_PATH_POSES: usize = 1000;
/// Samples of each planned image path in the annotations.
pub const ANNOTATION_PATH_SAMPLES: usize = 60;
/// Samples of the planned camera path.
pub const PLANNED_PATH_SAMPLES: usize = 200;
/// Points of a fitted ellipse's outline in the annotations.
pub const ELLIPSE_OUTLINE_POINTS: usize = 36;

/// Topics, in the order of the module table.
pub mod topics {
    pub const IMAGE: &str = "/camera/image";
    pub const CALIBRATION: &str = "/camera/calibration";
    pub const ANNOTATIONS: &str = "/camera/annotations";
    pub const PLAN_ANNOTATIONS: &str = "/camera/plan";
    pub const TF: &str = "/tf";
    pub const PLANNED_PATH: &str = "/camera_path/planned";
    pub const ACTUAL_PATH: &str = "/camera_path/actual";
    pub const SCENE: &str = "/scene";
    pub const IMAGE_ERROR: &str = "/servo/image_error";
    pub const TWIST: &str = "/servo/twist";
    pub const DEPTH: &str = "/servo/depth";
    pub const PLANNER: &str = "/servo/planner";
    pub const JOINTS: &str = "/robot/joints";
}

/// What a recording writes besides the per-step messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McapOptions {
    /// Least simulated time (s) between two camera images (with their calibration and
    /// annotations); `None`: every control step.
    pub image_period_s: Option<f64>,
    /// The encoding of Foxglove's well-known messages.
    pub encoding: Encoding,
}

impl Default for McapOptions {
    fn default() -> Self {
        Self {
            image_period_s: Some(1.0 / DEFAULT_IMAGE_RATE_HZ),
            encoding: Encoding::default(),
        }
    }
}

impl McapOptions {
    /// Images at `rate_hz` (simulated); 0 or non-finite: every control step.
    pub fn at_image_rate(rate_hz: f64) -> Self {
        Self {
            image_period_s: (rate_hz.is_finite() && rate_hz > 0.0).then(|| 1.0 / rate_hz),
            ..Self::default()
        }
    }

    /// The same with the well-known messages in `encoding`.
    pub fn encoded(self, encoding: Encoding) -> Self {
        Self { encoding, ..self }
    }
}

/// A recording error: which file and why.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct RecordError {
    pub path: PathBuf,
    pub reason: String,
}

/// What a finished recording holds.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct McapStats {
    pub messages: u64,
    /// Messages per topic.
    pub per_topic: BTreeMap<String, u64>,
    pub bytes: u64,
}

type McapWriter = mcap::Writer<BufWriter<OutputFile>>;

/// Where a recorder's messages go: the file, or the Foxglove app live
/// ([`super::live`]).
enum Sink {
    File(Box<McapWriter>),
    Live(LiveServer),
}

impl Sink {
    fn add_channel(&mut self, topic: &str, schema: &fg::ChannelSchema) -> Result<u16, String> {
        match self {
            Sink::File(w) => w
                .add_schema(schema.name, schema.encoding.schema_encoding(), &schema.data)
                .and_then(|sid| w.add_channel(sid, topic, schema.encoding.name(), &BTreeMap::new()))
                .map_err(|e| with_causes(&e)),
            Sink::Live(l) => l.add_channel(topic, schema),
        }
    }

    fn write(&mut self, header: &mcap::records::MessageHeader, data: &[u8]) -> Result<(), String> {
        match self {
            Sink::File(w) => w
                .write_to_known_channel(header, data)
                .map_err(|e| with_causes(&e)),
            Sink::Live(l) => {
                l.log(header.channel_id, header.log_time, data);
                Ok(())
            }
        }
    }

    /// Close the open chunk and hand it to the OS.
    fn flush(&mut self) -> Result<(), String> {
        match self {
            Sink::File(w) => w.flush().map_err(|e| with_causes(&e)),
            Sink::Live(_) => Ok(()),
        }
    }

    fn finish(&mut self) -> Result<(), String> {
        match self {
            Sink::File(w) => w.finish().map(|_| ()).map_err(|e| with_causes(&e)),
            Sink::Live(l) => {
                l.stop();
                Ok(())
            }
        }
    }
}

/// The camera path so far, decimated by 2 whenever it reaches
/// [`ACTUAL_PATH_POSES`] poses (every `stride`-th step kept).
#[derive(Debug, Default)]
struct DecimatedPath {
    poses: Vec<Pose>,
    stride: u64,
    steps: u64,
    /// The latest pose when it is not a kept one (the path always ends where the
    /// camera is).
    last: Option<Pose>,
}

impl DecimatedPath {
    fn push(&mut self, pose: Pose) {
        self.stride = self.stride.max(1);
        if self.steps % self.stride == 0 {
            if self.poses.len() == ACTUAL_PATH_POSES {
                let mut i = 0;
                self.poses.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
                self.stride *= 2;
            }
            if self.steps % self.stride == 0 {
                self.poses.push(pose);
                self.last = None;
            } else {
                self.last = Some(pose);
            }
        } else {
            self.last = Some(pose);
        }
        self.steps += 1;
    }

    fn poses(&self) -> Vec<Pose> {
        let mut out = self.poses.clone();
        out.extend(self.last);
        out
    }
}

/// The planned data the per-step messages reuse.
#[derive(Debug, Default)]
struct Prepared {
    camera: Option<Camera>,
    world_from_target: Isometry3<f64>,
    /// Messages resent every [`STATIC_EVERY_S`], with every timestamp at 0.
    statics: Vec<(&'static str, StaticMessage)>,
    last_static: Option<f64>,
    actual_path: DecimatedPath,
    last_actual_publish: Option<f64>,
    last_image: Option<f64>,
    last_time: Option<u64>,
    /// When the open chunk is closed and written out.
    flushes: super::flush::FlushSchedule,
    /// The simulated time of the last step whose messages reached the file.
    flushed_to_s: Option<f64>,
}

/// Writes `run.mcap`. Create it before the run ([`McapRecorder::create`] fails at once
/// on an unwritable path), pass it to the loop as a [`RunObserver`], then call
/// [`McapRecorder::finish`] to learn whether everything was written.
pub struct McapRecorder {
    path: PathBuf,
    options: McapOptions,
    writer: Option<Sink>,
    /// Whether the messages go to the file at `path` (else live).
    to_file: bool,
    channels: BTreeMap<&'static str, u16>,
    prepared: Prepared,
    buffer: Vec<u8>,
    error: Option<String>,
    sequence: u32,
    stats: McapStats,
    finished: bool,
}

impl std::fmt::Debug for McapRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("path", &self.path)
            .field("options", &self.options)
            .field("error", &self.error)
            .field("stats", &self.stats)
            .finish()
    }
}

/// `servocell.ImageError`.
#[derive(Serialize)]
struct ImageErrorMsg<'a> {
    timestamp: Timestamp,
    t_s: f64,
    e_px: &'a [[f64; 2]],
    norm_px: &'a [f64],
    rms_px: f64,
    max_px: f64,
}

/// `servocell.CameraTwist`.
#[derive(Serialize)]
struct TwistMsg {
    timestamp: Timestamp,
    t_s: f64,
    v: [f64; 3],
    w: [f64; 3],
}

/// `servocell.Depths`.
#[derive(Serialize)]
struct DepthsMsg<'a> {
    timestamp: Timestamp,
    t_s: f64,
    estimated_m: &'a [f64],
    true_m: &'a [f64],
    error_m: &'a [f64],
}

/// `servocell.PlannerProgress`.
#[derive(Serialize)]
struct PlannerMsg {
    timestamp: Timestamp,
    t_s: f64,
    s: f64,
}

/// `servocell.JointStates`.
#[derive(Serialize)]
struct JointsMsg<'a> {
    timestamp: Timestamp,
    t_s: f64,
    names: &'a [String],
    position: &'a [f64],
    reference: &'a [f64],
    torque: &'a [f64],
}

/// An error with the errors that caused it (the mcap crate's I/O error says "I/O
/// error" and keeps the OS' reason as its source).
fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let reason = s.to_string();
        if !text.contains(&reason) {
            text += &format!(": {reason}");
        }
        source = s.source();
    }
    text
}

/// Whether `period` has passed since `last` at time `t` (always the first time).
fn due(last: Option<f64>, period: f64, t: f64) -> bool {
    last.is_none_or(|l| t - l >= period - 1e-9)
}

impl McapRecorder {
    /// Create the file (and its folder), with the default [`McapOptions`].
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        Self::create_with(path, McapOptions::default())
    }

    /// Create the file (and its folder).
    pub fn create_with(path: &Path, options: McapOptions) -> Result<Self, RecordError> {
        let err = |reason: String| RecordError {
            path: path.to_owned(),
            reason,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| err(format!("cannot create the folder: {e}")))?;
        }
        let file = OutputFile::create(path).map_err(|e| err(format!("cannot create: {e}")))?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(3)
            .library(concat!("servocell ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| err(format!("cannot start the MCAP file: {}", with_causes(&e))))?;
        Ok(Self::with_sink(
            path.to_owned(),
            options,
            Sink::File(Box::new(writer)),
        ))
    }

    /// A recorder that streams the messages `run.mcap` would hold to the Foxglove app
    /// through `server` (its "path" in errors is the server's `ws://` address).
    pub fn live(server: LiveServer, options: McapOptions) -> Self {
        Self::with_sink(PathBuf::from(server.url()), options, Sink::Live(server))
    }

    /// A recorder writing to `sink`, named `path` in errors.
    fn with_sink(path: PathBuf, options: McapOptions, sink: Sink) -> Self {
        Self {
            path,
            options,
            to_file: matches!(sink, Sink::File(_)),
            writer: Some(sink),
            channels: BTreeMap::new(),
            prepared: Prepared::default(),
            buffer: Vec::with_capacity(1 << 16),
            error: None,
            sequence: 0,
            stats: McapStats::default(),
            finished: false,
        }
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Finalize the file (summary section, footer). Idempotent. Reports the first
    /// error met while recording, if any.
    pub fn finish(&mut self) -> Result<McapStats, RecordError> {
        if !self.finished {
            self.finished = true;
            if let Some(mut w) = self.writer.take() {
                if let Err(e) = w.finish() {
                    self.error.get_or_insert(format!("cannot finalize: {e}"));
                }
            }
            if self.to_file {
                self.stats.bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
            }
        }
        match &self.error {
            Some(reason) => Err(RecordError {
                path: self.path.clone(),
                reason: reason.clone(),
            }),
            None => Ok(self.stats.clone()),
        }
    }

    fn fail(&mut self, reason: String) {
        if self.error.is_none() {
            self.error = Some(reason);
        }
        // Stop writing but keep what is there readable.
        if let Some(mut w) = self.writer.take() {
            let _ = w.finish();
        }
    }

    /// A channel of servocell's own (JSON, `schema` its JSON schema).
    fn add_channel(&mut self, topic: &'static str, schema_name: &'static str, schema: &Value) {
        let data = serde_json::to_vec(schema).expect("a JSON value serializes");
        self.add_channel_with(
            topic,
            &fg::ChannelSchema {
                name: schema_name,
                encoding: Encoding::Json,
                data: data.into(),
            },
        );
    }

    fn add_channel_with(&mut self, topic: &'static str, schema: &fg::ChannelSchema) {
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        match w.add_channel(topic, schema) {
            Ok(id) => {
                self.channels.insert(topic, id);
            }
            Err(e) => self.fail(format!("cannot add channel {topic}: {e}")),
        }
    }

    /// A Foxglove well-known message, in the recording's encoding.
    fn write_known<T: WellKnown>(&mut self, topic: &'static str, ns: u64, message: &T) {
        match self.options.encoding {
            Encoding::Json => self.write(topic, ns, message),
            Encoding::Protobuf => {
                if self.writer.is_none() || !self.channels.contains_key(topic) {
                    return;
                }
                let mut data = std::mem::take(&mut self.buffer);
                match fg::encode_into(message, &mut data) {
                    Ok(()) => self.write_bytes(topic, ns, &data),
                    Err(e) => self.fail(format!("{topic}: cannot encode: {e}")),
                }
                self.buffer = data;
            }
        }
    }

    fn write<T: Serialize>(&mut self, topic: &'static str, ns: u64, message: &T) {
        if self.writer.is_none() || !self.channels.contains_key(topic) {
            return;
        }
        let mut data = std::mem::take(&mut self.buffer);
        data.clear();
        match serde_json::to_writer(&mut data, message) {
            Ok(()) => self.write_bytes(topic, ns, &data),
            Err(e) => self.fail(format!("{topic}: cannot serialize: {e}")),
        }
        self.buffer = data;
    }

    fn write_bytes(&mut self, topic: &'static str, ns: u64, data: &[u8]) {
        let Some(&channel_id) = self.channels.get(topic) else {
            return;
        };
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: ns,
            publish_time: ns,
        };
        match w.write(&header, data) {
            Ok(()) => {
                self.stats.messages += 1;
                match self.stats.per_topic.get_mut(topic) {
                    Some(n) => *n += 1,
                    None => {
                        self.stats.per_topic.insert(topic.to_owned(), 1);
                    }
                }
            }
            Err(e) => self.fail(format!("{topic}: cannot write: {e}")),
        }
    }

    fn add_channels(&mut self) {
        for (topic, name) in [
            (topics::IMAGE, "foxglove.CompressedImage"),
            (topics::CALIBRATION, "foxglove.CameraCalibration"),
            (topics::ANNOTATIONS, "foxglove.ImageAnnotations"),
            (topics::PLAN_ANNOTATIONS, "foxglove.ImageAnnotations"),
            (topics::TF, "foxglove.FrameTransform"),
            (topics::PLANNED_PATH, "foxglove.PosesInFrame"),
            (topics::ACTUAL_PATH, "foxglove.PosesInFrame"),
            (topics::SCENE, "foxglove.SceneUpdate"),
        ] {
            let schema = fg::ChannelSchema::well_known(name, self.options.encoding)
                .expect("a schema servocell writes");
            self.add_channel_with(topic, &schema);
        }
        let series: [SeriesChannel; 4] = [
            (
                topics::IMAGE_ERROR,
                "servocell.ImageError",
                vec![
                    ("e_px", fg::pairs()),
                    ("norm_px", fg::numbers()),
                    ("rms_px", fg::scalar()),
                    ("max_px", fg::scalar()),
                ],
            ),
            (
                topics::TWIST,
                "servocell.CameraTwist",
                vec![("v", fg::numbers()), ("w", fg::numbers())],
            ),
            (
                topics::DEPTH,
                "servocell.Depths",
                vec![
                    ("estimated_m", fg::numbers()),
                    ("true_m", fg::numbers()),
                    ("error_m", fg::numbers()),
                ],
            ),
            (
                topics::PLANNER,
                "servocell.PlannerProgress",
                vec![("s", fg::scalar())],
            ),
        ];
        for (topic, name, fields) in series {
            self.add_channel(topic, name, &fg::series_schema(name, &fields));
        }
    }

    fn add_joint_channel(&mut self) {
        let name = "servocell.JointStates";
        let schema = fg::series_schema(
            name,
            &[
                ("names", fg::strings()),
                ("position", fg::numbers()),
                ("reference", fg::numbers()),
                ("torque", fg::numbers()),
            ],
        );
        self.add_channel(topics::JOINTS, name, &schema);
    }

    /// Write the messages that do not change (the scene, the plan, world → target)
    /// with the timestamp `ns`.
    fn publish_statics(&mut self, ns: u64) {
        let ts = Timestamp::from_nanos(ns);
        let statics = std::mem::take(&mut self.prepared.statics);
        for (topic, message) in &statics {
            match message.stamped(ts) {
                StaticMessage::Annotations(m) => self.write_known(topic, ns, &m),
                StaticMessage::Poses(m) => self.write_known(topic, ns, &m),
                StaticMessage::Scene(m) => self.write_known(topic, ns, &m),
            }
        }
        self.prepared.statics = statics;
        let tf = fg::FrameTransform::new(
            ts,
            WORLD_FRAME,
            TARGET_FRAME,
            &self.prepared.world_from_target,
        );
        self.write_known(topics::TF, ns, &tf);
        self.prepared.last_static = Some(ns as f64 * 1e-9);
    }

    fn keep_static(&mut self, topic: &'static str, message: StaticMessage) {
        self.prepared.statics.push((topic, message));
    }

    fn publish_actual_path(&mut self, ns: u64) {
        let msg = fg::PosesInFrame {
            timestamp: Timestamp::from_nanos(ns),
            frame_id: WORLD_FRAME.to_owned(),
            poses: self.prepared.actual_path.poses(),
        };
        self.write_known(topics::ACTUAL_PATH, ns, &msg);
    }

    fn publish_image(
        &mut self,
        ns: u64,
        step: &StepRecord,
        extras: &StepExtras<'_>,
        camera: &Camera,
    ) {
        let ts = Timestamp::from_nanos(ns);
        let png = match extras.image {
            Some(CameraImage::Gray(img)) => encode_png_gray(img),
            Some(CameraImage::Rgb(img)) => encode_png_rgb(img),
            None => encode_png_gray(&synthetic_view(
                camera.width,
                camera.height,
                &step.measured_px,
            )),
        };
        let mut data = std::mem::take(&mut self.buffer);
        let encoded = match self.options.encoding {
            Encoding::Json => {
                json_compressed_image(ts, &png, &mut data);
                Ok(())
            }
            Encoding::Protobuf => {
                data.clear();
                ::foxglove::Encode::encode(
                    &fg::compressed_image(ts, CAMERA_FRAME, png, "png"),
                    &mut data,
                )
                .map_err(|e| e.to_string())
            }
        };
        match encoded {
            Ok(()) => self.write_bytes(topics::IMAGE, ns, &data),
            Err(e) => self.fail(format!("{}: cannot encode: {e}", topics::IMAGE)),
        }
        self.buffer = data;
        let calibration = fg::CameraCalibration::from_camera(ts, CAMERA_FRAME, camera);
        self.write_known(topics::CALIBRATION, ns, &calibration);
        let annotations = step_annotations(ts, step, extras);
        self.write_known(topics::ANNOTATIONS, ns, &annotations);
    }
}

/// `foxglove.CompressedImage` as JSON into `data` (cleared first), written directly:
/// the base64 text needs no escaping, so it goes into the message without an
/// intermediate string.
fn json_compressed_image(ts: Timestamp, png: &[u8], data: &mut Vec<u8>) {
    data.clear();
    data.extend_from_slice(
        format!(
            r#"{{"timestamp":{{"sec":{},"nsec":{}}},"frame_id":"{CAMERA_FRAME}","data":""#,
            ts.sec, ts.nsec
        )
        .as_bytes(),
    );
    fg::base64_encode_into(png, data);
    data.extend_from_slice(br#"","format":"png"}"#);
}

/// A message that does not change during the run, resent every [`STATIC_EVERY_S`].
#[derive(Debug, Clone)]
enum StaticMessage {
    Annotations(fg::ImageAnnotations),
    Poses(fg::PosesInFrame),
    Scene(fg::SceneUpdate),
}

impl StaticMessage {
    /// The message with every `timestamp` (its own, its annotations' and its
    /// entities') set to `ts`.
    fn stamped(&self, ts: Timestamp) -> Self {
        let mut m = self.clone();
        match &mut m {
            StaticMessage::Annotations(a) => {
                a.circles.iter_mut().for_each(|c| c.timestamp = ts);
                a.points.iter_mut().for_each(|p| p.timestamp = ts);
                a.texts.iter_mut().for_each(|t| t.timestamp = ts);
            }
            StaticMessage::Poses(p) => p.timestamp = ts,
            StaticMessage::Scene(s) => {
                s.entities.iter_mut().for_each(|e| e.timestamp = ts);
                s.deletions.iter_mut().for_each(|d| d.timestamp = ts);
            }
        }
        m
    }
}

/// The target as the renderer draws it (thesis §6.1: the board in z = 0 of T with a
/// dot at every point, the marker dot in its colour; a non-planar target's faces, each
/// a board placed in T); a solid of revolution's points, or a non-planar target's
/// without a solid, as spheres.
fn target_entity(ctx: &RunContext<'_>) -> fg::SceneEntity {
    let ts = Timestamp::from_nanos(0);
    let mut target = fg::SceneEntity::new(ts, TARGET_FRAME, "target");
    let colour = |c: [f64; 3]| Color::rgba(c[0], c[1], c[2], 1.0);
    let scene = scenario_scene(ctx.scenario);
    if !scene.boards.is_empty() {
        for board in &scene.boards {
            let (lo, hi) = (board.min, board.max);
            let at = |x: f64, y: f64, z: f64| {
                Pose::from_isometry(&(board.pose * nalgebra::Isometry3::translation(x, y, z)))
            };
            // The board (z = 0 of its frame), a thin slab just behind the dots (+z, away
            // from the camera).
            target.cubes.push(fg::CubePrimitive {
                pose: at(0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), 0.001),
                size: fg::Vector3 {
                    x: hi.x - lo.x,
                    y: hi.y - lo.y,
                    z: 0.002,
                },
                color: colour(board.colour),
            });
            for (i, d) in board.dots.iter().enumerate() {
                let c = if board.marker == Some(i) {
                    board.marker_colour
                } else {
                    board.dot_colour
                };
                target.push_cylinder(&fg::CylinderPrimitive {
                    pose: at(d.centre.x, d.centre.y, -0.0005),
                    size: fg::Vector3 {
                        x: 2.0 * d.radius,
                        y: 2.0 * d.radius,
                        z: 0.001,
                    },
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: colour(c),
                });
            }
        }
        return target;
    }
    let pts = &ctx.scenario.points;
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in pts {
        lo = [lo[0].min(p.x), lo[1].min(p.y)];
        hi = [hi[0].max(p.x), hi[1].max(p.y)];
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3);
    let d = 0.04 * span;
    for p in pts {
        target.spheres.push(fg::SpherePrimitive {
            pose: Pose::at(p),
            size: fg::Vector3 { x: d, y: d, z: d },
            color: Color::rgba(0.1, 0.1, 0.1, 1.0),
        });
    }
    target
}

impl RunObserver for McapRecorder {
    fn on_start(&mut self, ctx: &RunContext<'_>) {
        self.add_channels();
        let ts = Timestamp::from_nanos(0);
        self.prepared.world_from_target = ctx.world_from_target;
        if let Some(plan) = ctx.plan {
            let tf = plan.duration();
            let mut paths: Vec<Vec<Point2>> = (0..plan.point_count())
                .map(|_| Vec::with_capacity(ANNOTATION_PATH_SAMPLES))
                .collect();
            for i in 0..ANNOTATION_PATH_SAMPLES {
                let t = tf * i as f64 / (ANNOTATION_PATH_SAMPLES - 1) as f64;
                for (j, px) in plan.pixels(t).iter().enumerate() {
                    paths[j].push(Point2::from_vector(px));
                }
            }
            let plan_annotations = plan_annotations(ts, &paths);
            self.keep_static(
                topics::PLAN_ANNOTATIONS,
                StaticMessage::Annotations(plan_annotations),
            );
            // Fig. 6.2: the planned path scaled by the true d_i.
            let poses: Vec<Pose> = (0..PLANNED_PATH_SAMPLES)
                .map(|i| {
                    let s = i as f64 / (PLANNED_PATH_SAMPLES - 1) as f64;
                    Pose::from_isometry(
                        &(ctx.world_from_target * plan.target_from_planned_camera(s)),
                    )
                })
                .collect();
            let msg = fg::PosesInFrame {
                timestamp: ts,
                frame_id: WORLD_FRAME.to_owned(),
                poses,
            };
            self.keep_static(topics::PLANNED_PATH, StaticMessage::Poses(msg));
        }
        let mut entities = vec![target_entity(ctx)];
        entities.extend(ctx.scene.iter().cloned());
        let scene = fg::SceneUpdate {
            deletions: Vec::new(),
            entities,
        };
        self.keep_static(topics::SCENE, StaticMessage::Scene(scene));
        self.publish_statics(0);
        self.prepared.camera = Some(ctx.scenario.camera.clone());
    }

    fn on_step(&mut self, step: &StepRecord, extras: &StepExtras<'_>) {
        if self.writer.is_none() {
            return;
        }
        let Some(camera) = self.prepared.camera.take() else {
            return self.fail("on_step before on_start".to_owned());
        };
        self.record_step(step, extras, &camera);
        self.prepared.camera = Some(camera);
    }

    fn on_end(&mut self, _summary: &Summary) {
        // The last actual path, if it was not just published.
        if let (Some(last), Some(published)) =
            (self.prepared.last_time, self.prepared.last_actual_publish)
        {
            if nanos(published) != last && self.writer.is_some() {
                self.publish_actual_path(last);
            }
        }
        let _ = self.finish();
    }
}

impl McapRecorder {
    fn record_step(&mut self, step: &StepRecord, extras: &StepExtras<'_>, camera: &Camera) {
        let ns = nanos(step.time_s);
        if self.prepared.last_time.is_some_and(|last| ns <= last) {
            return self.fail(format!("step time {} s does not increase", step.time_s));
        }
        self.prepared.last_time = Some(ns);
        let ts = Timestamp::from_nanos(ns);
        let t = step.time_s;

        if due(self.prepared.last_static, STATIC_EVERY_S, t) {
            self.publish_statics(ns);
        }

        // Frames.
        let world_from_camera = self.prepared.world_from_target * step.target_from_camera;
        if extras.links.is_empty() {
            let tf = fg::FrameTransform::new(ts, WORLD_FRAME, CAMERA_FRAME, &world_from_camera);
            self.write_known(topics::TF, ns, &tf);
        } else {
            for l in extras.links {
                let tf = fg::FrameTransform::new(ts, &l.parent, &l.child, &l.parent_from_child);
                self.write_known(topics::TF, ns, &tf);
            }
        }

        // Camera image, calibration and annotations, at the image rate.
        let image_due = match self.options.image_period_s {
            None => true,
            Some(p) => due(self.prepared.last_image, p, t),
        };
        if image_due {
            self.prepared.last_image = Some(t);
            self.publish_image(ns, step, extras, camera);
        }

        // Time series.
        let e: Vec<[f64; 2]> = step
            .measured_px
            .iter()
            .zip(&step.planned_px)
            .map(|(m, d)| [m[0] - d[0], m[1] - d[1]])
            .collect();
        let norms: Vec<f64> = e.iter().map(|v| v[0].hypot(v[1])).collect();
        let rms = (norms.iter().map(|n| n * n).sum::<f64>() / norms.len().max(1) as f64).sqrt();
        let max = norms.iter().copied().fold(0.0, f64::max);
        self.write(
            topics::IMAGE_ERROR,
            ns,
            &ImageErrorMsg {
                timestamp: ts,
                t_s: t,
                e_px: &e,
                norm_px: &norms,
                rms_px: rms,
                max_px: max,
            },
        );
        let w = &step.twist;
        self.write(
            topics::TWIST,
            ns,
            &TwistMsg {
                timestamp: ts,
                t_s: t,
                v: [w[0], w[1], w[2]],
                w: [w[3], w[4], w[5]],
            },
        );
        let err: Vec<f64> = step
            .depth_estimates
            .iter()
            .zip(&step.depth_true)
            .map(|(a, b)| a - b)
            .collect();
        self.write(
            topics::DEPTH,
            ns,
            &DepthsMsg {
                timestamp: ts,
                t_s: t,
                estimated_m: &step.depth_estimates,
                true_m: &step.depth_true,
                error_m: &err,
            },
        );
        self.write(
            topics::PLANNER,
            ns,
            &PlannerMsg {
                timestamp: ts,
                t_s: t,
                s: step.s,
            },
        );
        if let Some(j) = extras.joints {
            if !self.channels.contains_key(topics::JOINTS) {
                self.add_joint_channel();
            }
            self.write(
                topics::JOINTS,
                ns,
                &JointsMsg {
                    timestamp: ts,
                    t_s: t,
                    names: &j.names,
                    position: &j.position,
                    reference: &j.reference,
                    torque: &j.torque,
                },
            );
        }

        // The actual camera path, decimated, published every ACTUAL_PATH_EVERY_S ×
        // the decimation.
        self.prepared
            .actual_path
            .push(Pose::from_isometry(&world_from_camera));
        let period = ACTUAL_PATH_EVERY_S * self.prepared.actual_path.stride as f64;
        if due(self.prepared.last_actual_publish, period, t) {
            self.prepared.last_actual_publish = Some(t);
            self.publish_actual_path(ns);
        }

        // Close the chunk and hand it to the OS, about every second.
        if self.prepared.flushes.due(t) {
            if let Some(Err(e)) = self.writer.as_mut().map(|w| w.flush()) {
                return self.fail(format!("cannot write: {e}"));
            }
            self.prepared.flushed_to_s = Some(t);
        }
    }

    /// The simulated time (s) up to which the file holds whole chunks (`None`: no step
    /// written out yet).
    pub fn flushed_to_s(&self) -> Option<f64> {
        self.prepared.flushed_to_s
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

const PLANNED_COLOR: Color = Color::rgba(0.0, 0.9, 0.0, 1.0);
const MEASURED_COLOR: Color = Color::rgba(1.0, 0.15, 0.15, 1.0);
const PATH_COLOR: Color = Color::rgba(0.0, 0.8, 1.0, 0.8);
const ELLIPSE_COLOR: Color = Color::rgba(1.0, 0.0, 1.0, 1.0);

fn polyline(
    ts: Timestamp,
    pts: Vec<Point2>,
    kind: fg::PointsType,
    color: Color,
) -> fg::PointsAnnotation {
    fg::PointsAnnotation {
        timestamp: ts,
        kind,
        points: pts,
        outline_color: color,
        outline_colors: Vec::new(),
        fill_color: Color::TRANSPARENT,
        thickness: 1.5,
        metadata: Vec::new(),
    }
}

fn label(ts: Timestamp, at: Point2, text: String, color: Color) -> fg::TextAnnotation {
    fg::TextAnnotation {
        timestamp: ts,
        position: at,
        text,
        font_size: 12.0,
        text_color: color,
        background_color: Color::rgba(0.0, 0.0, 0.0, 0.5),
        metadata: Vec::new(),
    }
}

/// The static part of the image overlay: every planned image path, numbered at its
/// start.
fn plan_annotations(ts: Timestamp, paths: &[Vec<Point2>]) -> fg::ImageAnnotations {
    let mut a = fg::ImageAnnotations::default();
    for (j, path) in paths.iter().enumerate() {
        a.points.push(polyline(
            ts,
            path.clone(),
            fg::PointsType::LineStrip,
            PATH_COLOR,
        ));
        if let Some(p) = path.first() {
            let at = Point2 {
                x: p.x - 16.0,
                y: p.y + 16.0,
            };
            a.texts.push(label(ts, at, j.to_string(), PATH_COLOR));
        }
    }
    a
}

/// What changes from frame to frame: the measured features (numbered), the planned
/// positions `x_d(t)` and the fitted ellipses.
fn step_annotations(
    ts: Timestamp,
    step: &StepRecord,
    extras: &StepExtras<'_>,
) -> fg::ImageAnnotations {
    let mut a = fg::ImageAnnotations::default();
    let circle = |p: [f64; 2], diameter: f64, fill: Color, outline: Color, what: &str, j: usize| {
        fg::CircleAnnotation {
            timestamp: ts,
            position: Point2::from_pixel(p),
            diameter,
            thickness: 2.0,
            fill_color: fill,
            outline_color: outline,
            metadata: vec![fg::KeyValuePair {
                key: what.to_owned(),
                value: j.to_string(),
            }],
        }
    };
    for (j, p) in step.planned_px.iter().enumerate() {
        a.circles.push(circle(
            *p,
            14.0,
            Color::TRANSPARENT,
            PLANNED_COLOR,
            "planned",
            j,
        ));
    }
    for (j, p) in step.measured_px.iter().enumerate() {
        a.circles.push(circle(
            *p,
            6.0,
            MEASURED_COLOR,
            MEASURED_COLOR,
            "feature",
            j,
        ));
    }
    for e in extras.ellipses {
        let pts = e
            .outline(ELLIPSE_OUTLINE_POINTS)
            .into_iter()
            .map(Point2::from_pixel)
            .collect();
        a.points
            .push(polyline(ts, pts, fg::PointsType::LineLoop, ELLIPSE_COLOR));
    }
    for (j, p) in step.measured_px.iter().enumerate() {
        a.texts.push(label(
            ts,
            Point2::from_pixel([p[0] + 8.0, p[1] - 8.0]),
            j.to_string(),
            Color::rgba(1.0, 1.0, 1.0, 1.0),
        ));
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(i: u64) -> Pose {
        Pose::at(&nalgebra::Point3::new(i as f64, 0.0, 0.0))
    }

    #[test]
    fn the_decimated_path_keeps_at_most_its_bound_evenly_and_ends_at_the_last_pose() {
        for n in [1u64, 10, 999, 1000, 1001, 2500, 100_000] {
            let mut p = DecimatedPath::default();
            for i in 0..n {
                p.push(pose(i));
            }
            let poses = p.poses();
            assert!(poses.len() <= ACTUAL_PATH_POSES + 1, "{n}: {}", poses.len());
            assert_eq!(poses[0].position.x, 0.0);
            assert_eq!(poses.last().unwrap().position.x, (n - 1) as f64, "{n}");
            // Evenly spaced by the stride (but the last).
            let xs: Vec<f64> = poses.iter().map(|q| q.position.x).collect();
            let kept = &xs[..p.poses.len()];
            assert!(
                kept.windows(2).all(|w| w[1] - w[0] == p.stride as f64),
                "{n}"
            );
            if n >= 2 * ACTUAL_PATH_POSES as u64 {
                assert!(poses.len() >= ACTUAL_PATH_POSES / 2, "{n}");
            }
        }
    }

    #[test]
    fn a_static_message_restamped_changes_only_its_stamps() {
        // As the static messages are kept: typed, every stamp at 0.
        let ts0 = Timestamp::from_nanos(0);
        let mut entity = fg::SceneEntity::new(ts0, "target", "target");
        entity.cubes.push(fg::CubePrimitive {
            pose: Pose::at(&nalgebra::Point3::origin()),
            size: fg::Vector3 {
                x: 1.0,
                y: 1.0,
                z: 1.0,
            },
            color: Color::rgba(1.0, 1.0, 1.0, 1.0),
        });
        let scene = fg::SceneUpdate {
            deletions: Vec::new(),
            entities: vec![entity.clone(), entity],
        };
        let ts = Timestamp::from_nanos(2_500_000_000);
        let StaticMessage::Scene(back) = StaticMessage::Scene(scene.clone()).stamped(ts) else {
            panic!("a scene stays a scene");
        };
        for e in &back.entities {
            assert_eq!(e.timestamp, ts);
            assert_eq!(e.lifetime, ts0);
        }
        let mut unstamped = back.clone();
        unstamped
            .entities
            .iter_mut()
            .for_each(|e| e.timestamp = ts0);
        assert_eq!(unstamped, scene, "only the stamps change");
        let paths = vec![vec![Point2 { x: 1.0, y: 2.0 }, Point2 { x: 3.0, y: 4.0 }]];
        let StaticMessage::Annotations(a) =
            StaticMessage::Annotations(plan_annotations(ts0, &paths)).stamped(ts)
        else {
            panic!("annotations stay annotations");
        };
        assert!(a.points.iter().all(|p| p.timestamp == ts));
        assert!(a.texts.iter().all(|t| t.timestamp == ts));
        assert_eq!(a.points[0].points, paths[0]);
    }

    #[test]
    fn the_image_message_is_the_compressed_image_serialized() {
        let png = vec![1u8, 2, 3, 250, 251];
        let ts = Timestamp::from_nanos(1_000_000_007);
        let mut data = b"left over".to_vec();
        json_compressed_image(ts, &png, &mut data);
        let typed = fg::CompressedImage {
            timestamp: ts,
            frame_id: CAMERA_FRAME.to_owned(),
            data: fg::base64_encode(&png),
            format: "png".to_owned(),
        };
        let a: Value = serde_json::from_slice(&data).unwrap();
        assert_eq!(a, serde_json::to_value(&typed).unwrap());
    }
}
