//! The scenario file format (TOML). Every table rejects unknown fields; every field is
//! documented in `docs/scenarios.md`. Units: metres, seconds, pixels, degrees in files.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::control::DepthSettings;
use crate::geometry::{EulerConvention, PlumbBob};
use crate::planning::VariantChoice;
use crate::platform::PlatformKind;
use crate::sensing::SensingKind;

/// A whole scenario file, as written.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name used for the output folder and the summary (default: the file's stem).
    pub name: Option<String>,
    /// Free text.
    pub description: Option<String>,
    /// Seed of every random draw of the run (pixel noise).
    #[serde(default)]
    pub seed: u64,
    /// Free-flying camera or robot.
    #[serde(default)]
    pub platform: PlatformKind,
    pub camera: CameraSpec,
    pub target: TargetSpec,
    pub poses: PosesSpec,
    #[serde(default)]
    pub sensing: SensingSpec,
    #[serde(default)]
    pub planner: PlannerSpec,
    #[serde(default)]
    pub control: ControlSpec,
    #[serde(default)]
    pub depth: DepthSettings,
    #[serde(default)]
    pub stop: StopSpec,
    /// Tolerances a regression test checks against the summary.
    pub expect: Option<ExpectSpec>,
    /// How camera frames are rendered (`servocell render`, `run --frames`).
    #[serde(default)]
    pub render: RenderSpec,
    /// `[record]`: what a run's recordings hold.
    #[serde(default)]
    pub record: RecordSpec,
    /// `[robot]`: the arm carrying the camera (`platform = "robot"`).
    pub robot: Option<RobotSpec>,
    /// `[occluder]`: a sphere crossing the view during the run (a fault).
    pub occluder: Option<crate::sensing::Occluder>,
    /// `[self_calibration]`: how `K̂` is estimated from the views of a coaxial target.
    pub self_calibration: Option<SelfCalibrationSpec>,
}

/// `[self_calibration]` (coaxial targets).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SelfCalibrationSpec {
    /// Standard deviation (px) of a Gaussian prior of the principal point about the
    /// image centre, in the maximum-likelihood refinement of the two views
    /// (`coaxial::refine::PrincipalPointPrior`). Absent: all five parameters of `K̂`
    /// from the views alone, as the thesis.
    pub principal_point_prior_px: Option<f64>,
}

/// `[render]`: the rendered scene and image effects. Colours are linear RGB in [0, 1].
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSpec {
    /// `auto` (Vulkan, else GL), `vulkan` or `gl`; default: `SERVOCELL_BACKEND`, else auto.
    pub backend: Option<crate::render::BackendChoice>,
    /// Radius of the target dots (m); default 1/12 of the smallest point spacing.
    pub dot_radius_m: Option<f64>,
    /// Board border around the dots (m); default 3 dot radii.
    pub board_margin_m: Option<f64>,
    pub board_colour: [f64; 3],
    pub dot_colour: [f64; 3],
    /// The target point drawn in `marker_colour`: the marker of the vision's
    /// correspondence rule (a vertex of the points' convex hull).
    pub marker_point: usize,
    pub marker_colour: [f64; 3],
    pub background: [f64; 3],
    /// Direction the light travels, in the target frame; default: along +z onto a
    /// planar target (from the camera's side), along −z onto a coaxial one (from above).
    pub light_direction: Option<[f64; 3]>,
    pub ambient: f64,
    pub diffuse: f64,
    /// σ of the Gaussian noise on each pixel value (8-bit levels).
    pub image_noise_levels: f64,
    /// Bend the image through `camera.distortion` (when there is one).
    pub distortion: bool,
    /// Clipping planes (m).
    pub near_m: f64,
    pub far_m: f64,
    /// Textured targets: strength of the light's specular highlight (Blinn–Phong; 0:
    /// matte), which moves over the target with the camera.
    pub specular: f64,
    /// Textured targets: the highlight's exponent (≥ 1; larger: smaller).
    pub shininess: f64,
}

