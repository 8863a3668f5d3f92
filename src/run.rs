//! The clocked on-line loop (thesis §4.3, "On-Line Steps"; DESIGN.md data flow): at each
//! visual period, measure → update depth estimates → planned `x_d(t)`, `ẋ_d(t)` → the
//! IBVS law (4.32) → the platform holds the twist for one period.

use std::time::Instant;

use nalgebra::{Isometry3, Vector2};
use serde::Serialize;

use crate::coaxial::servo::{run_coaxial_on, CoaxialFrame, CoaxialRun, CoaxialTask};
use crate::control::{ControlError, Convergence, DepthEstimator, IbvsLaw};
use crate::geometry::{rotation_angle, EulerConvention};
use crate::observe::{report_step, CameraImage, RunContext, RunObserver};
use crate::offline::Views;
use crate::offline::{normalize_points, prepare, prepare_views, OfflineError, OfflineTask};
use crate::platform::{FreeCamera, Platform, PlatformFault};
use crate::record::{
    DepthSummary, FinalError, ImageErrorSummary, LostFeature, PlanSummary, ReconstructionSummary,
    StepRecord, Summary,
};
use crate::robot::RobotPlatform;
use crate::scenario::Scenario;
use crate::sensing::{
    FeatureLost, ProjectedSensor, RenderedSensor, SensingError, SensingKind, Sensor,
};
use crate::twoview::MotionKind;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// After the planned duration the RMS image error stayed below `stop.image_rms_px`
    /// for `stop.settle_s`.
    Converged,
    /// `stop.max_time_s` was reached first.
    Timeout,
    /// A feature left the image or went behind the camera (`lost_feature` says which).
    FeaturesLost,
    /// The commanded twist exceeded `control.max_linear_speed` or `max_angular_speed`,
    /// or became non-finite.
    Diverged,
    /// The interaction matrix lost rank (condition number above `control.max_condition`).
    Singular,
    /// The two-view reconstruction failed (degenerate views, ambiguous decomposition).
    ReconstructionFailed,
    /// The planner refused its inputs.
    PlanningFailed,
    /// Robot: a joint reference reached a joint limit (within `robot.limit_tolerance_deg`).
    JointLimit,
    /// Robot: the arm's Jacobian lost rank (σ_min < `robot.min_singular_value`).
    KinematicSingularity,
    /// Robot: a joint torque held its effort limit for longer than
    /// `robot.torque_saturation_s`.
    TorqueLimit,
    /// Robot: the rapier model could not be built from the URDF.
    RobotSetupFailed,
    /// The sensor could not produce a measurement: the camera image could not be
    /// rendered, or its dots could not be labelled with the target's points.
    SensingFailed,
}

impl From<&PlatformFault> for Status {
    /// The status a run ends with when its platform cannot follow.
    fn from(f: &PlatformFault) -> Self {
        match f {
            PlatformFault::JointLimit(_) => Status::JointLimit,
            PlatformFault::Singularity(_) => Status::KinematicSingularity,
            PlatformFault::TorqueLimit(_) => Status::TorqueLimit,
        }
    }
}

impl Status {
    /// Every status name, as written in `summary.json`.
    pub const NAMES: [&'static str; 12] = [
        "converged",
        "timeout",
        "features_lost",
        "diverged",
        "singular",
        "reconstruction_failed",
        "planning_failed",
        "joint_limit",
        "kinematic_singularity",
        "torque_limit",
        "robot_setup_failed",
        "sensing_failed",
    ];

    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::Timeout => "timeout",
            Status::FeaturesLost => "features_lost",
            Status::Diverged => "diverged",
            Status::Singular => "singular",
            Status::ReconstructionFailed => "reconstruction_failed",
            Status::PlanningFailed => "planning_failed",
            Status::JointLimit => "joint_limit",
            Status::KinematicSingularity => "kinematic_singularity",
            Status::TorqueLimit => "torque_limit",
            Status::RobotSetupFailed => "robot_setup_failed",
            Status::SensingFailed => "sensing_failed",
        }
    }
}

/// Switches given on the command line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunOptions {
    /// Run without planning: `x_d = x_f`, `ẋ_d = 0`.
    pub no_plan: bool,
    /// Graphics backend of `sensing = rendered` (overrides the scenario's).
    pub backend: Option<crate::render::BackendChoice>,
}

