//! A positioning task on a coaxial target with the free-flying camera or the robot
//! (thesis §5.1.3, §6.1.2): off-line, the goal and initial views are measured, `K` is
//! self-calibrated, the quadrangle plane reconstructed and the coaxial helix planned;
//! on-line, each frame the rims and the reference point are measured, the quadrangle is
//! rebuilt with `ω̂` and normalized with `K̂` (5.8), and the IBVS law (5.11) drives the
//! camera along the planned quadrangle trajectories, with the depth estimation of the
//! point case.

use std::time::Instant;

use nalgebra::{Isometry3, Vector2};
use serde::Serialize;

use super::calibration::{calibrate, relative_errors, RANK_TOL};
use super::imaged::{axis_candidates, imaged_target_with_iac, ImagedTarget};
use super::reconstruction::{
    back_projected_plane_normal, reconstruct, CoaxialError, CoaxialReconstruction,
};
use super::refine::{
    reconstruction_from_views, refined_reconstruction, Observations, PrincipalPointPrior, ViewData,
};
use super::rendered::{CoaxialRendering, RenderedCoaxialSensor};
use super::sensor::{CoaxialLost, CoaxialSensing, CoaxialSensor};
use super::target::CoaxialTarget;
use crate::control::{ControlError, Convergence, DepthEstimator, DepthSettings, IbvsLaw};
use crate::geometry::{rotation_angle, Camera, EulerConvention, Intrinsics};
use crate::planning::coaxial_helix::{
    singular_planes, AxisLine, CoaxialPath, HelixAxisChoice, SingularPlanes,
};
use crate::planning::{ImagePlan, QuinticTimeLaw};
use crate::platform::{FreeCamera, Platform};
use crate::record::{FinalError, StepRecord};
use crate::run::{final_error, stream_seed, RunTiming, Status};
use crate::scenario::{ControlSpec, StopSpec};
use crate::twoview::PlanarOptions;

/// Everything a coaxial positioning task needs (built from a scenario, or by a sweep).
#[derive(Debug, Clone)]
pub struct CoaxialTask {
    pub name: String,
    /// The true camera (its intrinsics are only used to project, never by the method).
    pub camera: Camera,
    pub target: CoaxialTarget,
    pub target_from_initial: Isometry3<f64>,
    pub target_from_goal: Isometry3<f64>,
    pub goal_euler: EulerConvention,
    pub points_per_rim: usize,
    /// σ (px) of the noise of the off-line views and of the on-line frames.
    pub offline_noise_px: f64,
    pub online_noise_px: f64,
    pub seed: u64,
    pub planning: bool,
    pub duration_s: f64,
    pub axis: HelixAxisChoice,
    pub fov_margin_px: f64,
    /// `self_calibration.principal_point_prior_px`: the prior of the refinement on the
    /// principal point (none: all five parameters from the views alone, as the thesis).
    pub principal_point_prior: Option<PrincipalPointPrior>,
    pub control: ControlSpec,
    pub depth: DepthSettings,
    pub stop: StopSpec,
    /// `sensing.kind = "rendered"`: the views are rendered and measured from their
    /// pixels (the noise settings then do not apply); else projected.
    pub rendering: Option<CoaxialRendering>,
}

