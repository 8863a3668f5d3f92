//! Self-calibration from two views of the coaxial circles (thesis §5.1.2.2): the image of
//! the absolute conic `ω = (KKᵀ)⁻¹` (5.4) from `l_s = ω v_∞` (5.3) and
//! `iᵀωi = jᵀωj = 0` (5.5) in the initial and goal views, and the five parameters of `K`
//! (skew included) from `ω` by Cholesky.
//!
//! Per view the constraints are linear in the six entries of `ω`: (5.5) gives two real
//! equations (`j = ī` adds nothing), (5.3) (`l_s ∧ ωv_∞ = 0`) one more independent one
//! (`THESIS-ERRATA.md`). Two views fix `ω` up to scale except when the target axis has
//! the same direction in both camera frames (orbiting the axis, translating, changing
//! distance at the same tilt and roll): the system then has rank 4, which
//! [`calibrate`] detects and refuses.

use nalgebra::{DMatrix, Matrix3, RowVector6, Vector3, Vector6, SVD};

use super::imaged::{conditioning_of, AxisGeometry, ImagedCandidates};
use crate::geometry::Intrinsics;

/// Default threshold on `σ₅/σ₁` of the normalized system below which the two views are
/// reported as degenerate (rank 4). On exact data a general pair gives ≳ 1e-3 and a
/// degenerate one ≲ 1e-12.
pub const RANK_TOL: f64 = 1e-7;

/// Why self-calibration failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    #[error("the two views do not fix K: the constraint system has rank 4 (σ₅/σ₁ = {ratio:.2e}); the target axis has the same direction in both camera frames — choose views that tilt or roll differently about the axis")]
    Degenerate { ratio: f64 },
    #[error("the estimated image of the absolute conic is not positive definite (too much noise, or not two views of coaxial circles)")]
    NotPositiveDefinite,
    #[error("the singular value decomposition did not converge")]
    NotConverged,
}

/// The result of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelfCalibration {
    /// `K̂`.
    pub intrinsics: Intrinsics,
    /// `ω̂ = (K̂K̂ᵀ)⁻¹` scaled so that `ω̂₃₃`… is as computed (any scale is valid).
    pub omega: Matrix3<f64>,
    /// `σ₆/σ₅` of the normalized system: the residual of the best `ω` relative to the
    /// next direction (0 on exact data).
    pub residual: f64,
    /// `σ₅/σ₁`: how well the views fix `ω` (tiny: the rank-4 case).
    pub conditioning: f64,
    /// Which candidate of each view was used (see [`ImagedCandidates`]).
    pub chosen: [usize; 2],
}

/// Conditioning similarity `T` (pixels → about unit coordinates) common to both views.
fn conditioning(views: &[&ImagedCandidates]) -> Matrix3<f64> {
    let conics: Vec<Matrix3<f64>> = views.iter().flat_map(|v| v.conics).collect();
    conditioning_of(&conics)
}

/// `xᵀ ω y` as a row on `w = [ω₁₁, ω₁₂, ω₁₃, ω₂₂, ω₂₃, ω₃₃]`.
fn bilinear(x: &Vector3<f64>, y: &Vector3<f64>) -> RowVector6<f64> {
    RowVector6::new(
        x.x * y.x,
        x.x * y.y + x.y * y.x,
        x.x * y.z + x.z * y.x,
        x.y * y.y,
        x.y * y.z + x.z * y.y,
        x.z * y.z,
    )
}

fn omega_from(w: &Vector6<f64>) -> Matrix3<f64> {
    Matrix3::new(w[0], w[1], w[2], w[1], w[3], w[4], w[2], w[4], w[5])
}

/// The constraint rows of one view, in conditioned coordinates (`x' = T x`,
/// `l' = T⁻ᵀ l`), each of unit norm: (5.5) real and imaginary parts, (5.3) as
/// `l_s ∧ (ω v_∞) = 0` (three rows of rank 2).
fn rows(a: &AxisGeometry, t: &Matrix3<f64>, t_inv_t: &Matrix3<f64>) -> Vec<RowVector6<f64>> {
    let p = (t * a.circular_point.re).normalize();
    let q_raw = t * a.circular_point.im;
    let q = q_raw / (t * a.circular_point.re).norm();
    let v = (t * a.vanishing_point).normalize();
    let l = (t_inv_t * a.symmetry_axis).normalize();
    let mut out = vec![bilinear(&p, &p) - bilinear(&q, &q), bilinear(&p, &q)];
    // (ω v)_r = Σ_c ω_rc v_c = e_rᵀ ω v.
    let e = [Vector3::x(), Vector3::y(), Vector3::z()];
    let wv: Vec<RowVector6<f64>> = e.iter().map(|er| bilinear(er, &v)).collect();
    // l ∧ (ωv): components (l_y w_z − l_z w_y, l_z w_x − l_x w_z, l_x w_y − l_y w_x).
    out.push(wv[2] * l.y - wv[1] * l.z);
    out.push(wv[0] * l.z - wv[2] * l.x);
    out.push(wv[1] * l.x - wv[0] * l.y);
    out.into_iter()
        .filter_map(|r| {
            let n = r.norm();
            (n > 0.0).then(|| r / n)
        })
        .collect()
}

