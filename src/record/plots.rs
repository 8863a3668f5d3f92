//! The thesis' figure set for a run, written to `DIR/plots/` as SVG and PNG:
//!
//! | file | thesis | what |
//! |---|---|---|
//! | `image_trajectories` | Figs. 6.1, 6.6, 6.71 | planned (dashed) and executed image trajectories, initial (○) and goal (×) views numbered, image bounds |
//! | `twist` | Figs. 6.4–6.5 | camera twist `v` (m/s) and `ω` (rad/s) vs time |
//! | `image_error` | Fig. 6.3a | image error components `p − p_d` (px) vs time, a colour per point (u solid, v dashed) |
//! | `error_norm` | — | RMS of `p − p_d` over the points (px) on a log scale, with the stop threshold `stop.image_rms_px` |
//! | `pose_error` | (6.6)–(6.7) | the camera's pose error against its goal pose from the ground truth: translation (mm), rotation angle (deg), vs time |
//! | `depth_error` | Fig. 6.3b | depth estimation errors `Z − Ẑ` (m) vs time |
//! | `camera_path` | Figs. 6.2, 6.73 | planned path (scaled by the true `d_i`) and actual camera path, in the target frame, equal scale, camera triads (x red, y green, z blue) along the path, start and goal marked |
//! | `joints` | — | joint positions and references, positions within their limits, tracking error `q_ref − q`, torques vs time (runs with joint data only) |
//! | `monte_carlo` | Fig. 6.18 | positioning error vs pixel noise σ: mean and ±1 std bars ([`write_monte_carlo_plot`]) |
//!
//! With a comparison run (`servocell run --compare-no-plan`: the same task by plain
//! IBVS, `x_d = x_f`), `image_trajectories`, `error_norm`, `pose_error` and
//! `camera_path` overlay it.

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use super::figure::{Figure, Label, Panel, Panel3, PanelKind, Series, Series3, Style, PALETTE};
use crate::observe::JointStates;
use crate::observe::PlannedPaths;
use crate::outcome::StepRecord;
use crate::scenario::Scenario;

const PLANNED: RGBColor = RGBColor(31, 119, 180);
const EXECUTED: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(90, 90, 90);
/// The plain-IBVS comparison run.
const COMPARED: RGBColor = RGBColor(148, 103, 189);
/// Camera triads: x, y, z.
const TRIAD: [RGBColor; 3] = [
    RGBColor(220, 30, 30),
    RGBColor(30, 160, 30),
    RGBColor(30, 60, 220),
];
/// Camera triads drawn along the actual path (besides its start and end).
const TRIADS: usize = 8;
/// The most points of a time series drawn (longer traces are sampled evenly).
const MAX_PLOT_POINTS: usize = 4000;
/// Samples of the planned trajectories.
const SAMPLES: usize = 301;

/// Everything a run's figures are drawn from.
#[derive(Debug, Clone, Copy)]
pub struct RunPlotInput<'a> {
    pub scenario: &'a Scenario,
    pub trace: &'a [StepRecord],
    /// The plan, when the run had one.
    pub plan: Option<&'a dyn PlannedPaths>,
    /// The pixels of the off-line initial and goal views.
    pub views: Option<[&'a [nalgebra::Vector2<f64>]; 2]>,
    /// `(t, joint states)` per step, when the platform has joints.
    pub joints: &'a [(f64, JointStates)],
    /// The trace of the same task by plain IBVS, overlaid when given.
    pub compare: Option<&'a [StepRecord]>,
}

/// Every `k`-th step so that at most [`MAX_PLOT_POINTS`] remain, and the last.
fn sampled<T>(items: &[T]) -> impl Iterator<Item = &T> {
    let k = items.len().div_ceil(MAX_PLOT_POINTS).max(1);
    let last = items.len().saturating_sub(1);
    items
        .iter()
        .enumerate()
        .filter(move |(i, _)| i % k == 0 || *i == last)
        .map(|(_, x)| x)
}

/// Write the run's figures to `dir`; returns the files written.
pub fn write_run_plots(dir: &Path, input: &RunPlotInput<'_>) -> std::io::Result<Vec<PathBuf>> {
    let mut figures = vec![
        image_trajectories(input),
        twist(input.trace),
        image_error(input.trace),
        error_norm(input),
        pose_error(input),
        depth_error(input.trace),
        camera_path(input),
    ];
    if !input.joints.is_empty() {
        figures.push(joints(input));
    }
    let mut files = Vec::new();
    for f in &figures {
        files.extend(f.write(dir)?);
    }
    Ok(files)
}

