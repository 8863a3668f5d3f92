//! Field-of-view prediction of planned image trajectories and the choice of the helix
//! variant by image margin (`THESIS-ERRATA.md`: predict each variant and choose by margin
//! rather than by the §4.3.3 rules).

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;

use super::{
    AutoDuration, HelixParameters, HelixVariant, HomographyPath, ImagePlan, PlanTime,
    PlanningError, ReferencePath, ThesisRule, VariantChoice,
};
use crate::geometry::{homogeneous, Camera};

/// Margin recorded for a point behind the planned camera (depth ratio ≤ 0): far below
/// any real pixel margin, and finite so that the reports stay valid JSON.
pub const BEHIND_CAMERA_MARGIN_PX: f64 = -1.0e9;

/// Time samples (uniform in `t`, both ends included) used by [`choose_plan`]. With the
/// quintic law the largest step in `s` is `15/8 / (FOV_SAMPLES − 1)` ≈ 0.0019.
pub const FOV_SAMPLES: usize = 1001;

/// Tolerance of the input checks of [`choose_plan`]: `‖RᵀR − I‖`, `| |n_i| − 1 |`.
pub const INPUT_TOL: f64 = 1e-6;

/// Two minimum margins count as a tie in the automatic choice when they differ by at
/// most this many pixels ...
///
/// Half a pixel: the margins are sampled ([`FOV_SAMPLES`]), which misses up to about
/// 0.5 px of a minimum between samples, and they are predicted from views measured to a
/// fraction of a pixel; a smaller difference says nothing about which plan keeps the
/// points better in view (the variants of a pure rotation about the optical axis, which
/// sweep the same image circle, differ by 1e-4 px of sampling alone).
pub const MARGIN_TIE_PX: f64 = 0.5;

/// ... or by at most this fraction of the larger margin (2 px of a 200 px margin).
pub const MARGIN_TIE_REL: f64 = 0.01;

/// Motions ([`FovReport::motion`]) within this relative difference are equal (a
/// variant without effect on a motion, e.g. the convexity flip of a pure rotation,
/// builds the same motion up to rounding).
pub const MOTION_TIE_REL: f64 = 1e-6;

/// Whether two minimum margins tie ([`MARGIN_TIE_PX`], [`MARGIN_TIE_REL`]).
pub fn margins_tie(a: f64, b: f64) -> bool {
    (a - b).abs() <= MARGIN_TIE_PX.max(MARGIN_TIE_REL * a.abs().max(b.abs()))
}

/// What one variant's planned image trajectories do w.r.t. the image borders.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FovReport {
    /// The variant predicted.
    pub variant: HelixVariant,
    /// Minimum over time samples and points of `camera.border_margin(pixel)` (positive
    /// inside the image); [`BEHIND_CAMERA_MARGIN_PX`] if a point goes behind the camera.
    pub min_margin_px: f64,
    /// Index of the point reaching the minimum margin.
    pub worst_point: usize,
    /// Time (seconds from the start of the plan) of the minimum margin.
    pub worst_time_s: f64,
    /// Minimum over samples and points of `Z_d / Z_i`; ≤ 0 means behind the camera.
    pub min_depth_ratio: f64,
    /// All points in front of the camera and at least `required_margin_px` inside the
    /// image at every sample.
    pub feasible: bool,
    /// Length of the scaled translation path (units of `d_i`).
    pub path_length_scaled: f64,
    /// Total rotation angle of the planned motion, `θ` of (4.53) (after (4.78) for the
    /// long way), radians.
    pub rotation_angle_rad: f64,
    /// The total motion that breaks ties of margin: `θ + L / d_i`, the rotation angle
    /// (rad) plus the scaled path length. One radian weighs as one `d_i` of translation:
    /// turning by `θ` moves a point of the plane in front of the camera (at about `d_i`)
    /// along an arc of about `θ d_i`, as a translation of `θ d_i` would.
    pub motion: f64,
    /// The margin required for feasibility, in pixels.
    pub required_margin_px: f64,
    /// The duration `t_f` of this variant's plan (s): the one given, or its own shortest
    /// within the speed limits (`planner.duration_s = "auto"`).
    pub duration_s: f64,
    /// Number of time samples evaluated.
    pub samples: usize,
    /// The helix this variant builds.
    pub helix: HelixParameters,
}

