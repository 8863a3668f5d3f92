//! Benchmarks behind `servocell bench` (speed is measured here, never asserted in
//! tests): the real-time factor of whole runs with their per-stage times, and the
//! vision pipeline per 640×480 frame on rendered images. `servocell bench render`
//! lives in [`crate::render::bench`].

use std::time::Instant;

use image::GrayImage;
use nalgebra::Isometry3;
use serde::Serialize;

use crate::geometry::{twist_exp, twist_log};
use crate::outcome::{RunTiming, Status};
use crate::render::{BackendChoice, RenderError, Renderer};
use crate::scenario::Scenario;
use crate::scenario::{scenario_scene, scenario_settings};
use crate::servo::{run, RunOptions};
use crate::vision::colour::{has_colour, mark_colour_markers, MIN_MARKER_EXCESS};
use crate::vision::perspective::corrected_centres;
use crate::vision::tracking::Prior;
use crate::vision::{
    fit_ellipse_robust, rim_points, Conic, DotDetector, PlanarLayout, RimSearch, RobustFit,
    Tracker, Window,
};

/// One run of [`bench_run`].
#[derive(Debug, Clone, Serialize)]
pub struct RunBench {
    pub scenario: String,
    pub platform: String,
    pub sensing: String,
    /// Adapter and backend, for rendered sensing.
    pub render: Option<String>,
    pub status: Status,
    pub sim_time_s: f64,
    /// The fastest of the repetitions.
    pub timing: RunTiming,
    pub repeats: u32,
    /// Views of the off-line stage: 3 for a planar target (goal, auxiliary, initial),
    /// 2 for a coaxial one.
    pub offline_views: usize,
}

impl RunBench {
    /// Simulated seconds per wall second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_time_s / self.timing.wall_s
    }

    /// A few lines for the terminal.
    pub fn report(&self) -> String {
        let t = &self.timing;
        let steps = t.steps.max(1) as f64;
        let per = |s: f64| 1e3 * s / steps;
        let mut out = format!(
            "{} ({}, {} sensing{}): {} after {:.2} s simulated in {:.3} s wall → real-time factor {:.1}× (best of {})\n",
            self.scenario,
            self.platform,
            self.sensing,
            self.render
                .as_ref()
                .map(|r| format!(" on {r}"))
                .unwrap_or_default(),
            self.status.name(),
            self.sim_time_s,
            t.wall_s,
            self.real_time_factor(),
            self.repeats
        );
        out += &format!(
            "  setup {:.3} s, off-line stage {:.3} s ({} views, then reconstruction {:.3} ms, planning {:.3} ms)\n",
            t.setup_s,
            t.offline_s,
            self.offline_views,
            1e3 * t.reconstruction_s,
            1e3 * t.planning_s
        );
        out += &format!(
            "  per control step ({} steps): render {:.3} ms, measure {:.3} ms, control {:.4} ms, platform {:.4} ms",
            t.steps,
            per(t.sensing.render_s),
            per(t.sensing.measure_s),
            per(t.control_s),
            per(t.platform_s)
        );
        if t.sensing.region_frames > 0 {
            out += &format!(
                "\n  {} of {} frames read out as the tracked dots' regions only",
                t.sensing.region_frames, t.sensing.frames
            );
        }
        out
    }
}

/// Run `scenario` `repeats` times (no recorders) and keep the fastest. When
/// `options.interrupt` asks to stop, the run in progress ends `interrupted` at its next
/// step and no repetition follows: the result is that run's.
pub fn bench_run(scenario: &Scenario, options: &RunOptions, repeats: u32) -> RunBench {
    let offline_views = crate::servo::front_end(scenario, options).views().len();
    let mut best: Option<RunBench> = None;
    for _ in 0..repeats.max(1) {
        let out = run(scenario, options);
        if out.summary.status == Status::Interrupted {
            best = None;
        }
        let b = RunBench {
            scenario: scenario.name.clone(),
            platform: scenario.file.platform.name().to_owned(),
            sensing: scenario.sensing().kind.name().to_owned(),
            render: out.summary.render.as_ref().map(|r| r.to_string()),
            status: out.summary.status,
            sim_time_s: out.summary.sim_time_s,
            timing: out.timing,
            repeats: repeats.max(1),
            offline_views,
        };
        if best
            .as_ref()
            .is_none_or(|x| b.timing.wall_s < x.timing.wall_s)
        {
            best = Some(b);
        }
        if best
            .as_ref()
            .is_some_and(|b| b.status == Status::Interrupted)
        {
            break;
        }
    }
    best.expect("at least one repetition")
}