impl CoaxialTask {
    /// The task of a coaxial-target scenario (`None` for other targets).
    pub fn from_scenario(sc: &crate::scenario::Scenario, no_plan: bool) -> Option<Self> {
        let target = sc.coaxial?;
        let sensing = sc.sensing();
        let planner = sc.planner();
        Some(Self {
            name: sc.name.clone(),
            camera: sc.camera.clone(),
            target,
            target_from_initial: sc.target_from_initial,
            target_from_goal: sc.target_from_goal,
            goal_euler: sc.goal_euler,
            points_per_rim: sc.file.target.points_per_rim.unwrap_or(100),
            offline_noise_px: sensing
                .offline_pixel_noise_px
                .unwrap_or(sensing.pixel_noise_px),
            online_noise_px: sensing.pixel_noise_px,
            seed: sc.file.seed,
            planning: planner.enabled && !no_plan,
            duration_s: planner.duration_s,
            axis: planner.helix_axis,
            fov_margin_px: planner.fov_margin_px,
            principal_point_prior: sc.file.self_calibration.as_ref().and_then(|c| {
                c.principal_point_prior_px.map(|sigma| {
                    PrincipalPointPrior::image_centre(sc.camera.width, sc.camera.height, sigma)
                })
            }),
            control: sc.control().clone(),
            depth: *sc.depth(),
            stop: sc.stop().clone(),
            rendering: (sensing.kind == crate::sensing::SensingKind::Rendered).then(|| {
                CoaxialRendering {
                    scene: crate::render::scenario_scene(sc),
                    settings: crate::render::scenario_settings(sc, None).map_err(|e| e.to_string()),
                }
            }),
        })
    }
}

/// The coaxial part of the summary.
#[derive(Debug, Clone, Serialize)]
pub struct CoaxialSummary {
    /// `K̂` as `[fx, fy, skew, cx, cy]` and its relative errors (skew relative to fx).
    pub k_estimate: [f64; 5],
    pub k_true: [f64; 5],
    pub k_relative_error: [f64; 5],
    pub calibration_residual: f64,
    pub calibration_conditioning: f64,
    /// σ (px) of the refinement's prior on the principal point about the image centre
    /// (`self_calibration.principal_point_prior_px`); `null`: none.
    pub principal_point_prior_px: Option<f64>,
    /// Translational / rotational positioning error in % of the camera displacement
    /// (thesis §6.1.2.2, Fig. 6.18).
    pub translation_error_percent: f64,
    pub rotation_error_percent: f64,
    pub displacement_m: f64,
    pub displacement_deg: f64,
    pub helix_axis: String,
    pub helix_radius_initial: Option<f64>,
    pub helix_radius_final: Option<f64>,
    pub helix_angle_deg: Option<f64>,
    /// Predicted smallest margin of the planned quadrangle vertices (px, with `K̂`).
    pub planned_min_margin_px: Option<f64>,
    pub singular_planes: Option<SingularPlanes>,
    /// Scaled-pose reconstruction errors against ground truth.
    pub rotation_error_deg: f64,
    pub normal_error_deg: f64,
    pub scaled_translation_rel_error: f64,
}

/// What a coaxial run produced.
#[derive(Debug, Clone)]
pub struct CoaxialRun {
    pub status: Status,
    pub detail: String,
    pub final_error: FinalError,
    pub coaxial: Option<CoaxialSummary>,
    pub trace: Vec<StepRecord>,
    pub steps: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub final_rms_px: f64,
    pub max_tracking_px: f64,
    pub max_after_plan_px: f64,
    pub reached: Isometry3<f64>,
    /// The depth filter's final relative model error and the time its model check
    /// withheld the depth correction (s).
    pub depth_model_error: f64,
    pub depth_withheld_s: f64,
    /// Rendered sensing: the adapter and backend of the views.
    pub render: Option<crate::render::RenderInfo>,
    /// Where the wall time went (`servocell bench run`).
    pub timing: RunTiming,
}

impl CoaxialRun {
    /// A run that has not started: status `timeout`, the camera still at the initial
    /// pose (its final error the whole displacement).
    pub fn before_start(task: &CoaxialTask) -> Self {
        CoaxialRun {
            status: Status::Timeout,
            detail: String::new(),
            final_error: final_error(
                &task.target_from_goal,
                &task.target_from_initial,
                task.goal_euler,
            ),
            coaxial: None,
            trace: Vec::new(),
            steps: 0,
            sim_time_s: 0.0,
            wall_time_s: 0.0,
            final_rms_px: f64::NAN,
            max_tracking_px: 0.0,
            max_after_plan_px: 0.0,
            reached: task.target_from_initial,
            depth_model_error: f64::NAN,
            depth_withheld_s: 0.0,
            render: None,
            timing: RunTiming::default(),
        }
    }
}