/// One named curve of a time panel: its label and how to read it from a step.
type Curve<'a> = (String, Box<dyn Fn(&StepRecord) -> f64 + 'a>);

fn time_panel(title: &str, y_label: &str, trace: &[StepRecord], series: Vec<Curve<'_>>) -> Panel {
    Panel {
        title: title.to_owned(),
        x_label: "t [s]".to_owned(),
        y_label: y_label.to_owned(),
        series: series
            .into_iter()
            .enumerate()
            .map(|(i, (label, f))| {
                Series::new(
                    label,
                    sampled(trace).map(|r| (r.time_s, f(r))).collect(),
                    Style::Line,
                    PALETTE[i % PALETTE.len()],
                )
            })
            .collect(),
        ..Panel::default()
    }
}

/// Figs. 6.1 / 6.6 / 6.71.
fn image_trajectories(input: &RunPlotInput<'_>) -> Figure {
    let cam = &input.scenario.camera;
    let (w, h) = (cam.width as f64, cam.height as f64);
    let mut series = vec![Series::new(
        "image bounds",
        vec![
            (0.0, 0.0),
            (w - 1.0, 0.0),
            (w - 1.0, h - 1.0),
            (0.0, h - 1.0),
            (0.0, 0.0),
        ],
        Style::Line,
        GREY,
    )];
    let n = input
        .trace
        .first()
        .map(|r| r.measured_px.len())
        .or(input.plan.map(|p| p.point_count()))
        .unwrap_or(0);
    // Drawn after the executed trajectories, so that the dashes stay visible on top.
    let mut planned = Vec::new();
    if let Some(plan) = input.plan {
        let tf = plan.duration();
        let mut paths = vec![Vec::with_capacity(SAMPLES); n];
        for i in 0..SAMPLES {
            let t = tf * i as f64 / (SAMPLES - 1) as f64;
            for (j, p) in plan.pixels(t).iter().enumerate() {
                paths[j].push((p.x, p.y));
            }
        }
        for (j, p) in paths.into_iter().enumerate() {
            planned.push(Series::new(
                if j == 0 { "planned" } else { "" },
                p,
                Style::Dashed,
                PLANNED,
            ));
        }
    }
    if let Some(other) = input.compare {
        let m = other.first().map_or(0, |r| r.measured_px.len());
        for j in 0..m {
            let pts = sampled(other)
                .map(|r| (r.measured_px[j][0], r.measured_px[j][1]))
                .collect();
            series.push(Series::new(
                if j == 0 { "plain IBVS" } else { "" },
                pts,
                Style::Line,
                COMPARED,
            ));
        }
    }
    for j in 0..n {
        let pts = sampled(input.trace)
            .map(|r| (r.measured_px[j][0], r.measured_px[j][1]))
            .collect();
        series.push(Series::new(
            if j == 0 { "executed" } else { "" },
            pts,
            Style::Line,
            EXECUTED,
        ));
    }
    series.extend(planned);
    // Point numbers at the initial and goal views (or the first and last steps).
    let mut texts = Vec::new();
    let ends: Option<[Vec<(f64, f64)>; 2]> = match input.views {
        Some([i, g]) => Some([
            i.iter().map(|p| (p.x, p.y)).collect(),
            g.iter().map(|p| (p.x, p.y)).collect(),
        ]),
        None => input.trace.first().zip(input.trace.last()).map(|(a, b)| {
            [
                a.measured_px.iter().map(|p| (p[0], p[1])).collect(),
                b.measured_px.iter().map(|p| (p[0], p[1])).collect(),
            ]
        }),
    };
    for (k, pts) in ends.iter().flatten().enumerate() {
        let color = if k == 0 {
            RGBColor(0, 0, 0)
        } else {
            RGBColor(0, 120, 0)
        };
        for (j, p) in pts.iter().enumerate() {
            texts.push(Label {
                at: (p.0 + 8.0, p.1 - 8.0),
                text: j.to_string(),
                color,
            });
        }
    }
    if let Some([initial, goal]) = input.views {
        let pts = |v: &[nalgebra::Vector2<f64>]| v.iter().map(|p| (p.x, p.y)).collect::<Vec<_>>();
        series.push(Series::new(
            "initial view",
            pts(initial),
            Style::Markers(5),
            RGBColor(0, 0, 0),
        ));
        series.push(Series::new(
            "goal view",
            pts(goal),
            Style::Crosses(6),
            RGBColor(0, 150, 0),
        ));
    }
    Figure {
        name: "image_trajectories".into(),
        title: format!("{}: image trajectories", input.scenario.name),
        columns: 1,
        panel_size: (820, 640),
        panels: vec![PanelKind::Plot(Panel {
            title: String::new(),
            x_label: "u [px]".into(),
            y_label: "v [px]".into(),
            series,
            x_range: Some((-0.05 * w, 1.05 * w)),
            y_range: Some((-0.05 * h, 1.05 * h)),
            y_down: true,
            texts,
            ..Panel::default()
        })],
    }
}