impl Default for RenderSpec {
    fn default() -> Self {
        let light = crate::render::Light::default();
        Self {
            backend: None,
            dot_radius_m: None,
            board_margin_m: None,
            board_colour: [0.9, 0.9, 0.9],
            dot_colour: [0.05, 0.05, 0.05],
            marker_point: 0,
            marker_colour: crate::render::scene::MARKER_COLOUR,
            background: [0.25, 0.25, 0.25],
            light_direction: None,
            ambient: light.ambient,
            diffuse: light.diffuse,
            image_noise_levels: 0.0,
            distortion: true,
            near_m: 0.01,
            far_m: 100.0,
            specular: 0.0,
            shininess: 50.0,
        }
    }
}

/// Intrinsics without an image size (`[camera.controller_intrinsics]`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IntrinsicsSpec {
    pub fx: f64,
    pub fy: f64,
    #[serde(default)]
    pub skew: f64,
    pub cx: f64,
    pub cy: f64,
}

/// `[robot]`: the URDF arm, its camera mount and its joint controller (thesis §6.2).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF file, relative to the scenario file.
    pub urdf: std::path::PathBuf,
    pub base_link: String,
    /// The end-effector link E whose poses `[poses]` give.
    pub tip_link: String,
    /// A link rigidly attached to the tip whose frame is the camera's optical frame.
    pub camera_link: Option<String>,
    /// Or the hand-eye transform (4.3) itself: the camera frame in the tip frame.
    pub camera_mount: Option<PoseSpec>,
    /// Initial guess of the joint positions for the inverse kinematics, one per chain
    /// joint (deg; m for a prismatic joint).
    pub joint_guess_deg: Option<Vec<f64>>,
    /// Reflected motor inertia per chain joint (kg m²; kg for a prismatic joint).
    /// Default for a six-joint arm: [`DEFAULT_ARMATURE_6`]; an arm with another number
    /// of joints gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub armature: Option<Vec<f64>>,
    /// PD gains per chain joint (N m/rad, N m s/rad; N/m, N s/m for a prismatic joint);
    /// default: from `bandwidth_hz` and `damping_ratio`.
    pub kp: Option<Vec<f64>>,
    pub kd: Option<Vec<f64>>,
    #[serde(default = "default_bandwidth")]
    pub bandwidth_hz: f64,
    #[serde(default = "one")]
    pub damping_ratio: f64,
    #[serde(default = "default_pd_rate")]
    pub pd_rate_hz: f64,
    #[serde(default = "default_physics_rate")]
    pub physics_rate_hz: f64,
    /// Substeps of rapier's solver per physics step (its `num_solver_iterations`).
    #[serde(default = "default_solver_substeps")]
    pub solver_substeps: u32,
    #[serde(default = "default_min_sigma")]
    pub min_singular_value: f64,
    #[serde(default = "default_limit_tol")]
    pub limit_tolerance_deg: f64,
    /// The same tolerance for prismatic joints (mm).
    #[serde(default = "default_limit_tol_mm")]
    pub limit_tolerance_mm: f64,
    /// Whether and how the planned path is checked in joint space before the arm moves:
    /// `plan_check = false`, or a `[robot.plan_check]` table.
    #[serde(default)]
    pub plan_check: PlanCheckSpec,
    /// Workcell bodies (boxes in W) the plan check keeps the arm and the camera clear of.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleSpec>,
    /// The camera body's size for the plan check's collisions (m: width along x, height
    /// along y, depth behind the optical centre along −z of the camera frame), when the
    /// camera link has no `<collision>` geometry (or the camera is `camera_mount`ed).
    #[serde(default = "default_camera_body")]
    pub camera_body_m: [f64; 3],
    #[serde(default = "default_saturation")]
    pub torque_saturation_s: f64,
    #[serde(default = "default_settle")]
    pub settle_s: f64,
    /// Moving joints off the chain (a gripper's fingers, passive joints) held rigid at
    /// these positions: degrees for revolute and continuous joints, metres for prismatic
    /// ones (default: 0).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub hold_joints: BTreeMap<String, f64>,
    /// `package://NAME/…` mesh URIs: the folder of package NAME, relative to the scenario
    /// file (searched before `ROS_PACKAGE_PATH`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub package_paths: BTreeMap<String, std::path::PathBuf>,
    /// Masses (kg) of links, for links without `<inertial>` (or to correct one).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub link_masses: BTreeMap<String, f64>,
    /// Density of the solid a link without `<inertial>` is taken to be (kg/m³).
    #[serde(default = "default_link_density")]
    pub link_density_kg_m3: f64,
    /// Effort limit of a chain joint whose URDF gives `effort="0"` (unknown) or none (N m).
    #[serde(default = "default_effort")]
    pub default_effort_nm: f64,
}

