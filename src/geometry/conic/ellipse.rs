//! The geometric form of an ellipse (centre, semi-axes, angle of the major axis) and
//! its conic matrix `C` of (2.6), both ways; the ellipse of a region's second moments.

use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector2};
use serde::Serialize;

use super::Conic;

/// An ellipse in pixel coordinates: `centre`, semi-axes `a ≥ b > 0` and the angle of
/// the major axis from the image x axis (radians, in `(−π/2, π/2]`, towards +y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ellipse {
    pub centre: Vector2<f64>,
    pub semi_major: f64,
    pub semi_minor: f64,
    pub angle: f64,
}

impl Conic {
    /// The geometric ellipse, or `None` when the conic is not a real ellipse.
    pub fn ellipse(&self) -> Option<Ellipse> {
        let m = &self.0;
        let a2 = Matrix2::new(m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]);
        let centre = a2.try_inverse()? * -Vector2::new(m[(0, 2)], m[(1, 2)]);
        let f0 = m[(2, 2)] + m[(0, 2)] * centre.x + m[(1, 2)] * centre.y;
        let eig = SymmetricEigen::new(a2);
        let (l0, l1) = (eig.eigenvalues[0], eig.eigenvalues[1]);
        // Real ellipse: both eigenvalues of one sign, f0 of the other.
        if !(l0 * l1 > 0.0 && f0 * l0 < 0.0) {
            return None;
        }
        let (r0, r1) = ((-f0 / l0).sqrt(), (-f0 / l1).sqrt());
        let (major, minor, axis) = if r0 >= r1 {
            (r0, r1, eig.eigenvectors.column(0).into_owned())
        } else {
            (r1, r0, eig.eigenvectors.column(1).into_owned())
        };
        let mut angle = axis.y.atan2(axis.x);
        if angle <= -std::f64::consts::FRAC_PI_2 {
            angle += std::f64::consts::PI;
        } else if angle > std::f64::consts::FRAC_PI_2 {
            angle -= std::f64::consts::PI;
        }
        Some(Ellipse {
            centre,
            semi_major: major,
            semi_minor: minor,
            angle,
        })
    }
}

impl Ellipse {
    /// The conic matrix `C` of (2.6) of this ellipse:
    /// `(x − c)ᵀ A (x − c) = 1` with `A = R diag(1/a², 1/b²) Rᵀ`.
    pub fn conic(&self) -> Conic {
        let (s, c) = self.angle.sin_cos();
        let r = Matrix2::new(c, -s, s, c);
        let a =
            r * Matrix2::from_diagonal(&Vector2::new(
                1.0 / self.semi_major.powi(2),
                1.0 / self.semi_minor.powi(2),
            )) * r.transpose();
        let ac = a * self.centre;
        Conic::from_matrix(Matrix3::new(
            a[(0, 0)],
            a[(0, 1)],
            -ac.x,
            a[(1, 0)],
            a[(1, 1)],
            -ac.y,
            -ac.x,
            -ac.y,
            self.centre.dot(&ac) - 1.0,
        ))
    }

    /// The ellipse of semi-axes `2√λ` along the eigenvectors of `covariance` (second
    /// central moments, pixels²): the ellipse itself for a filled ellipse's moments.
    pub fn from_moments(centre: Vector2<f64>, covariance: &Matrix2<f64>) -> Ellipse {
        let eig = nalgebra::SymmetricEigen::new(*covariance);
        let (i, j) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
            (0, 1)
        } else {
            (1, 0)
        };
        let axis = eig.eigenvectors.column(i);
        let mut angle = axis.y.atan2(axis.x);
        if angle <= -std::f64::consts::FRAC_PI_2 {
            angle += std::f64::consts::PI;
        } else if angle > std::f64::consts::FRAC_PI_2 {
            angle -= std::f64::consts::PI;
        }
        Ellipse {
            centre,
            semi_major: 2.0 * eig.eigenvalues[i].max(0.0).sqrt(),
            semi_minor: 2.0 * eig.eigenvalues[j].max(0.0).sqrt(),
            angle,
        }
    }

    /// The point of parameter `t` (radians): `c + R [a cos t, b sin t]`.
    pub fn point(&self, t: f64) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.semi_major * t.cos(), self.semi_minor * t.sin());
        self.centre + Vector2::new(c * x - s * y, s * x + c * y)
    }

    /// The outward unit normal at the point of parameter `t`.
    pub fn normal(&self, t: f64) -> Vector2<f64> {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.semi_minor * t.cos(), self.semi_major * t.sin());
        Vector2::new(c * x - s * y, s * x + c * y).normalize()
    }
}