fn k_vec(k: &Intrinsics) -> [f64; 5] {
    [k.fx, k.fy, k.skew, k.cx, k.cy]
}

/// The off-line stage: views, self-calibration, reconstruction, plan.
struct Offline {
    rec: CoaxialReconstruction,
    plan: Option<ImagePlan<CoaxialPath>>,
    /// `δ_i`, `δ_f`: the sensor's initial and goal quadrangles minus the plan's ends;
    /// the reference is `x_d(t) = x_plan(t) + (1 − s) δ_i + s δ_f`.
    offsets: [Vec<Vector2<f64>>; 2],
    initial_normalized: Vec<Vector2<f64>>,
    goal_normalized: Vec<Vector2<f64>>,
    singular: Option<SingularPlanes>,
    margin: Option<f64>,
    /// Wall time of the calibration, reconstruction and refinement, and of the plan.
    reconstruction_s: f64,
    planning_s: f64,
}

/// The rendered sensor when there is one, else a projected sensor (stored in `slot`)
/// with pixel noise `noise_px` from the random stream `stream` of the task's seed (0:
/// the off-line views, 1: the loop's frames).
fn sensor_of<'a>(
    task: &CoaxialTask,
    rendered: Option<&'a mut RenderedCoaxialSensor>,
    slot: &'a mut Option<CoaxialSensor>,
    noise_px: f64,
    stream: u64,
) -> &'a mut dyn CoaxialSensing {
    match rendered {
        Some(r) => r,
        None => slot.insert(CoaxialSensor::new(
            task.camera.clone(),
            task.target,
            task.points_per_rim,
            noise_px,
            stream_seed(task.seed, stream),
        )),
    }
}

