//! The Euclidean homography from the pixel homography (thesis §3.3.2, (3.41)–(3.51)):
//! undo the intrinsics, fix the scale with the second singular value and the sign with
//! the positive-depth condition (3.51), corrected.

use nalgebra::{Matrix3, Vector2, Vector3, SVD};

use super::dlt::{pixel_homography, SVD_MAX_ITER};
use super::error::TwoViewError;
use crate::geometry::Intrinsics;

/// Eqs. (3.42) and (3.50)–(3.51): `H_i^f` from a pixel homography `G` (any scale) and
/// `K`, with `m_f ∝ H m_i` on the normalized homogeneous points `m_i`, `m_f` of the
/// plane.
///
/// - (3.42): `H̃ = K⁻¹ G K`;
/// - (3.50): `H = H̃ / σ₂(H̃)`, so that `H = ±(R_i^f + ts_i^f n_iᵀ)`;
/// - (3.51), corrected (THESIS-ERRATA; printed `m_fᵀ(H m_f) > 0`): the sign making
///   `m̃_f^jᵀ (H m̃_i^j) > 0` for every point `j` (then `H m̃_i = (Z_i/Z_f) m̃_f` with a
///   positive factor). An error when the points disagree.
pub fn euclidean_homography(
    g: &Matrix3<f64>,
    k: &Intrinsics,
    m_i: &[Vector3<f64>],
    m_f: &[Vector3<f64>],
) -> Result<Matrix3<f64>, TwoViewError> {
    k.check().map_err(TwoViewError::InvalidIntrinsics)?;
    let h_tilde = k.inverse() * g * k.matrix();
    normalize_and_sign(&h_tilde, m_i, m_f)
}

/// The Euclidean homography directly from normalized homogeneous points (the DLT of
/// (3.33)–(3.40) with `K = I`, then (3.50)–(3.51) as in [`euclidean_homography`]).
pub fn euclidean_homography_normalized(
    m_i: &[Vector3<f64>],
    m_f: &[Vector3<f64>],
) -> Result<Matrix3<f64>, TwoViewError> {
    let xy = |m: &[Vector3<f64>]| -> Vec<Vector2<f64>> {
        m.iter()
            .map(|v| Vector2::new(v.x / v.z, v.y / v.z))
            .collect()
    };
    let g = pixel_homography(&xy(m_i), &xy(m_f))?;
    normalize_and_sign(&g, m_i, m_f)
}

/// (3.50) and corrected (3.51) on `H̃ = λ H`.
pub fn normalize_and_sign(
    h_tilde: &Matrix3<f64>,
    m_i: &[Vector3<f64>],
    m_f: &[Vector3<f64>],
) -> Result<Matrix3<f64>, TwoViewError> {
    if m_i.len() != m_f.len() {
        return Err(TwoViewError::LengthMismatch {
            view: "goal",
            expected: m_i.len(),
            got: m_f.len(),
        });
    }
    if m_i.is_empty() {
        return Err(TwoViewError::TooFewPoints {
            method: "the sign test (3.51)",
            needed: 1,
            got: 0,
        });
    }
    for (view, m) in [("initial", m_i), ("goal", m_f)] {
        if let Some(index) = m.iter().position(|v| !v.iter().all(|x| x.is_finite())) {
            return Err(TwoViewError::NonFinite { view, index });
        }
    }
    let sigma2 = second_singular_value(h_tilde)?;
    if sigma2.is_nan() || sigma2 <= 0.0 {
        return Err(TwoViewError::Degenerate {
            reason: "σ₂ of the homography is zero".into(),
        });
    }
    let h = h_tilde / sigma2;
    let (mut positive, mut negative) = (0, 0);
    for (mi, mf) in m_i.iter().zip(m_f) {
        let s = mf.dot(&(h * mi));
        if s > 0.0 {
            positive += 1;
        } else if s < 0.0 {
            negative += 1;
        }
    }
    match (positive, negative) {
        (p, 0) if p == m_i.len() => Ok(h),
        (0, q) if q == m_i.len() => Ok(-h),
        (positive, negative) => Err(TwoViewError::InconsistentSign { positive, negative }),
    }
}

/// (3.44): `σ₂`, the middle singular value.
pub(crate) fn second_singular_value(m: &Matrix3<f64>) -> Result<f64, TwoViewError> {
    let svd = SVD::try_new(*m, false, false, f64::EPSILON, SVD_MAX_ITER).ok_or(
        TwoViewError::NotConverged {
            routine: "SVD of the homography",
        },
    )?;
    Ok(svd.singular_values[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{homogeneous, rodrigues};

    #[test]
    fn scale_and_sign_are_recovered_from_a_scaled_pixel_homography() {
        let k = Intrinsics::THESIS_6_1;
        let r = rodrigues(&Vector3::new(0.3, -0.5, 0.8).normalize(), 0.4);
        let ts = Vector3::new(0.2, -0.1, 0.3);
        let n = Vector3::new(0.1, -0.2, 1.0).normalize();
        let h = r + ts * n.transpose();
        // Points on the plane nᵀP = 1 seen from C_i.
        let pts = [(-0.2, -0.1), (0.25, -0.15), (0.2, 0.2), (-0.15, 0.18)];
        let m_i: Vec<_> = pts
            .iter()
            .map(|&(x, y)| {
                let z = (1.0 - n.x * x - n.y * y) / n.z;
                Vector3::new(x / z, y / z, 1.0)
            })
            .collect();
        let m_f: Vec<_> = m_i
            .iter()
            .map(|m| {
                let q = h * m;
                q / q.z
            })
            .collect();
        for lambda in [2.5, -0.03] {
            let g = k.matrix() * h * k.inverse() * lambda;
            let back = euclidean_homography(&g, &k, &m_i, &m_f).unwrap();
            assert!((back - h).norm() < 1e-12, "λ = {lambda}");
        }
        let direct = euclidean_homography_normalized(&m_i, &m_f).unwrap();
        assert!((direct - h).norm() < 1e-12);
        // A wrong correspondence far on the opposite side of the image centre makes
        // m_fᵀ H m_i negative for that point only: 1 + x_f x' + y_f y' = 1 − 2 < 0.
        let mut bad = m_f.clone();
        let c = 2.0 / m_f[0].xy().norm_squared();
        bad[0] = homogeneous(-m_f[0].xy() * c);
        assert!(matches!(
            normalize_and_sign(&h, &m_i, &bad),
            Err(TwoViewError::InconsistentSign {
                positive: 3,
                negative: 1
            })
        ));
    }
}
