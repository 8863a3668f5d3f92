//! The normalized Direct Linear Transformation (thesis §3.3.1.2, (3.33)–(3.40)): the
//! pixel homography `G_i^f` of a plane from `n ≥ 4` correspondences `p_f ∝ G p_i`.
//!
//! Conditioning: both point sets are first normalized with Hartley's similarity
//! (translate to the centroid, scale to mean distance √2), the homography `Ĝ` of the
//! normalized points is estimated and then de-normalized, `G = T_f⁻¹ Ĝ T_i`.

use nalgebra::{DMatrix, Matrix3, Vector2, Vector3, SVD};

use super::correspondences::{check_pair, collinear_triple};
use super::error::TwoViewError;
use super::normalization::{apply, hartley_inverse, hartley_transform};

/// Numerical rank test of (3.40): `A` (Hartley-normalized) must have rank 8, i.e. its
/// 8th singular value must exceed this fraction of the largest one.
pub const DLT_RANK_TOL: f64 = 1e-8;

/// The null vector of `A` must be well separated: the smallest singular value must be
/// below this fraction of the 8th (it is 0 on exact data, about the normalized pixel
/// noise otherwise; a ratio near 1 means the system has a 2-D near-null space).
pub const DLT_NULL_SEPARATION: f64 = 0.5;

/// `|det G| / ‖G‖_F³` below this counts as a singular homography.
pub const SINGULAR_TOL: f64 = 1e-12;

/// Iteration cap of the SVDs used in this module.
pub(crate) const SVD_MAX_ITER: usize = 10_000;

/// Eqs. (3.33)–(3.40), normalized: the pixel homography `G_i^f` with `p_f ∝ G p_i`,
/// scaled to `‖G‖_F = 1` (the thesis' `‖g‖ = 1`) and, for determinism, signed so that
/// `det G > 0` (the physical sign is fixed later by the corrected (3.51)).
///
/// The null vector of the `2n × 9` matrix `A` of (3.39) is taken from a full SVD (for
/// `n = 4`, `A` is padded with a zero row to 9 × 9, since the thin SVD of an 8 × 9
/// matrix does not contain the null vector).
///
/// Errors: fewer than 4 points, lists of different lengths, non-finite coordinates,
/// duplicated points, three collinear points in either image (`n = 4`), numerical
/// rank of `A` below 8 or a poorly separated null vector (any `n`, see
/// [`DLT_RANK_TOL`], [`DLT_NULL_SEPARATION`]), or a singular result.
pub fn pixel_homography(
    p_i: &[Vector2<f64>],
    p_f: &[Vector2<f64>],
) -> Result<Matrix3<f64>, TwoViewError> {
    check_pair("the DLT homography", 4, p_i, p_f, "goal")?;
    if p_i.len() == 4 {
        if let Some(indices) = collinear_triple(p_i) {
            return Err(TwoViewError::Collinear {
                view: "initial",
                indices,
            });
        }
        if let Some(indices) = collinear_triple(p_f) {
            return Err(TwoViewError::Collinear {
                view: "goal",
                indices,
            });
        }
    }
    let t_i = hartley_transform(p_i);
    let t_f = hartley_transform(p_f);
    let q_i = apply(&t_i, p_i);
    let q_f = apply(&t_f, p_f);
    let g_n = null_vector_homography(&q_i, &q_f)?;
    denormalize(&g_n, &t_i, &t_f)
}

