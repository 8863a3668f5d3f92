//! Where the wall time of a run went, by stage (`servocell bench run`).

use serde::Serialize;

/// Wall time (s) of a run by stage, for `servocell bench run`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RunTiming {
    /// The whole run.
    pub wall_s: f64,
    /// Setting up the sensor (rendered: the device, pipelines and scene upload).
    pub setup_s: f64,
    /// The off-line stage: acquisition of the three views, reconstruction, planning
    /// (and, on the robot, moving the arm to the views).
    pub offline_s: f64,
    /// Of the off-line stage: the two-view reconstruction and the planning.
    pub reconstruction_s: f64,
    pub planning_s: f64,
    /// The on-line loop's measurements (render and vision, or projection).
    pub sensing: crate::sensing::SensorBusy,
    /// Depth estimation and the control law.
    pub control_s: f64,
    /// The platform: the free camera's motion, or the robot's DLS, PD and physics.
    pub platform_s: f64,
    /// Control steps run.
    pub steps: u64,
}