/// Milliseconds per frame of each vision stage.
#[derive(Debug, Clone, Serialize)]
pub struct VisionBench {
    pub render: String,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    /// The target's points (dots tracked).
    pub points: usize,
    /// Whole-image detection, colour marker and labelling (a new view).
    pub detect_label_ms: f64,
    /// Tracking the dots in their windows with the planned-motion prior, and the
    /// perspective correction.
    pub track_ms: f64,
    /// Rim points along the normals + the direct (Halíř–Flusser) fit, 2 ellipses.
    pub ellipses_direct_ms: f64,
    /// The same with RANSAC (50 iterations).
    pub ellipses_robust_ms: f64,
}

impl VisionBench {
    pub fn report(&self) -> String {
        format!(
            "vision on {} rendered {}×{} frames (rendered by {}), one thread:\n  \
             detection + colour marker + labelling : {:.3} ms/frame\n  \
             tracking {} dots + perspective correction: {:.3} ms/frame\n  \
             2 ellipses, rim points + direct fit   : {:.3} ms/frame\n  \
             2 ellipses, rim points + RANSAC(50)   : {:.3} ms/frame",
            self.frames,
            self.width,
            self.height,
            self.render,
            self.detect_label_ms,
            self.points,
            self.track_ms,
            self.ellipses_direct_ms,
            self.ellipses_robust_ms
        )
    }
}

