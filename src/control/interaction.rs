//! The interaction matrix (image Jacobian) of normalized image points, thesis §4.2.1.1.

use nalgebra::{DMatrix, Matrix2x6, Vector2};

/// Eq. (4.21): `ṁ = J_i w` for a normalized point `m = (x, y)` at depth `Z` in the
/// camera frame, with `w = [v; ω]` the camera's body twist (4.10):
///
/// ```text
/// J_i = [ −1/Z   0    x/Z   x y     −(1 + x²)   y ]
///       [  0    −1/Z  y/Z   1 + y²   −x y      −x ]
/// ```
pub fn point_interaction(m: Vector2<f64>, z: f64) -> Matrix2x6<f64> {
    let (x, y) = (m.x, m.y);
    let iz = 1.0 / z;
    Matrix2x6::new(
        -iz,
        0.0,
        x * iz,
        x * y,
        -(1.0 + x * x),
        y,
        0.0,
        -iz,
        y * iz,
        1.0 + y * y,
        -x * y,
        -x,
    )
}

/// Eq. (4.24): the `2n × 6` interaction matrix of `n` points, rows `2j, 2j+1` for point
/// `j` in the order of the state vector (4.23).
pub fn stacked_interaction(points: &[Vector2<f64>], depths: &[f64]) -> DMatrix<f64> {
    assert_eq!(points.len(), depths.len(), "one depth per point");
    let mut j = DMatrix::zeros(2 * points.len(), 6);
    for (i, (m, z)) in points.iter().zip(depths).enumerate() {
        j.fixed_view_mut::<2, 6>(2 * i, 0)
            .copy_from(&point_interaction(*m, *z));
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{twist_exp, Twist};
    use nalgebra::{Point3, Vector6};
    use proptest::prelude::*;

    fn project(p: &Point3<f64>) -> Vector2<f64> {
        Vector2::new(p.x / p.z, p.y / p.z)
    }

    proptest! {
        /// The analytic matrix matches central finite differences of the projection of a
        /// fixed point seen from a camera moving with each unit twist.
        #[test]
        fn matches_finite_differences(x in -1.0..1.0f64, y in -1.0..1.0f64, z in 0.3..5.0f64) {
            let p = Point3::new(x * z, y * z, z);
            let j = point_interaction(Vector2::new(x, y), z);
            let h = 1e-6;
            for k in 0..6 {
                let mut w = Twist::zeros();
                w[k] = 1.0;
                // camera moves by exp(w h): the point in the new camera frame is M⁻¹ p.
                let plus = twist_exp(&w, h).inverse() * p;
                let minus = twist_exp(&w, -h).inverse() * p;
                let fd = (project(&plus) - project(&minus)) / (2.0 * h);
                let col: Vector2<f64> = j.column(k).into_owned();
                prop_assert!((fd - col).norm() < 1e-6 * (1.0 + col.norm()), "column {k}: fd {fd} vs {col}");
            }
        }
    }

    #[test]
    fn stacking_places_blocks_in_order() {
        let pts = [Vector2::new(0.1, 0.2), Vector2::new(-0.3, 0.4)];
        let j = stacked_interaction(&pts, &[2.0, 3.0]);
        assert_eq!(j.nrows(), 4);
        let w = Vector6::new(0.1, -0.2, 0.3, 0.01, 0.02, -0.03);
        let v = &j * w;
        let b = point_interaction(pts[1], 3.0) * w;
        assert!((v[2] - b[0]).abs() < 1e-15 && (v[3] - b[1]).abs() < 1e-15);
    }
}
