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

use image::{GrayImage, RgbImage};
use nalgebra::Isometry3;

use crate::offline::OfflineTask;
use crate::record::foxglove::SceneEntity;
use crate::record::{StepRecord, Summary};
use crate::scenario::Scenario;

/// Name of the world frame (robot base frame W of `DESIGN.md`).
pub const WORLD_FRAME: &str = "world";
/// Name of the target frame T.
pub const TARGET_FRAME: &str = "target";
/// Name of the camera's optical frame (OpenCV convention: x right, y down, z forward).
pub const CAMERA_FRAME: &str = "camera_optical";

/// What a run is about, given to observers before the first step.
#[derive(Debug, Clone)]
pub struct RunContext<'a> {
    pub scenario: &'a Scenario,
    /// The off-line stage; `None` when it failed (the run then has no step).
    pub offline: Option<&'a OfflineTask>,
    /// Control period (s).
    pub dt: f64,
    /// Pose of the target in the world frame (identity for the free camera, whose
    /// world is the target frame).
    pub world_from_target: Isometry3<f64>,
    /// Extra geometry for the 3D scene (a robot's links), in addition to the target.
    pub scene: Vec<SceneEntity>,
}

/// A camera image of one step, as rendered.
#[derive(Debug, Clone, Copy)]
pub enum CameraImage<'a> {
    Gray(&'a GrayImage),
    Rgb(&'a RgbImage),
}

impl CameraImage<'_> {
    pub fn dimensions(&self) -> (u32, u32) {
        match self {
            CameraImage::Gray(i) => i.dimensions(),
            CameraImage::Rgb(i) => i.dimensions(),
        }
    }

    /// As an RGB image (copied).
    pub fn to_rgb(&self) -> RgbImage {
        match self {
            CameraImage::Gray(i) => image::DynamicImage::ImageLuma8((*i).clone()).to_rgb8(),
            CameraImage::Rgb(i) => (*i).clone(),
        }
    }
}

/// Joint states of a robot at one step (radians, rad, N·m; one entry per joint).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointStates {
    pub names: Vec<String>,
    pub position: Vec<f64>,
    /// Position references sent to the joint controllers.
    pub reference: Vec<f64>,
    pub torque: Vec<f64>,
}

/// One link of the frame chain: the pose of `child` in `parent`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameLink {
    pub parent: String,
    pub child: String,
    pub parent_from_child: Isometry3<f64>,
}

/// An ellipse fitted in the image (pixels; `angle_rad` of the first semi-axis from the
/// image u axis, towards v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageEllipse {
    pub center: [f64; 2],
    pub semi_axes: [f64; 2],
    pub angle_rad: f64,
}

impl ImageEllipse {
    /// `n` points on the ellipse.
    pub fn outline(&self, n: usize) -> Vec<[f64; 2]> {
        let (c, s) = (self.angle_rad.cos(), self.angle_rad.sin());
        (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                let (x, y) = (self.semi_axes[0] * a.cos(), self.semi_axes[1] * a.sin());
                [
                    self.center[0] + c * x - s * y,
                    self.center[1] + s * x + c * y,
                ]
            })
            .collect()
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
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_outline_lies_on_the_rotated_ellipse() {
        let e = ImageEllipse {
            center: [100.0, 50.0],
            semi_axes: [20.0, 5.0],
            angle_rad: 0.5,
        };
        for p in e.outline(17) {
            let (dx, dy) = (p[0] - 100.0, p[1] - 50.0);
            let (c, s) = (0.5f64.cos(), 0.5f64.sin());
            let (x, y) = (c * dx + s * dy, -s * dx + c * dy);
            let r = (x / 20.0).powi(2) + (y / 5.0).powi(2);
            assert!((r - 1.0).abs() < 1e-12, "{r}");
        }
    }
}
