//! The direct least-squares ellipse fit of Fitzgibbon, Pilu and Fisher ([FPF99], PAMI
//! 1999; the fit the thesis' simulator uses, §6.1.2) in the numerically stable form of
//! Halíř and Flusser (WSCG 1998): minimize the algebraic distance `Σ wₖ (aᵀ dₖ)²`
//! (`a` the coefficients of (2.3), `dₖ = [u², uv, v², u, v, 1]`) subject to
//! `4ac − b² = 1`, which always returns an ellipse. Split `a = [a₁; a₂]` (quadratic and
//! linear parts) and the scatter matrix into `S₁, S₂, S₃`: `a₂ = −S₃⁻¹S₂ᵀa₁`, and `a₁` is
//! the eigenvector of the 3×3 non-symmetric `C₁⁻¹(S₁ − S₂S₃⁻¹S₂ᵀ)` that meets the
//! constraint, solved exactly by [`crate::geometry::eigen3`].
//!
//! This is the one direct fit of the crate: the projected sensing of coaxial targets
//! (and so the Fig. 6.18 sweep, bit for bit), the vision's robust and weighted fits of
//! rim points, the refinement's own-fit residuals.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::conic_matrix;
use crate::geometry::eigen3::real_eigenpairs;

/// Fewest points of a direct fit: five fix a conic.
pub const MIN_POINTS: usize = 5;

/// Why an ellipse could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConicFitError {
    #[error("{got} points cannot fix an ellipse (at least {MIN_POINTS} are needed)")]
    TooFewPoints { got: usize },
    #[error("point {index} is not finite")]
    NonFinite { index: usize },
    #[error("the points do not determine an ellipse ({reason})")]
    Degenerate { reason: &'static str },
}