fn offline(
    task: &CoaxialTask,
    rendered: Option<&mut RenderedCoaxialSensor>,
) -> Result<Offline, (Status, String)> {
    let mut projected = None;
    let sensor = sensor_of(task, rendered, &mut projected, task.offline_noise_px, 0);
    let lost = |view: &str, e: CoaxialLost| (Status::FeaturesLost, format!("{view} view: {e}"));
    let (goal, goal_pts) = sensor
        .measure_with_points(&task.target_from_goal)
        .map_err(|e| lost("goal", e))?;
    let (initial, initial_pts) = sensor
        .measure_with_points(&task.target_from_initial)
        .map_err(|e| lost("initial", e))?;
    let cand = |m: &super::sensor::CoaxialMeasurement, view: &str| {
        axis_candidates(&m.conics[0], &m.conics[1])
            .map_err(|e| (Status::ReconstructionFailed, format!("{view} view: {e}")))
    };
    let reconstruction = Instant::now();
    let (ci, cf) = (cand(&initial, "initial")?, cand(&goal, "goal")?);
    let noisy = task.offline_noise_px > 0.0;
    let options = PlanarOptions {
        accept_ambiguous_pure_rotation_normal: true,
        pure_rotation_tol: if noisy { 1e-3 } else { 1e-10 },
        pure_translation_tol_rad: if noisy { 1e-3 } else { 1e-6 },
        min_normal_margin_rad: if noisy { 0.0 } else { 1e-6 },
    };
    let data = Observations::new(
        [
            ViewData {
                rims: [&initial_pts[0], &initial_pts[1]],
                reference: initial.reference_px,
            },
            ViewData {
                rims: [&goal_pts[0], &goal_pts[1]],
                reference: goal.reference_px,
            },
        ],
        task.principal_point_prior,
    );
    let views_with = |omega: &nalgebra::Matrix3<f64>| {
        [&initial, &goal]
            .map(|m| imaged_target_with_iac(&m.conics[0], &m.conics[1], omega, m.reference_px).ok())
    };
    let (rec, fallback_model) = match reconstruct(
        (&ci, initial.reference_px),
        (&cf, goal.reference_px),
        RANK_TOL,
        &options,
    ) {
        Ok(rec) => (rec, None),
        // The calibration stands but the linear quadrangles have no physical
        // decomposition: the maximum-likelihood model from the two views instead.
        Err(e @ CoaxialError::TwoView(_)) => calibrate(&ci, &cf, RANK_TOL)
            .ok()
            .and_then(|cal| {
                let per_view = views_with(&cal.omega);
                reconstruction_from_views(
                    &cal,
                    [per_view[0].as_ref(), per_view[1].as_ref()],
                    &data,
                    &options,
                )
            })
            .map(|(rec, r)| (rec, Some(r.model)))
            .ok_or_else(|| (Status::ReconstructionFailed, e.to_string()))?,
        Err(e) => return Err((Status::ReconstructionFailed, e.to_string())),
    };
    // Per-view starts for the refinement: l_∞ from the rounder ellipse and ω̂ of the
    // linear calibration.
    let per_view = views_with(&rec.calibration.omega);
    let (rec, refined) = refined_reconstruction(
        &rec,
        [per_view[0].as_ref(), per_view[1].as_ref()],
        &data,
        &options,
    );
    let k = rec.calibration.intrinsics;
    let norm = |q: &ImagedTarget| -> Vec<Vector2<f64>> {
        q.quadrangle
            .iter()
            .map(|x| {
                let m = k.inverse() * x;
                Vector2::new(m.x / m.z, m.y / m.z)
            })
            .collect()
    };
    let initial_normalized = norm(&rec.initial);
    // The goal image as the on-line sensor builds it (the same construction with the
    // same ω̂, `imaged_target_with_iac`), and likewise the initial one: the references
    // of the loop must be in the sensor's own terms, so that the loop, closed in the
    // image, converges where the sensor sees the goal image whatever the errors of
    // K̂ (thesis §6.1.2.1). The plan (from the refined model) is shifted onto them.
    let seen = |m: &super::sensor::CoaxialMeasurement| {
        imaged_target_with_iac(
            &m.conics[0],
            &m.conics[1],
            &rec.calibration.omega,
            m.reference_px,
        )
        .map(|q| norm(&q))
    };
    // The goal image itself is the model's when there is one: its conics and `p_r` are
    // the goal view de-noised by every rim point of both views and by the solid's shape.
    // The quadrangle built from the measured goal view alone inherits that view's noise
    // through (5.1)–(5.2), amplified near a singular plane (a thin `C₁`: `q_r` 1–2 px
    // off at σ = 0.2 px, docs/sweeps.md), and the loop converges wherever the sensor
    // sees its reference.
    let model = refined.map(|r| r.model).or(fallback_model);
    let goal_model = model.and_then(|m| m.view_image(1)).and_then(|(c, p)| {
        imaged_target_with_iac(&c[0], &c[1], &rec.calibration.omega, p)
            .ok()
            .map(|q| norm(&q))
    });
    let goal_normalized = goal_model
        .map(Ok)
        .unwrap_or_else(|| seen(&goal))
        .unwrap_or_else(|_| norm(&rec.goal));
    let initial_seen = seen(&initial).unwrap_or_else(|_| initial_normalized.clone());
    let reconstruction_s = reconstruction.elapsed().as_secs_f64();
    let planning = Instant::now();
    let (mut plan, mut singular, mut margin) = (None, None, None);
    let mut offsets = [vec![Vector2::zeros(); 4], vec![Vector2::zeros(); 4]];
    if task.planning {
        let sol = rec.planar.solution;
        let r_f_i = sol.rotation_initial_from_goal();
        let ts = sol.ts_initial_from_goal();
        let axis = match task.axis {
            HelixAxisChoice::Target => {
                let km = k.matrix();
                let n_i = back_projected_plane_normal(&km, &rec.initial.axis.symmetry_axis);
                let n_f = r_f_i * back_projected_plane_normal(&km, &rec.goal.axis.symmetry_axis);
                AxisLine::from_axial_planes(&n_i, &n_f, &ts).or_else(|_| {
                    let [o1, o2] = rec.centres_scaled;
                    AxisLine::new(o1, o1 - o2)
                })
            }
            HelixAxisChoice::Instantaneous => AxisLine::screw_axis(&r_f_i, &ts),
        }
        .map_err(|e| (Status::PlanningFailed, e.to_string()))?;
        let path = CoaxialPath::new(&r_f_i, &ts, &sol.normal_initial, axis, task.axis)
            .map_err(|e| (Status::PlanningFailed, e.to_string()))?;
        let law = QuinticTimeLaw::new(task.duration_s)
            .map_err(|e| (Status::PlanningFailed, e.to_string()))?;
        let p = ImagePlan::new(path, law, &initial_normalized);
        singular = Some(singular_planes(&path, &rec.centres_scaled, 400));
        let mut camera_hat = task.camera.clone();
        camera_hat.intrinsics = k;
        camera_hat.distortion = None;
        let mut worst = f64::INFINITY;
        for j in 0..=400 {
            let t = task.duration_s * j as f64 / 400.0;
            for (m, z) in p.features(t).iter().zip(p.depth_ratios(t)) {
                let b = if z > 0.0 {
                    camera_hat.border_margin(camera_hat.normalized_to_pixel(*m))
                } else {
                    f64::NEG_INFINITY
                };
                worst = worst.min(b);
            }
        }
        margin = Some(worst);
        let end = p.features(task.duration_s);
        offsets = [
            initial_seen
                .iter()
                .zip(&initial_normalized)
                .map(|(a, b)| a - b)
                .collect(),
            goal_normalized
                .iter()
                .zip(&end)
                .map(|(a, b)| a - b)
                .collect(),
        ];
        plan = Some(p);
    }
    Ok(Offline {
        reconstruction_s,
        planning_s: planning.elapsed().as_secs_f64(),
        rec,
        plan,
        offsets,
        initial_normalized,
        goal_normalized,
        singular,
        margin,
    })
}