/// Everything a run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub summary: Summary,
    pub trace: Vec<StepRecord>,
    /// The off-line stage, when it succeeded.
    pub offline: Option<OfflineTask>,
    /// Where the wall time went (not in the summary: it depends on the machine).
    pub timing: RunTiming,
}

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

/// Seeds of the independent random streams of a run, derived from the scenario seed.
pub fn stream_seed(seed: u64, stream: u64) -> u64 {
    // SplitMix64 step: decorrelates the streams of neighbouring seeds.
    let mut z = seed.wrapping_add(stream.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The sensor of the off-line views (goal, auxiliary, initial), with the off-line noise
/// and its own random stream; `servocell plan` and `servocell run` see the same views.
pub fn acquisition_sensor(scenario: &Scenario) -> ProjectedSensor {
    let sensing = scenario.sensing();
    let sigma = sensing
        .offline_pixel_noise_px
        .unwrap_or(sensing.pixel_noise_px);
    ProjectedSensor::new(
        scenario.camera.clone(),
        scenario.points.clone(),
        sigma,
        stream_seed(scenario.file.seed, 0),
    )
}

/// Run a scenario end to end. Never panics on a valid [`Scenario`]: every failure ends
/// with a [`Status`] in the summary.
pub fn run(scenario: &Scenario, options: &RunOptions) -> RunOutput {
    run_observed(scenario, options, &mut ())
}

/// [`run`], telling `observer` about the run as it goes (recorders, progress): its
/// context after the off-line stage, every step, and the summary. The observer is told
/// `on_end` on every exit path.
pub fn run_observed(
    scenario: &Scenario,
    options: &RunOptions,
    observer: &mut dyn RunObserver,
) -> RunOutput {
    if let Some(mut task) = CoaxialTask::from_scenario(scenario, options.no_plan) {
        if let (Some(backend), Some(r)) = (options.backend, task.rendering.as_mut()) {
            r.settings = crate::render::scenario_settings(scenario, Some(backend))
                .map_err(|e| e.to_string());
        }
        return run_coaxial_scenario(scenario, &task, observer);
    }
    let wall = Instant::now();
    let sensing = scenario.sensing();
    let seed = scenario.file.seed;
    let planning = scenario.planner().enabled && !options.no_plan;
    let mut run = Runner::new(scenario, planning);
    // Rendered sensing: one camera for the off-line views and the loop. Projected: the
    // off-line views and the loop draw their noise from streams of their own.
    let mut rendered = None;
    let setup = Instant::now();
    if sensing.kind == SensingKind::Rendered {
        match RenderedSensor::from_scenario(scenario, options.backend) {
            Ok(r) => {
                run.render = Some(r.render_info().clone());
                rendered = Some(r);
            }
            Err(e) => {
                return run.stop_before_the_loop(
                    Status::SensingFailed,
                    format!("rendered sensing: {e}"),
                    observer,
                    wall,
                );
            }
        }
    }
    run.timing.setup_s = setup.elapsed().as_secs_f64();
    let offline_start = Instant::now();
    let mut projected_acquisition = acquisition_sensor(scenario);
    let mut projected_loop = ProjectedSensor::new(
        scenario.camera.clone(),
        scenario.points.clone(),
        sensing.pixel_noise_px,
        stream_seed(seed, 1),
    )
    .with_occluder(scenario.file.occluder);
    let acquisition: &mut dyn Sensor = match &mut rendered {
        Some(r) => r,
        None => &mut projected_acquisition,
    };
    let prepared = match &scenario.robot {
        None => prepare(scenario, acquisition, planning),
        Some(r) => {
            // Thesis §4.1.1: move the robot to the goal pose and take the goal view, then
            // the auxiliary view, then go to the initial pose and start.
            let mut robot = match RobotPlatform::new(r.config.clone(), &r.q_goal) {
                Ok(p) => p,
                Err(e) => {
                    return run.stop_before_the_loop(
                        Status::RobotSetupFailed,
                        e.to_string(),
                        observer,
                        wall,
                    );
                }
            };
            let views = acquire_with_robot(scenario, &mut robot, acquisition);
            run.platform = Box::new(robot);
            views.and_then(|v| prepare_views(scenario, v, planning))
        }
    };
    run.timing.offline_s = offline_start.elapsed().as_secs_f64();
    let offline = match prepared {
        Ok(o) => o,
        Err(e) => {
            let status = match &e {
                OfflineError::Sensing {
                    error: SensingError::Render(_) | SensingError::Unidentified(_),
                    ..
                } => Status::SensingFailed,
                OfflineError::Sensing { .. } | OfflineError::Undistort { .. } => {
                    Status::FeaturesLost
                }
                OfflineError::Reconstruction(_) => Status::ReconstructionFailed,
                OfflineError::Planning(_) => Status::PlanningFailed,
                OfflineError::Robot(f) => Status::from(f),
            };
            return run.stop_before_the_loop(status, e.to_string(), observer, wall);
        }
    };
    run.timing.reconstruction_s = offline.reconstruction_s;
    run.timing.planning_s = offline.planning_s;
    let sensor: &mut dyn Sensor = match &mut rendered {
        Some(r) => r,
        None => &mut projected_loop,
    };
    sensor.new_view();
    sensor.set_whole_frames(observer.wants_extras());
    observer.on_start(&run.context(Some(&offline)));
    let before = sensor.busy();
    run.servo(&offline, sensor, observer);
    let after = sensor.busy();
    run.timing.sensing = crate::sensing::SensorBusy {
        render_s: after.render_s - before.render_s,
        measure_s: after.measure_s - before.measure_s,
        frames: after.frames - before.frames,
        region_frames: after.region_frames - before.region_frames,
    };
    run.timing.steps = run.steps;
    let summary = run.summary(Some(&offline), wall.elapsed().as_secs_f64());
    observer.on_end(&summary);
    run.timing.wall_s = wall.elapsed().as_secs_f64();
    RunOutput {
        summary,
        trace: run.trace,
        offline: Some(offline),
        timing: run.timing,
    }
}

/// The robot of a coaxial task, having taken the off-line views as in §4.1.1: the arm
/// moves to the goal pose (the goal view), then to the initial pose, where the loop
/// starts; the task's camera poses become the ones rapier reports.
fn coaxial_robot(
    r: &crate::scenario::RobotScenario,
    task: &mut CoaxialTask,
) -> Result<RobotPlatform, (Status, String)> {
    let mut robot = RobotPlatform::new(r.config.clone(), &r.q_goal)
        .map_err(|e| (Status::RobotSetupFailed, e.to_string()))?;
    let fault = |f: PlatformFault| {
        (
            Status::from(&f),
            format!("moving to the off-line views: {f}"),
        )
    };
    robot.move_to(&r.q_goal).map_err(fault)?;
    task.target_from_goal = robot.target_from_camera();
    robot.move_to(&r.q_initial).map_err(fault)?;
    task.target_from_initial = robot.target_from_camera();
    Ok(robot)
}

/// A coaxial-target scenario (thesis chapter 5) through [`run_coaxial_on`], on the free
/// camera or (`platform = "robot"`) on the arm, reported in the same summary (with its
/// `coaxial` section); the observers see every step as it is taken.
fn run_coaxial_scenario(
    sc: &Scenario,
    task: &CoaxialTask,
    observer: &mut dyn RunObserver,
) -> RunOutput {
    let wall = Instant::now();
    let mut task = task.clone();
    let robot = sc.robot.as_ref().map(|r| coaxial_robot(r, &mut task));
    observer.on_start(&RunContext {
        scenario: sc,
        offline: None,
        dt: 1.0 / sc.control().rate_hz,
        world_from_target: match &robot {
            Some(Ok(p)) => p.world_from_target(),
            _ => Isometry3::identity(),
        },
        scene: match &robot {
            Some(Ok(p)) => p.scene(),
            _ => Vec::new(),
        },
    });
    let mut on_step = |step: &StepRecord, p: &dyn Platform, frame: &CoaxialFrame<'_>| {
        report_step(
            observer,
            step,
            p,
            frame.image.map(CameraImage::Gray),
            || frame.ellipses.iter().flatten().copied().collect(),
        );
    };
    let (r, robot) = match robot {
        None => {
            let mut camera = FreeCamera::new(task.target_from_initial);
            (run_coaxial_on(&task, &mut camera, true, &mut on_step), None)
        }
        Some(Ok(mut p)) => {
            let mut run = run_coaxial_on(&task, &mut p, true, &mut on_step);
            let goal = &sc
                .robot
                .as_ref()
                .expect("robot scenario")
                .world_from_goal_tip;
            // Thesis (6.6)–(6.7): the end effector in W, RPY.
            run.final_error = final_error(goal, &p.world_from_tip(), EulerConvention::Rpy);
            (run, Some(p))
        }
        Some(Err((status, detail))) => {
            let mut run = CoaxialRun::before_start(&task);
            run.status = status;
            run.detail = detail;
            run.wall_time_s = wall.elapsed().as_secs_f64();
            (run, None)
        }
    };
    let c = r.coaxial.as_ref();
    let summary = Summary {
        scenario: sc.name.clone(),
        status: r.status,
        status_detail: r.detail.clone(),
        platform: sc.file.platform.name().to_owned(),
        sensing: sc.sensing().kind.name().to_owned(),
        seed: sc.file.seed,
        final_error: r.final_error.clone(),
        image_error_px: ImageErrorSummary {
            final_rms: r.final_rms_px,
            max_tracking: r.max_tracking_px,
            max_after_plan: r.max_after_plan_px,
        },
        plan: PlanSummary {
            enabled: task.planning && c.is_some(),
            variant: c
                .map(|c| format!("coaxial_helix_{}", c.helix_axis))
                .unwrap_or_else(|| "none".to_owned()),
            requested: task.axis.name().to_owned(),
            min_margin_px: c.and_then(|c| c.planned_min_margin_px),
            feasible: c.and_then(|c| {
                c.planned_min_margin_px
                    .map(|m| m >= task.fov_margin_px && c.singular_planes.is_none_or(|s| s.clear()))
            }),
            duration_s: task.planning.then_some(task.duration_s),
            reason: "coaxial helix of §5.1.3.2 about the requested axis; margins predicted with the self-calibrated K".to_owned(),
            helix: None,
            variants: Vec::new(),
        },
        reconstruction: None,
        depth: DepthSummary {
            adaptive: task.depth.adaptive,
            scale_estimate: f64::NAN,
            true_scale: task.target.reference_plane_in_camera(&task.target_from_initial).1,
            scale_error_percent: f64::NAN,
            target_size_estimate_m: f64::NAN,
            target_size_true_m: f64::NAN,
            final_depth_error_max_m: r
                .trace
                .last()
                .map(|s| {
                    s.depth_estimates
                        .iter()
                        .zip(&s.depth_true)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max)
                })
                .unwrap_or(f64::NAN),
            observable: true,
            model_error: r.depth_model_error,
            correction_withheld_s: r.depth_withheld_s,
        },
        lost_feature: None,
        steps: r.steps,
        sim_time_s: r.sim_time_s,
        wall_time_s: r.wall_time_s,
        coaxial: r.coaxial.clone(),
        robot: robot.as_ref().map(RobotPlatform::tracking),
        render: r.render.clone(),
    };
    observer.on_end(&summary);
    RunOutput {
        summary,
        trace: r.trace,
        offline: None,
        timing: r.timing,
    }
}