/// The smallest border margin of a plan's image trajectories: where and when it is
/// reached, and the smallest depth ratio `Z_d / Z_i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedMargin {
    /// Minimum over time samples and points of `camera.border_margin(pixel)` (positive
    /// inside the image); [`BEHIND_CAMERA_MARGIN_PX`] if a point goes behind the camera.
    pub min_margin_px: f64,
    /// Index of the point reaching the minimum margin.
    pub worst_point: usize,
    /// Time (s from the start of the plan) of the minimum margin.
    pub worst_time_s: f64,
    /// Minimum over samples and points of `Z_d / Z_i`; ≤ 0 means behind the camera.
    pub min_depth_ratio: f64,
}

/// Sample `t` uniformly over `[0, t_f]` (`samples` times, at least 2), project each
/// planned point with `camera.normalized_to_pixel` (through the lens distortion when
/// there is one) and find the smallest border margin. A point with depth ratio ≤ 0 is
/// behind the planned camera: its margin is [`BEHIND_CAMERA_MARGIN_PX`]. With no points
/// the margin is `+∞`. Any path of the features' plane: the §4.3 helix or the §5.1.3.2
/// coaxial helix.
pub fn planned_margin<P: HomographyPath>(
    plan: &ImagePlan<P>,
    camera: &Camera,
    samples: usize,
) -> PlannedMargin {
    let samples = samples.max(2);
    let tf = plan.duration();
    let mut m = PlannedMargin {
        min_margin_px: f64::INFINITY,
        worst_point: 0,
        worst_time_s: 0.0,
        min_depth_ratio: f64::INFINITY,
    };
    for k in 0..samples {
        let t = tf * k as f64 / (samples - 1) as f64;
        let depths = plan.depth_ratios(t);
        let features = plan.features(t);
        for (j, (depth, p)) in depths.iter().zip(&features).enumerate() {
            m.min_depth_ratio = m.min_depth_ratio.min(*depth);
            let margin = if *depth > 0.0 {
                camera.border_margin(camera.normalized_to_pixel(*p))
            } else {
                BEHIND_CAMERA_MARGIN_PX
            };
            let margin = if margin.is_nan() {
                BEHIND_CAMERA_MARGIN_PX
            } else {
                margin
            };
            if margin < m.min_margin_px {
                m.min_margin_px = margin;
                m.worst_point = j;
                m.worst_time_s = t;
            }
        }
    }
    m
}

/// Predict where the planned points of a §4.3 helix variant go ([`planned_margin`]);
/// feasible when every point stays in front of the camera and `margin_px` inside the
/// image.
pub fn predict_fov(plan: &ImagePlan, camera: &Camera, samples: usize, margin_px: f64) -> FovReport {
    let m = planned_margin(plan, camera, samples);
    FovReport {
        variant: plan.path.variant(),
        min_margin_px: m.min_margin_px,
        worst_point: m.worst_point,
        worst_time_s: m.worst_time_s,
        min_depth_ratio: m.min_depth_ratio,
        feasible: m.min_depth_ratio > 0.0 && m.min_margin_px >= margin_px,
        path_length_scaled: plan.path.path_length_scaled(),
        rotation_angle_rad: plan.path.reference_rotation().angle(),
        motion: plan.path.reference_rotation().angle() + plan.path.path_length_scaled(),
        required_margin_px: margin_px,
        duration_s: plan.duration(),
        samples: samples.max(2),
        helix: plan.path.parameters(),
    }
}

/// The chosen plan with the evidence for the choice.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanChoice {
    /// The plan to execute.
    pub plan: ImagePlan,
    /// One report per variant, in the order of [`HelixVariant::ALL`].
    pub reports: Vec<FovReport>,
    /// Why this variant, in words (includes what the thesis' rules would pick).
    pub reason: String,
    /// What the §4.3.3 rules would have picked.
    pub thesis_rule: ThesisRule,
    /// How the chosen plan's duration was found, when it was (`auto`).
    pub auto_duration: Option<AutoDuration>,
}