/// The ellipse the unit tests of the conics share.
#[cfg(test)]
pub(crate) fn test_ellipse() -> Ellipse {
    Ellipse {
        centre: Vector2::new(312.4, 205.7),
        semi_major: 40.0,
        semi_minor: 22.0,
        angle: 0.6,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use proptest::prelude::*;

    fn ellipse() -> Ellipse {
        test_ellipse()
    }

    #[test]
    fn conic_and_ellipse_round_trip() {
        let e = ellipse();
        let c = e.conic();
        for k in 0..12 {
            assert!(c.eval(e.point(k as f64 * 0.5)).abs() < 1e-12);
        }
        let back = c.ellipse().unwrap();
        assert!((back.centre - e.centre).norm() < 1e-9);
        assert!((back.semi_major - 40.0).abs() < 1e-9);
        assert!((back.semi_minor - 22.0).abs() < 1e-9);
        assert!((back.angle - 0.6).abs() < 1e-9);
        assert!((c.pole(&Vector3::new(0.0, 0.0, 1.0)).unwrap() - e.centre).norm() < 1e-9);
    }

    proptest! {
        /// Ellipse → conic → ellipse is the identity (the angle modulo π), and the
        /// moments of the filled ellipse give it back.
        #[test]
        fn ellipse_round_trips(
            centre in proptest::array::uniform2(-500.0..500.0f64),
            a in 1.0..300.0f64,
            ratio in 0.05..0.95f64,
            angle in -1.5..1.5f64,
        ) {
            let e = Ellipse {
                centre: Vector2::new(centre[0], centre[1]),
                semi_major: a,
                semi_minor: a * ratio,
                angle,
            };
            let back = e.conic().ellipse().unwrap();
            let tol = 1e-7 * (a + e.centre.norm());
            prop_assert!((back.centre - e.centre).norm() < tol);
            prop_assert!((back.semi_major - e.semi_major).abs() < tol);
            prop_assert!((back.semi_minor - e.semi_minor).abs() < tol);
            prop_assert!((back.angle - e.angle).abs() < 1e-6, "{} vs {}", back.angle, e.angle);
            // A filled ellipse has covariance R diag(a², b²) Rᵀ / 4.
            let (s, c) = angle.sin_cos();
            let r = Matrix2::new(c, -s, s, c);
            let cov = r * Matrix2::from_diagonal(&Vector2::new(a * a, e.semi_minor.powi(2)))
                * r.transpose() / 4.0;
            let m = Ellipse::from_moments(e.centre, &cov);
            prop_assert!((m.semi_major - a).abs() < 1e-9 * a);
            prop_assert!((m.semi_minor - e.semi_minor).abs() < 1e-9 * a);
            prop_assert!((m.angle - angle).abs() < 1e-6);
        }
    }

    #[test]
    fn hyperbolas_and_imaginary_ellipses_are_not_ellipses() {
        assert!(Conic::from_coefficients([1.0, 0.0, -1.0, 0.0, 0.0, -1.0])
            .ellipse()
            .is_none());
        assert!(Conic::from_coefficients([1.0, 0.0, 1.0, 0.0, 0.0, 1.0])
            .ellipse()
            .is_none());
    }
}