/// Render `frames` frames of `scenario` (a planar one) along the screw motion from its
/// initial to its auxiliary view, then time every vision stage on them (rendering is
/// not timed).
pub fn bench_vision(
    scenario: &Scenario,
    backend: Option<BackendChoice>,
    frames: usize,
) -> Result<VisionBench, RenderError> {
    if scenario.file.target.kind != crate::scenario::TargetKind::Planar {
        return Err(RenderError::Config(format!(
            "target.kind: `bench vision` times the vision of a planar target's board; this target is `{}` (`bench run` times its vision with the rest of its loop)",
            match scenario.file.target.kind {
                crate::scenario::TargetKind::Points => "points",
                _ => "coaxial",
            }
        )));
    }
    let settings = scenario_settings(scenario, backend)?;
    let mut renderer = Renderer::new(&scenario.camera, &settings)?;
    let scene = renderer.upload(&scenario_scene(scenario))?;
    let start = scenario.target_from_initial;
    let end = scenario
        .target_from_auxiliary
        .unwrap_or(scenario.target_from_goal);
    let screw = twist_log(&(start.inverse() * end));
    let n = frames.max(2);
    let poses: Vec<Isometry3<f64>> = (0..n)
        .map(|k| start * twist_exp(&screw, k as f64 / (n - 1) as f64))
        .collect();
    let first_rgb = renderer.render_rgb(&scene, &poses[0])?.clone();
    let images: Vec<GrayImage> = poses
        .iter()
        .map(|p| renderer.render(&scene, p).cloned())
        .collect::<Result<_, _>>()?;
    let layout = PlanarLayout::new(&scenario.points, scenario.file.render.marker_point)
        .map_err(|e| RenderError::Config(format!("render.marker_point: {e}")))?;
    let dot_settings = crate::sensing::VisionSettings::default().tracker;
    let mut detector = DotDetector::new(dot_settings.dots);
    let mut dots = Vec::new();
    let colour = has_colour(&first_rgb, 2);
    // A new view: whole-image detection, colour marker, labelling.
    let t0 = Instant::now();
    for img in &images {
        dots.clear();
        if let Some(levels) = detector.detect(img, &Window::full(img), &mut dots) {
            if colour {
                // The marker's colour is read from the first view's colour image for
                // every frame (the timing is what matters here).
                mark_colour_markers(&first_rgb, img, &levels, &mut dots, MIN_MARKER_EXCESS, 2);
            }
        }
        let _ = layout.order(&dots);
    }
    let detect_label = t0.elapsed().as_secs_f64() / n as f64;
    dots.clear();
    detector.detect(&images[0], &Window::full(&images[0]), &mut dots);
    mark_colour_markers(
        &first_rgb,
        &images[0],
        &crate::vision::threshold::otsu(&crate::vision::threshold::histogram(
            &images[0],
            &Window::full(&images[0]),
        ))
        .expect("a contrasted image"),
        &mut dots,
        MIN_MARKER_EXCESS,
        2,
    );
    let order0 = layout
        .order(&dots)
        .map_err(|e| RenderError::Config(format!("the first frame cannot be labelled: {e}")))?;
    let labelled: Vec<_> = order0.iter().map(|&i| dots[i]).collect();
    let mut tracker = Tracker::new(dot_settings, &labelled);
    // The planned motion: the exact motion of the points between frames.
    let exact = crate::sensing::ProjectedSensor::new(
        scenario.camera.clone(),
        scenario.points.clone(),
        0.0,
        0,
    );
    let px: Vec<_> = poses
        .iter()
        .map(|p| exact.project_exact(p).unwrap_or_default())
        .collect();
    let motions: Vec<Vec<_>> = px
        .windows(2)
        .map(|w| w[1].iter().zip(&w[0]).map(|(b, a)| b - a).collect())
        .collect();
    let t0 = Instant::now();
    let mut tracked = 0;
    for (img, motion) in images.iter().skip(1).zip(&motions) {
        let prior = Prior {
            planned_motion: (motion.len() == labelled.len()).then_some(motion.as_slice()),
            vanishing_line: None,
        };
        if tracker.track(img, &prior).is_err() {
            break;
        }
        let _ = corrected_centres(layout.points(), tracker.dots(), 2);
        tracked += 1;
    }
    let track = t0.elapsed().as_secs_f64() / tracked.max(1) as f64;
    let mut pts = Vec::with_capacity(256);
    let (mut direct, mut robust) = (0.0, 0.0);
    for img in &images {
        dots.clear();
        detector.detect(img, &Window::full(img), &mut dots);
        let t0 = Instant::now();
        for d in dots.iter().take(2) {
            pts.clear();
            rim_points(img, &d.moment_ellipse(), &RimSearch::default(), &mut pts);
            let _ = Conic::fit(&pts, None);
        }
        direct += t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        for d in dots.iter().take(2) {
            pts.clear();
            rim_points(img, &d.moment_ellipse(), &RimSearch::default(), &mut pts);
            let _ = fit_ellipse_robust(
                &pts,
                &RobustFit {
                    iterations: 50,
                    ..Default::default()
                },
            );
        }
        robust += t0.elapsed().as_secs_f64();
    }
    Ok(VisionBench {
        render: renderer.info().to_string(),
        frames: n,
        width: scenario.camera.width,
        height: scenario.camera.height,
        points: scenario.points.len(),
        detect_label_ms: 1e3 * detect_label,
        track_ms: 1e3 * track,
        ellipses_direct_ms: 1e3 * direct / n as f64,
        ellipses_robust_ms: 1e3 * robust / n as f64,
    })
}

/// [`bench_physics`]: the arm's physics alone, per control step.
#[derive(Debug, Clone, Serialize)]
pub struct PhysicsBench {
    pub scenario: String,
    /// The URDF as given in the scenario, resolved.
    pub urdf: String,
    pub joints: Vec<String>,
    /// The move: from the initial view's joints to the goal view's (rad, m).
    pub q_start: Vec<f64>,
    pub q_end: Vec<f64>,
    pub armature: Vec<f64>,
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub effort: Vec<f64>,
    pub control_rate_hz: f64,
    pub pd_rate_hz: f64,
    pub physics_rate_hz: f64,
    pub solver_substeps: usize,
    pub steps: usize,
    /// Duration of the quintic move (s); the arm holds the end for the rest.
    pub move_s: f64,
    /// Per control step (ms), over every step of every repetition.
    pub min_ms: f64,
    pub median_ms: f64,
    /// Physics steps per control step, on average.
    pub physics_steps_per_step: f64,
    /// The PD's tracking over one repetition (deg): largest and RMS `|q_ref − q|` per
    /// joint, and `|q − q_end|` at the end.
    pub max_error_deg: Vec<f64>,
    pub rms_error_deg: Vec<f64>,
    pub final_error_deg: Vec<f64>,
    pub repeats: u32,
}