/// The reflected motor inertia (kg m²) of a six-axis arm's joints when `armature` is not
/// given: about 0.003 s² times the shipped KR 16's effort limits (N m), rounded.
pub const DEFAULT_ARMATURE_6: [f64; 6] = [8.0, 8.0, 4.0, 0.6, 0.6, 0.3];
fn default_bandwidth() -> f64 {
    4.0
}
fn one() -> f64 {
    1.0
}
fn default_pd_rate() -> f64 {
    100.0
}
fn default_physics_rate() -> f64 {
    1200.0
}
fn default_solver_substeps() -> u32 {
    1
}
fn default_min_sigma() -> f64 {
    1e-3
}
fn default_limit_tol() -> f64 {
    0.5
}
fn default_limit_tol_mm() -> f64 {
    1.0
}
fn default_camera_body() -> [f64; 3] {
    crate::robot::DEFAULT_CAMERA_BODY_M
}

/// `[robot.plan_check]`: the joint-space check of the planned path (thesis §4.3's
/// camera path through the arm's resolved-rate solution), or `plan_check = false`.
#[derive(Debug, Clone, Serialize)]
pub struct PlanCheckSpec {
    /// Check at all.
    pub enabled: bool,
    /// The margin to a joint limit beyond `limit_tolerance_deg` (deg; mm for a prismatic
    /// joint beyond `limit_tolerance_mm`).
    pub limit_margin_deg: f64,
    /// The smallest σ_min(J) allowed along the path (default: `robot.min_singular_value`).
    pub min_singular_value: Option<f64>,
    /// The fraction of each joint's velocity limit the path may ask for.
    pub speed_factor: f64,
    /// The fraction of each joint's effort limit the path may ask for.
    pub torque_factor: f64,
    /// How far the tip may trail the planned pose (mm, deg).
    pub max_position_error_mm: f64,
    pub max_rotation_error_deg: f64,
    /// Two bodies closer than this collide (mm).
    pub clearance_mm: f64,
}

impl Default for PlanCheckSpec {
    fn default() -> Self {
        PlanCheckTable::default().into()
    }
}

/// The table form of [`PlanCheckSpec`], every field optional.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct PlanCheckTable {
    enabled: bool,
    limit_margin_deg: f64,
    min_singular_value: Option<f64>,
    speed_factor: f64,
    torque_factor: f64,
    max_position_error_mm: f64,
    max_rotation_error_deg: f64,
    clearance_mm: f64,
}

impl Default for PlanCheckTable {
    fn default() -> Self {
        Self {
            enabled: true,
            limit_margin_deg: crate::robot::PLAN_LIMIT_MARGIN_DEG,
            min_singular_value: None,
            speed_factor: 1.0,
            torque_factor: 1.0,
            max_position_error_mm: 2.0,
            max_rotation_error_deg: 0.5,
            clearance_mm: crate::robot::PLAN_CLEARANCE_MM,
        }
    }
}

impl From<PlanCheckTable> for PlanCheckSpec {
    fn from(t: PlanCheckTable) -> Self {
        Self {
            enabled: t.enabled,
            limit_margin_deg: t.limit_margin_deg,
            min_singular_value: t.min_singular_value,
            speed_factor: t.speed_factor,
            torque_factor: t.torque_factor,
            max_position_error_mm: t.max_position_error_mm,
            max_rotation_error_deg: t.max_rotation_error_deg,
            clearance_mm: t.clearance_mm,
        }
    }
}

impl<'de> Deserialize<'de> for PlanCheckSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Form {
            Flag(bool),
            Table(toml::Table),
        }
        match Form::deserialize(d).map_err(|_| {
            serde::de::Error::custom(
                "`plan_check` must be `true`, `false` or a table of the check's settings",
            )
        })? {
            Form::Flag(enabled) => Ok(PlanCheckSpec {
                enabled,
                ..Default::default()
            }),
            Form::Table(t) => PlanCheckTable::deserialize(t)
                .map(Into::into)
                .map_err(serde::de::Error::custom),
        }
    }
}

