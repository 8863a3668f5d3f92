//! What the clocked loop tells the recorders (MCAP, GIF, progress bar): a
//! [`RunObserver`] gets the run's context once, every control step with what the other
//! stages measured, and the summary at the end.
//!
//! Entry points for stages that attach data to a step ([`StepExtras`]):
//! - a renderer passes the camera image it rendered ([`CameraImage`]); without one the
//!   recorders draw a synthetic camera view from the projected features;
//! - a robot platform passes its joint states ([`JointStates`]) and the frame chain
//!   world → base → links → flange → camera ([`FrameLink`]);
//! - a vision pipeline passes the ellipses it fitted ([`ImageEllipse`]).

use nalgebra::{Isometry3, Vector2};

use crate::foxglove::SceneEntity;
use crate::outcome::{StepRecord, Summary};
pub use crate::platform::{FrameLink, JointStates, CAMERA_FRAME, TARGET_FRAME, WORLD_FRAME};
use crate::scenario::Scenario;
pub use crate::sensing::{CameraImage, ImageEllipse};

/// What a run is about, given to observers before the first step.
#[derive(Debug, Clone)]
pub struct RunContext<'a> {
    pub scenario: &'a Scenario,
    /// The plan; `None` without planning or when the off-line stage failed.
    pub plan: Option<&'a dyn PlannedPaths>,
    /// The pixels of the off-line initial and goal views; `None` when the off-line stage
    /// failed (the run then has no step).
    pub views: Option<[&'a [Vector2<f64>]; 2]>,
    /// Control period (s).
    pub dt: f64,
    /// Pose of the target in the world frame (identity for the free camera, whose
    /// world is the target frame).
    pub world_from_target: Isometry3<f64>,
    /// Extra geometry for the 3D scene (a robot's links), in addition to the target.
    pub scene: Vec<SceneEntity>,
}

/// The plan of a run as the recorders draw it: the planned image paths and the
/// planned camera path.
pub trait PlannedPaths {
    /// The planned duration `t_f` (s).
    fn duration(&self) -> f64;
    /// Number of planned features.
    fn point_count(&self) -> usize;
    /// The planned pixels `p_d(t)` of every feature (the controller's camera model).
    fn pixels(&self, t: f64) -> Vec<Vector2<f64>>;
    /// The planned camera at `s ∈ [0, 1]` in the target frame, its scaled path drawn at
    /// the true `d_i` (thesis Figs. 6.2, 6.73).
    fn target_from_planned_camera(&self, s: f64) -> Isometry3<f64>;
}

impl std::fmt::Debug for dyn PlannedPaths + '_ {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "PlannedPaths({} features, {} s)",
            self.point_count(),
            self.duration()
        )
    }
}

/// What other stages attach to a step; everything is optional.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepExtras<'a> {
    pub image: Option<CameraImage<'a>>,
    pub joints: Option<&'a JointStates>,
    /// World → … → camera chain. Empty: the camera pose of the step is used
    /// (world → camera directly).
    pub links: &'a [FrameLink],
    pub ellipses: &'a [ImageEllipse],
}

/// Something that watches a run. Observers keep their own errors (a recorder that
/// cannot write stops writing and reports it when asked); they never stop the run.
pub trait RunObserver {
    /// Once, after the off-line stage (also when it failed).
    fn on_start(&mut self, _context: &RunContext<'_>) {}
    /// After every control step, once its record is complete.
    fn on_step(&mut self, _step: &StepRecord, _extras: &StepExtras<'_>) {}
    /// Whether `on_step` uses the [`StepExtras`] (the loop skips gathering the frame
    /// chain, joint states and ellipses every step when no observer does).
    fn wants_extras(&self) -> bool {
        true
    }
    /// Whether `on_step` is wanted at all (the loop skips building the step records
    /// when nobody reads them and the run keeps no trace).
    fn wants_steps(&self) -> bool {
        true
    }
    /// Once, with the summary.
    fn on_end(&mut self, _summary: &Summary) {}
}

/// Tell `observer` about `step`: when it wants the extras, with the platform's joint
/// states and frame chain, `image`, and the ellipses `ellipses` makes (gathered only
/// then); else with none.
pub fn report_step(
    observer: &mut dyn RunObserver,
    step: &StepRecord,
    platform: &dyn crate::platform::Platform,
    image: Option<CameraImage<'_>>,
    ellipses: impl FnOnce() -> Vec<ImageEllipse>,
) {
    if !observer.wants_extras() {
        observer.on_step(step, &StepExtras::default());
        return;
    }
    let joints = platform.joint_states();
    let links = platform.frame_chain();
    let ellipses = ellipses();
    let extras = StepExtras {
        image,
        joints: joints.as_ref(),
        links: &links,
        ellipses: &ellipses,
    };
    observer.on_step(step, &extras);
}

/// No observer.
impl RunObserver for () {
    fn wants_extras(&self) -> bool {
        false
    }
    fn wants_steps(&self) -> bool {
        false
    }
}

/// Several observers, called in order.
impl RunObserver for Vec<&mut dyn RunObserver> {
    fn on_start(&mut self, context: &RunContext<'_>) {
        for o in self.iter_mut() {
            o.on_start(context);
        }
    }
    fn on_step(&mut self, step: &StepRecord, extras: &StepExtras<'_>) {
        for o in self.iter_mut() {
            o.on_step(step, extras);
        }
    }
    fn on_end(&mut self, summary: &Summary) {
        for o in self.iter_mut() {
            o.on_end(summary);
        }
    }
    fn wants_extras(&self) -> bool {
        self.iter().any(|o| o.wants_extras())
    }
    fn wants_steps(&self) -> bool {
        self.iter().any(|o| o.wants_steps())
    }
}
