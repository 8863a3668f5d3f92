//! The plots of a sweep, against each numeric bin column `x` (a parameter, or a task
//! bin at its middle): `success_vs_<x>` (the % of trials that converged) and
//! `error_vs_<x>` (the median final translation and rotation errors of the trials with
//! a final pose, log scale) and `retreat_vs_<x>` (the median `retreat_m`), one curve per arm and per value of the non-numeric bins
//! (the rotation axis), pooled over the other bins; and, for a coaxial target swept
//! over one parameter, the Fig. 6.18 plot `monte_carlo` (thesis §6.1.2.2) per arm.

use std::path::{Path, PathBuf};

use super::aggregate::{aggregate, ErrorStats};
use super::TrialResult;
use crate::record::figure::{Figure, Panel, PanelKind, Series, Style, PALETTE};

/// The numeric bin columns of `rows` (every row's value a number or a `lo..hi` bin).
fn numeric_columns(rows: &[TrialResult]) -> Vec<usize> {
    let Some(first) = rows.first() else {
        return Vec::new();
    };
    (0..first.columns.bins.len())
        .filter(|&i| {
            rows.iter()
                .all(|r| super::task::column_number(&r.bins[i]).is_some())
        })
        .collect()
}

/// The curve of a row: its arm and its non-numeric bins.
fn curve_of(r: &TrialResult, numeric: &[usize]) -> String {
    let mut parts = vec![r.arm.clone()];
    parts.extend(
        r.bins
            .iter()
            .enumerate()
            .filter(|(i, _)| !numeric.contains(i))
            .map(|(i, v)| format!("{} {v}", r.columns.bins[i])),
    );
    parts.join(", ")
}

/// The rows of one curve, by `x`.
type CurveRows<'a> = Vec<(f64, Vec<&'a TrialResult>)>;

/// Per curve (in order of appearance), the points `(x, y)` of `y(rows at x)`.
fn curves(
    rows: &[TrialResult],
    column: usize,
    numeric: &[usize],
    y: &dyn Fn(&[&TrialResult]) -> f64,
) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut out: Vec<(String, CurveRows)> = Vec::new();
    for r in rows {
        let c = curve_of(r, numeric);
        let x = super::task::column_number(&r.bins[column]).expect("a numeric column");
        let i = match out.iter().position(|(n, _)| *n == c) {
            Some(i) => i,
            None => {
                out.push((c, Vec::new()));
                out.len() - 1
            }
        };
        match out[i].1.iter_mut().find(|(v, _)| *v == x) {
            Some((_, m)) => m.push(r),
            None => out[i].1.push((x, vec![r])),
        }
    }
    out.into_iter()
        .map(|(c, mut pts)| {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let p = pts
                .iter()
                .map(|(x, m)| (*x, y(m)))
                .filter(|(_, y)| y.is_finite())
                .collect();
            (c, p)
        })
        .collect()
}

fn panel(
    title: &str,
    x: &str,
    y: &str,
    curves: Vec<(String, Vec<(f64, f64)>)>,
    log: bool,
) -> PanelKind {
    PanelKind::Plot(Panel {
        title: title.into(),
        x_label: x.into(),
        y_label: y.into(),
        series: curves
            .into_iter()
            .enumerate()
            .map(|(k, (label, pts))| {
                Series::new(label, pts, Style::Line, PALETTE[k % PALETTE.len()])
            })
            .collect(),
        y_log: log,
        ..Panel::default()
    })
}

fn median_of(m: &[&TrialResult], measure: &str) -> f64 {
    let x: Vec<f64> = m
        .iter()
        .filter(|r| r.has_final_pose())
        .map(|r| r.measure(measure))
        .filter(|x| x.is_finite())
        .collect();
    ErrorStats::of(&x).median
}