impl PlanChoice {
    /// The report of the chosen variant.
    pub fn chosen(&self) -> &FovReport {
        let v = self.plan.path.variant();
        self.reports
            .iter()
            .find(|r| r.variant == v)
            .expect("every variant is reported")
    }

    /// True when the chosen plan keeps every point in view with the required margin.
    pub fn feasible(&self) -> bool {
        self.chosen().feasible
    }
}

/// Build the plan for every helix variant, predict their fields of view and pick one.
///
/// `Auto` takes, among the variants that keep all points in front of the camera and at
/// least `margin_px` inside the image, the one with the largest minimum margin; the
/// variants whose margin ties with the largest ([`margins_tie`]) go to the smallest total
/// motion ([`FovReport::motion`]: rotation angle plus scaled path length), then to the
/// order of [`HelixVariant::ALL`]. When no variant is feasible it returns the one with the
/// largest margin, reported infeasible (the caller decides whether to refuse). `Fixed`
/// is honoured whatever the prediction. The inputs are checked first: finite values, a
/// proper rotation, a unit normal, at least one point, every point on the visible side of
/// the plane (`n_iᵀ m̃_i > 0`, corrected (3.51)/(3.67)) and a usable camera.
#[allow(clippy::too_many_arguments)]
pub fn choose_plan(
    r_f_i: &Matrix3<f64>,
    ts_f_i: &Vector3<f64>,
    n_i: &Vector3<f64>,
    m_i: &[Vector2<f64>],
    time: impl Into<PlanTime>,
    camera: &Camera,
    margin_px: f64,
    requested: VariantChoice,
) -> Result<PlanChoice, PlanningError> {
    choose_plan_at_depths(
        r_f_i, ts_f_i, n_i, m_i, None, time, camera, margin_px, requested,
    )
}

/// [`choose_plan`] for points that need not lie on the plane of `n_i` (a non-planar
/// target's, thesis §3.3.1.1, planned with its virtual plane): `zeta` holds their
/// scaled depths `Z_i / d_i` ([`ImagePlan::with_scaled_depths`]); `None`: every point
/// on the plane, as [`choose_plan`]. With depths, the plane test of the points becomes
/// `ζ > 0`.
#[allow(clippy::too_many_arguments)]
pub fn choose_plan_at_depths(
    r_f_i: &Matrix3<f64>,
    ts_f_i: &Vector3<f64>,
    n_i: &Vector3<f64>,
    m_i: &[Vector2<f64>],
    zeta: Option<&[f64]>,
    time: impl Into<PlanTime>,
    camera: &Camera,
    margin_px: f64,
    requested: VariantChoice,
) -> Result<PlanChoice, PlanningError> {
    validate(r_f_i, ts_f_i, n_i, m_i, zeta, camera, margin_px)?;
    let time = time.into();
    let mut plans: Vec<ImagePlan> = Vec::with_capacity(HelixVariant::ALL.len());
    let mut durations = Vec::with_capacity(HelixVariant::ALL.len());
    for v in HelixVariant::ALL {
        let path = ReferencePath::new(r_f_i, ts_f_i, n_i, v);
        let (law, auto) = time.law_for(&path)?;
        let plan = ImagePlan::new(path, law, m_i);
        plans.push(match zeta {
            Some(z) => plan.with_scaled_depths(z),
            None => plan,
        });
        durations.push(auto);
    }
    let reports: Vec<FovReport> = plans
        .iter()
        .map(|p| predict_fov(p, camera, FOV_SAMPLES, margin_px))
        .collect();
    let thesis_rule = ThesisRule::evaluate(r_f_i, ts_f_i, n_i);
    let (auto, tied) = auto_pick(&reports);
    let chosen = match requested {
        VariantChoice::Auto => auto,
        VariantChoice::Fixed(v) => HelixVariant::ALL.iter().position(|x| *x == v).unwrap_or(0),
    };
    let mut reason = explain(
        requested,
        chosen,
        (auto, &tied),
        &reports,
        &thesis_rule,
        camera,
    );
    if let Some(a) = &durations[chosen] {
        reason.push_str(&format!(
            " Duration: auto, {:.2} s, limited by the {} (peak planned speeds {:.3} m/s, {:.3} rad/s).",
            a.duration_s,
            match a.limited_by {
                "minimum" => "minimum duration",
                "linear" => "linear speed limit",
                _ => "angular speed limit",
            },
            a.peak_linear_m_s,
            a.peak_angular_rad_s
        ));
    }
    let plan = plans.into_iter().nth(chosen).expect("one plan per variant");
    Ok(PlanChoice {
        plan,
        reports,
        reason,
        thesis_rule,
        auto_duration: durations[chosen],
    })
}

