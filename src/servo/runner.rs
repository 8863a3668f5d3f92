//! The state of one run and its clocked on-line loop (thesis §4.3, "On-Line Steps").

use std::time::Instant;

use nalgebra::{Isometry3, Vector2};

use super::{free_camera, RunOutput};
use crate::control::divergence::{DepthDivergence, HOLD_S};
use crate::control::{ControlError, Convergence, DepthEstimator, IbvsLaw, OnLimit};
use crate::feature::{Ending, FeatureFrontEnd, Prepared, Reference};
use crate::geometry::EulerConvention;
use crate::observe::{report_step, RunContext, RunObserver};
use crate::outcome::{
    final_error, ControlSummary, ImageErrorSummary, LostFeature, RunTiming, Status, StepRecord,
    Summary,
};
use crate::platform::Platform;
use crate::scenario::Scenario;

/// State of one run.
pub(super) struct Runner<'a> {
    scenario: &'a Scenario,
    planning: bool,
    keep_trace: bool,
    interrupt: Option<&'static crate::interrupt::Interrupt>,
    pub(super) platform: Box<dyn Platform>,
    trace: Vec<StepRecord>,
    status: Status,
    detail: String,
    lost: Option<LostFeature>,
    steps: u64,
    time_s: f64,
    max_tracking_px: f64,
    max_after_plan_px: f64,
    final_rms_px: f64,
    /// The depth estimates of the last measured step and the camera pose they were
    /// estimated at (the summary's depth errors).
    last_depths: Option<(Vec<f64>, Isometry3<f64>)>,
    /// The depth filter's relative model error and withheld time (s).
    depth_model_error: f64,
    depth_withheld_s: f64,
    /// The gain and the speed limits as the loop met them.
    control: ControlSummary,
    /// The adapter of `sensing = rendered`.
    pub(super) render: Option<crate::render::RenderInfo>,
    pub(super) timing: RunTiming,
}

impl<'a> Runner<'a> {
    pub(super) fn new(
        scenario: &'a Scenario,
        planning: bool,
        keep_trace: bool,
        interrupt: Option<&'static crate::interrupt::Interrupt>,
    ) -> Self {
        Self {
            scenario,
            planning,
            keep_trace,
            interrupt,
            platform: free_camera(scenario),
            trace: Vec::new(),
            status: Status::Timeout,
            detail: String::new(),
            lost: None,
            steps: 0,
            time_s: 0.0,
            max_tracking_px: 0.0,
            max_after_plan_px: 0.0,
            final_rms_px: f64::NAN,
            last_depths: None,
            depth_model_error: f64::NAN,
            depth_withheld_s: 0.0,
            control: ControlSummary {
                gain: scenario.control().gain.kind().to_owned(),
                gain_first: f64::NAN,
                gain_last: f64::NAN,
                on_limit: match scenario.control().on_limit {
                    OnLimit::Saturate => "saturate",
                    OnLimit::Stop => "stop",
                }
                .to_owned(),
                saturated_steps: 0,
                saturated_s: 0.0,
                smallest_speed_scale: 1.0,
            },
            render: None,
            timing: RunTiming::default(),
        }
    }

    /// End a run that failed before its loop: the observers still get their context
    /// and the summary (recorders finalize their files).
    pub(super) fn stop_before_the_loop(
        mut self,
        front: &dyn FeatureFrontEnd,
        ending: Ending,
        observer: &mut dyn RunObserver,
        wall: Instant,
    ) -> RunOutput {
        self.end(ending);
        observer.on_start(&self.context(None));
        let summary = self.summary(front, wall.elapsed().as_secs_f64());
        observer.on_end(&summary);
        self.timing.wall_s = wall.elapsed().as_secs_f64();
        RunOutput {
            summary,
            trace: self.trace,
            reference: None,
            views: None,
            timing: self.timing,
        }
    }

    fn end(&mut self, ending: Ending) {
        self.status = ending.status;
        self.detail = ending.detail;
        self.lost = ending.lost;
        self.platform.stop();
    }

