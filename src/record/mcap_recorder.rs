//! `run.mcap`: the whole run for Foxglove, written as the run goes (mcap crate, zstd
//! chunks). Log time = publish time = simulation time in ns since the start of the
//! on-line loop; the off-line products (calibration, scene, planned path) are logged at
//! t = 0. Every message is JSON; Foxglove's well-known schemas are used under their
//! exact names (see [`super::foxglove`]), the time series have servocell's own schemas.
//!
//! | topic | schema | messages |
//! |---|---|---|
//! | `/camera/image` | `foxglove.CompressedImage` (PNG) | one per step |
//! | `/camera/calibration` | `foxglove.CameraCalibration` | one per step (K with skew, plumb-bob D) |
//! | `/camera/annotations` | `foxglove.ImageAnnotations` | one per step: measured features, planned `x_d`, planned image paths, fitted ellipses |
//! | `/tf` | `foxglove.FrameTransform` | per step: world → target, then world → camera_optical (or the platform's chain) |
//! | `/camera_path/planned` | `foxglove.PosesInFrame` | one at t = 0: the planned path, scaled by the true `d_i` |
//! | `/camera_path/actual` | `foxglove.PosesInFrame` | every [`ACTUAL_PATH_EVERY_S`] s and at the end: the path so far |
//! | `/scene` | `foxglove.SceneUpdate` | one at t = 0: target plane and points (and any robot geometry) |
//! | `/servo/image_error` | `servocell.ImageError` | one per step: `e = p − p_d` (px) per point, norms, RMS |
//! | `/servo/twist` | `servocell.CameraTwist` | one per step: `v` (m/s), `w` (rad/s), camera frame |
//! | `/servo/depth` | `servocell.Depths` | one per step: estimated, true, error (m) |
//! | `/servo/planner` | `servocell.PlannerProgress` | one per step: `s(t)` |
//! | `/robot/joints` | `servocell.JointStates` | one per step that has joint data |
//!
//! The file is finalized by [`McapRecorder::finish`], by `on_end`, and by `Drop`, so a
//! run that ends early (or unwinds) still leaves a readable file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::Serialize;
use serde_json::{json, Value};

use super::camera_view::{encode_png_gray, encode_png_rgb, synthetic_view};
use crate::foxglove::{self as fg, nanos, Color, Point2, Pose, Timestamp};
use crate::geometry::Camera;
use crate::observe::{
    CameraImage, RunContext, RunObserver, StepExtras, CAMERA_FRAME, TARGET_FRAME, WORLD_FRAME,
};
use crate::outcome::{StepRecord, Summary};

/// A time-series channel: topic, schema name and the schema's properties.
type SeriesChannel<'a> = (&'static str, &'a str, Vec<(&'a str, Value)>);

/// Period (simulated s) of the `/camera_path/actual` messages.
pub const ACTUAL_PATH_EVERY_S: f64 = 0.5;
/// Samples of each planned image path in the annotations.
pub const ANNOTATION_PATH_SAMPLES: usize = 60;
/// Samples of the planned camera path.
pub const PLANNED_PATH_SAMPLES: usize = 200;

/// Topics, in the order of the module table.
pub mod topics {
    pub const IMAGE: &str = "/camera/image";
    pub const CALIBRATION: &str = "/camera/calibration";
    pub const ANNOTATIONS: &str = "/camera/annotations";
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

type McapWriter = mcap::Writer<BufWriter<File>>;

#[derive(Debug, Default)]
struct Channels {
    ids: BTreeMap<&'static str, u16>,
}

/// The planned data the per-step messages reuse.
#[derive(Debug)]
struct Prepared {
    camera: Option<Camera>,
    world_from_target: Isometry3<f64>,
    planned_paths: Vec<Vec<Point2>>,
    actual_path: Vec<Pose>,
    last_actual_publish: Option<f64>,
    last_time: Option<u64>,
}

/// Writes `run.mcap`. Create it before the run ([`McapRecorder::create`] fails at once
/// on an unwritable path), pass it to the loop as a [`RunObserver`], then call
/// [`McapRecorder::finish`] to learn whether everything was written.
pub struct McapRecorder {
    path: PathBuf,
    writer: Option<McapWriter>,
    channels: Channels,
    prepared: Prepared,
    error: Option<String>,
    sequence: u32,
    stats: McapStats,
    finished: bool,
}

impl std::fmt::Debug for McapRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("path", &self.path)
            .field("error", &self.error)
            .field("stats", &self.stats)
            .finish()
    }
}