/// Figs. 6.4–6.5.
fn twist(trace: &[StepRecord]) -> Figure {
    let comp = |names: [&str; 3], off: usize| -> Vec<Curve<'static>> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let f: Box<dyn Fn(&StepRecord) -> f64> =
                    Box::new(move |r: &StepRecord| r.twist[off + i]);
                (n.to_string(), f)
            })
            .collect()
    };
    Figure {
        name: "twist".into(),
        title: "camera twist".into(),
        columns: 1,
        panel_size: (820, 320),
        panels: vec![
            PanelKind::Plot(time_panel(
                "translational velocity",
                "v [m/s]",
                trace,
                comp(["vx", "vy", "vz"], 0),
            )),
            PanelKind::Plot(time_panel(
                "angular velocity",
                "ω [rad/s]",
                trace,
                comp(["ωx", "ωy", "ωz"], 3),
            )),
        ],
    }
}

/// Fig. 6.3a: a colour per point, `u` solid, `v` dashed.
fn image_error(trace: &[StepRecord]) -> Figure {
    let n = trace.first().map(|r| r.measured_px.len()).unwrap_or(0);
    let mut series = Vec::new();
    for j in 0..n {
        for (c, style) in [Style::Line, Style::Dashed].into_iter().enumerate() {
            let pts = sampled(trace)
                .map(|r| (r.time_s, r.measured_px[j][c] - r.planned_px[j][c]))
                .collect();
            let label = if c == 0 {
                format!("point {j}")
            } else {
                String::new()
            };
            series.push(Series::new(label, pts, style, PALETTE[j % PALETTE.len()]));
        }
    }
    Figure {
        name: "image_error".into(),
        title: "image error p − p_d (solid: u, dashed: v)".into(),
        columns: 1,
        panel_size: (820, 420),
        panels: vec![PanelKind::Plot(Panel {
            x_label: "t [s]".into(),
            y_label: "e [px]".into(),
            series,
            ..Panel::default()
        })],
    }
}

/// A number as a reader writes it: `0.05`, `1e-4`, `1e-300`.
fn short_number(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e5) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// RMS of `p − p_d` over the points (px).
fn rms_error(r: &StepRecord) -> f64 {
    let n = r.measured_px.len().max(1) as f64;
    let sum: f64 = r
        .measured_px
        .iter()
        .zip(&r.planned_px)
        .map(|(m, d)| (m[0] - d[0]).powi(2) + (m[1] - d[1]).powi(2))
        .sum();
    (sum / n).sqrt()
}

/// The image error norm on a log scale with the stop threshold.
fn error_norm(input: &RunPlotInput<'_>) -> Figure {
    let mut series = vec![Series::new(
        "planned (p_d = x_d(t))",
        sampled(input.trace)
            .map(|r| (r.time_s, rms_error(r)))
            .collect(),
        Style::Line,
        EXECUTED,
    )];
    if let Some(other) = input.compare {
        series.push(Series::new(
            "plain IBVS (p_d = x_f)",
            sampled(other).map(|r| (r.time_s, rms_error(r))).collect(),
            Style::Line,
            COMPARED,
        ));
    }
    let end = input
        .trace
        .iter()
        .chain(input.compare.into_iter().flatten())
        .map(|r| r.time_s)
        .fold(0.0, f64::max);
    let threshold = input.scenario.file.stop.image_rms_px;
    // A threshold more than 16 decades below the largest error is out of reach: named
    // in the title instead of stretching the axis.
    let largest = series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let drawn = largest == 0.0 || threshold >= largest * 1e-16;
    let mut title = "image error: RMS of p − p_d over the points".to_owned();
    if drawn {
        series.push(Series::new(
            format!("stop threshold {} px", short_number(threshold)),
            vec![(0.0, threshold), (end, threshold)],
            Style::Dashed,
            GREY,
        ));
    } else {
        title.push_str(&format!(
            " (stop threshold {} px, off the scale)",
            short_number(threshold)
        ));
    }
    Figure {
        name: "error_norm".into(),
        title,
        columns: 1,
        panel_size: (820, 420),
        panels: vec![PanelKind::Plot(Panel {
            x_label: "t [s]".into(),
            y_label: "RMS error [px]".into(),
            series,
            y_log: true,
            ..Panel::default()
        })],
    }
}

