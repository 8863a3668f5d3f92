//! The off-line stage of a positioning task (thesis §4.3, "Off-Line Steps" 1–5):
//! acquire the goal, auxiliary and initial views, reconstruct the two-view geometry
//! (pixel homography → Euclidean homography → decomposition → disambiguation) and plan
//! the image trajectories.

use nalgebra::{Isometry3, Vector2};

use crate::geometry::Camera;
use crate::planning::{choose_plan, PlanChoice, PlanningError, QuinticTimeLaw};
use crate::scenario::Scenario;
use crate::sensing::{SensingError, Sensor};
use crate::twoview::{self, PlanarOptions, PlanarReconstruction, TwoViewError};

/// Pixel coordinates of the target points in the three views (same order).
#[derive(Debug, Clone, PartialEq)]
pub struct Views {
    pub initial: Vec<Vector2<f64>>,
    pub goal: Vec<Vector2<f64>>,
    pub auxiliary: Vec<Vector2<f64>>,
}

/// What the off-line stage produced.
#[derive(Debug, Clone)]
pub struct OfflineTask {
    pub views: Views,
    /// Undistorted normalized points of the initial view.
    pub initial_normalized: Vec<Vector2<f64>>,
    /// Undistorted normalized points of the goal view: `x_f`.
    pub goal_normalized: Vec<Vector2<f64>>,
    pub reconstruction: PlanarReconstruction,
    /// The chosen plan, `None` when planning is disabled.
    pub plan: Option<PlanChoice>,
    /// Wall time (s) of the reconstruction and of the planning.
    pub reconstruction_s: f64,
    pub planning_s: f64,
}

/// Why the off-line stage failed.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    #[error("{view} view: {error}")]
    Sensing {
        view: &'static str,
        error: SensingError,
    },
    #[error("{view} view: point {feature}: {reason}")]
    Undistort {
        view: &'static str,
        feature: usize,
        reason: String,
    },
    #[error("two-view reconstruction: {0}")]
    Reconstruction(#[from] TwoViewError),
    #[error("planning: {0}")]
    Planning(#[from] PlanningError),
    #[error("moving the robot to a view: {0}")]
    Robot(crate::platform::PlatformFault),
}

/// Undistorted normalized coordinates of pixel points.
pub fn normalize_points(
    camera: &Camera,
    px: &[Vector2<f64>],
    view: &'static str,
) -> Result<Vec<Vector2<f64>>, OfflineError> {
    px.iter()
        .enumerate()
        .map(|(j, p)| {
            camera
                .pixel_to_normalized(*p)
                .map_err(|e| OfflineError::Undistort {
                    view,
                    feature: j,
                    reason: e.to_string(),
                })
        })
        .collect()
}

fn acquire(
    sensor: &mut dyn Sensor,
    pose: &Isometry3<f64>,
    view: &'static str,
) -> Result<Vec<Vector2<f64>>, OfflineError> {
    sensor.new_view();
    sensor
        .measure(pose)
        .map_err(|error| OfflineError::Sensing { view, error })
}

/// Run the off-line steps. `sensor` produces the three views (the goal view first, as
/// on the robot: §4.1.1 "Goal View Acquisition"); `plan` false skips the planning
/// (`--no-plan`). The reconstruction is computed in both cases: it initialises the
/// depth estimates.
pub fn prepare(
    scenario: &Scenario,
    sensor: &mut dyn Sensor,
    plan: bool,
) -> Result<OfflineTask, OfflineError> {
    let aux_pose = scenario
        .target_from_auxiliary
        .expect("validated: planar targets have an auxiliary view");
    let goal = acquire(sensor, &scenario.target_from_goal, "goal")?;
    let auxiliary = acquire(sensor, &aux_pose, "auxiliary")?;
    let initial = acquire(sensor, &scenario.target_from_initial, "initial")?;
    prepare_views(
        scenario,
        Views {
            initial,
            goal,
            auxiliary,
        },
        plan,
    )
}

/// The off-line steps after acquisition: reconstruction and planning from the three
/// views, with the controller's camera model (`camera.controller_intrinsics`).
pub fn prepare_views(
    scenario: &Scenario,
    views: Views,
    plan: bool,
) -> Result<OfflineTask, OfflineError> {
    let Views {
        initial,
        goal,
        auxiliary,
    } = views;
    let camera = &scenario.controller_camera;
    let initial_normalized = normalize_points(camera, &initial, "initial")?;
    let goal_normalized = normalize_points(camera, &goal, "goal")?;
    let aux_normalized = normalize_points(camera, &auxiliary, "auxiliary")?;
    // The reconstruction works on undistorted points: map them back to ideal pixels.
    let k = &camera.intrinsics;
    let ideal = |m: &[Vector2<f64>]| -> Vec<Vector2<f64>> {
        m.iter().map(|p| k.normalized_to_pixel(*p)).collect()
    };
    let options = PlanarOptions {
        accept_ambiguous_pure_rotation_normal: true,
        ..Default::default()
    };
    let started = std::time::Instant::now();
    let reconstruction = twoview::reconstruct_planar_with(
        k,
        &ideal(&initial_normalized),
        &ideal(&goal_normalized),
        &ideal(&aux_normalized),
        &options,
    )?;
    let reconstruction_s = started.elapsed().as_secs_f64();
    let started = std::time::Instant::now();
    let plan = if plan {
        let spec = scenario.planner();
        let sol = &reconstruction.solution;
        Some(choose_plan(
            &sol.rotation_initial_from_goal(),
            &sol.ts_initial_from_goal(),
            &sol.normal_initial,
            &initial_normalized,
            QuinticTimeLaw::new(spec.duration_s)?,
            camera,
            spec.fov_margin_px,
            spec.variant,
        )?)
    } else {
        None
    };
    Ok(OfflineTask {
        views: Views {
            initial,
            goal,
            auxiliary,
        },
        initial_normalized,
        goal_normalized,
        reconstruction,
        plan,
        reconstruction_s,
        planning_s: started.elapsed().as_secs_f64(),
    })
}