/// The direct least-squares ellipse fit (module doc) of `points` (pixels), each with its
/// weight in the algebraic distance (`None`: all 1; `Some` must give one per point).
///
/// The points are first translated to their (weighted) centroid and scaled to an RMS
/// radius of √2 (Hartley's conditioning); the conic is mapped back to pixels,
/// symmetrized and scaled to unit Frobenius norm. Its sign is that of the eigenvector
/// (either; [`super::Conic::fit`] gives the `C₁₁ + C₂₂ ≥ 0` one). At least
/// [`MIN_POINTS`] finite points, not all collinear, with a positive sum of weights.
pub fn fit_conic_direct(
    points: &[Vector2<f64>],
    weights: Option<&[f64]>,
) -> Result<Matrix3<f64>, ConicFitError> {
    if let Some(w) = weights {
        assert_eq!(w.len(), points.len(), "one weight per point");
    }
    if points.len() < MIN_POINTS {
        return Err(ConicFitError::TooFewPoints { got: points.len() });
    }
    if let Some(index) = points
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite()))
    {
        return Err(ConicFitError::NonFinite { index });
    }
    // Unit weights multiply exactly, so `None` and all-ones weights give the same bits.
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    let wsum: f64 = (0..points.len()).map(w).sum();
    if !(wsum > 0.0 && wsum.is_finite()) {
        return Err(ConicFitError::Degenerate {
            reason: "the weights do not sum to a positive number",
        });
    }
    let centroid = points
        .iter()
        .enumerate()
        .map(|(i, p)| p * w(i))
        .sum::<Vector2<f64>>()
        / wsum;
    let rms = (points
        .iter()
        .enumerate()
        .map(|(i, p)| (p - centroid).norm_squared() * w(i))
        .sum::<f64>()
        / wsum)
        .sqrt();
    if rms <= 0.0 {
        return Err(ConicFitError::Degenerate {
            reason: "all points coincide",
        });
    }
    let scale = std::f64::consts::SQRT_2 / rms;
    // Scatter matrices of the quadratic part D1 = [x², xy, y²] and linear part D2 = [x, y, 1].
    let mut s1 = Matrix3::<f64>::zeros();
    let mut s2 = Matrix3::<f64>::zeros();
    let mut s3 = Matrix3::<f64>::zeros();
    // The symmetric s1, s3 accumulate their upper triangles only (the same products in
    // the same order as the full outer products, so the same bits), s3's last column and
    // s2's are products with 1.
    for (k, p) in points.iter().enumerate() {
        let wk = w(k);
        let q = (p - centroid) * scale;
        let d1 = [q.x * q.x, q.x * q.y, q.y * q.y];
        let d2 = [q.x, q.y];
        for i in 0..3 {
            for j in i..3 {
                s1[(i, j)] += d1[i] * d1[j] * wk;
            }
            for j in 0..2 {
                s2[(i, j)] += d1[i] * d2[j] * wk;
            }
            s2[(i, 2)] += d1[i] * wk;
        }
        s3[(0, 0)] += d2[0] * d2[0] * wk;
        s3[(0, 1)] += d2[0] * d2[1] * wk;
        s3[(1, 1)] += d2[1] * d2[1] * wk;
        s3[(0, 2)] += d2[0] * wk;
        s3[(1, 2)] += d2[1] * wk;
        s3[(2, 2)] += wk;
    }
    for (i, j) in [(1, 0), (2, 0), (2, 1)] {
        s1[(i, j)] = s1[(j, i)];
        s3[(i, j)] = s3[(j, i)];
    }
    let s3_inv = s3.try_inverse().ok_or(ConicFitError::Degenerate {
        reason: "the points are collinear",
    })?;
    let t = -s3_inv * s2.transpose();
    let m = s1 + s2 * t;
    // Premultiply by C1⁻¹ for C1 = [[0, 0, 2], [0, −1, 0], [2, 0, 0]].
    let m = Matrix3::new(
        m[(2, 0)] / 2.0,
        m[(2, 1)] / 2.0,
        m[(2, 2)] / 2.0,
        -m[(1, 0)],
        -m[(1, 1)],
        -m[(1, 2)],
        m[(0, 0)] / 2.0,
        m[(0, 1)] / 2.0,
        m[(0, 2)] / 2.0,
    );
    // The eigenvector with 4ac − b² > 0 (the one of the smallest positive eigenvalue for
    // exact arithmetic; the largest 4ac − b² under rounding).
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for (_, a1) in real_eigenpairs(&m) {
        let cond = 4.0 * a1.x * a1.z - a1.y * a1.y;
        if cond > 0.0 && best.is_none_or(|(c, _)| cond > c) {
            best = Some((cond, a1));
        }
    }
    let (_, a1) = best.ok_or(ConicFitError::Degenerate {
        reason: "no ellipse-specific solution",
    })?;
    let a2 = t * a1;
    let conditioned = conic_matrix(&[a1.x, a1.y, a1.z, a2.x, a2.y, a2.z]);
    // Undo the conditioning x' = S (x − c): C = Sᵀ C' S with S the 3×3 similarity.
    let s = Matrix3::new(
        scale,
        0.0,
        -scale * centroid.x,
        0.0,
        scale,
        -scale * centroid.y,
        0.0,
        0.0,
        1.0,
    );
    let c = s.transpose() * conditioned * s;
    let c = (c + c.transpose()) * 0.5;
    let c = c / c.norm();
    if c.iter().all(|x| x.is_finite()) {
        Ok(c)
    } else {
        Err(ConicFitError::Degenerate {
            reason: "the fit is not finite",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::conic::{circle_image, sampson, Conic, Ellipse};
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn k62() -> Matrix3<f64> {
        Matrix3::new(468.2, 1.0, 310.0, 0.0, 427.2, 230.0, 0.0, 0.0, 1.0)
    }

    fn target_from_camera() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.3, -0.9, 0.6),
            UnitQuaternion::from_euler_angles(1.9, 0.2, 0.1),
        )
    }

    fn pixel(k: &Matrix3<f64>, tfc: &Isometry3<f64>, p: Point3<f64>) -> Vector2<f64> {
        let q = k * (tfc.inverse() * p).coords;
        Vector2::new(q.x / q.z, q.y / q.z)
    }

    /// `a` scaled to `b`'s sign.
    fn same_sign(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
        if (a.transpose() * b).trace() < 0.0 {
            -a
        } else {
            *a
        }
    }

    fn ellipse() -> Ellipse {
        crate::geometry::conic::ellipse::test_ellipse()
    }

    #[test]
    fn direct_fit_recovers_the_projected_circle() {
        let (k, tfc) = (k62(), target_from_camera());
        let circle = |phi: f64| Point3::new(0.1 * phi.cos(), 0.1 * phi.sin(), 0.25);
        let truth = circle_image(&k, &tfc.inverse(), &Vector3::new(0.0, 0.0, 0.25), 0.1).unwrap();
        // A partial arc (as under self-occlusion), exact points.
        let pts: Vec<Vector2<f64>> = (0..40)
            .map(|j| pixel(&k, &tfc, circle(-1.0 + 2.5 * j as f64 / 39.0)))
            .collect();
        let fit = fit_conic_direct(&pts, None).unwrap();
        assert!(
            (same_sign(&fit, &truth) - truth).norm() < 1e-9,
            "{fit} vs {truth}"
        );
        // Noisy points: the fitted ellipse passes within a fraction of a pixel.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noisy: Vec<Vector2<f64>> = pts
            .iter()
            .map(|p| p + Vector2::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2)))
            .collect();
        let fit = fit_conic_direct(&noisy, None).unwrap();
        let c = Conic(truth).centre().unwrap();
        let cf = Conic(fit).centre().unwrap();
        assert!(
            (c - cf).norm() < 3.0,
            "centre {} vs {}",
            c.transpose(),
            cf.transpose()
        );
        assert!(matches!(
            fit_conic_direct(&pts[..4], None),
            Err(ConicFitError::TooFewPoints { got: 4 })
        ));
    }

    #[test]
    fn exact_points_give_the_exact_ellipse() {
        let e = ellipse();
        // Only an arc of 120°: the direct fit is still exact on exact data.
        let pts: Vec<_> = (0..30).map(|k| e.point(0.3 + k as f64 * 0.07)).collect();
        let f = Conic::fit(&pts, None).unwrap().ellipse().unwrap();
        assert!((f.centre - e.centre).norm() < 1e-6, "{f:?}");
        assert!((f.semi_major - e.semi_major).abs() < 1e-6);
        assert!((f.semi_minor - e.semi_minor).abs() < 1e-6);
    }

    #[test]
    fn always_an_ellipse_even_for_hyperbolic_data() {
        // Points on the hyperbola xy = 100: FPF still returns an ellipse.
        let pts: Vec<_> = (1..20)
            .map(|k| {
                let x = k as f64 * 3.0;
                Vector2::new(x, 100.0 / x)
            })
            .collect();
        let c = Conic::fit(&pts, None).unwrap();
        let [a, b, cc, ..] = c.coefficients();
        assert!(4.0 * a * cc - b * b > 0.0);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let line: Vec<_> = (0..10)
            .map(|k| Vector2::new(k as f64, 2.0 * k as f64))
            .collect();
        assert!(fit_conic_direct(&line, None).is_err());
        assert_eq!(
            fit_conic_direct(&line[..4], None),
            Err(ConicFitError::TooFewPoints { got: 4 })
        );
        let e = ellipse();
        let mut pts: Vec<_> = (0..8).map(|k| e.point(k as f64 * 0.8)).collect();
        assert!(fit_conic_direct(&pts, Some(&[0.0; 8])).is_err());
        pts[3].y = f64::NAN;
        assert_eq!(
            fit_conic_direct(&pts, None),
            Err(ConicFitError::NonFinite { index: 3 })
        );
    }

    #[test]
    fn unit_weights_are_no_weights_bit_for_bit() {
        let e = ellipse();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let pts: Vec<_> = (0..50)
            .map(|k| e.point(k as f64 * 0.05) + Vector2::new(rng.random(), rng.random()))
            .collect();
        assert_eq!(
            fit_conic_direct(&pts, None),
            fit_conic_direct(&pts, Some(&vec![1.0; pts.len()]))
        );
    }

    proptest! {
        /// From exact points on an arc of a random ellipse (down to five points on a
        /// quarter of it), the fit is that ellipse.
        #[test]
        fn direct_fit_recovers_a_known_ellipse(
            centre in proptest::array::uniform2(0.0..640.0f64),
            a in 5.0..200.0f64,
            ratio in 0.2..1.0f64,
            angle in -1.57..1.57f64,
            start in -3.2..3.2f64,
            arc in 1.6..6.3f64,
            n in MIN_POINTS..60usize,
        ) {
            let e = Ellipse {
                centre: Vector2::new(centre[0], centre[1]),
                semi_major: a,
                semi_minor: a * ratio,
                angle,
            };
            let pts: Vec<_> = (0..n)
                .map(|k| e.point(start + arc * k as f64 / n as f64))
                .collect();
            let fit = fit_conic_direct(&pts, None).unwrap();
            prop_assert!((fit.norm() - 1.0).abs() < 1e-12);
            let truth = e.conic().0;
            let err = (same_sign(&fit, &truth) - truth).norm();
            prop_assert!(err < 1e-6, "{err}: {fit} vs {truth}");
            for p in &pts {
                prop_assert!(sampson(&fit, p).abs() < 1e-6);
            }
        }

        /// Weights are the multiplicity of a point: weight 2 is the point twice.
        #[test]
        fn integer_weights_are_repeated_points(
            seed in 0u64..1000,
            n in 6..40usize,
        ) {
            let e = ellipse();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let pts: Vec<_> = (0..n)
                .map(|k| e.point(k as f64 * 0.1) + Vector2::new(rng.random(), rng.random()))
                .collect();
            let weights: Vec<f64> = (0..n).map(|_| rng.random_range(1..4) as f64).collect();
            let repeated: Vec<_> = pts
                .iter()
                .zip(&weights)
                .flat_map(|(p, &w)| std::iter::repeat_n(*p, w as usize))
                .collect();
            let a = fit_conic_direct(&pts, Some(&weights)).unwrap();
            let b = fit_conic_direct(&repeated, None).unwrap();
            prop_assert!((same_sign(&a, &b) - b).norm() < 1e-9, "{a} vs {b}");
        }
    }
}