/// The camera's pose error against its goal pose (ground truth): translation (mm)
/// and the angle of the relative rotation (deg), (6.6)–(6.7) along the run.
fn pose_error(input: &RunPlotInput<'_>) -> Figure {
    let goal = input.scenario.target_from_goal;
    let errors = |trace: &[StepRecord]| -> [Vec<(f64, f64)>; 2] {
        let mut t = Vec::new();
        let mut a = Vec::new();
        for r in sampled(trace) {
            let p = r.target_from_camera;
            t.push((
                r.time_s,
                1e3 * (goal.translation.vector - p.translation.vector).norm(),
            ));
            a.push((
                r.time_s,
                (goal.rotation.inverse() * p.rotation).angle().to_degrees(),
            ));
        }
        [t, a]
    };
    let [t, a] = errors(input.trace);
    let mut translation = vec![Series::new("planned", t, Style::Line, EXECUTED)];
    let mut rotation = vec![Series::new("planned", a, Style::Line, EXECUTED)];
    if let Some(other) = input.compare {
        let [t, a] = errors(other);
        translation.push(Series::new("plain IBVS", t, Style::Line, COMPARED));
        rotation.push(Series::new("plain IBVS", a, Style::Line, COMPARED));
    }
    let panel = |title: &str, y: &str, series| {
        PanelKind::Plot(Panel {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: y.into(),
            series,
            ..Panel::default()
        })
    };
    Figure {
        name: "pose_error".into(),
        title: "camera pose error against the goal pose (ground truth)".into(),
        columns: 1,
        panel_size: (820, 340),
        panels: vec![
            panel("translation ‖t_goal − t‖", "[mm]", translation),
            panel("rotation angle of R_goalᵀ R", "[deg]", rotation),
        ],
    }
}

/// Fig. 6.3b.
fn depth_error(trace: &[StepRecord]) -> Figure {
    let n = trace.first().map(|r| r.depth_true.len()).unwrap_or(0);
    let series = (0..n)
        .map(|j| {
            let f: Box<dyn Fn(&StepRecord) -> f64> =
                Box::new(move |r: &StepRecord| r.depth_true[j] - r.depth_estimates[j]);
            (format!("Z{j} − Ẑ{j}"), f)
        })
        .collect();
    Figure {
        name: "depth_error".into(),
        title: "depth estimation error".into(),
        columns: 1,
        panel_size: (820, 420),
        panels: vec![PanelKind::Plot(time_panel("", "Z − Ẑ [m]", trace, series))],
    }
}

