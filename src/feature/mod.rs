//! Feature front-ends: what a target kind brings to the one servo loop
//! ([`crate::servo`]; ARCHITECTURE.md, "The servo loop").
//!
//! A front-end owns its sensor, its off-line stage (views → reconstruction → the planned
//! reference `t ↦ (x_d, ẋ_d)` with its plan report) and its measurement of each frame
//! (sensor → pixels and normalized features, or the reason it has none). Its features
//! are normalized image points, so the loop's IBVS law uses the point interaction matrix
//! (4.29) for them: the target's own points ([`points`], thesis §4.3) or the
//! quadrangle of a solid of revolution ([`coaxial`], (5.8)–(5.11)).

pub(crate) mod arm_plan;
pub(crate) mod coaxial;
pub(crate) mod plan_files;
pub(crate) mod points;
pub(crate) mod reference;

use nalgebra::{Isometry3, Point3, Vector2};

use crate::observe::{CameraImage, ImageEllipse};
use crate::outcome::{
    CoaxialSummary, DepthSummary, LostFeature, PlanSummary, ReconstructionSummary, Status,
};
use crate::render::RenderInfo;
use crate::sensing::SensorBusy;

pub use reference::Reference;

/// An off-line view (thesis §4.1.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    Goal,
    Auxiliary,
    Initial,
}

impl View {
    pub fn name(self) -> &'static str {
        match self {
            View::Goal => "goal",
            View::Auxiliary => "auxiliary",
            View::Initial => "initial",
        }
    }
}

/// Why a run ends before its loop, or at a step of it: the status, the reason in
/// words, and the feature that was lost when that is why.
#[derive(Debug, Clone)]
pub struct Ending {
    pub status: Status,
    pub detail: String,
    pub lost: Option<LostFeature>,
}

impl Ending {
    pub fn new(status: Status, detail: impl Into<String>) -> Self {
        Self {
            status,
            detail: detail.into(),
            lost: None,
        }
    }
}

/// One frame as the front-end measured it.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The features in pixels, as the image error is measured (the measured pixels of
    /// the target's points; the quadrangle's vertices in the image).
    pub px: Vec<Vector2<f64>>,
    /// The features as the control law sees them: normalized with the controller's
    /// camera model.
    pub x: Vec<Vector2<f64>>,
}

/// What the off-line stage gives the loop.
#[derive(Debug)]
pub struct Prepared {
    /// The reference `t ↦ (x_d, ẋ_d)`.
    pub reference: Reference,
    /// The initial normalized features and their scaled depths `ζ = Z / d_i`: the depth
    /// estimator's start.
    pub initial: Vec<Vector2<f64>>,
    pub scaled_depths: Vec<f64>,
    pub timing: OfflineTiming,
}

/// Wall time (s) of the off-line stage's computations.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OfflineTiming {
    pub reconstruction_s: f64,
    pub planning_s: f64,
}

/// What a target kind brings to the servo loop. The loop calls, in order:
/// [`Self::set_up`], [`Self::acquire`] for each of [`Self::views`], [`Self::prepare`], then per control
/// step [`Self::measure`] (and [`Self::expect_motion`]), and the summary's sections at
/// the end (also when the off-line stage failed).
pub trait FeatureFrontEnd {
    /// Set up the sensor (rendered sensing: the device, its pipelines, the scene).
    fn set_up(&mut self) -> Result<(), Ending>;

    /// The off-line views, in the order they are taken (the goal view first, §4.1.1).
    fn views(&self) -> &'static [View];

    /// Take the off-line view `view` from `target_from_camera` (the scenario's pose, or
    /// the pose the robot reached).
    fn acquire(&mut self, view: View, target_from_camera: &Isometry3<f64>) -> Result<(), Ending>;

    /// The off-line stage after acquisition: reconstruction and (when `planning`) the
    /// plan. The reconstruction is computed in both cases: it initialises the depths.
    fn prepare(&mut self, planning: bool) -> Result<Prepared, Ending>;

    /// The focal length (px) of the controller's camera model, and the pixel noise the
    /// depth estimator assumes unless told otherwise.
    fn depth_noise_model(&self) -> (f64, f64);

    /// The target points whose depths the loop estimates, in the target frame (the
    /// trace's true depths).
    fn feature_points(&self) -> &[Point3<f64>];

    /// The loop starts: the next measurement is a view of its own; `whole_frames` says
    /// whether somebody looks at the images (else a camera may read out regions only).
    fn start_loop(&mut self, whole_frames: bool);

    /// The features seen from `target_from_camera` at time `t_s` (frame `frame`).
    fn measure(
        &mut self,
        target_from_camera: &Isometry3<f64>,
        t_s: f64,
        frame: u64,
    ) -> Result<Frame, Ending>;

    /// How far (px) each feature is expected to move until the next measurement.
    fn expect_motion(&mut self, _motion_px: &[Vector2<f64>]) {}

    /// Whether [`Self::expect_motion`] is used (the loop skips computing it otherwise).
    fn wants_motion(&self) -> bool {
        false
    }

    /// The camera image of the last measurement, when there is one.
    fn image(&self) -> Option<CameraImage<'_>>;

    /// The ellipses fitted in the last image, for the recordings' annotations.
    fn ellipses(&self) -> Vec<ImageEllipse>;

    /// Wall time the sensor spent so far.
    fn busy(&self) -> SensorBusy;

    /// The adapter of rendered sensing.
    fn render_info(&self) -> Option<RenderInfo>;

    /// The pixels of the off-line initial and goal views, when taken.
    fn view_pixels(&self) -> Option<[&[Vector2<f64>]; 2]>;

    /// The summary's `plan` section (`planning`: whether it was asked for).
    fn plan_summary(&self, planning: bool) -> PlanSummary;

    /// The summary's `reconstruction` section.
    fn reconstruction_summary(&self) -> Option<ReconstructionSummary>;

    /// The summary's `depth` section from the final depth estimates (`None`: the loop
    /// never ran). The loop fills in the filter's own fields.
    fn depth_summary(&self, estimates: Option<&[f64]>) -> DepthSummary;

    /// Write the plan files of `servocell plan` into `dir` (after a successful
    /// [`Self::prepare`] that planned; `reference` is what it returned); returns a line
    /// that says which plan was chosen and why.
    fn write_plan(&self, reference: &Reference, dir: &std::path::Path) -> std::io::Result<String>;

    /// The summary's `coaxial` section, with the camera at `reached`.
    fn coaxial_summary(&self, _reached: &Isometry3<f64>) -> Option<CoaxialSummary> {
        None
    }
}
