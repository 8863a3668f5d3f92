//! What carries the camera: `platform = free_camera` (an ideal velocity-controlled
//! camera, thesis §6.1) or, in later builds, `platform = robot` (a rapier arm). The
//! control loop sends camera twists; the platform reports its camera pose (ground truth,
//! for the summary and the sensor) and its own odometry (the displacement over a step,
//! which the depth estimator uses).

pub mod free_camera;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::geometry::Twist;

pub use free_camera::FreeCamera;

/// Which platform a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlatformKind {
    #[default]
    FreeCamera,
    Robot,
}

impl PlatformKind {
    pub fn name(self) -> &'static str {
        match self {
            PlatformKind::FreeCamera => "free_camera",
            PlatformKind::Robot => "robot",
        }
    }
}

/// A camera carrier driven by camera twists.
pub trait Platform {
    /// The true camera pose in the target frame.
    fn target_from_camera(&self) -> Isometry3<f64>;
    /// Hold the body twist `w` (4.10) for `dt` seconds. Returns the camera's
    /// displacement over the step as the platform measures it (`prev_from_now`).
    fn apply_twist(&mut self, w: &Twist, dt: f64) -> Isometry3<f64>;
    /// Bring the camera to rest (end of run, fault).
    fn stop(&mut self);
}