/// What the loop tells about each step it recorded: the record and the platform
/// after the step's measurement (recorders read the joint states and frames from it).
pub type StepCallback<'a> = dyn FnMut(&StepRecord, &dyn Platform, &CoaxialFrame<'_>) + 'a;

/// What the step's measurement saw: the camera image (rendered sensing) and the two
/// fitted ellipses `C₁`, `C₂` (pixels).
#[derive(Debug, Clone, Copy)]
pub struct CoaxialFrame<'a> {
    pub image: Option<&'a image::GrayImage>,
    pub ellipses: [Option<crate::observe::ImageEllipse>; 2],
}

/// The ellipse of a measured conic, for the recorders.
fn image_ellipse(c: &nalgebra::Matrix3<f64>) -> Option<crate::observe::ImageEllipse> {
    crate::vision::Conic::from_matrix(*c)
        .ellipse()
        .map(|e| crate::observe::ImageEllipse {
            center: [e.centre.x, e.centre.y],
            semi_axes: [e.semi_major, e.semi_minor],
            angle_rad: e.angle,
        })
}

/// Run the task end to end with the free-flying camera. Never panics on a valid task.
pub fn run_coaxial(task: &CoaxialTask, keep_trace: bool) -> CoaxialRun {
    let mut platform = FreeCamera::new(task.target_from_initial);
    run_coaxial_on(task, &mut platform, keep_trace, &mut |_, _, _| {})
}

