//! The thesis' figure set for a run, written to `DIR/plots/` as SVG and PNG:
//!
//! | file | thesis | what |
//! |---|---|---|
//! | `image_trajectories` | Figs. 6.1, 6.6, 6.71 | planned (dashed) and executed image trajectories, initial (○) and goal (×) views, image bounds |
//! | `twist` | Figs. 6.4–6.5 | camera twist `v` (m/s) and `ω` (rad/s) vs time |
//! | `image_error` | Fig. 6.3a | image error components `p − p_d` (px) vs time |
//! | `depth_error` | Fig. 6.3b | depth estimation errors `Z − Ẑ` (m) vs time |
//! | `camera_path` | Figs. 6.2, 6.73 | planned path (scaled by the true `d_i`) and actual camera path, in the target frame |
//! | `joints` | — | joint positions, references and torques vs time (runs with joint data only) |
//! | `monte_carlo` | Fig. 6.18 | positioning error vs pixel noise σ: mean and ±1 std bars ([`write_monte_carlo_plot`]) |

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use super::figure::{Figure, Panel, Panel3, PanelKind, Series, Series3, Style, PALETTE};
use crate::observe::JointStates;
use crate::observe::PlannedPaths;
use crate::outcome::StepRecord;
use crate::scenario::Scenario;

const PLANNED: RGBColor = RGBColor(31, 119, 180);
const EXECUTED: RGBColor = RGBColor(214, 39, 40);
const GREY: RGBColor = RGBColor(90, 90, 90);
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
}

/// Write the run's figures to `dir`; returns the files written.
pub fn write_run_plots(dir: &Path, input: &RunPlotInput<'_>) -> std::io::Result<Vec<PathBuf>> {
    let mut figures = vec![
        image_trajectories(input),
        twist(input.trace),
        image_error(input.trace),
        depth_error(input.trace),
        camera_path(input),
    ];
    if !input.joints.is_empty() {
        figures.push(joints(input.joints));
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
                    trace.iter().map(|r| (r.time_s, f(r))).collect(),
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
    for j in 0..n {
        let pts = input
            .trace
            .iter()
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

/// Fig. 6.3a.
fn image_error(trace: &[StepRecord]) -> Figure {
    let n = trace.first().map(|r| r.measured_px.len()).unwrap_or(0);
    let mut series: Vec<Curve<'static>> = Vec::new();
    for j in 0..n {
        for (c, name) in ["u", "v"].iter().enumerate() {
            series.push((
                format!("e{name}{j}"),
                Box::new(move |r: &StepRecord| r.measured_px[j][c] - r.planned_px[j][c]),
            ));
        }
    }
    Figure {
        name: "image_error".into(),
        title: "image error p − p_d".into(),
        columns: 1,
        panel_size: (820, 420),
        panels: vec![PanelKind::Plot(time_panel("", "e [px]", trace, series))],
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
    let mut series = Vec::new();
    if let Some(plan) = input.plan {
        let pts = (0..SAMPLES)
            .map(|i| {
                let s = i as f64 / (SAMPLES - 1) as f64;
                let p = plan.target_from_planned_camera(s).translation.vector;
                (p.x, p.y, p.z)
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
        points: input
            .trace
            .iter()
            .map(|r| {
                let t = r.target_from_camera.translation.vector;
                (t.x, t.y, t.z)
            })
            .collect(),
        line: true,
        color: EXECUTED,
    });
    series.push(Series3 {
        label: "target".into(),
        points: sc.points.iter().map(|p| (p.x, p.y, p.z)).collect(),
        line: false,
        color: RGBColor(0, 0, 0),
    });
    let at = |m: &nalgebra::Isometry3<f64>| {
        let t = m.translation.vector;
        vec![(t.x, t.y, t.z)]
    };
    series.push(Series3 {
        label: "initial".into(),
        points: at(&sc.target_from_initial),
        line: false,
        color: RGBColor(255, 127, 14),
    });
    series.push(Series3 {
        label: "goal".into(),
        points: at(&sc.target_from_goal),
        line: false,
        color: RGBColor(44, 160, 44),
    });
    Figure {
        name: "camera_path".into(),
        title: format!("{}: camera path in the target frame [m]", sc.name),
        columns: 1,
        panel_size: (820, 720),
        panels: vec![PanelKind::Plot3(Panel3 {
            title: String::new(),
            labels: ["x [m]".into(), "y [m]".into(), "z [m]".into()],
            series,
        })],
    }
}

fn joints(joints: &[(f64, JointStates)]) -> Figure {
    let names = joints
        .first()
        .map(|j| j.1.names.clone())
        .unwrap_or_default();
    let panel = |title: &str, y: &str, get: fn(&JointStates) -> &Vec<f64>, dashed_ref: bool| {
        let mut series = Vec::new();
        for (i, name) in names.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let pts = joints
                .iter()
                .map(|(t, j)| (*t, get(j).get(i).copied().unwrap_or(f64::NAN)))
                .collect();
            series.push(Series::new(name.clone(), pts, Style::Line, color));
            if dashed_ref {
                let pts = joints
                    .iter()
                    .map(|(t, j)| (*t, j.reference.get(i).copied().unwrap_or(f64::NAN)))
                    .collect();
                series.push(Series::new("", pts, Style::Dashed, color));
            }
        }
        PanelKind::Plot(Panel {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: y.into(),
            series,
            ..Panel::default()
        })
    };
    Figure {
        name: "joints".into(),
        title: "joints".into(),
        columns: 1,
        panel_size: (820, 360),
        panels: vec![
            panel(
                "positions (dashed: references)",
                "q [rad]",
                |j| &j.position,
                true,
            ),
            panel("torques", "τ [N·m]", |j| &j.torque, false),
        ],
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