/// The three views taken with the robot: each pose is reached by the joint loop, and
/// the view is taken from the camera pose rapier reports.
fn acquire_with_robot(
    scenario: &Scenario,
    robot: &mut RobotPlatform,
    sensor: &mut dyn Sensor,
) -> Result<Views, OfflineError> {
    let r = scenario.robot.as_ref().expect("robot scenario");
    let mut view = |q: &crate::robot::JointVector, name: &'static str| {
        robot.move_to(q).map_err(OfflineError::Robot)?;
        sensor.new_view();
        sensor
            .measure(&robot.target_from_camera())
            .map_err(|error| OfflineError::Sensing { view: name, error })
    };
    let goal = view(&r.q_goal, "goal")?;
    let auxiliary = view(
        r.q_auxiliary
            .as_ref()
            .expect("validated: planar targets have an auxiliary view"),
        "auxiliary",
    )?;
    let initial = view(&r.q_initial, "initial")?;
    Ok(Views {
        initial,
        goal,
        auxiliary,
    })
}

/// State of one run.
struct Runner<'a> {
    scenario: &'a Scenario,
    planning: bool,
    platform: Box<dyn Platform>,
    trace: Vec<StepRecord>,
    status: Status,
    detail: String,
    lost: Option<LostFeature>,
    steps: u64,
    time_s: f64,
    max_tracking_px: f64,
    max_after_plan_px: f64,
    final_rms_px: f64,
    depth_estimates: Vec<f64>,
    /// The depth filter's relative model error and withheld time (s).
    depth_model_error: f64,
    depth_withheld_s: f64,
    /// The adapter of `sensing = rendered`.
    render: Option<crate::render::RenderInfo>,
    timing: RunTiming,
}