/// Figs. 6.2 / 6.73, in the target frame T.
fn camera_path(input: &RunPlotInput<'_>) -> Figure {
    let sc = input.scenario;
    let xyz = |m: &nalgebra::Isometry3<f64>| {
        let t = m.translation.vector;
        (t.x, t.y, t.z)
    };
    let mut series = Vec::new();
    if let Some(plan) = input.plan {
        let pts = (0..SAMPLES)
            .map(|i| {
                let s = i as f64 / (SAMPLES - 1) as f64;
                xyz(&plan.target_from_planned_camera(s))
            })
            .collect();
        series.push(Series3 {
            label: "planned (× true d_i)".into(),
            points: pts,
            line: true,
            color: PLANNED,
        });
    }
    series.push(Series3 {
        label: "actual".into(),
        points: sampled(input.trace)
            .map(|r| xyz(&r.target_from_camera))
            .collect(),
        line: true,
        color: EXECUTED,
    });
    if let Some(other) = input.compare {
        series.push(Series3 {
            label: "plain IBVS".into(),
            points: sampled(other).map(|r| xyz(&r.target_from_camera)).collect(),
            line: true,
            color: COMPARED,
        });
    }
    series.push(Series3 {
        label: "target points".into(),
        points: sc.points.iter().map(|p| (p.x, p.y, p.z)).collect(),
        line: false,
        color: RGBColor(0, 0, 0),
    });
    series.push(Series3 {
        label: "start".into(),
        points: vec![xyz(&sc.target_from_initial)],
        line: false,
        color: RGBColor(255, 127, 14),
    });
    series.push(Series3 {
        label: "goal".into(),
        points: vec![xyz(&sc.target_from_goal)],
        line: false,
        color: RGBColor(44, 160, 44),
    });
    // Camera triads: at the start and goal poses and along the actual path, their
    // length a tenth of the scene's extent.
    let mut extent: f64 = 0.0;
    let all = series.iter().flat_map(|s| s.points.iter());
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for q in all {
        for (k, v) in [q.0, q.1, q.2].into_iter().enumerate() {
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    }
    for k in 0..3 {
        extent = extent.max(hi[k] - lo[k]);
    }
    let len = 0.1 * extent.max(1e-3);
    let mut poses = vec![sc.target_from_initial, sc.target_from_goal];
    let steps = input.trace.len();
    for i in 1..=TRIADS {
        if steps > 1 {
            let k = (i * (steps - 1)) / (TRIADS + 1);
            poses.push(input.trace[k].target_from_camera);
        }
    }
    let mut segments = Vec::new();
    for pose in &poses {
        let o = pose.translation.vector;
        for (k, color) in TRIAD.iter().enumerate() {
            let axis = pose.rotation * nalgebra::Vector3::ith(k, len);
            let e = o + axis;
            segments.push(([(o.x, o.y, o.z), (e.x, e.y, e.z)], *color));
        }
    }
    let texts = vec![
        (
            xyz(&sc.target_from_initial),
            "  start".to_owned(),
            RGBColor(200, 90, 0),
        ),
        (
            xyz(&sc.target_from_goal),
            "  goal".to_owned(),
            RGBColor(20, 120, 20),
        ),
    ];
    Figure {
        name: "camera_path".into(),
        title: format!(
            "{}: camera path in T [m], triads x/y/z red/green/blue",
            sc.name
        ),
        columns: 1,
        panel_size: (820, 720),
        panels: vec![PanelKind::Plot3(Panel3 {
            title: String::new(),
            labels: ["x [m]".into(), "y [m]".into(), "z [m]".into()],
            series,
            segments,
            texts,
        })],
    }
}

/// Joint positions with their references and limits, the tracking error and the
/// torques.
fn joints(input: &RunPlotInput<'_>) -> Figure {
    let joints = input.joints;
    let names = joints
        .first()
        .map(|j| j.1.names.clone())
        .unwrap_or_default();
    let model = input.scenario.robot.as_ref().map(|r| &r.config.model);
    let limit = |i: usize| {
        model
            .and_then(|m| m.joints.get(i))
            .map(|j| (j.lower, j.upper))
    };
    let samples: Vec<&(f64, JointStates)> = sampled(joints).collect();
    let curve = |i: usize, f: &dyn Fn(&JointStates, usize) -> f64| -> Vec<(f64, f64)> {
        samples.iter().map(|(t, j)| (*t, f(j, i))).collect()
    };
    let at = |v: &Vec<f64>, i: usize| v.get(i).copied().unwrap_or(f64::NAN);
    let mut positions = Vec::new();
    let mut within = Vec::new();
    let mut tracking = Vec::new();
    let mut torques = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        positions.push(Series::new(
            name.clone(),
            curve(i, &|j, i| at(&j.position, i)),
            Style::Line,
            color,
        ));
        positions.push(Series::new(
            "",
            curve(i, &|j, i| at(&j.reference, i)),
            Style::Dashed,
            color,
        ));
        if let Some((lo, hi)) = limit(i).filter(|l| l.0.is_finite() && l.1.is_finite()) {
            within.push(Series::new(
                name.clone(),
                curve(i, &|j, i| (at(&j.position, i) - lo) / (hi - lo)),
                Style::Line,
                color,
            ));
        }
        tracking.push(Series::new(
            name.clone(),
            curve(i, &|j, i| 1e3 * (at(&j.reference, i) - at(&j.position, i))),
            Style::Line,
            color,
        ));
        torques.push(Series::new(
            name.clone(),
            curve(i, &|j, i| at(&j.torque, i)),
            Style::Line,
            color,
        ));
    }
    let panel = |title: &str, y: &str, series, y_range| {
        PanelKind::Plot(Panel {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: y.into(),
            series,
            y_range,
            ..Panel::default()
        })
    };
    let mut panels = vec![panel(
        "positions (dashed: references)",
        "q [rad]",
        positions,
        None,
    )];
    if !within.is_empty() {
        panels.push(panel(
            "positions within their limits (0: lower, 1: upper)",
            "(q − q_min) / (q_max − q_min)",
            within,
            Some((-0.02, 1.02)),
        ));
    }
    panels.push(panel(
        "PD tracking error q_ref − q",
        "[mrad]",
        tracking,
        None,
    ));
    panels.push(panel("torques", "τ [N·m]", torques, None));
    Figure {
        name: "joints".into(),
        title: "joints".into(),
        columns: 1,
        panel_size: (820, 320),
        panels,
    }
}