/// `K` from `ω = K⁻ᵀK⁻¹`: Cholesky `ω = LLᵀ` gives `L = K⁻ᵀ`, `K = L⁻ᵀ`, scaled to
/// `K₃₃ = 1`. `None` when `±ω` is not positive definite.
pub fn intrinsics_from_iac(omega: &Matrix3<f64>) -> Option<Intrinsics> {
    for sign in [1.0, -1.0] {
        if let Some(ch) = (omega * sign).cholesky() {
            let k = ch.l().transpose().try_inverse()?;
            let k = k / k[(2, 2)];
            return Some(Intrinsics::from_matrix(&k));
        }
    }
    None
}

/// Solve the stacked system of the two views for one choice of candidates.
fn solve(
    a: &AxisGeometry,
    b: &AxisGeometry,
    t: &Matrix3<f64>,
) -> Result<(Matrix3<f64>, f64, f64), CalibrationError> {
    let t_inv_t = t.try_inverse().expect("similarity").transpose();
    let mut all = rows(a, t, &t_inv_t);
    all.extend(rows(b, t, &t_inv_t));
    let m = DMatrix::from_fn(all.len(), 6, |r, c| all[r][c]);
    let svd =
        SVD::try_new(m, false, true, f64::EPSILON, 10_000).ok_or(CalibrationError::NotConverged)?;
    let s = &svd.singular_values;
    let v_t = svd.v_t.ok_or(CalibrationError::NotConverged)?;
    let mut order: Vec<usize> = (0..s.len()).collect();
    order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    if order.len() < 6 {
        return Err(CalibrationError::Degenerate { ratio: 0.0 });
    }
    let w = Vector6::from_iterator(v_t.row(order[5]).iter().copied());
    let omega_c = omega_from(&w);
    // Back to pixels: ω = Tᵀ ω' T.
    let omega = t.transpose() * omega_c * t;
    let conditioning = s[order[4]] / s[order[0]];
    let residual = s[order[5]] / s[order[4]];
    Ok((omega, residual, conditioning))
}

/// Self-calibration (§5.1.2.2) from the imaged geometry of the initial and goal views.
/// When a view has two candidates for `l_∞` (the ellipses do not intersect), every
/// combination is solved and the one with a positive-definite `ω` and the smallest
/// residual is kept (the two views over-determine `ω` by one equation).
pub fn calibrate(
    initial: &ImagedCandidates,
    goal: &ImagedCandidates,
    rank_tol: f64,
) -> Result<SelfCalibration, CalibrationError> {
    let t = conditioning(&[initial, goal]);
    let mut best: Option<SelfCalibration> = None;
    let mut last_err = CalibrationError::NotPositiveDefinite;
    for (ia, a) in initial.candidates.iter().enumerate() {
        for (ib, b) in goal.candidates.iter().enumerate() {
            let (omega, residual, cond) = match solve(a, b, &t) {
                Ok(x) => x,
                Err(e) => {
                    last_err = e;
                    continue;
                }
            };
            if cond < rank_tol {
                last_err = CalibrationError::Degenerate { ratio: cond };
                continue;
            }
            let Some(k) = intrinsics_from_iac(&omega) else {
                continue;
            };
            let omega = (k.matrix() * k.matrix().transpose())
                .try_inverse()
                .unwrap_or(omega);
            let cand = SelfCalibration {
                intrinsics: k,
                omega,
                residual,
                conditioning: cond,
                chosen: [ia, ib],
            };
            if best.is_none_or(|b| cand.residual < b.residual) {
                best = Some(cand);
            }
        }
    }
    best.ok_or(last_err)
}