impl<'a> Runner<'a> {
    fn new(scenario: &'a Scenario, planning: bool) -> Self {
        Self {
            scenario,
            planning,
            platform: Box::new(FreeCamera::new(scenario.target_from_initial)),
            trace: Vec::new(),
            status: Status::Timeout,
            detail: String::new(),
            lost: None,
            steps: 0,
            time_s: 0.0,
            max_tracking_px: 0.0,
            max_after_plan_px: 0.0,
            final_rms_px: f64::NAN,
            depth_estimates: Vec::new(),
            depth_model_error: f64::NAN,
            depth_withheld_s: 0.0,
            render: None,
            timing: RunTiming::default(),
        }
    }

    /// End a run that failed before its loop: the observers still get their context
    /// and the summary (recorders finalize their files).
    fn stop_before_the_loop(
        mut self,
        status: Status,
        detail: String,
        observer: &mut dyn RunObserver,
        wall: Instant,
    ) -> RunOutput {
        self.end(status, detail);
        observer.on_start(&self.context(None));
        let summary = self.summary(None, wall.elapsed().as_secs_f64());
        observer.on_end(&summary);
        self.timing.wall_s = wall.elapsed().as_secs_f64();
        RunOutput {
            summary,
            trace: self.trace,
            offline: None,
            timing: self.timing,
        }
    }

