//! One control step of a run, as the loop records it (the rows of `trace.csv`, the
//! messages of the MCAP recording, the figures).

use nalgebra::Isometry3;

use crate::geometry::Twist;

/// One control step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    pub time_s: f64,
    /// Planner progress `s(t)` (1 without planning).
    pub s: f64,
    /// Measured pixels of every point.
    pub measured_px: Vec<[f64; 2]>,
    /// Planned pixels of every point.
    pub planned_px: Vec<[f64; 2]>,
    /// The commanded camera twist, as sent to the platform: within the speed limits
    /// (`control.on_limit = "saturate"`), or as the law computed it (`"stop"`, where a
    /// twist beyond the limits ends the run).
    pub twist: Twist,
    pub depth_estimates: Vec<f64>,
    pub depth_true: Vec<f64>,
    /// True camera pose.
    pub target_from_camera: Isometry3<f64>,
    /// The robot's joint loop at this step (`platform = robot`).
    pub joints: Option<crate::platform::JointSample>,
}
