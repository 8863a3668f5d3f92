//! Hartley's isotropic normalization of image points (the conditioning step that makes
//! the DLT of §3.3.1.2 well posed in pixels): translate the centroid to the origin and
//! scale so that the mean distance to it is √2.

use nalgebra::{Matrix3, Vector2, Vector3};

/// The similarity `T` with `T [x, y, 1]ᵀ` normalized as described in the module doc.
/// The points must be finite and not all equal (checked by the callers).
pub fn hartley_transform(points: &[Vector2<f64>]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let c = points.iter().fold(Vector2::zeros(), |a, p| a + p) / n;
    let mean = points.iter().map(|p| (p - c).norm()).sum::<f64>() / n;
    let s = std::f64::consts::SQRT_2 / mean;
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

/// `T⁻¹` of a transform built by [`hartley_transform`], in closed form.
pub fn hartley_inverse(t: &Matrix3<f64>) -> Matrix3<f64> {
    let s = t[(0, 0)];
    Matrix3::new(
        1.0 / s,
        0.0,
        -t[(0, 2)] / s,
        0.0,
        1.0 / s,
        -t[(1, 2)] / s,
        0.0,
        0.0,
        1.0,
    )
}

/// Apply `T` to non-homogeneous points, returning non-homogeneous points.
pub fn apply(t: &Matrix3<f64>, points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    points
        .iter()
        .map(|p| {
            let q = t * Vector3::new(p.x, p.y, 1.0);
            Vector2::new(q.x / q.z, q.y / q.z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalized_points_have_zero_centroid_and_mean_distance_sqrt2() {
        let p = [
            Vector2::new(10.0, 20.0),
            Vector2::new(300.0, 25.0),
            Vector2::new(150.0, 400.0),
        ];
        let t = hartley_transform(&p);
        let q = apply(&t, &p);
        let c = q.iter().fold(Vector2::zeros(), |a, p| a + p) / 3.0;
        assert!(c.norm() < 1e-13);
        let mean = q.iter().map(|p| p.norm()).sum::<f64>() / 3.0;
        assert!((mean - std::f64::consts::SQRT_2).abs() < 1e-13);
        assert!((hartley_inverse(&t) * t - Matrix3::identity()).norm() < 1e-13);
    }
}