fn validate(
    r: &Matrix3<f64>,
    ts: &Vector3<f64>,
    n: &Vector3<f64>,
    m_i: &[Vector2<f64>],
    zeta: Option<&[f64]>,
    camera: &Camera,
    margin_px: f64,
) -> Result<(), PlanningError> {
    if !r.iter().all(|x| x.is_finite()) {
        return Err(PlanningError::NonFinite { what: "R_f^i" });
    }
    if !ts.iter().all(|x| x.is_finite()) {
        return Err(PlanningError::NonFinite { what: "ts_f^i" });
    }
    if !n.iter().all(|x| x.is_finite()) {
        return Err(PlanningError::NonFinite { what: "n_i" });
    }
    if !m_i.iter().all(|m| m.x.is_finite() && m.y.is_finite()) {
        return Err(PlanningError::NonFinite {
            what: "initial points m_i",
        });
    }
    if !margin_px.is_finite() {
        return Err(PlanningError::InvalidMargin(margin_px));
    }
    let orthogonality_error = (r.transpose() * r - Matrix3::identity()).norm();
    let det = r.determinant();
    if orthogonality_error > INPUT_TOL || det <= 0.0 {
        return Err(PlanningError::NotARotation {
            orthogonality_error,
            det,
        });
    }
    if (n.norm() - 1.0).abs() > INPUT_TOL {
        return Err(PlanningError::NormalNotUnit(n.norm()));
    }
    if m_i.is_empty() {
        return Err(PlanningError::NoPoints);
    }
    match zeta {
        None => {
            for (index, m) in m_i.iter().enumerate() {
                let value = n.dot(&homogeneous(*m));
                if value <= 0.0 {
                    return Err(PlanningError::PointNotOnPlane { index, value });
                }
            }
        }
        Some(z) => {
            if z.len() != m_i.len() {
                return Err(PlanningError::DepthCount {
                    depths: z.len(),
                    points: m_i.len(),
                });
            }
            if let Some((index, &value)) = z
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v > 0.0))
            {
                return Err(PlanningError::InvalidDepth { index, value });
            }
        }
    }
    camera
        .intrinsics
        .check()
        .map_err(PlanningError::InvalidCamera)?;
    if camera.width == 0 || camera.height == 0 {
        return Err(PlanningError::InvalidCamera(format!(
            "image size must be positive, got {}x{}",
            camera.width, camera.height
        )));
    }
    Ok(())
}

/// The automatic choice among `reports` (in the order of `HelixVariant::ALL`): its
/// index, and the candidates that tied on margin (itself included).
///
/// The candidates are the feasible variants (all of them when none is). Among those
/// whose margin ties with the largest margin ([`margins_tie`]), the smallest motion
/// wins; motions within [`MOTION_TIE_REL`] go to the first in order. The tie set is
/// taken against the one largest margin, so the choice does not depend on the order
/// the variants are compared in.
fn auto_pick(reports: &[FovReport]) -> (usize, Vec<usize>) {
    let any_feasible = reports.iter().any(|r| r.feasible);
    let candidates: Vec<usize> = (0..reports.len())
        .filter(|&i| !any_feasible || reports[i].feasible)
        .collect();
    let best_margin = candidates
        .iter()
        .map(|&i| reports[i].min_margin_px)
        .fold(f64::NEG_INFINITY, f64::max);
    let tied: Vec<usize> = candidates
        .into_iter()
        .filter(|&i| margins_tie(reports[i].min_margin_px, best_margin))
        .collect();
    let mut best: Option<usize> = None;
    for &i in &tied {
        best = match best {
            Some(b) if !shorter(&reports[i], &reports[b]) => Some(b),
            _ => Some(i),
        };
    }
    (best.unwrap_or(0), tied)
}