/// `[[robot.obstacles]]`: a box fixed in W.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// How reports name it.
    pub name: String,
    /// Full sizes along its x, y, z (m).
    pub size_m: [f64; 3],
    /// Its centre in W (m).
    pub position_m: [f64; 3],
    /// Its orientation in W: RPY `Rz(φ) Ry(θ) Rx(ψ)` (deg, `[φ, θ, ψ]`).
    #[serde(default)]
    pub rpy_deg: [f64; 3],
}
fn default_saturation() -> f64 {
    0.05
}
fn default_settle() -> f64 {
    0.3
}
fn default_link_density() -> f64 {
    crate::robot::DEFAULT_DENSITY_KG_M3
}
fn default_effort() -> f64 {
    crate::robot::DEFAULT_EFFORT_NM
}

/// `[camera]`: intrinsics of (2.26), image size, optional distortion (2.28)–(2.29).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub fx: f64,
    pub fy: f64,
    #[serde(default)]
    pub skew: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
    pub distortion: Option<PlumbBob>,
    /// The intrinsics the planner and the controller use when they differ from the true
    /// ones above (thesis §6.2.4, coarse calibration); the sensor always uses the truth.
    pub controller_intrinsics: Option<IntrinsicsSpec>,
}

/// `[record]`: what a run's recordings hold (the command line overrides it).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RecordSpec {
    /// Camera images (with their annotations) in the MCAP per simulated second
    /// (`None`: 10; `servocell run --image-rate` or `--image-every-step` overrides it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_rate_hz: Option<f64>,
    /// How the MCAP encodes Foxglove's well-known messages, `"protobuf"` or `"json"`
    /// (`None`: protobuf; `servocell run --mcap-encoding` overrides it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mcap_encoding: Option<crate::foxglove::Encoding>,
}

/// What kind of target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    /// Coplanar points in the plane z = 0 of the target frame.
    Planar,
    /// Points in 3D, not all in one plane, at least 8: the virtual-plane method of
    /// thesis §3.3.1.1 (two views; the second virtual plane disambiguates, §3.3.3).
    Points,
    /// A solid of revolution about the z axis of the target frame: two coaxial circles
    /// and a reference point on the first (thesis chapter 5).
    Coaxial,
    /// A natural planar target: an image on the plane z = 0 of the target frame
    /// (thesis §6.2.3).
    Textured,
}

/// `[target]`: the feature points in the target frame.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    pub kind: TargetKind,
    /// Explicit points `[x, y, z]` in metres (z must be 0 for planar targets).
    pub points: Option<Vec<[f64; 3]>>,
    /// Shortcut: the four corners of a square of this side, centred at the origin,
    /// in the order (−,−), (+,−), (+,+), (−,+).
    pub square_side_m: Option<f64>,
    /// Coaxial targets: the two circles `{ radius, height }` (m) on the z axis; the
    /// object is the solid frustum between them (self-occlusion). The first carries
    /// the reference point.
    pub circles: Option<Vec<crate::coaxial::Circle>>,
    /// Coaxial targets: azimuth of the reference point on the first circle, degrees
    /// from the x axis of the target frame.
    pub reference_azimuth_deg: Option<f64>,
    /// Coaxial targets: sample points per rim before self-occlusion (default 100).
    pub points_per_rim: Option<usize>,
    /// The target frame T in W (robot scenarios).
    pub pose_in_world: Option<PoseSpec>,
    /// `points` targets: the solid carrying the dots, a union of boxes aligned with T's
    /// axes (`[[target.boxes]]`); every point lies on a face of one. Absent: each point
    /// is drawn as a small sphere.
    pub boxes: Option<Vec<BoxSpec>>,
    /// Textured targets: the image file (PNG), relative to the scenario file.
    pub texture: Option<std::path::PathBuf>,
    /// Textured targets: the image's physical width along x of T (m).
    pub width_m: Option<f64>,
}