/// One noise level of a Monte Carlo sweep (Fig. 6.18): mean and standard deviation
/// of the positioning errors over the trials.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarloPoint {
    /// Pixel noise σ (px).
    pub sigma_px: f64,
    pub translation_mean: f64,
    pub translation_std: f64,
    pub rotation_mean: f64,
    pub rotation_std: f64,
}

/// Fig. 6.18: positioning error vs noise σ, mean as a polyline and ±1 std as vertical
/// bars; (a) translational error in `translation_unit`, (b) rotational error in
/// `rotation_unit` (e.g. `"mm"`, `"deg"`, or `"%"` of the ground-truth displacement as
/// in the thesis). Writes `dir/monte_carlo.svg` and `.png`.
pub fn write_monte_carlo_plot(
    dir: &Path,
    points: &[MonteCarloPoint],
    translation_unit: &str,
    rotation_unit: &str,
) -> std::io::Result<[PathBuf; 2]> {
    let panel = |title: &str,
                 unit: &str,
                 mean: fn(&MonteCarloPoint) -> f64,
                 std: fn(&MonteCarloPoint) -> f64| {
        PanelKind::Plot(Panel {
            title: title.into(),
            x_label: "pixel noise σ [px]".into(),
            y_label: format!("error [{unit}]"),
            series: vec![Series::new(
                "mean ± std",
                points.iter().map(|p| (p.sigma_px, mean(p))).collect(),
                Style::ErrorBars(points.iter().map(std).collect()),
                PLANNED,
            )],
            ..Panel::default()
        })
    };
    Figure {
        name: "monte_carlo".into(),
        title: "positioning error vs noise".into(),
        columns: 2,
        panel_size: (560, 420),
        panels: vec![
            panel(
                "(a) translational error",
                translation_unit,
                |p| p.translation_mean,
                |p| p.translation_std,
            ),
            panel(
                "(b) rotational error",
                rotation_unit,
                |p| p.rotation_mean,
                |p| p.rotation_std,
            ),
        ],
    }
    .write(dir)
}

/// Collects the joint states of every step for [`write_run_plots`].
#[derive(Debug, Clone, Default)]
pub struct JointLog(pub Vec<(f64, JointStates)>);

impl crate::observe::RunObserver for JointLog {
    fn on_step(&mut self, step: &StepRecord, extras: &crate::observe::StepExtras<'_>) {
        if let Some(j) = extras.joints {
            self.0.push((step.time_s, j.clone()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_as_a_reader_writes_them() {
        assert_eq!(short_number(0.05), "0.05");
        assert_eq!(short_number(1e-4), "1e-4");
        assert_eq!(short_number(1e-300), "1e-300");
        assert_eq!(short_number(2.0), "2");
    }

    #[test]
    fn long_traces_are_sampled_to_the_bound_and_keep_their_last_step() {
        let items: Vec<usize> = (0..10_001).collect();
        let kept: Vec<usize> = sampled(&items).copied().collect();
        assert!(kept.len() <= MAX_PLOT_POINTS + 1);
        assert_eq!(kept[0], 0);
        assert_eq!(*kept.last().unwrap(), 10_000);
        let short: Vec<usize> = sampled(&items[..50]).copied().collect();
        assert_eq!(short, items[..50].to_vec());
    }
}
