//! Where a line meets a conic: two real points, or a pair of complex-conjugate points
//! (the line at infinity meets every circle in the circular points `I`, `J` (2.7); the
//! vanishing line of a circle's plane meets its image in the imaged circular points
//! `i`, `j` of chapter 5, `iᵀ ω i = 0` in (5.5)).

use nalgebra::{Matrix3, Vector3};

/// A complex projective point `p + i q` (for example an imaged circular point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComplexPoint {
    /// Real part.
    pub re: Vector3<f64>,
    /// Imaginary part.
    pub im: Vector3<f64>,
}

impl ComplexPoint {
    /// `xᵀ A x` for a symmetric `A`, as (real, imaginary) parts:
    /// `(pᵀAp − qᵀAq, 2 pᵀAq)`.
    pub fn quadratic(&self, a: &Matrix3<f64>) -> (f64, f64) {
        let (p, q) = (self.re, self.im);
        (p.dot(&(a * p)) - q.dot(&(a * q)), 2.0 * p.dot(&(a * q)))
    }

    /// `|xᵀ A x| / (pᵀAp + qᵀAq)`: how far the point is from lying on the conic `A`,
    /// independent of the scale of `x` (0 when it lies on it).
    pub fn relative_residual(&self, a: &Matrix3<f64>) -> f64 {
        let (re, im) = self.quadratic(a);
        let (p, q) = (self.re, self.im);
        let norm = p.dot(&(a * p)).abs() + q.dot(&(a * q)).abs();
        re.hypot(im) / norm.max(f64::MIN_POSITIVE)
    }
}

/// Where a line meets a conic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LineConicIntersection {
    /// Two real points (homogeneous; equal when the line is tangent).
    Real([Vector3<f64>; 2]),
    /// A pair of complex-conjugate points `p ± i q`; the one returned is `p + i q`.
    Complex(ComplexPoint),
}

/// An orthonormal basis `(a, b)` of the plane orthogonal to the unit vector `n`, with
/// `a × b = n`. For a line `n`, `a` and `b` are two points spanning it.
pub(super) fn orthonormal_complement(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let seed = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let a = n.cross(&seed).normalize();
    let b = n.cross(&a);
    (a, b)
}

/// The points of the line `l` on the conic `c`: with `x = a + t b` (a basis of `l`),
/// `(bᵀCb) t² + 2 (aᵀCb) t + aᵀCa = 0`.
pub fn intersect_line(c: &Matrix3<f64>, l: &Vector3<f64>) -> LineConicIntersection {
    let (a, b) = orthonormal_complement(&l.normalize());
    let (caa, cab, cbb) = (a.dot(&(c * a)), a.dot(&(c * b)), b.dot(&(c * b)));
    // Homogeneous in (μ, ν): x = μ a + ν b, caa μ² + 2 cab μ ν + cbb ν² = 0. Solve for the
    // larger leading coefficient to stay away from the root at infinity.
    let disc = cab * cab - caa * cbb;
    let (lead, base, other) = if cbb.abs() >= caa.abs() {
        (cbb, a, b)
    } else {
        (caa, b, a)
    };
    // lead·t² + 2 cab t + tail = 0 with x = base + t other.
    if disc >= 0.0 {
        let s = disc.sqrt();
        let q = -(cab + cab.signum() * s);
        let tail = if cbb.abs() >= caa.abs() { caa } else { cbb };
        let (t1, t2) = if q == 0.0 {
            (0.0, 0.0)
        } else {
            (q / lead, tail / q)
        };
        LineConicIntersection::Real([base + other * t1, base + other * t2])
    } else {
        let s = (-disc).sqrt();
        LineConicIntersection::Complex(ComplexPoint {
            re: base + other * (-cab / lead),
            im: other * (s / lead),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::conic::Ellipse;
    use nalgebra::Vector2;
    use proptest::prelude::*;

    #[test]
    fn line_intersections() {
        let c = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)); // unit circle
        match intersect_line(&c, &Vector3::new(1.0, 0.0, -0.5)) {
            LineConicIntersection::Real(p) => {
                for x in p {
                    let x = x / x.z;
                    assert!(
                        (x.x - 0.5).abs() < 1e-12 && (x.y.abs() - 0.75f64.sqrt()).abs() < 1e-12
                    );
                }
            }
            other => panic!("{other:?}"),
        }
        match intersect_line(&c, &Vector3::new(0.0, 0.0, 1.0)) {
            // The line at infinity meets the circle at the circular points (1, ±i, 0).
            LineConicIntersection::Complex(z) => {
                assert!(z.relative_residual(&c) < 1e-12);
                assert!(
                    z.relative_residual(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -4.0)))
                        < 1e-12
                );
            }
            other => panic!("{other:?}"),
        }
    }

    proptest! {
        /// The line through two points of an ellipse meets it in those two points; a
        /// line that misses it meets it in a complex pair on the line and the conic.
        #[test]
        fn chords_meet_the_ellipse_at_their_ends(
            a in 5.0..200.0f64,
            ratio in 0.1..1.0f64,
            angle in -1.57..1.57f64,
            t in proptest::array::uniform2(-3.2..3.2f64),
            miss in 1.1..10.0f64,
        ) {
            prop_assume!((t[0] - t[1]).abs() > 0.05);
            let e = Ellipse {
                centre: Vector2::new(320.0, 240.0),
                semi_major: a,
                semi_minor: a * ratio,
                angle,
            };
            let c = e.conic().0;
            let h = |p: Vector2<f64>| Vector3::new(p.x, p.y, 1.0);
            let (p, q) = (e.point(t[0]), e.point(t[1]));
            let LineConicIntersection::Real(pts) = intersect_line(&c, &h(p).cross(&h(q))) else {
                return Err(TestCaseError::fail("a chord meets the ellipse"));
            };
            let got: Vec<Vector2<f64>> = pts.iter().map(|x| x.xy() / x.z).collect();
            let tol = 1e-6 * a;
            prop_assert!(
                ((got[0] - p).norm() < tol && (got[1] - q).norm() < tol)
                    || ((got[0] - q).norm() < tol && (got[1] - p).norm() < tol),
                "{got:?} vs {p}, {q}"
            );
            // The tangent at p, moved outwards: no real point.
            let n = e.normal(t[0]);
            let far = p + n * (miss - 1.0) * a;
            let line = Vector3::new(n.x, n.y, -n.dot(&far));
            let LineConicIntersection::Complex(z) = intersect_line(&c, &line) else {
                return Err(TestCaseError::fail("the line misses the ellipse"));
            };
            prop_assert!(z.relative_residual(&c) < 1e-9);
            prop_assert!(line.dot(&z.re).abs() < 1e-9 * z.re.norm() * line.norm());
            prop_assert!(line.dot(&z.im).abs() < 1e-9 * z.im.norm() * line.norm());
        }
    }
}