/// Eq. (3.39) for every correspondence, stacked into (3.40), and its null vector.
fn null_vector_homography(
    q_i: &[Vector2<f64>],
    q_f: &[Vector2<f64>],
) -> Result<Matrix3<f64>, TwoViewError> {
    let n = q_i.len();
    let mut a = DMatrix::<f64>::zeros((2 * n).max(9), 9);
    for (j, (pi, pf)) in q_i.iter().zip(q_f).enumerate() {
        let p = [pi.x, pi.y, 1.0];
        for c in 0..3 {
            // Row 1 of (3.39): [0ᵀ, −p_iᵀ, y_f p_iᵀ].
            a[(2 * j, 3 + c)] = -p[c];
            a[(2 * j, 6 + c)] = pf.y * p[c];
            // Row 2 of (3.39): [p_iᵀ, 0ᵀ, −x_f p_iᵀ].
            a[(2 * j + 1, c)] = p[c];
            a[(2 * j + 1, 6 + c)] = -pf.x * p[c];
        }
    }
    let svd = SVD::try_new(a, false, true, f64::EPSILON, SVD_MAX_ITER).ok_or(
        TwoViewError::NotConverged {
            routine: "SVD of the DLT system",
        },
    )?;
    let s = &svd.singular_values; // sorted in descending order
    if s[7] <= DLT_RANK_TOL * s[0] {
        return Err(TwoViewError::Degenerate {
            reason: format!(
                "the DLT system (3.40) has rank below 8 (σ8/σ1 = {:.2e}): points collinear or too few distinct points",
                s[7] / s[0]
            ),
        });
    }
    if s[8] > DLT_NULL_SEPARATION * s[7] {
        return Err(TwoViewError::Degenerate {
            reason: format!(
                "the DLT system (3.40) has no well separated null vector (σ9/σ8 = {:.2}): the points are not related by one homography or are nearly collinear",
                s[8] / s[7]
            ),
        });
    }
    let v_t = svd.v_t.as_ref().expect("V requested");
    let g = v_t.row(8);
    Ok(Matrix3::new(
        g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8],
    ))
}

/// From the homography `Ĝ` of Hartley-normalized points to `G = T_f⁻¹ Ĝ T_i`: reject a
/// singular `Ĝ` (tested in the normalized coordinates, where its entries are balanced;
/// in pixels `|det G|/‖G‖³` is small for any homography), then scale to `‖G‖_F = 1`
/// with `det G > 0`.
pub(crate) fn denormalize(
    g_n: &Matrix3<f64>,
    t_i: &Matrix3<f64>,
    t_f: &Matrix3<f64>,
) -> Result<Matrix3<f64>, TwoViewError> {
    let norm = g_n.norm();
    if !norm.is_finite() || norm == 0.0 {
        return Err(TwoViewError::Degenerate {
            reason: "the homography estimate is zero or not finite".into(),
        });
    }
    let det = (g_n / norm).determinant();
    if det.abs() < SINGULAR_TOL {
        return Err(TwoViewError::Degenerate {
            reason: format!(
                "the homography estimate is singular (|det Ĝ|/‖Ĝ‖³ = {:.2e} in normalized coordinates): the plane passes through a camera centre",
                det.abs()
            ),
        });
    }
    let g = hartley_inverse(t_f) * g_n * t_i;
    let g = g / g.norm();
    Ok(if g.determinant() < 0.0 { -g } else { g })
}