impl PhysicsBench {
    pub fn report(&self) -> String {
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        format!(
            "{}: {} control steps at {} Hz, PD at {} Hz, physics at {} Hz ({:.2} steps each, {} solver substep(s)), best of {}\n  per control step: {:.4} ms min, {:.4} ms median\n  PD tracking |q_ref − q| (deg): max [{}], rms [{}]; final |q − q_end| [{}]",
            self.scenario,
            self.steps,
            self.control_rate_hz,
            self.pd_rate_hz,
            self.physics_rate_hz,
            self.physics_steps_per_step,
            self.solver_substeps,
            self.repeats,
            self.min_ms,
            self.median_ms,
            fmt(&self.max_error_deg),
            fmt(&self.rms_error_deg),
            fmt(&self.final_error_deg),
        )
    }
}

/// Why [`bench_physics`] cannot run.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsBenchError {
    #[error("{0}: bench physics needs a robot scenario (platform = \"robot\")")]
    NotRobot(String),
    #[error("{0}")]
    World(#[from] crate::robot::WorldError),
    #[error("the arm faulted during the move: {0}")]
    Fault(crate::platform::PlatformFault),
}

/// Time the arm's physics alone (rapier steps, the PD at its rate, the torques) on the
/// scenario's robot: `steps` control steps of `1 / control.rate_hz`, the joint reference
/// moving from the initial view's joints to the goal view's by the quintic time law
/// (4.44) over 80 % of them, then held. The workload `bench/physics_vs_mujoco.py`
/// replays in MuJoCo.
pub fn bench_physics(
    scenario: &Scenario,
    steps: usize,
    repeats: u32,
) -> Result<PhysicsBench, PhysicsBenchError> {
    use crate::planning::QuinticTimeLaw;
    use crate::robot::{JointVector, RobotPlatform};
    let r = scenario
        .robot
        .as_ref()
        .ok_or_else(|| PhysicsBenchError::NotRobot(scenario.name.clone()))?;
    let dt = 1.0 / scenario.control().rate_hz;
    let steps = steps.max(1);
    let move_s = 0.8 * steps as f64 * dt;
    let law = QuinticTimeLaw::new(move_s).expect("a positive duration");
    let (q0, q1) = (&r.q_initial, &r.q_goal);
    let reference = |t: f64| -> (JointVector, JointVector) {
        let t = t.min(move_s);
        (q0 + (q1 - q0) * law.s(t), (q1 - q0) * law.s_dot(t))
    };
    let mut times = Vec::with_capacity(steps * repeats.max(1) as usize);
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let mut arm = RobotPlatform::new(r.config.clone(), q0)?;
        for i in 0..steps {
            // The reference at the step's start, moving at the mean rate over the step.
            let (q_a, _) = reference(i as f64 * dt);
            let (q_b, _) = reference((i + 1) as f64 * dt);
            let rate = (&q_b - &q_a) / dt;
            let start = Instant::now();
            arm.follow(&q_a, &rate, dt)
                .map_err(PhysicsBenchError::Fault)?;
            times.push(start.elapsed().as_secs_f64());
        }
        last = Some(arm);
    }
    let arm = last.expect("at least one repetition");
    times.sort_by(f64::total_cmp);
    let tracking = arm.tracking();
    let q = arm.joint_positions();
    let cfg = &r.config;
    let gains = arm.gains();
    let v = |x: &JointVector| x.as_slice().to_vec();
    Ok(PhysicsBench {
        scenario: scenario.name.clone(),
        urdf: cfg.model.file.display().to_string(),
        joints: cfg.model.joints.iter().map(|j| j.name.clone()).collect(),
        q_start: v(q0),
        q_end: v(q1),
        armature: v(&cfg.armature),
        kp: v(&gains.kp),
        kd: v(&gains.kd),
        effort: v(&gains.effort),
        control_rate_hz: scenario.control().rate_hz,
        pd_rate_hz: cfg.pd_rate_hz,
        physics_rate_hz: cfg.physics_rate_hz,
        solver_substeps: cfg.solver_substeps,
        steps,
        move_s,
        min_ms: 1e3 * times[0],
        median_ms: 1e3 * times[times.len() / 2],
        physics_steps_per_step: tracking.physics_steps as f64 / steps as f64,
        max_error_deg: tracking.max_error_deg.clone(),
        rms_error_deg: tracking.rms_error_deg.clone(),
        final_error_deg: (&q - q1).iter().map(|e| e.abs().to_degrees()).collect(),
        repeats: repeats.max(1),
    })
}
