//! Pole and polar (thesis §2.1.3): the polar of a point `x` with respect to `C` is the
//! line `l = Cx` (Theorem 2.1.3.1: the tangent at `x` when `x` is on `C`), and `x` is
//! the pole of `l`, `x = C⁻¹ l`. The centre of an ellipse is the pole of the line at
//! infinity `(0, 0, 1)ᵀ`; the image of a circle's centre is the pole of the vanishing
//! line of the circle's plane.

use nalgebra::{Matrix3, Vector2, Vector3};

/// The polar line `C x` of the point `x` (Theorem 2.1.3.1).
pub fn polar(c: &Matrix3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
    c * x
}

/// The pole `C⁻¹ l` of the line `l`, as a pixel. `None` when `C` is singular or the pole
/// is at infinity.
pub fn pole(c: &Matrix3<f64>, line: &Vector3<f64>) -> Option<Vector2<f64>> {
    let x = c.try_inverse()? * line;
    (x.z.abs() > f64::EPSILON * x.norm()).then(|| x.xy() / x.z)
}

/// The centre of the conic: the pole of the line at infinity. For the image of a circle
/// this is the centre of the imaged ellipse, which differs from the image of the
/// circle's centre under perspective.
pub fn centre(c: &Matrix3<f64>) -> Option<Vector2<f64>> {
    pole(c, &Vector3::z())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::conic::{intersect_line, Ellipse, LineConicIntersection};
    use proptest::prelude::*;

    proptest! {
        /// The polar of an outside point meets the ellipse in the two points whose
        /// tangents pass through it (Theorem 2.1.3.2); the pole of that polar is the
        /// point again.
        #[test]
        fn polar_meets_the_conic_at_the_tangency_points(
            a in 5.0..100.0f64,
            ratio in 0.1..1.0f64,
            angle in -1.5..1.5f64,
            t in -3.2..3.2f64,
            out in 0.1..5.0f64,
        ) {
            let e = Ellipse {
                centre: Vector2::new(300.0, 200.0),
                semi_major: a,
                semi_minor: a * ratio,
                angle,
            };
            let c = e.conic().0;
            let x = e.point(t) + e.normal(t) * (out * a);
            let xh = Vector3::new(x.x, x.y, 1.0);
            let l = polar(&c, &xh);
            let back = pole(&c, &l).unwrap();
            prop_assert!((back - x).norm() < 1e-7 * (1.0 + x.norm()), "{back} vs {x}");
            let LineConicIntersection::Real(pts) = intersect_line(&c, &l) else {
                return Err(TestCaseError::fail("an outside point's polar meets the ellipse"));
            };
            for y in pts {
                // The tangent at y (its polar) passes through x.
                let tangent = polar(&c, &y);
                prop_assert!(
                    tangent.dot(&xh).abs() < 1e-8 * tangent.norm() * xh.norm(),
                    "{tangent} misses {x}"
                );
            }
        }
    }

    #[test]
    fn the_centre_is_the_pole_of_the_line_at_infinity() {
        let e = Ellipse {
            centre: Vector2::new(312.4, 205.7),
            semi_major: 40.0,
            semi_minor: 22.0,
            angle: 0.6,
        };
        let c = e.conic().0;
        assert!((centre(&c).unwrap() - e.centre).norm() < 1e-9);
        // A degenerate (rank-1) conic has no pole.
        let l = Vector3::new(1.0, 2.0, 3.0);
        assert!(pole(&(l * l.transpose()), &Vector3::z()).is_none());
    }
}