/// Root-mean-square transfer error `‖p_f − π(G p_i)‖` over the correspondences, in
/// the units of the points (pixels for a pixel homography). Infinite if a point maps
/// to the line at infinity.
pub fn transfer_rms(g: &Matrix3<f64>, p_i: &[Vector2<f64>], p_f: &[Vector2<f64>]) -> f64 {
    if p_i.is_empty() {
        return 0.0;
    }
    let sum: f64 = p_i
        .iter()
        .zip(p_f)
        .map(|(pi, pf)| {
            let q = g * Vector3::new(pi.x, pi.y, 1.0);
            if q.z == 0.0 {
                f64::INFINITY
            } else {
                (Vector2::new(q.x / q.z, q.y / q.z) - pf).norm_squared()
            }
        })
        .sum();
    (sum / p_i.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(g: &Matrix3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
        let q = g * Vector3::new(p.x, p.y, 1.0);
        Vector2::new(q.x / q.z, q.y / q.z)
    }

    fn truth() -> Matrix3<f64> {
        Matrix3::new(1.1, 0.05, 30.0, -0.02, 0.95, -12.0, 1e-4, -2e-4, 1.0)
    }

    fn square() -> Vec<Vector2<f64>> {
        vec![
            Vector2::new(100.0, 80.0),
            Vector2::new(420.0, 95.0),
            Vector2::new(400.0, 390.0),
            Vector2::new(120.0, 360.0),
            Vector2::new(250.0, 210.0),
            Vector2::new(310.0, 150.0),
        ]
    }

    fn same_up_to_scale(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        let (a, b) = (a / a.norm(), b / b.norm());
        (a - b).norm().min((a + b).norm())
    }

    #[test]
    fn recovers_a_known_homography_with_4_and_6_points() {
        let h = truth();
        for n in [4, 6] {
            let p_i: Vec<_> = square().into_iter().take(n).collect();
            let p_f: Vec<_> = p_i.iter().map(|p| map(&h, p)).collect();
            let g = pixel_homography(&p_i, &p_f).unwrap();
            assert!(same_up_to_scale(&g, &h) < 1e-12, "n={n}");
            assert!((g.norm() - 1.0).abs() < 1e-14 && g.determinant() > 0.0);
            assert!(transfer_rms(&g, &p_i, &p_f) < 1e-9);
        }
    }

    #[test]
    fn too_few_points_mismatch_and_nan_are_errors() {
        let p = square();
        assert!(matches!(
            pixel_homography(&p[..3], &p[..3]),
            Err(TwoViewError::TooFewPoints {
                needed: 4,
                got: 3,
                ..
            })
        ));
        assert!(matches!(
            pixel_homography(&p[..5], &p[..4]),
            Err(TwoViewError::LengthMismatch {
                expected: 5,
                got: 4,
                ..
            })
        ));
        let mut q = p.clone();
        q[2].y = f64::NAN;
        assert_eq!(
            pixel_homography(&p, &q),
            Err(TwoViewError::NonFinite {
                view: "goal",
                index: 2
            })
        );
        let mut q = p.clone();
        q[3] = q[1];
        assert_eq!(
            pixel_homography(&q, &p),
            Err(TwoViewError::DuplicatePoints {
                view: "initial",
                first: 1,
                second: 3
            })
        );
    }

    #[test]
    fn collinear_points_are_rejected() {
        let h = truth();
        // Four points with three on a line (n = 4): explicit test in either image.
        let p_i = vec![
            Vector2::new(100.0, 100.0),
            Vector2::new(200.0, 150.0),
            Vector2::new(300.0, 200.0),
            Vector2::new(150.0, 300.0),
        ];
        let p_f: Vec<_> = p_i.iter().map(|p| map(&h, p)).collect();
        assert!(matches!(
            pixel_homography(&p_i, &p_f),
            Err(TwoViewError::Collinear {
                view: "initial",
                indices: [0, 1, 2]
            })
        ));
        let p_g = square()[..4].to_vec();
        assert!(matches!(
            pixel_homography(&p_g, &p_i),
            Err(TwoViewError::Collinear { view: "goal", .. })
        ));
        // All six points on one line (n > 4): rank of A below 8.
        let line: Vec<_> = (0..6)
            .map(|k| Vector2::new(50.0 + 40.0 * k as f64, 70.0 + 25.0 * k as f64))
            .collect();
        let line_f: Vec<_> = line.iter().map(|p| map(&h, p)).collect();
        assert!(matches!(
            pixel_homography(&line, &line_f),
            Err(TwoViewError::Degenerate { .. })
        ));
        // Five points on a line and one off it: still rank 7.
        let mut five = line.clone();
        five[5] = Vector2::new(300.0, 40.0);
        let five_f: Vec<_> = five.iter().map(|p| map(&h, p)).collect();
        assert!(matches!(
            pixel_homography(&five, &five_f),
            Err(TwoViewError::Degenerate { .. })
        ));
    }
}