    fn end(&mut self, status: Status, detail: String) {
        self.status = status;
        self.detail = detail;
        self.platform.stop();
    }

    fn lose(&mut self, lost: FeatureLost, frame: u64, t: f64) {
        let what = lost.reason.describe();
        self.lost = Some(LostFeature {
            feature: format!("point {}", lost.feature),
            index: lost.feature,
            frame,
            time_s: t,
            reason: lost.reason,
        });
        self.end(
            Status::FeaturesLost,
            format!(
                "point {} {what} at frame {frame} (t = {t:.3} s)",
                lost.feature
            ),
        );
    }

    fn context<'b>(&'b self, offline: Option<&'b OfflineTask>) -> RunContext<'b> {
        RunContext {
            scenario: self.scenario,
            offline,
            dt: 1.0 / self.scenario.control().rate_hz,
            world_from_target: self.platform.world_from_target(),
            scene: self.platform.scene(),
        }
    }

    /// The on-line loop.
    fn servo(
        &mut self,
        offline: &OfflineTask,
        sensor: &mut dyn Sensor,
        observer: &mut dyn RunObserver,
    ) {
        let sc = self.scenario;
        let camera = &sc.controller_camera;
        let control = sc.control();
        let stop = sc.stop();
        let dt = 1.0 / control.rate_hz;
        let law = IbvsLaw {
            gain: control.gain,
            max_condition: control.max_condition,
        };
        let focal = 0.5 * (camera.intrinsics.fx + camera.intrinsics.fy);
        let mut depth = DepthEstimator::new(
            &offline.initial_normalized,
            &offline.reconstruction.scaled_depths_initial,
            *sc.depth(),
            sc.sensing().pixel_noise_px,
            focal,
        );
        let plan = offline.plan.as_ref().map(|c| &c.plan);
        let t_plan = plan.map(|p| p.duration()).unwrap_or(0.0);
        let mut convergence = Convergence::new(stop, dt);
        let n = sc.points.len();
        let zero = vec![Vector2::zeros(); n];
        let mut previous: Option<Isometry3<f64>> = None;
        let mut k: u64 = 0;
        loop {
            let t = k as f64 * dt;
            self.time_s = t;
            self.steps = k;
            let pose = self.platform.target_from_camera();
            sensor.set_time(t);
            let px = match sensor.measure(&pose) {
                Ok(px) => px,
                Err(SensingError::Lost(lost)) => {
                    self.lose(lost, k, t);
                    return;
                }
                Err(e) => {
                    self.end(
                        Status::SensingFailed,
                        format!("frame {k} (t = {t:.3} s): {e}"),
                    );
                    return;
                }
            };
            let x = match normalize_points(camera, &px, "current") {
                Ok(x) => x,
                Err(e) => {
                    self.end(Status::FeaturesLost, format!("frame {k}: {e}"));
                    return;
                }
            };
            let control_start = Instant::now();
            if let Some(motion) = &previous {
                depth.update(&x, motion, dt);
            }
            self.depth_model_error = depth.relative_model_error();
            self.depth_withheld_s = depth.withheld_updates() as f64 * dt;
            let (x_d, x_d_dot, s) = match plan {
                Some(p) => (p.features(t), p.feature_velocities(t), p.time_law.s(t)),
                None => (offline.goal_normalized.clone(), zero.clone(), 1.0),
            };
            let depths = depth.depths();
            self.depth_estimates = depths.clone();
            // Image error in pixels (ideal pixels of the normalized points).
            let planned_px: Vec<Vector2<f64>> =
                x_d.iter().map(|m| camera.normalized_to_pixel(*m)).collect();
            let errors: Vec<Vector2<f64>> =
                px.iter().zip(&planned_px).map(|(a, b)| a - b).collect();
            let dist: Vec<f64> = errors.iter().map(|e| e.norm()).collect();
            let worst = dist.iter().copied().fold(0.0, f64::max);
            let rms = (dist.iter().map(|d| d * d).sum::<f64>() / n as f64).sqrt();
            self.max_tracking_px = self.max_tracking_px.max(worst);
            if t >= t_plan {
                self.max_after_plan_px = self.max_after_plan_px.max(worst);
            }
            self.final_rms_px = rms;
            let out = law.compute(&x, &x_d, &x_d_dot, &depths);
            self.timing.control_s += control_start.elapsed().as_secs_f64();
            let camera_from_target = pose.inverse();
            let depth_true: Vec<f64> = sc
                .points
                .iter()
                .map(|p| (camera_from_target * p).z)
                .collect();
            let twist = out
                .as_ref()
                .map(|o| o.twist)
                .unwrap_or_else(|_| nalgebra::Vector6::zeros());
            self.trace.push(StepRecord {
                time_s: t,
                s,
                measured_px: px.iter().map(|p| [p.x, p.y]).collect(),
                planned_px: planned_px.iter().map(|p| [p.x, p.y]).collect(),
                twist,
                depth_estimates: depths,
                depth_true,
                target_from_camera: pose,
                joints: self.platform.joint_sample(),
            });
            if let Some(step) = self.trace.last() {
                report_step(observer, step, &*self.platform, sensor.image(), || {
                    sensor.ellipses()
                });
            }
            let out = match out {
                Ok(o) => o,
                Err(ControlError::Singular { condition, limit }) => {
                    self.end(Status::Singular, format!("interaction matrix condition number {condition:.3e} > {limit:.1e} at t = {t:.3} s"));
                    return;
                }
                Err(ControlError::InvalidInput(why)) => {
                    self.end(
                        Status::Diverged,
                        format!("control input became invalid at t = {t:.3} s: {why}"),
                    );
                    return;
                }
            };
            if let Some(why) = convergence.observe(t >= t_plan, &errors) {
                self.end(Status::Converged, why);
                return;
            }
            if t >= stop.max_time_s {
                self.end(
                    Status::Timeout,
                    format!(
                        "stop.max_time_s = {} s reached with image RMS error {rms:.3e} px",
                        stop.max_time_s
                    ),
                );
                return;
            }
            let v = out.twist.fixed_rows::<3>(0).norm();
            let w = out.twist.fixed_rows::<3>(3).norm();
            if !(v <= control.max_linear_speed && w <= control.max_angular_speed) {
                self.end(
                    Status::Diverged,
                    format!(
                        "commanded twist |v| = {v:.3} m/s, |ω| = {w:.3} rad/s exceeds the limits ({} m/s, {} rad/s) at t = {t:.3} s",
                        control.max_linear_speed, control.max_angular_speed
                    ),
                );
                return;
            }
            let platform_start = Instant::now();
            let applied = self.platform.apply_twist(&out.twist, dt);
            self.timing.platform_s += platform_start.elapsed().as_secs_f64();
            let motion = match applied {
                Ok(m) => m,
                Err(fault) => {
                    let status = Status::from(&fault);
                    self.time_s = t + dt;
                    self.end(status, fault.to_string());
                    return;
                }
            };
            previous = Some(motion);
            if let Some(p) = plan {
                // The tracker's prediction: the planned image motion over the next period.
                let next: Vec<Vector2<f64>> = p
                    .features(t + dt)
                    .iter()
                    .zip(&planned_px)
                    .map(|(m, now)| camera.normalized_to_pixel(*m) - now)
                    .collect();
                sensor.expect_motion(&next);
            }
            k += 1;
        }
    }