impl McapRecorder {
    /// Create the file (and its folder).
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        let err = |reason: String| RecordError {
            path: path.to_owned(),
            reason,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| err(format!("cannot create the folder: {e}")))?;
        }
        let file = File::create(path).map_err(|e| err(format!("cannot create: {e}")))?;
        let writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(3)
            .library(concat!("servocell ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| err(format!("cannot start the MCAP file: {e}")))?;
        Ok(Self {
            path: path.to_owned(),
            writer: Some(writer),
            channels: Channels::default(),
            prepared: Prepared {
                camera: None,
                world_from_target: Isometry3::identity(),
                planned_paths: Vec::new(),
                actual_path: Vec::new(),
                last_actual_publish: None,
                last_time: None,
            },
            error: None,
            sequence: 0,
            stats: McapStats::default(),
            finished: false,
        })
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
            self.stats.bytes = std::fs::metadata(&self.path).map(|m| m.len()).unwrap_or(0);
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

    fn add_channel(&mut self, topic: &'static str, schema_name: &str, schema: &Value) {
        let Some(w) = self.writer.as_mut() else {
            return;
        };
        let data = serde_json::to_vec(schema).expect("a JSON value serializes");
        let result = w
            .add_schema(schema_name, "jsonschema", &data)
            .and_then(|sid| w.add_channel(sid, topic, "json", &BTreeMap::new()));
        match result {
            Ok(id) => {
                self.channels.ids.insert(topic, id);
            }
            Err(e) => self.fail(format!("cannot add channel {topic}: {e}")),
        }
    }

    fn write<T: Serialize>(&mut self, topic: &'static str, ns: u64, message: &T) {
        let Some(&channel_id) = self.channels.ids.get(topic) else {
            return;
        };
        if self.writer.is_none() {
            return;
        }
        let data = match serde_json::to_vec(message) {
            Ok(d) => d,
            Err(e) => return self.fail(format!("{topic}: cannot serialize: {e}")),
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
        match w.write_to_known_channel(&header, &data) {
            Ok(()) => {
                self.stats.messages += 1;
                *self.stats.per_topic.entry(topic.to_owned()).or_insert(0) += 1;
            }
            Err(e) => self.fail(format!("{topic}: cannot write: {e}")),
        }
    }

    fn add_channels(&mut self, with_joints: bool) {
        for (topic, name) in [
            (topics::IMAGE, "foxglove.CompressedImage"),
            (topics::CALIBRATION, "foxglove.CameraCalibration"),
            (topics::ANNOTATIONS, "foxglove.ImageAnnotations"),
            (topics::TF, "foxglove.FrameTransform"),
            (topics::PLANNED_PATH, "foxglove.PosesInFrame"),
            (topics::ACTUAL_PATH, "foxglove.PosesInFrame"),
            (topics::SCENE, "foxglove.SceneUpdate"),
        ] {
            let schema = fg::schema(name).expect("a schema servocell writes");
            self.add_channel(topic, name, &schema);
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
        if with_joints {
            self.add_joint_channel();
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

    fn scene(&self, ctx: &RunContext<'_>) -> fg::SceneUpdate {
        let ts = Timestamp::from_nanos(0);
        let mut target = fg::SceneEntity::new(ts, TARGET_FRAME, "target");
        let pts = &ctx.scenario.points;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pts {
            lo = [lo[0].min(p.x), lo[1].min(p.y)];
            hi = [hi[0].max(p.x), hi[1].max(p.y)];
        }
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3);
        let margin = 0.15 * span;
        // The target plane (z = 0 of T), a thin slab just behind the points.
        target.cubes.push(fg::CubePrimitive {
            pose: Pose::at(&nalgebra::Point3::new(
                0.5 * (lo[0] + hi[0]),
                0.5 * (lo[1] + hi[1]),
                0.002,
            )),
            size: fg::Vector3 {
                x: hi[0] - lo[0] + 2.0 * margin,
                y: hi[1] - lo[1] + 2.0 * margin,
                z: 0.002,
            },
            color: Color::rgba(0.85, 0.85, 0.85, 1.0),
        });
        let d = 0.04 * span;
        for p in pts {
            target.spheres.push(fg::SpherePrimitive {
                pose: Pose::at(p),
                size: fg::Vector3 { x: d, y: d, z: d },
                color: Color::rgba(0.1, 0.1, 0.1, 1.0),
            });
        }
        let mut entities = vec![target];
        entities.extend(ctx.scene.iter().cloned());
        fg::SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }

    fn publish_actual_path(&mut self, ns: u64) {
        let msg = fg::PosesInFrame {
            timestamp: Timestamp::from_nanos(ns),
            frame_id: WORLD_FRAME.to_owned(),
            poses: self.prepared.actual_path.clone(),
        };
        self.write(topics::ACTUAL_PATH, ns, &msg);
    }
}

impl RunObserver for McapRecorder {
    fn on_start(&mut self, ctx: &RunContext<'_>) {
        self.add_channels(false);
        let sc = ctx.scenario;
        let camera = sc.camera.clone();
        let ts = Timestamp::from_nanos(0);
        let p = &mut self.prepared;
        p.world_from_target = ctx.world_from_target;
        if let Some(plan) = ctx.plan {
            let tf = plan.duration();
            p.planned_paths = (0..plan.point_count())
                .map(|_| Vec::with_capacity(ANNOTATION_PATH_SAMPLES))
                .collect();
            for i in 0..ANNOTATION_PATH_SAMPLES {
                let t = tf * i as f64 / (ANNOTATION_PATH_SAMPLES - 1) as f64;
                for (j, px) in plan.pixels(t).iter().enumerate() {
                    p.planned_paths[j].push(Point2::from_vector(px));
                }
            }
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
            self.write(topics::PLANNED_PATH, 0, &msg);
        }
        let scene = self.scene(ctx);
        self.write(topics::SCENE, 0, &scene);
        let tf = fg::FrameTransform::new(ts, WORLD_FRAME, TARGET_FRAME, &ctx.world_from_target);
        self.write(topics::TF, 0, &tf);
        self.prepared.camera = Some(camera);
    }

    fn on_step(&mut self, step: &StepRecord, extras: &StepExtras<'_>) {
        if self.writer.is_none() {
            return;
        }
        let Some(camera) = self.prepared.camera.clone() else {
            return self.fail("on_step before on_start".to_owned());
        };
        let ns = nanos(step.time_s);
        if self.prepared.last_time.is_some_and(|last| ns <= last) {
            return self.fail(format!("step time {} s does not increase", step.time_s));
        }
        self.prepared.last_time = Some(ns);
        let ts = Timestamp::from_nanos(ns);

        // Frames.
        let world_from_target = self.prepared.world_from_target;
        let tf = fg::FrameTransform::new(ts, WORLD_FRAME, TARGET_FRAME, &world_from_target);
        self.write(topics::TF, ns, &tf);
        let world_from_camera = world_from_target * step.target_from_camera;
        if extras.links.is_empty() {
            let tf = fg::FrameTransform::new(ts, WORLD_FRAME, CAMERA_FRAME, &world_from_camera);
            self.write(topics::TF, ns, &tf);
        } else {
            for l in extras.links {
                let tf = fg::FrameTransform::new(ts, &l.parent, &l.child, &l.parent_from_child);
                self.write(topics::TF, ns, &tf);
            }
        }

        // Camera image and calibration.
        let png = match extras.image {
            Some(CameraImage::Gray(img)) => encode_png_gray(img),
            Some(CameraImage::Rgb(img)) => encode_png_rgb(img),
            None => encode_png_gray(&synthetic_view(
                camera.width,
                camera.height,
                &step.measured_px,
            )),
        };
        let image = fg::CompressedImage {
            timestamp: ts,
            frame_id: CAMERA_FRAME.to_owned(),
            data: fg::base64_encode(&png),
            format: "png".to_owned(),
        };
        self.write(topics::IMAGE, ns, &image);
        let calibration = fg::CameraCalibration::from_camera(ts, CAMERA_FRAME, &camera);
        self.write(topics::CALIBRATION, ns, &calibration);

        // Annotations.
        let annotations = annotations(ts, step, &self.prepared.planned_paths, extras);
        self.write(topics::ANNOTATIONS, ns, &annotations);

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
            &json!({"timestamp": ts, "t_s": step.time_s, "e_px": e, "norm_px": norms, "rms_px": rms, "max_px": max}),
        );
        let w = &step.twist;
        self.write(
            topics::TWIST,
            ns,
            &json!({"timestamp": ts, "t_s": step.time_s, "v": [w[0], w[1], w[2]], "w": [w[3], w[4], w[5]]}),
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
            &json!({"timestamp": ts, "t_s": step.time_s, "estimated_m": step.depth_estimates, "true_m": step.depth_true, "error_m": err}),
        );
        self.write(
            topics::PLANNER,
            ns,
            &json!({"timestamp": ts, "t_s": step.time_s, "s": step.s}),
        );
        if let Some(j) = extras.joints {
            if !self.channels.ids.contains_key(topics::JOINTS) {
                self.add_joint_channel();
            }
            self.write(
                topics::JOINTS,
                ns,
                &json!({"timestamp": ts, "t_s": step.time_s, "names": j.names, "position": j.position, "reference": j.reference, "torque": j.torque}),
            );
        }

        // The actual camera path, every ACTUAL_PATH_EVERY_S.
        self.prepared
            .actual_path
            .push(Pose::from_isometry(&world_from_camera));
        let due = match self.prepared.last_actual_publish {
            None => true,
            Some(t) => step.time_s - t >= ACTUAL_PATH_EVERY_S - 1e-9,
        };
        if due {
            self.prepared.last_actual_publish = Some(step.time_s);
            self.publish_actual_path(ns);
        }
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

impl Drop for McapRecorder {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}

fn annotations(
    ts: Timestamp,
    step: &StepRecord,
    planned_paths: &[Vec<Point2>],
    extras: &StepExtras<'_>,
) -> fg::ImageAnnotations {
    let planned_color = Color::rgba(0.0, 0.9, 0.0, 1.0);
    let measured_color = Color::rgba(1.0, 0.15, 0.15, 1.0);
    let path_color = Color::rgba(0.0, 0.8, 1.0, 0.8);
    let ellipse_color = Color::rgba(1.0, 0.0, 1.0, 1.0);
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
            planned_color,
            "planned",
            j,
        ));
    }
    for (j, p) in step.measured_px.iter().enumerate() {
        a.circles.push(circle(
            *p,
            6.0,
            measured_color,
            measured_color,
            "feature",
            j,
        ));
    }
    let polyline = |pts: Vec<Point2>, kind: fg::PointsType, color: Color| fg::PointsAnnotation {
        timestamp: ts,
        kind,
        points: pts,
        outline_color: color,
        outline_colors: Vec::new(),
        fill_color: Color::TRANSPARENT,
        thickness: 1.5,
        metadata: Vec::new(),
    };
    for path in planned_paths {
        a.points.push(polyline(
            path.clone(),
            fg::PointsType::LineStrip,
            path_color,
        ));
    }
    for e in extras.ellipses {
        let pts = e.outline(36).into_iter().map(Point2::from_pixel).collect();
        a.points
            .push(polyline(pts, fg::PointsType::LineLoop, ellipse_color));
    }
    for (j, p) in step.measured_px.iter().enumerate() {
        a.texts.push(fg::TextAnnotation {
            timestamp: ts,
            position: Point2::from_pixel([p[0] + 8.0, p[1] - 8.0]),
            text: j.to_string(),
            font_size: 12.0,
            text_color: Color::rgba(1.0, 1.0, 1.0, 1.0),
            background_color: Color::rgba(0.0, 0.0, 0.0, 0.5),
            metadata: Vec::new(),
        });
    }
    a
}