/// Run the task end to end on `platform`, which must hold the camera at
/// `task.target_from_initial` (a robot that took the off-line views there: the task's
/// initial and goal poses are then the camera poses the robot reached). Never panics on
/// a valid task.
pub fn run_coaxial_on(
    task: &CoaxialTask,
    platform: &mut dyn Platform,
    keep_trace: bool,
    on_step: &mut StepCallback<'_>,
) -> CoaxialRun {
    let wall = Instant::now();
    let mut out = CoaxialRun::before_start(task);
    let setup = Instant::now();
    let mut rendered = match &task.rendering {
        None => None,
        Some(r) => match RenderedCoaxialSensor::new(&task.camera, &task.target, r) {
            Ok(s) => Some(s),
            Err(e) => {
                out.status = Status::SensingFailed;
                out.detail = format!("rendered sensing: {e}");
                out.wall_time_s = wall.elapsed().as_secs_f64();
                out.timing.wall_s = out.wall_time_s;
                return out;
            }
        },
    };
    out.render = rendered.as_ref().map(|r| r.info().clone());
    out.timing.setup_s = setup.elapsed().as_secs_f64();
    let started = Instant::now();
    let off = offline(task, rendered.as_mut());
    out.timing.offline_s = started.elapsed().as_secs_f64();
    let off = match off {
        Ok(o) => o,
        Err((status, detail)) => {
            out.status = status;
            out.detail = detail;
            out.wall_time_s = wall.elapsed().as_secs_f64();
            out.timing.wall_s = out.wall_time_s;
            return out;
        }
    };
    servo(
        task,
        &off,
        rendered.as_mut(),
        platform,
        &mut out,
        keep_trace,
        on_step,
    );
    platform.stop();
    let reached = platform.target_from_camera();
    out.reached = reached;
    out.final_error = final_error(&task.target_from_goal, &reached, task.goal_euler);
    out.coaxial = Some(summary(task, &off, &reached));
    out.wall_time_s = wall.elapsed().as_secs_f64();
    out.timing.wall_s = out.wall_time_s;
    out.timing.steps = out.steps;
    out.timing.reconstruction_s = off.reconstruction_s;
    out.timing.planning_s = off.planning_s;
    out
}

fn summary(task: &CoaxialTask, off: &Offline, reached: &Isometry3<f64>) -> CoaxialSummary {
    let (g, i) = (&task.target_from_goal, &task.target_from_initial);
    let displacement_m = (g.translation.vector - i.translation.vector).norm();
    let displacement = rotation_angle(
        &(g.rotation.inverse() * i.rotation)
            .to_rotation_matrix()
            .into_inner(),
    );
    let e_t = (g.translation.vector - reached.translation.vector).norm();
    let e_r = rotation_angle(
        &(g.rotation.inverse() * reached.rotation)
            .to_rotation_matrix()
            .into_inner(),
    );
    let k = off.rec.calibration.intrinsics;
    let goal_from_initial = g.inverse() * i;
    let r_true = goal_from_initial.rotation.to_rotation_matrix().into_inner();
    let (n_true, d_i) = task.target.reference_plane_in_camera(i);
    let ts_true = goal_from_initial.translation.vector / d_i;
    let sol = off.rec.planar.solution;
    let helix = off.plan.as_ref().map(|p| p.path.helix);
    CoaxialSummary {
        k_estimate: k_vec(&k),
        k_true: k_vec(&task.camera.intrinsics),
        k_relative_error: relative_errors(&k, &task.camera.intrinsics),
        calibration_residual: off.rec.calibration.residual,
        calibration_conditioning: off.rec.calibration.conditioning,
        principal_point_prior_px: task.principal_point_prior.map(|p| p.sigma_px),
        translation_error_percent: 100.0 * e_t / displacement_m,
        rotation_error_percent: 100.0 * e_r / displacement,
        displacement_m,
        displacement_deg: displacement.to_degrees(),
        helix_axis: if off.plan.is_some() {
            task.axis.name().to_owned()
        } else {
            "none".to_owned()
        },
        helix_radius_initial: helix.map(|h| h.radius_initial),
        helix_radius_final: helix.map(|h| h.radius_final),
        helix_angle_deg: helix.map(|h| h.angle.to_degrees()),
        planned_min_margin_px: off.margin,
        singular_planes: off.singular,
        rotation_error_deg: rotation_angle(&(r_true.transpose() * sol.rotation_goal_from_initial))
            .to_degrees(),
        normal_error_deg: sol.normal_initial.angle(&n_true).to_degrees(),
        scaled_translation_rel_error: (sol.ts_goal_from_initial - ts_true).norm()
            / ts_true.norm().max(1e-12),
    }
}