    fn summary(&self, offline: Option<&OfflineTask>, wall_time_s: f64) -> Summary {
        let sc = self.scenario;
        let final_error = match (&sc.robot, self.platform.world_from_tip()) {
            // Thesis (6.6)–(6.7): the end effector in W, RPY.
            (Some(r), Some(tip)) => final_error(&r.world_from_goal_tip, &tip, EulerConvention::Rpy),
            _ => final_error(
                &sc.target_from_goal,
                &self.platform.target_from_camera(),
                sc.goal_euler,
            ),
        };
        Summary {
            scenario: sc.name.clone(),
            status: self.status,
            status_detail: self.detail.clone(),
            platform: sc.file.platform.name().to_owned(),
            sensing: sc.sensing().kind.name().to_owned(),
            seed: sc.file.seed,
            final_error,
            robot: self.platform.tracking(),
            image_error_px: ImageErrorSummary {
                final_rms: self.final_rms_px,
                max_tracking: self.max_tracking_px,
                max_after_plan: self.max_after_plan_px,
            },
            plan: plan_summary(sc, offline, self.planning),
            reconstruction: offline.map(|o| reconstruction_summary(sc, o)),
            depth: self.depth_summary(offline),
            lost_feature: self.lost.clone(),
            steps: self.steps,
            sim_time_s: self.time_s,
            wall_time_s,
            render: self.render.clone(),
            coaxial: None,
        }
    }