/// `[[target.boxes]]`: a box aligned with the axes of T.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// The corner of smallest coordinates (m).
    pub min_m: [f64; 3],
    /// The corner of largest coordinates (m).
    pub max_m: [f64; 3],
}

impl BoxSpec {
    /// The six faces: `(axis, sign)` of the outward normal `sign · e_axis`.
    pub const FACES: [(usize, f64); 6] = [
        (0, -1.0),
        (0, 1.0),
        (1, -1.0),
        (1, 1.0),
        (2, -1.0),
        (2, 1.0),
    ];

    /// Whether `p` lies on the face `(axis, sign)` (within `tol` of its plane, inside
    /// its rectangle).
    pub fn face_holds(&self, (axis, sign): (usize, f64), p: &[f64; 3], tol: f64) -> bool {
        let plane = if sign > 0.0 {
            self.max_m[axis]
        } else {
            self.min_m[axis]
        };
        (p[axis] - plane).abs() <= tol
            && (0..3)
                .filter(|&k| k != axis)
                .all(|k| p[k] >= self.min_m[k] - tol && p[k] <= self.max_m[k] + tol)
    }
}

/// One pose (a camera w.r.t. the target frame, or a frame in W): a position and Euler
/// angles, or (camera poses of a free camera) a look-at.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    /// Origin of the camera frame in the target frame (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<[f64; 3]>,
    /// The convention of `angles_deg`: `zyz` or `rpy`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub euler: Option<EulerConvention>,
    /// `(φ, θ, ψ)` in degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angles_deg: Option<[f64; 3]>,
    /// Instead of the three above: the camera at `eye_m` looking at `at_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub look_at: Option<LookAtSpec>,
}

impl PoseSpec {
    /// A pose by position and Euler angles.
    pub fn euler_form(position_m: [f64; 3], euler: EulerConvention, angles_deg: [f64; 3]) -> Self {
        Self {
            position_m: Some(position_m),
            euler: Some(euler),
            angles_deg: Some(angles_deg),
            look_at: None,
        }
    }

    /// The Euler convention the pose is written in (`zyz` for a look-at).
    pub fn convention(&self) -> EulerConvention {
        self.euler.unwrap_or(EulerConvention::Zyz)
    }
}

/// A camera pose by look-at, in the camera frame conventions of ARCHITECTURE.md (x right,
/// y down, z forward): the optical axis from `eye_m` through `at_m`, and the image's up
/// (−y) the projection of `up` on the image plane.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LookAtSpec {
    /// The camera's optical centre (m).
    pub eye_m: [f64; 3],
    /// A point on the optical axis in front of the camera (m).
    pub at_m: [f64; 3],
    /// The direction that looks up in the image (default `[0, 0, 1]`).
    #[serde(default = "LookAtSpec::default_up")]
    pub up: [f64; 3],
}

impl LookAtSpec {
    fn default_up() -> [f64; 3] {
        [0.0, 0.0, 1.0]
    }
}

/// `[poses]`: camera w.r.t. the target (thesis §6.1.1 convention).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PosesSpec {
    pub initial: PoseSpec,
    pub goal: PoseSpec,
    /// The third view that disambiguates the planar decomposition (§3.3.3); not used by
    /// `points` targets.
    pub auxiliary: Option<PoseSpec>,
}

/// `[sensing]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingSpec {
    pub kind: SensingKind,
    /// Standard deviation of the Gaussian noise on every pixel coordinate, on-line.
    pub pixel_noise_px: f64,
    /// Standard deviation of the noise in the goal, initial and auxiliary views used by
    /// the off-line planning (default: the same as on-line).
    pub offline_pixel_noise_px: Option<f64>,
}

impl Default for SensingSpec {
    fn default() -> Self {
        Self {
            kind: SensingKind::Projected,
            pixel_noise_px: 0.0,
            offline_pixel_noise_px: None,
        }
    }
}