fn servo(
    task: &CoaxialTask,
    off: &Offline,
    rendered: Option<&mut RenderedCoaxialSensor>,
    platform: &mut dyn Platform,
    out: &mut CoaxialRun,
    keep_trace: bool,
    on_step: &mut StepCallback<'_>,
) {
    let control = &task.control;
    let stop = &task.stop;
    let dt = 1.0 / control.rate_hz;
    let law = IbvsLaw {
        gain: control.gain,
        max_condition: control.max_condition,
    };
    let cal = off.rec.calibration;
    let k = cal.intrinsics;
    let focal = 0.5 * (k.fx + k.fy);
    let mut depth = DepthEstimator::new(
        &off.initial_normalized,
        &off.rec.planar.scaled_depths_initial,
        task.depth,
        task.online_noise_px,
        focal,
    );
    let mut projected = None;
    let sensor = sensor_of(task, rendered, &mut projected, task.online_noise_px, 1);
    // A sensor that times itself (rendered) has the off-line views in its count.
    let busy_offline = sensor.busy().unwrap_or_default();
    let self_timed = sensor.busy().is_some();
    let t_plan = off.plan.as_ref().map(|p| p.duration()).unwrap_or(0.0);
    let mut convergence = Convergence::new(stop, dt);
    let zero = vec![Vector2::zeros(); 4];
    let quad3 = task.target.quadrangle();
    let mut previous: Option<Isometry3<f64>> = None;
    let mut step: u64 = 0;
    let end = |out: &mut CoaxialRun, status: Status, detail: String| {
        out.status = status;
        out.detail = detail;
    };
    loop {
        let t = step as f64 * dt;
        out.sim_time_s = t;
        out.steps = step;
        let pose = platform.target_from_camera();
        let measuring = Instant::now();
        let meas = sensor.measure(&pose);
        if !self_timed {
            out.timing.sensing.measure_s += measuring.elapsed().as_secs_f64();
            out.timing.sensing.frames += 1;
        } else if let Some(b) = sensor.busy() {
            out.timing.sensing = crate::sensing::SensorBusy {
                render_s: b.render_s - busy_offline.render_s,
                measure_s: b.measure_s - busy_offline.measure_s,
                frames: b.frames - busy_offline.frames,
                region_frames: 0,
            };
        }
        let meas = match meas {
            Ok(m) => m,
            Err(e) => {
                return end(
                    out,
                    Status::FeaturesLost,
                    format!("frame {step} (t = {t:.3} s): {e}"),
                )
            }
        };
        // l_∞ from the rounder ellipse and ω̂ (`imaged_target_with_iac`).
        let quad = imaged_target_with_iac(
            &meas.conics[0],
            &meas.conics[1],
            &cal.omega,
            meas.reference_px,
        )
        .map_err(|e| e.to_string());
        let quad = match quad {
            Ok(q) => q.quadrangle,
            Err(e) => {
                return end(
                    out,
                    Status::Singular,
                    format!("frame {step} (t = {t:.3} s): {e}"),
                )
            }
        };
        // (5.8): normalized with K̂.
        let x: Vec<Vector2<f64>> = quad
            .iter()
            .map(|p| {
                let m = k.inverse() * p;
                Vector2::new(m.x / m.z, m.y / m.z)
            })
            .collect();
        let controlling = Instant::now();
        if let Some(motion) = &previous {
            depth.update(&x, motion, dt);
        }
        out.depth_model_error = depth.relative_model_error();
        out.depth_withheld_s = depth.withheld_updates() as f64 * dt;
        let (x_d, x_d_dot, s) = match &off.plan {
            Some(p) => {
                let (s, s_dot) = (p.time_law.s(t), p.time_law.s_dot(t));
                let [di, df] = &off.offsets;
                let mut x = p.features(t);
                let mut v = p.feature_velocities(t);
                for j in 0..x.len() {
                    x[j] += di[j] * (1.0 - s) + df[j] * s;
                    v[j] += (df[j] - di[j]) * s_dot;
                }
                (x, v, s)
            }
            None => (off.goal_normalized.clone(), zero.clone(), 1.0),
        };
        let depths = depth.depths();
        let px: Vec<Vector2<f64>> = quad
            .iter()
            .map(|p| Vector2::new(p.x / p.z, p.y / p.z))
            .collect();
        let planned_px: Vec<Vector2<f64>> = x_d.iter().map(|m| k.normalized_to_pixel(*m)).collect();
        let errors: Vec<Vector2<f64>> = px.iter().zip(&planned_px).map(|(a, b)| a - b).collect();
        let dist: Vec<f64> = errors.iter().map(|e| e.norm()).collect();
        let worst = dist.iter().copied().fold(0.0, f64::max);
        let rms = (dist.iter().map(|d| d * d).sum::<f64>() / 4.0).sqrt();
        out.max_tracking_px = out.max_tracking_px.max(worst);
        if t >= t_plan {
            out.max_after_plan_px = out.max_after_plan_px.max(worst);
        }
        out.final_rms_px = rms;
        let result = law.compute(&x, &x_d, &x_d_dot, &depths);
        out.timing.control_s += controlling.elapsed().as_secs_f64();
        if keep_trace {
            let cft = pose.inverse();
            out.trace.push(StepRecord {
                time_s: t,
                s,
                measured_px: px.iter().map(|p| [p.x, p.y]).collect(),
                planned_px: planned_px.iter().map(|p| [p.x, p.y]).collect(),
                twist: result
                    .as_ref()
                    .map(|o| o.twist)
                    .unwrap_or_else(|_| nalgebra::Vector6::zeros()),
                depth_estimates: depths.clone(),
                depth_true: quad3.iter().map(|p| (cft * p).z).collect(),
                target_from_camera: pose,
                joints: platform.joint_sample(),
            });
            if let Some(step) = out.trace.last() {
                let frame = CoaxialFrame {
                    image: sensor.image(),
                    ellipses: meas.conics.each_ref().map(image_ellipse),
                };
                on_step(step, &*platform, &frame);
            }
        }
        let result = match result {
            Ok(o) => o,
            Err(ControlError::Singular { condition, limit }) => {
                return end(out, Status::Singular, format!("interaction matrix condition number {condition:.3e} > {limit:.1e} at t = {t:.3} s"))
            }
            Err(ControlError::InvalidInput(why)) => {
                return end(out, Status::Diverged, format!("control input became invalid at t = {t:.3} s: {why}"))
            }
        };
        if let Some(why) = convergence.observe(t >= t_plan, &errors) {
            return end(out, Status::Converged, why);
        }
        if t >= stop.max_time_s {
            return end(
                out,
                Status::Timeout,
                format!(
                    "stop.max_time_s = {} s reached with image RMS error {rms:.3e} px",
                    stop.max_time_s
                ),
            );
        }
        let v = result.twist.fixed_rows::<3>(0).norm();
        let w = result.twist.fixed_rows::<3>(3).norm();
        if !(v <= control.max_linear_speed && w <= control.max_angular_speed) {
            return end(out, Status::Diverged, format!("commanded twist |v| = {v:.3} m/s, |ω| = {w:.3} rad/s exceeds the limits at t = {t:.3} s"));
        }
        let moving = Instant::now();
        let moved = platform.apply_twist(&result.twist, dt);
        out.timing.platform_s += moving.elapsed().as_secs_f64();
        match moved {
            Ok(motion) => previous = Some(motion),
            Err(fault) => {
                return end(out, Status::from(&fault), format!("t = {t:.3} s: {fault}"));
            }
        }
        step += 1;
    }
}

/// The true depth of the quadrangle vertices (for tests and traces).
pub fn true_depths(target: &CoaxialTarget, target_from_camera: &Isometry3<f64>) -> Vec<f64> {
    let cft = target_from_camera.inverse();
    target.quadrangle().iter().map(|p| (cft * p).z).collect()
}