    fn depth_summary(&self, offline: Option<&OfflineTask>) -> DepthSummary {
        let sc = self.scenario;
        let (_, true_scale) = sc.true_initial_plane();
        let target_size_true_m =
            max_pairwise(&sc.points.iter().map(|p| p.coords).collect::<Vec<_>>());
        let Some(o) = offline else {
            return DepthSummary {
                adaptive: sc.depth().adaptive,
                scale_estimate: f64::NAN,
                true_scale,
                scale_error_percent: f64::NAN,
                target_size_estimate_m: f64::NAN,
                target_size_true_m,
                final_depth_error_max_m: f64::NAN,
                observable: false,
                model_error: f64::NAN,
                correction_withheld_s: 0.0,
            };
        };
        let rec = &o.reconstruction;
        let h = rec.homography;
        // ζ_f = ζ_i (H m̃_i)_3 (from (3.16)); at the goal Ẑ_j / ζ_f^j estimates d_i.
        let ratios: Vec<f64> = o
            .initial_normalized
            .iter()
            .zip(&rec.scaled_depths_initial)
            .zip(&self.depth_estimates)
            .map(|((m, zeta), z)| z / (zeta * (h * crate::geometry::homogeneous(*m)).z))
            .collect();
        let scale_estimate = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
        let scaled_points: Vec<_> = o
            .initial_normalized
            .iter()
            .zip(&rec.scaled_depths_initial)
            .map(|(m, zeta)| crate::geometry::homogeneous(*m) * *zeta)
            .collect();
        let last = self.trace.last();
        let final_depth_error_max_m = last
            .map(|r| {
                r.depth_estimates
                    .iter()
                    .zip(&r.depth_true)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max)
            })
            .unwrap_or(f64::NAN);
        let observable = rec.solution.ts_initial_from_goal().norm() > 1e-6;
        DepthSummary {
            adaptive: sc.depth().adaptive,
            scale_estimate,
            true_scale,
            scale_error_percent: 100.0 * (scale_estimate - true_scale) / true_scale,
            target_size_estimate_m: max_pairwise(&scaled_points) * scale_estimate,
            target_size_true_m,
            final_depth_error_max_m,
            observable,
            model_error: self.depth_model_error,
            correction_withheld_s: self.depth_withheld_s,
        }
    }
}

