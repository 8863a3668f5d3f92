//! What a platform with joints reports: the joint loop's samples and statistics, the
//! named joint states and the frame chain world → … → camera, with the names of the
//! frames every recording uses.

use nalgebra::Isometry3;
use serde::Serialize;

/// Name of the world frame (robot base frame W, ARCHITECTURE.md "Frames and naming").
pub const WORLD_FRAME: &str = "world";
/// Name of the target frame T.
pub const TARGET_FRAME: &str = "target";
/// Name of the camera's optical frame (OpenCV convention: x right, y down, z forward).
pub const CAMERA_FRAME: &str = "camera_optical";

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

/// One sample of the joint loop, recorded at each visual step (plain data for the trace,
/// MCAP and plots); one entry per chain joint in each vector.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSample {
    pub time_s: f64,
    /// Measured joint positions (rad).
    pub q: Vec<f64>,
    /// Joint references (rad).
    pub q_ref: Vec<f64>,
    /// Measured joint velocities (rad/s).
    pub qd: Vec<f64>,
    /// Joint velocity references (rad/s).
    pub qd_ref: Vec<f64>,
    /// Held torques (N m).
    pub torque: Vec<f64>,
    /// `q_ref − q` (rad).
    pub tracking_error: Vec<f64>,
    /// Smallest singular value of J at this step.
    pub sigma_min: f64,
}

/// Joint tracking statistics over a run (one entry per chain joint in each vector).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrackingSummary {
    /// Largest `|q_ref − q|` per joint (deg), sampled at every PD update.
    pub max_error_deg: Vec<f64>,
    /// RMS of `q_ref − q` per joint (deg).
    pub rms_error_deg: Vec<f64>,
    /// Largest `|τ|` per joint (N m).
    pub max_torque_nm: Vec<f64>,
    /// Smallest σ_min(J) seen.
    pub min_singular_value: f64,
    pub pd_samples: u64,
    pub physics_steps: u64,
    /// Control steps whose joint speeds were scaled into the velocity limits, and the
    /// smallest factor (1: never).
    pub speed_limited_steps: u64,
    pub smallest_joint_speed_scale: f64,
}