/// Write every plot of `rows` into `dir`; the files written.
pub fn write_plots(dir: &Path, rows: &[TrialResult]) -> std::io::Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let numeric = numeric_columns(rows);
    for &c in &numeric {
        let name = &rows[0].columns.bins[c];
        let success = curves(rows, c, &numeric, &|m| {
            100.0 * m.iter().filter(|r| r.status == "converged").count() as f64 / m.len() as f64
        });
        let fig = Figure {
            name: format!("success_vs_{name}"),
            title: format!("converged trials against {name}"),
            panels: vec![panel("", name, "converged [%]", success, false)],
            columns: 1,
            panel_size: (720, 480),
        };
        written.extend(fig.write(dir)?);
        let t = curves(rows, c, &numeric, &|m| median_of(m, "translation_error_mm"));
        let r = curves(rows, c, &numeric, &|m| median_of(m, "rotation_error_deg"));
        let fig = Figure {
            name: format!("error_vs_{name}"),
            title: format!("final error against {name} (median, trials with a final pose)"),
            panels: vec![
                panel("(a) translation", name, "error [mm]", t, true),
                panel("(b) rotation", name, "error [deg]", r, true),
            ],
            columns: 2,
            panel_size: (560, 420),
        };
        written.extend(fig.write(dir)?);
        if rows[0].columns.measures.iter().any(|m| m == "retreat_m") {
            let retreat = curves(rows, c, &numeric, &|m| {
                let x: Vec<f64> = m
                    .iter()
                    .map(|r| r.measure("retreat_m"))
                    .filter(|x| x.is_finite())
                    .collect();
                ErrorStats::of(&x).median
            });
            let fig = Figure {
                name: format!("retreat_vs_{name}"),
                title: format!("retreat against {name} (median)"),
                panels: vec![panel("", name, "retreat [m]", retreat, false)],
                columns: 1,
                panel_size: (720, 480),
            };
            written.extend(fig.write(dir)?);
        }
    }
    written.extend(monte_carlo(dir, rows, &numeric)?);
    Ok(written)
}

/// Fig. 6.18: mean ± one standard deviation of the translational and rotational errors
/// in % of the camera displacement against the one swept parameter; `dir/monte_carlo`
/// for one arm, `dir/monte_carlo/<arm>/monte_carlo` for several. Values without a
/// single measured trial are left out.
fn monte_carlo(
    dir: &Path,
    rows: &[TrialResult],
    numeric: &[usize],
) -> std::io::Result<Vec<PathBuf>> {
    let Some(first) = rows.first() else {
        return Ok(Vec::new());
    };
    if first.columns.bins.len() != 1
        || numeric != [0]
        || !first
            .columns
            .measures
            .iter()
            .any(|m| m == "translation_error_percent")
    {
        return Ok(Vec::new());
    }
    let groups = aggregate(rows);
    let mut arms: Vec<&str> = groups.iter().map(|g| g.arm.as_str()).collect();
    arms.dedup();
    let mut written = Vec::new();
    for arm in &arms {
        let points: Vec<crate::record::MonteCarloPoint> = groups
            .iter()
            .filter(|g| g.arm == *arm)
            .filter_map(|g| {
                let t = g.error("translation_error_percent")?;
                let r = g.error("rotation_error_percent")?;
                let x = super::task::column_number(&g.bins[0].1)?;
                [t.mean, t.std, r.mean, r.std]
                    .iter()
                    .all(|v| v.is_finite())
                    .then_some(crate::record::MonteCarloPoint {
                        sigma_px: x,
                        translation_mean: t.mean,
                        translation_std: t.std,
                        rotation_mean: r.mean,
                        rotation_std: r.std,
                    })
            })
            .collect();
        if points.is_empty() {
            continue;
        }
        let at = match arms.len() {
            1 => dir.to_owned(),
            _ => dir.join("monte_carlo").join(arm),
        };
        std::fs::create_dir_all(&at)?;
        written.extend(crate::record::write_monte_carlo_plot(
            &at, &points, "%", "%",
        )?);
    }
    Ok(written)
}