fn max_pairwise(p: &[nalgebra::Vector3<f64>]) -> f64 {
    let mut best: f64 = 0.0;
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            best = best.max((p[a] - p[b]).norm());
        }
    }
    best
}

/// Thesis (6.6)–(6.7) for camera poses w.r.t. the target.
pub fn final_error(
    goal: &Isometry3<f64>,
    reached: &Isometry3<f64>,
    euler: EulerConvention,
) -> FinalError {
    let ep = (goal.translation.vector - reached.translation.vector) * 1000.0;
    let rg = goal.rotation.to_rotation_matrix().into_inner();
    let rr = reached.rotation.to_rotation_matrix().into_inner();
    let ag = euler.from_matrix(&rg);
    let ar = euler.from_matrix(&rr);
    let ea = [0, 1, 2].map(|i| crate::geometry::euler::wrap_angle(ag[i] - ar[i]).to_degrees());
    FinalError {
        translation_mm: [ep.x, ep.y, ep.z],
        rotation_deg: ea,
        euler: euler.name().to_owned(),
        translation_norm_mm: ep.norm(),
        rotation_angle_deg: rotation_angle(&(rg.transpose() * rr)).to_degrees(),
    }
}

fn plan_summary(sc: &Scenario, offline: Option<&OfflineTask>, planning: bool) -> PlanSummary {
    let requested = sc.planner().variant.to_string();
    match offline.and_then(|o| o.plan.as_ref()) {
        Some(choice) => {
            let chosen = choice.chosen();
            PlanSummary {
                enabled: true,
                variant: chosen.variant.name().to_owned(),
                requested,
                min_margin_px: Some(chosen.min_margin_px),
                feasible: Some(chosen.feasible),
                duration_s: Some(choice.plan.duration()),
                reason: choice.reason.clone(),
                helix: Some(chosen.helix),
                variants: choice.reports.clone(),
            }
        }
        None => PlanSummary {
            enabled: false,
            variant: "none".to_owned(),
            requested,
            min_margin_px: None,
            feasible: None,
            duration_s: None,
            reason: if planning {
                "the off-line stage failed before planning".to_owned()
            } else {
                "planning disabled: x_d = x_f, ẋ_d = 0".to_owned()
            },
            helix: None,
            variants: Vec::new(),
        },
    }
}

fn reconstruction_summary(sc: &Scenario, o: &OfflineTask) -> ReconstructionSummary {
    let initial_from_goal = sc.target_from_initial.inverse() * sc.target_from_goal;
    let r_true = initial_from_goal.rotation.to_rotation_matrix().into_inner();
    let (n_true, d_i) = sc.true_initial_plane();
    let ts_true = initial_from_goal.translation.vector / d_i;
    let sol = &o.reconstruction.solution;
    let r_est = sol.rotation_initial_from_goal();
    let ts_est = sol.ts_initial_from_goal();
    ReconstructionSummary {
        motion: match o.reconstruction.motion {
            MotionKind::General => "general",
            MotionKind::PureRotation => "pure_rotation",
            MotionKind::PureTranslation => "pure_translation",
        }
        .to_owned(),
        rotation_error_deg: rotation_angle(&(r_true.transpose() * r_est)).to_degrees(),
        normal_error_deg: sol.normal_initial.angle(&n_true).to_degrees(),
        scaled_translation_rel_error: if ts_true.norm() > 0.0 {
            (ts_est - ts_true).norm() / ts_true.norm()
        } else {
            ts_est.norm()
        },
        disambiguation_margin_deg: o.reconstruction.normal_margin_rad.map(f64::to_degrees),
        normal_consistency_deg: o.reconstruction.normal_angle_error_rad.map(f64::to_degrees),
        candidates: o.reconstruction.candidates,
        transfer_rms_px: o.reconstruction.transfer_rms_px,
        normal_ambiguous: o.reconstruction.normal_ambiguous,
    }
}