/// Relative error of each parameter of `K̂` against `K`, in the order
/// `fx, fy, skew, cx, cy`; the skew error is relative to `fx` (a skew of 0 has no
/// relative error of its own).
pub fn relative_errors(estimate: &Intrinsics, truth: &Intrinsics) -> [f64; 5] {
    [
        (estimate.fx - truth.fx) / truth.fx,
        (estimate.fy - truth.fy) / truth.fy,
        (estimate.skew - truth.skew) / truth.fx,
        (estimate.cx - truth.cx) / truth.cx,
        (estimate.cy - truth.cy) / truth.cy,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coaxial::imaged::axis_candidates;
    use crate::coaxial::imaged::tests::{k62, look_at, random_view, vase};
    use crate::geometry::conic::fit_conic_direct;
    use nalgebra::{Isometry3, Point3, Vector2};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn view(k: &Matrix3<f64>, tfc: &Isometry3<f64>) -> ImagedCandidates {
        let t = vase();
        let c1 = t.circles[0].image(k, tfc).unwrap();
        let c2 = t.circles[1].image(k, tfc).unwrap();
        axis_candidates(&c1, &c2).unwrap()
    }

    #[test]
    fn exact_views_give_k_to_1e8() {
        let k = k62();
        let truth = Intrinsics::from_matrix(&k);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let (a, b) = (random_view(&mut rng), random_view(&mut rng));
            match calibrate(&view(&k, &a), &view(&k, &b), RANK_TOL) {
                Ok(cal) => {
                    let e = relative_errors(&cal.intrinsics, &truth);
                    let m = e.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    // Nearly degenerate pairs (axis almost the same in both) amplify
                    // rounding; require 1e-8 when the system is well conditioned.
                    if cal.conditioning > 1e-3 {
                        worst = worst.max(m);
                    }
                    assert!(m < 1e-4, "{e:?} cond {}", cal.conditioning);
                }
                Err(CalibrationError::Degenerate { .. }) => {}
                Err(e) => panic!("{e}"),
            }
        }
        assert!(worst < 1e-8, "worst relative error {worst}");
    }

    #[test]
    fn the_rank_4_case_is_detected() {
        let k = k62();
        // Orbiting the axis at the same elevation, looking at the same axis point.
        let a = look_at(
            Vector3::new(1.0, 0.0, 0.5),
            Vector3::new(0.0, 0.0, 0.1),
            0.1,
        );
        let b = look_at(
            Vector3::new(0.0, 1.0, 0.5),
            Vector3::new(0.0, 0.0, 0.1),
            0.1,
        );
        let err = calibrate(&view(&k, &a), &view(&k, &b), RANK_TOL).unwrap_err();
        assert!(matches!(err, CalibrationError::Degenerate { .. }), "{err}");
        // Same direction of the axis: a pure translation along the optical axis.
        let c = Isometry3::from_parts(
            (a.translation.vector + a.rotation * Vector3::new(0.0, 0.0, 0.3)).into(),
            a.rotation,
        );
        assert!(matches!(
            calibrate(&view(&k, &a), &view(&k, &c), RANK_TOL),
            Err(CalibrationError::Degenerate { .. })
        ));
    }

    /// Fitted ellipses from 100 noisy points each at 0.2 px: K̂ within a few percent,
    /// statistically over seeded trials (the thesis' (6.3)–(6.4) are single draws).
    #[test]
    fn noisy_fits_calibrate_within_a_few_percent() {
        let k = k62();
        let truth = Intrinsics::from_matrix(&k);
        let t = vase();
        let a = look_at(
            Vector3::new(0.8, -0.3, 0.7),
            Vector3::new(0.0, 0.0, 0.12),
            0.2,
        );
        let b = look_at(
            Vector3::new(-0.2, 0.9, 0.05),
            Vector3::new(0.0, 0.0, 0.12),
            -0.4,
        );
        let noise = Normal::new(0.0, 0.2).unwrap();
        let mut errs = Vec::new();
        for seed in 0..40 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let fit = |tfc: &Isometry3<f64>, rng: &mut ChaCha8Rng| {
                let cs: Vec<Matrix3<f64>> = (0..2)
                    .map(|w| {
                        let pts: Vec<Vector2<f64>> = t
                            .visible_rim(w, 100, tfc)
                            .iter()
                            .map(|p| {
                                let q = k * (tfc.inverse() * p).coords;
                                Vector2::new(
                                    q.x / q.z + noise.sample(rng),
                                    q.y / q.z + noise.sample(rng),
                                )
                            })
                            .collect();
                        fit_conic_direct(&pts, None).unwrap()
                    })
                    .collect();
                axis_candidates(&cs[0], &cs[1]).unwrap()
            };
            let (va, vb) = (fit(&a, &mut rng), fit(&b, &mut rng));
            let cal = calibrate(&va, &vb, RANK_TOL).unwrap();
            errs.push(relative_errors(&cal.intrinsics, &truth));
        }
        let rms =
            |i: usize| (errs.iter().map(|e| e[i] * e[i]).sum::<f64>() / errs.len() as f64).sqrt();
        let all: Vec<f64> = (0..5).map(rms).collect();
        eprintln!("rms relative errors fx fy skew cx cy: {all:?}");
        for (i, name) in ["fx", "fy", "skew", "cx", "cy"].iter().enumerate() {
            assert!(rms(i) < 0.12, "{name}: rms relative error {}", rms(i));
        }
        let _ = Point3::<f64>::origin();
    }
}
