//! What carries the camera: `platform = free_camera` (an ideal velocity-controlled
//! camera, thesis §6.1) or `platform = robot` (the rapier arm of [`crate::robot`]). The
//! control loop sends camera twists; the platform reports its camera pose (ground truth,
//! for the summary and the sensor) and its own odometry (the displacement over a step,
//! which the depth estimator uses).

pub(crate) mod free_camera;
pub(crate) mod joints;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::geometry::Twist;

pub use free_camera::FreeCamera;
pub use joints::{
    FrameLink, JointSample, JointStates, TrackingSummary, CAMERA_FRAME, TARGET_FRAME, WORLD_FRAME,
};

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
    /// Fails when the carrier cannot follow (a robot's joint limit, singularity or
    /// torque limit).
    fn apply_twist(&mut self, w: &Twist, dt: f64) -> Result<Isometry3<f64>, PlatformFault>;
    /// Bring the camera to rest (end of run, fault).
    fn stop(&mut self);
    /// The last joint-loop sample (robots only).
    fn joint_sample(&self) -> Option<JointSample> {
        None
    }
    /// Joint tracking statistics of the run (robots only).
    fn tracking(&self) -> Option<TrackingSummary> {
        None
    }
    /// The end-effector pose in W (robots only).
    fn world_from_tip(&self) -> Option<Isometry3<f64>> {
        None
    }
    /// The target frame in the world frame of recordings (identity for the free
    /// camera, whose world is the target frame).
    fn world_from_target(&self) -> Isometry3<f64> {
        Isometry3::identity()
    }
    /// The frame chain world → … → camera at the current state, for recordings
    /// (empty: the camera pose is recorded directly).
    fn frame_chain(&self) -> Vec<FrameLink> {
        Vec::new()
    }
    /// The joint states of the last sample, named (robots only).
    fn joint_states(&self) -> Option<JointStates> {
        None
    }
    /// The platform's own geometry for a recording's 3D scene (a robot's links).
    fn scene(&self) -> Vec<crate::foxglove::SceneEntity> {
        Vec::new()
    }
}

/// Why a platform could not follow a twist.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlatformFault {
    #[error("joint limit: {0}")]
    JointLimit(String),
    #[error("kinematic singularity: {0}")]
    Singularity(String),
    #[error("torque limit: {0}")]
    TorqueLimit(String),
    /// A joint speed beyond its limit with `control.on_limit = "stop"`.
    #[error("speed limit: {0}")]
    SpeedLimit(String),
}