/// `a`'s motion is shorter than `b`'s by more than [`MOTION_TIE_REL`].
fn shorter(a: &FovReport, b: &FovReport) -> bool {
    a.motion < b.motion - MOTION_TIE_REL * b.motion.abs().max(1e-12)
}

/// How a tie of margins was broken, in words (empty without a tie): by the motion when
/// it differed, else by the order of [`HelixVariant::ALL`].
fn tie_text(c: &FovReport, tied: &[usize], reports: &[FovReport]) -> String {
    if tied.len() < 2 {
        return String::new();
    }
    let largest = tied
        .iter()
        .map(|&i| reports[i].min_margin_px.abs())
        .fold(0.0, f64::max);
    let tol = MARGIN_TIE_PX.max(MARGIN_TIE_REL * largest);
    let others: Vec<&FovReport> = tied
        .iter()
        .map(|&i| &reports[i])
        .filter(|r| r.variant != c.variant)
        .collect();
    let by_motion = others.iter().all(|r| shorter(c, r));
    let ways: Vec<String> = std::iter::once(c)
        .chain(others.iter().copied())
        .map(|r| {
            format!(
                "{} {:.1}° + {:.3} d_i",
                r.variant,
                r.rotation_angle_rad.to_degrees(),
                r.path_length_scaled
            )
        })
        .collect();
    let broken = if by_motion {
        "the smallest motion (rotation + translation, 1 rad as 1 d_i)"
    } else {
        "the smallest motion, then the order original, convexity_flip, long_way, long_way_convexity_flip (equal motions)"
    };
    format!(
        "; {} variants tie on margin (within {tol:.2} px), broken by {broken}: {}",
        tied.len(),
        ways.join(", ")
    )
}

fn margin_text(r: &FovReport) -> String {
    if r.min_depth_ratio <= 0.0 {
        format!("{}: a point goes behind the camera", r.variant)
    } else {
        let verdict = if r.feasible { "feasible" } else { "infeasible" };
        format!("{}: {:.1} px ({verdict})", r.variant, r.min_margin_px)
    }
}