    fn context<'b>(
        &'b self,
        front: Option<(&'b dyn FeatureFrontEnd, &'b Reference)>,
    ) -> RunContext<'b> {
        RunContext {
            scenario: self.scenario,
            plan: front.and_then(|(_, r)| r.planned_paths()),
            views: front.and_then(|(f, _)| f.view_pixels()),
            dt: 1.0 / self.scenario.control().rate_hz,
            world_from_target: self.platform.world_from_target(),
            scene: self.platform.scene(),
        }
    }

    /// The on-line loop after a successful off-line stage, and the run's output.
    pub(super) fn servo(
        mut self,
        mut front: Box<dyn FeatureFrontEnd + '_>,
        prepared: Prepared,
        observer: &mut dyn RunObserver,
        wall: Instant,
    ) -> RunOutput {
        front.start_loop(observer.wants_extras());
        observer.on_start(&self.context(Some((front.as_ref(), &prepared.reference))));
        let before = front.busy();
        self.steps_until_the_end(front.as_mut(), &prepared, observer);
        let after = front.busy();
        self.timing.sensing = crate::sensing::SensorBusy {
            render_s: after.render_s - before.render_s,
            measure_s: after.measure_s - before.measure_s,
            frames: after.frames - before.frames,
            region_frames: after.region_frames - before.region_frames,
        };
        self.timing.steps = self.steps;
        let summary = self.summary(front.as_ref(), wall.elapsed().as_secs_f64());
        observer.on_end(&summary);
        self.timing.wall_s = wall.elapsed().as_secs_f64();
        let views = front.view_pixels().map(|v| v.map(<[_]>::to_vec));
        RunOutput {
            summary,
            trace: self.trace,
            reference: Some(prepared.reference),
            views,
            timing: self.timing,
        }
    }

    /// Control steps until a stop test, a fault or a lost feature ends the run.
    fn steps_until_the_end(
        &mut self,
        front: &mut dyn FeatureFrontEnd,
        prepared: &Prepared,
        observer: &mut dyn RunObserver,
    ) {
        let reference = &prepared.reference;
        let sc = self.scenario;
        let control = sc.control();
        let stop = sc.stop();
        let dt = 1.0 / control.rate_hz;
        let law = IbvsLaw {
            gain: control.gain,
            max_condition: control.max_condition,
        };
        let limits = control.limits();
        let depth_bounds = (sc.depth().min_depth, sc.depth().max_depth);
        let mut divergence = DepthDivergence::new(depth_bounds.0, depth_bounds.1, dt);
        let (focal, noise_px) = front.depth_noise_model();
        let mut depth = DepthEstimator::new(
            &prepared.initial,
            &prepared.scaled_depths,
            *sc.depth(),
            noise_px,
            focal,
        );
        let t_plan = reference.duration();
        let mut convergence = Convergence::new(stop, dt);
        let record_steps = self.keep_trace || observer.wants_steps();
        let mut previous: Option<Isometry3<f64>> = None;
        let mut k: u64 = 0;
        loop {
            let t = k as f64 * dt;
            self.time_s = t;
            self.steps = k;
            if let Some(signal) = crate::interrupt::requested(self.interrupt) {
                return self.end(Ending::new(
                    Status::Interrupted,
                    format!(
                        "{} received: stopped at the control step of t = {t:.3} s",
                        signal.name()
                    ),
                ));
            }
            let pose = self.platform.target_from_camera();
            let frame = match front.measure(&pose, t, k) {
                Ok(f) => f,
                Err(ending) => return self.end(ending),
            };
            let control_start = Instant::now();
            if let Some(motion) = &previous {
                depth.update(&frame.x, motion, dt);
            }
            self.depth_model_error = depth.relative_model_error();
            self.depth_withheld_s = depth.withheld_updates() as f64 * dt;
            let (x_d, x_d_dot, s) = reference.at(t);
            let depths = depth.depths();
            // Image error in pixels (the planned pixels of the controller's model).
            let planned_px = reference.pixels(&x_d);
            let errors: Vec<Vector2<f64>> = frame
                .px
                .iter()
                .zip(&planned_px)
                .map(|(a, b)| a - b)
                .collect();
            let dist: Vec<f64> = errors.iter().map(|e| e.norm()).collect();
            let worst = dist.iter().copied().fold(0.0, f64::max);
            let rms = (dist.iter().map(|d| d * d).sum::<f64>() / dist.len() as f64).sqrt();
            self.max_tracking_px = self.max_tracking_px.max(worst);
            if t >= t_plan {
                self.max_after_plan_px = self.max_after_plan_px.max(worst);
            }
            self.final_rms_px = rms;
            let out = law.compute(&frame.x, &x_d, &x_d_dot, &depths);
            // The twist within the speed limits (`None`: not finite).
            let limited = out.as_ref().ok().and_then(|o| limits.saturate(&o.twist));
            self.timing.control_s += control_start.elapsed().as_secs_f64();
            if record_steps {
                let record = StepRecord {
                    time_s: t,
                    s,
                    measured_px: frame.px.iter().map(|p| [p.x, p.y]).collect(),
                    planned_px: planned_px.iter().map(|p| [p.x, p.y]).collect(),
                    twist: match (&limited, control.on_limit) {
                        (Some(l), OnLimit::Saturate) => l.twist,
                        _ => out
                            .as_ref()
                            .map(|o| o.twist)
                            .unwrap_or_else(|_| nalgebra::Vector6::zeros()),
                    },
                    depth_estimates: depths.clone(),
                    depth_true: true_depths(front.feature_points(), &pose),
                    target_from_camera: pose,
                    joints: self.platform.joint_sample(),
                };
                report_step(observer, &record, &*self.platform, front.image(), || {
                    front.ellipses()
                });
                if self.keep_trace {
                    self.trace.push(record);
                }
            }
            self.last_depths = Some((depths, pose));
            let out = match out {
                Ok(o) => o,
                Err(ControlError::Singular { condition, limit }) => {
                    return self.end(Ending::new(
                        Status::Singular,
                        format!("interaction matrix condition number {condition:.3e} > {limit:.1e} at t = {t:.3} s"),
                    ));
                }
                Err(ControlError::InvalidInput(why)) => {
                    return self.end(Ending::new(
                        Status::Diverged,
                        format!("control input became invalid at t = {t:.3} s: {why}"),
                    ));
                }
            };
            if k == 0 {
                self.control.gain_first = out.gain;
            }
            self.control.gain_last = out.gain;
            if let Some(why) = convergence.observe(t >= t_plan, &errors) {
                return self.end(Ending::new(Status::Converged, why));
            }
            if let Some((j, z, bound)) = divergence.observe(&depth.depths()) {
                return self.end(Ending::new(
                    Status::Diverged,
                    format!(
                        "the depth estimate of point {j} is at {z:.3e} m, the depth filter's bound (depth.{}), and has been at a bound for {HOLD_S} s in all, at t = {t:.3} s",
                        if bound == depth_bounds.1 { "max_depth" } else { "min_depth" }
                    ),
                ));
            }
            if t >= stop.max_time_s {
                return self.end(Ending::new(
                    Status::Timeout,
                    format!(
                        "stop.max_time_s = {} s reached with image RMS error {rms:.3e} px",
                        stop.max_time_s
                    ),
                ));
            }
            let Some(limited) = limited else {
                return self.end(Ending::new(
                    Status::Diverged,
                    format!("the commanded twist is not finite at t = {t:.3} s"),
                ));
            };
            if limited.scale < 1.0 {
                if control.on_limit == OnLimit::Stop {
                    return self.end(Ending::new(
                        Status::SpeedLimit,
                        format!(
                            "commanded twist |v| = {:.3} m/s, |ω| = {:.3} rad/s exceeds the limits ({} m/s, {} rad/s) at t = {t:.3} s (control.on_limit = \"stop\")",
                            limited.linear, limited.angular, limits.linear, limits.angular
                        ),
                    ));
                }
                self.control.saturated_steps += 1;
                self.control.saturated_s += dt;
                self.control.smallest_speed_scale =
                    self.control.smallest_speed_scale.min(limited.scale);
            }
            let platform_start = Instant::now();
            let applied = self.platform.apply_twist(&limited.twist, dt);
            self.timing.platform_s += platform_start.elapsed().as_secs_f64();
            match applied {
                Ok(motion) => previous = Some(motion),
                Err(fault) => {
                    self.time_s = t + dt;
                    return self.end(Ending::new(Status::from(&fault), fault.to_string()));
                }
            }
            if reference.is_planned() && front.wants_motion() {
                // The tracker's prediction: the planned image motion over the next period.
                let next: Vec<Vector2<f64>> = reference
                    .pixels(&reference.features(t + dt))
                    .iter()
                    .zip(&planned_px)
                    .map(|(next, now)| next - now)
                    .collect();
                front.expect_motion(&next);
            }
            k += 1;
        }
    }

    fn summary(&self, front: &dyn FeatureFrontEnd, wall_time_s: f64) -> Summary {
        let sc = self.scenario;
        let reached = self.platform.target_from_camera();
        let final_error = match (&sc.robot, self.platform.world_from_tip()) {
            // Thesis (6.6)–(6.7): the end effector in W, RPY.
            (Some(r), Some(tip)) => final_error(&r.world_from_goal_tip, &tip, EulerConvention::Rpy),
            _ => final_error(&sc.target_from_goal, &reached, sc.goal_euler),
        };
        let mut depth = front.depth_summary(self.last_depths.as_ref().map(|(d, _)| d.as_slice()));
        depth.adaptive = sc.depth().adaptive;
        depth.model_error = self.depth_model_error;
        depth.correction_withheld_s = self.depth_withheld_s;
        depth.final_depth_error_max_m = match &self.last_depths {
            Some((estimates, pose)) => estimates
                .iter()
                .zip(true_depths(front.feature_points(), pose))
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max),
            None => f64::NAN,
        };
        if !matches!(self.status, Status::Converged | Status::Timeout)
            && depth.scale_estimate.is_finite()
        {
            depth.scale_estimate = f64::NAN;
            depth.scale_error_percent = f64::NAN;
            depth.target_size_estimate_m = f64::NAN;
            depth.estimates_withheld = Some(format!(
                "the run ended `{}` at t = {:.3} s, not at the goal, where the depth estimates give d_i and the target's size",
                self.status.name(),
                self.time_s
            ));
        }
        Summary {
            scenario: sc.name.clone(),
            status: self.status,
            status_detail: self.detail.clone(),
            platform: sc.file.platform.name().to_owned(),
            sensing: sc.sensing().kind.name().to_owned(),
            seed: sc.file.seed,
            final_error,
            robot: self.platform.tracking(),
            control: self.control.clone(),
            image_error_px: ImageErrorSummary {
                final_rms: self.final_rms_px,
                max_tracking: self.max_tracking_px,
                max_after_plan: self.max_after_plan_px,
            },
            plan: front.plan_summary(self.planning),
            reconstruction: front.reconstruction_summary(),
            depth,
            lost_feature: self.lost.clone(),
            steps: self.steps,
            sim_time_s: self.time_s,
            wall_time_s,
            render: self.render.clone(),
            coaxial: front.coaxial_summary(&reached),
            auxiliary_view: sc.auxiliary_choice.as_ref().map(|c| c.summary()),
            warnings: sc.warnings.clone(),
        }
    }
}

/// The true depths `Z` of `points` (target frame) seen from `target_from_camera`.
fn true_depths(points: &[nalgebra::Point3<f64>], target_from_camera: &Isometry3<f64>) -> Vec<f64> {
    let camera_from_target = target_from_camera.inverse();
    points.iter().map(|p| (camera_from_target * p).z).collect()
}