/// `[planner]` (§4.3).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerSpec {
    /// false: no planning, `x_d = x_f`, `ẋ_d = 0` (same as `--no-plan`).
    pub enabled: bool,
    /// Duration `t_f` of the quintic time law (4.44): seconds, or `"auto"`, the shortest
    /// whose planned twist stays within `[control]`'s speed limits
    /// (`planning::duration`).
    pub duration_s: crate::planning::DurationSpec,
    /// `auto` or one named helix variant (§4.3.3): `original`, `convexity_flip`,
    /// `long_way`, `long_way_convexity_flip`.
    pub variant: VariantChoice,
    /// Points must stay this many pixels inside the image along the planned paths.
    pub fov_margin_px: f64,
    /// Coaxial targets: the helix axis of §5.1.3.2, `target` (default) or
    /// `instantaneous` (the rotation axis of the motion, as in §4.3).
    pub helix_axis: crate::planning::coaxial_helix::HelixAxisChoice,
}

impl Default for PlannerSpec {
    fn default() -> Self {
        Self {
            enabled: true,
            duration_s: crate::planning::DurationSpec::Seconds(10.0),
            variant: VariantChoice::Auto,
            fov_margin_px: 10.0,
            helix_axis: Default::default(),
        }
    }
}

/// `[control]` (§4.2.2.2).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSpec {
    /// The gain `k` of (4.32), 1/s: a number, or ViSP's adaptive gain
    /// `{ at_zero, at_infinity, slope_at_zero }` (`control::gain`).
    pub gain: crate::control::Gain,
    /// Rate of the visual loop, Hz (thesis §6.2: 60 Hz).
    pub rate_hz: f64,
    /// Largest linear speed of the camera (m/s).
    pub max_linear_speed: f64,
    /// Largest angular speed of the camera (rad/s).
    pub max_angular_speed: f64,
    /// A twist beyond the limits: `saturate` (scaled into them) or `stop` (the run ends
    /// as `speed_limit`).
    pub on_limit: crate::control::OnLimit,
    /// Largest condition number of the interaction matrix before `singular`.
    pub max_condition: f64,
}

impl Default for ControlSpec {
    fn default() -> Self {
        Self {
            gain: crate::control::Gain::Constant(1.0),
            rate_hz: 60.0,
            max_linear_speed: 5.0,
            max_angular_speed: 10.0,
            on_limit: crate::control::OnLimit::Saturate,
            max_condition: 1e8,
        }
    }
}

pub use crate::control::StopSpec;

impl ControlSpec {
    /// The speed limits of the commanded twist.
    pub fn limits(&self) -> crate::control::SpeedLimits {
        crate::control::SpeedLimits {
            linear: self.max_linear_speed,
            angular: self.max_angular_speed,
        }
    }
}

/// `[expect]`: what a regression test checks (see [`ExpectSpec::check`]).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectSpec {
    /// Expected status (default `converged`).
    pub status: Option<String>,
    /// Upper bound on `final_error.translation_norm_mm`.
    pub translation_norm_mm: Option<f64>,
    /// Upper bound on `final_error.rotation_angle_deg`.
    pub rotation_angle_deg: Option<f64>,
    /// Upper bound on `image_error_px.max_tracking`.
    pub max_tracking_px: Option<f64>,
}

impl ExpectSpec {
    /// Compare a run's summary with the expectations; one message per failed check.
    pub fn check(&self, summary: &crate::outcome::Summary) -> Result<(), Vec<String>> {
        let mut failures = Vec::new();
        let status = self.status.as_deref().unwrap_or("converged");
        if summary.status.name() != status {
            failures.push(format!(
                "status is `{}` ({}), expected `{status}`",
                summary.status.name(),
                summary.status_detail
            ));
        }
        let checks = [
            (
                "final_error.translation_norm_mm",
                summary.final_error.translation_norm_mm,
                self.translation_norm_mm,
            ),
            (
                "final_error.rotation_angle_deg",
                summary.final_error.rotation_angle_deg,
                self.rotation_angle_deg,
            ),
            (
                "image_error_px.max_tracking",
                summary.image_error_px.max_tracking,
                self.max_tracking_px,
            ),
        ];
        for (name, value, bound) in checks {
            if let Some(bound) = bound {
                if value.is_nan() || value > bound {
                    failures.push(format!(
                        "{name} = {value:.6} exceeds the expected bound {bound}"
                    ));
                }
            }
        }
        if failures.is_empty() {
            Ok(())
        } else {
            Err(failures)
        }
    }
}