fn explain(
    requested: VariantChoice,
    chosen: usize,
    (auto, tied): (usize, &[usize]),
    reports: &[FovReport],
    thesis: &ThesisRule,
    camera: &Camera,
) -> String {
    let c = &reports[chosen];
    let a = &reports[auto];
    let margins: Vec<String> = reports.iter().map(margin_text).collect();
    let margins = margins.join(", ");
    let worst = format!("point {} at t = {:.2} s", c.worst_point, c.worst_time_s);
    let image = format!("{}x{} image", camera.width, camera.height);
    let head = match requested {
        VariantChoice::Auto if c.feasible => {
            let tie = tie_text(c, tied, reports);
            format!(
                "auto: chose {} because it keeps all points in front of the camera and at least {} px inside the {image} with the largest minimum margin, {:.1} px ({worst}){tie}",
                c.variant, c.required_margin_px, c.min_margin_px
            )
        }
        VariantChoice::Auto => format!(
            "auto: NO helix variant keeps all points in front of the camera and {} px inside the {image}; {} is the least bad, minimum margin {:.1} px ({worst}){}; the plan is infeasible",
            c.required_margin_px,
            c.variant,
            c.min_margin_px,
            tie_text(c, tied, reports)
        ),
        VariantChoice::Fixed(v) => {
            let verdict = if c.feasible { "feasible" } else { "INFEASIBLE" };
            format!(
                "fixed: {v} as requested; predicted {verdict}, minimum margin {:.1} px ({worst}); auto would have chosen {}",
                c.min_margin_px, a.variant
            )
        }
    };
    let timed = match reports.iter().any(|r| r.duration_s != c.duration_s) {
        true => format!(
            " Durations (the shortest within the speed limits): {}.",
            reports
                .iter()
                .map(|r| format!("{} {:.2} s", r.variant, r.duration_s))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        false => String::new(),
    };
    format!(
        "{head}. Margins: {margins}.{timed} For comparison, {}.",
        thesis.describe()
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::fixtures::{camera_6_1, simulation_i, simulation_ii, TwoView};
    use crate::planning::QuinticTimeLaw;

    fn choose(sim: &TwoView, margin_px: f64, requested: VariantChoice) -> PlanChoice {
        let law = QuinticTimeLaw::new(10.0).unwrap();
        choose_plan(
            &sim.r_f_i,
            &sim.ts_f_i,
            &sim.n_i,
            &sim.m_i,
            law,
            &camera_6_1(),
            margin_px,
            requested,
        )
        .unwrap()
    }

    fn report(c: &PlanChoice, v: HelixVariant) -> &FovReport {
        c.reports.iter().find(|r| r.variant == v).unwrap()
    }

    /// Simulation I: the original helix (the screw motion) takes a point out of the image
    /// (about 10 px past the border); the long way keeps all in view, and auto takes it.
    #[test]
    fn auto_avoids_the_original_helix_when_it_leaves_the_image() {
        let c = choose(&simulation_i(), 0.0, VariantChoice::Auto);
        let orig = report(&c, HelixVariant::Original);
        assert!(!orig.feasible);
        assert!(orig.min_margin_px < -5.0, "{}", orig.min_margin_px);
        assert_eq!(c.plan.path.variant(), HelixVariant::LongWay, "{}", c.reason);
        assert!(c.feasible());
        assert!(c.chosen().min_margin_px > 20.0);
        assert!(c
            .reports
            .iter()
            .all(|r| r.min_margin_px <= c.chosen().min_margin_px));
        assert!(c.reason.starts_with("auto: chose long_way"), "{}", c.reason);
        // The thesis' rules pick the convexity flip here, which leaves the image too.
        assert_eq!(c.thesis_rule.variant, HelixVariant::ConvexityFlip);
        assert!(!report(&c, c.thesis_rule.variant).feasible);
        assert!(
            c.reason.contains("would pick convexity_flip"),
            "{}",
            c.reason
        );
        // Regression values (FOV_SAMPLES samples), also quoted in the planning report.
        for (v, m) in [
            (HelixVariant::Original, -10.64),
            (HelixVariant::LongWay, 25.73),
        ] {
            assert!((report(&c, v).min_margin_px - m).abs() < 0.01, "{v}");
        }
    }

    /// Simulation II: the original helix stays in view and is chosen; the thesis' rules
    /// (long way, since the goal optical axis meets the plane behind the camera, plus the
    /// flip) would take a point behind the camera.
    #[test]
    fn simulation_ii_keeps_the_original_helix() {
        let c = choose(&simulation_ii(), 0.0, VariantChoice::Auto);
        assert_eq!(
            c.plan.path.variant(),
            HelixVariant::Original,
            "{}",
            c.reason
        );
        assert!(c.feasible());
        assert!((c.chosen().min_margin_px - 55.89).abs() < 0.01);
        assert!(c.thesis_rule.goal_axis_meets_plane_behind);
        assert!(!c.thesis_rule.initial_axis_meets_plane_behind);
        assert_eq!(c.thesis_rule.variant, HelixVariant::LongWayConvexityFlip);
        let behind = report(&c, HelixVariant::LongWayConvexityFlip);
        assert!(behind.min_depth_ratio < 0.0 && !behind.feasible);
        assert_eq!(behind.min_margin_px, BEHIND_CAMERA_MARGIN_PX);
    }

    #[test]
    fn fixed_choice_is_honoured_and_reported() {
        let c = choose(
            &simulation_i(),
            0.0,
            VariantChoice::Fixed(HelixVariant::Original),
        );
        assert_eq!(c.plan.path.variant(), HelixVariant::Original);
        assert!(!c.feasible());
        assert_eq!(c.reports.len(), 4);
        assert!(
            c.reason
                .contains("fixed: original as requested; predicted INFEASIBLE"),
            "{}",
            c.reason
        );
        assert!(
            c.reason.contains("auto would have chosen long_way"),
            "{}",
            c.reason
        );
    }

    #[test]
    fn no_feasible_variant_returns_the_largest_margin_marked_infeasible() {
        let c = choose(&simulation_i(), 100.0, VariantChoice::Auto);
        assert!(c.reports.iter().all(|r| !r.feasible));
        assert_eq!(c.plan.path.variant(), HelixVariant::LongWay);
        assert!(!c.feasible());
        assert!(c.reason.contains("NO helix variant"), "{}", c.reason);
    }

    #[test]
    fn worst_point_and_time_reproduce_the_margin() {
        let cam = camera_6_1();
        for sim in [simulation_i(), simulation_ii()] {
            let c = choose(&sim, 0.0, VariantChoice::Auto);
            for (r, v) in c.reports.iter().zip(HelixVariant::ALL) {
                assert_eq!(r.variant, v);
                if r.min_depth_ratio <= 0.0 {
                    continue;
                }
                let plan = ImagePlan::new(
                    ReferencePath::new(&sim.r_f_i, &sim.ts_f_i, &sim.n_i, v),
                    c.plan.time_law,
                    &sim.m_i,
                );
                let m = plan.features(r.worst_time_s)[r.worst_point];
                let margin = cam.border_margin(cam.normalized_to_pixel(m));
                assert!((margin - r.min_margin_px).abs() < 1e-9);
                // A finer sampling finds no margin much below the reported one.
                let fine = predict_fov(&plan, &cam, 20001, 0.0);
                assert!(fine.min_margin_px > r.min_margin_px - 0.5, "{v}");
                assert!(fine.min_margin_px <= r.min_margin_px);
            }
        }
    }

    #[test]
    fn ties_go_to_the_smaller_motion_then_to_the_order_of_all() {
        let c = choose(&simulation_i(), 0.0, VariantChoice::Auto);
        let mut reports = c.reports.clone();
        for r in &mut reports {
            r.feasible = true;
            r.min_margin_px = 10.0;
            r.motion = 1.0;
        }
        // Equal margins and motions: the order of ALL.
        assert_eq!(auto_pick(&reports).0, 0);
        // A margin larger by less than the tolerance still ties: the smaller motion wins.
        reports[1].motion = 0.5;
        reports[0].min_margin_px = 10.0 + 0.9 * MARGIN_TIE_PX;
        assert_eq!(auto_pick(&reports), (1, vec![0, 1, 2, 3]));
        // A margin larger by more than the tolerance wins whatever its motion.
        reports[3].min_margin_px = 10.0 + 3.0 * MARGIN_TIE_PX;
        reports[3].motion = 9.0;
        assert_eq!(auto_pick(&reports), (3, vec![3]));
        // Infeasible variants are not candidates while a feasible one exists.
        reports[3].feasible = false;
        assert_eq!(auto_pick(&reports).0, 1);
        // The tolerance is relative for large margins: 1 % of 300 px.
        for r in &mut reports {
            r.feasible = true;
            r.min_margin_px = 300.0;
        }
        reports[2].min_margin_px = 302.5;
        reports[2].motion = 2.0;
        assert_eq!(auto_pick(&reports).0, 1);
        reports[2].min_margin_px = 304.0;
        assert_eq!(auto_pick(&reports).0, 2);
    }

    /// The camera turns by `deg` about its optical axis in front of a square (the
    /// classic task of ViSP's and Corke's tutorials): every variant sweeps the points
    /// round the same image circle, so the margins tie and the shortest way is chosen,
    /// with the reason saying so.
    fn optical_axis_rotation(deg: f64) -> PlanChoice {
        // The fixture's 0.4 m square from 2 m (in the 640×480 image of (6.1)).
        let sim = crate::planning::fixtures::two_view(
            [0.0, 0.0, -2.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, -2.0],
            [deg, 0.0, 0.0],
        );
        choose(&sim, 10.0, VariantChoice::Auto)
    }

    #[test]
    fn pure_rotations_about_the_optical_axis_take_the_shortest_way() {
        for deg in [90.0, 150.0, -150.0] {
            let c = optical_axis_rotation(deg);
            assert_eq!(
                c.plan.path.variant(),
                HelixVariant::Original,
                "{}",
                c.reason
            );
            let turned = c.chosen().rotation_angle_rad.to_degrees();
            assert!(
                (turned - f64::abs(deg)).abs() < 1e-6,
                "{deg}°: turns {turned}°"
            );
            let long = report(&c, HelixVariant::LongWay);
            assert!((long.rotation_angle_rad.to_degrees() - (360.0 - f64::abs(deg))).abs() < 1e-6);
            // The margins differ by sampling only, far below the tolerance.
            assert!((long.min_margin_px - c.chosen().min_margin_px).abs() < 0.05);
            assert!(
                c.reason.contains("4 variants tie on margin"),
                "{}",
                c.reason
            );
            assert!(
                c.reason.contains("broken by the smallest motion"),
                "{}",
                c.reason
            );
        }
    }
    #[test]
    fn identical_variants_of_a_pure_translation_resolve_to_original() {
        let m_i: Vec<Vector2<f64>> = [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)]
            .map(|(x, y)| Vector2::new(x, y))
            .to_vec();
        let law = QuinticTimeLaw::new(5.0).unwrap();
        let c = choose_plan(
            &Matrix3::identity(),
            &Vector3::new(0.05, 0.0, -0.2),
            &Vector3::z(),
            &m_i,
            law,
            &camera_6_1(),
            5.0,
            VariantChoice::Auto,
        )
        .unwrap();
        assert_eq!(c.plan.path.variant(), HelixVariant::Original);
        assert!(c
            .reports
            .iter()
            .all(|r| r.min_margin_px == c.reports[0].min_margin_px));
        assert!(
            c.reason.contains("4 variants tie on margin"),
            "{}",
            c.reason
        );
        assert!(c.reason.contains("then the order"), "{}", c.reason);
        assert!(c.reason.contains("no helix"), "{}", c.reason);
    }

    #[test]
    fn bad_inputs_are_rejected_with_a_reason() {
        let sim = simulation_i();
        let law = QuinticTimeLaw::new(10.0).unwrap();
        let cam = camera_6_1();
        let go = |r: &Matrix3<f64>,
                  ts: &Vector3<f64>,
                  n: &Vector3<f64>,
                  m: &[Vector2<f64>],
                  margin: f64| {
            choose_plan(r, ts, n, m, law, &cam, margin, VariantChoice::Auto).map(|_| ())
        };
        let (r, ts, n, m) = (&sim.r_f_i, &sim.ts_f_i, &sim.n_i, &sim.m_i[..]);
        assert!(matches!(
            go(r, ts, &(n * 1.1), m, 0.0),
            Err(PlanningError::NormalNotUnit(_))
        ));
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(
            go(r, &nan, n, m, 0.0),
            Err(PlanningError::NonFinite { what: "ts_f^i" })
        );
        assert!(matches!(
            go(&(r * 1.01), ts, n, m, 0.0),
            Err(PlanningError::NotARotation { .. })
        ));
        assert!(matches!(
            go(&(-r), ts, n, m, 0.0),
            Err(PlanningError::NotARotation { .. })
        ));
        assert_eq!(go(r, ts, n, &[], 0.0), Err(PlanningError::NoPoints));
        assert_eq!(
            go(r, ts, n, m, f64::INFINITY),
            Err(PlanningError::InvalidMargin(f64::INFINITY))
        );
        assert!(matches!(
            go(r, ts, &(-n), m, 0.0),
            Err(PlanningError::PointNotOnPlane { index: 0, .. })
        ));
        let mut bad_cam = cam.clone();
        bad_cam.intrinsics.fx = 0.0;
        let e = choose_plan(r, ts, n, m, law, &bad_cam, 0.0, VariantChoice::Auto).unwrap_err();
        assert!(e.to_string().contains("fx must be positive"), "{e}");
    }

    #[test]
    fn reports_serialize_with_file_names() {
        let c = choose(&simulation_ii(), 0.0, VariantChoice::Auto);
        let json = serde_json::to_value(&c.reports).unwrap();
        assert_eq!(json[2]["variant"], "long_way");
        assert_eq!(json[0]["helix"]["case"], "general");
        assert!(json[3]["min_margin_px"].is_number());
        let rule = serde_json::to_value(c.thesis_rule).unwrap();
        assert_eq!(rule["variant"], "long_way_convexity_flip");
    }
}
