//! Projective conics (thesis §2.1.3): the one implementation the vision pipeline and
//! the coaxial targets (chapter 5) share.
//!
//! A conic is the symmetric 3×3 matrix `C` of (2.6),
//! `[[a, b/2, d/2], [b/2, c, e/2], [d/2, e/2, f]]`, of `a u² + b u v + c v² + d u + e v + f = 0`
//! (2.3), with `x̃ᵀ C x̃ = 0` (2.5) for its points `x̃ = [u, v, 1]` (pixels, as in
//! ARCHITECTURE.md "Frames and naming"); lines are homogeneous 3-vectors `l` with
//! `lᵀ x̃ = 0`. `C` is homogeneous: only its ratios count, so every routine here returns
//! it at unit Frobenius norm.
//!
//! - [`circle`]: the image of a circle, `C = G⁻ᵀ C_F G⁻¹` (Theorem 2.1.6.3);
//! - [`fit`]: the direct least-squares ellipse fit ([FPF99], Halíř–Flusser form);
//! - [`distance`]: the Sampson distance, its gradient, the normal of the level set;
//! - [`polar`]: pole and polar (Theorems 2.1.3.1–2.1.3.3), the centre;
//! - [`intersection`]: a line meets a conic in two real or two complex points;
//! - [`pencil`]: the degenerate members `C₁ − λC₂` of a pencil that are two real lines;
//! - [`ellipse`]: the geometric ellipse (centre, semi-axes, angle) ↔ its conic.
//!
//! The routines take the matrix (`&Matrix3<f64>`), as the coaxial constructions of
//! chapter 5 carry it; [`Conic`] wraps it with the sign convention the vision uses and
//! calls the same routines.

pub mod circle;
pub mod distance;
pub mod ellipse;
pub mod fit;
pub mod intersection;
pub mod pencil;
pub mod polar;

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::Serialize;

pub use circle::circle_image;
pub use distance::{normal, sampson, sampson_gradient};
pub use ellipse::Ellipse;
pub use fit::{fit_conic_direct, ConicFitError};
pub use intersection::{intersect_line, ComplexPoint, LineConicIntersection};
pub use pencil::{real_line_pairs, LinePair};
pub use polar::{centre, polar, pole};

/// The matrix `C` of (2.6) of the coefficients `[a, b, c, d, e, f]` of (2.3), as given
/// (not normalized).
pub fn conic_matrix(&[a, b, c, d, e, f]: &[f64; 6]) -> Matrix3<f64> {
    Matrix3::new(
        a,
        b / 2.0,
        d / 2.0,
        b / 2.0,
        c,
        e / 2.0,
        d / 2.0,
        e / 2.0,
        f,
    )
}

/// A conic `x̃ᵀ C x̃ = 0` in homogeneous pixel coordinates, `C` the symmetric matrix of
/// (2.6). The constructors scale it to unit Frobenius norm with `C₁₁ + C₂₂ ≥ 0` (for an
/// ellipse: `x̃ᵀ C x̃ < 0` inside); the methods hold for either sign of a `Conic(m)`
/// built directly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Conic(pub Matrix3<f64>);

impl Conic {
    /// The conic of the six coefficients of (2.3), normalized.
    pub fn from_coefficients(k: [f64; 6]) -> Self {
        Self::from_matrix(conic_matrix(&k))
    }

    /// Normalize a matrix: symmetric part, unit Frobenius norm, `C₁₁ + C₂₂ ≥ 0`.
    pub fn from_matrix(m: Matrix3<f64>) -> Self {
        let m = (m + m.transpose()) / 2.0;
        let n = m.norm();
        let s = if m[(0, 0)] + m[(1, 1)] < 0.0 { -n } else { n };
        Conic(m / s)
    }

    /// The direct least-squares ellipse fit of `points` ([`fit_conic_direct`], weights
    /// optional), normalized by [`Self::from_matrix`].
    pub fn fit(points: &[Vector2<f64>], weights: Option<&[f64]>) -> Result<Self, ConicFitError> {
        fit_conic_direct(points, weights).map(Self::from_matrix)
    }

    /// `(a, b, c, d, e, f)` of (2.3).
    pub fn coefficients(&self) -> [f64; 6] {
        let m = &self.0;
        [
            m[(0, 0)],
            2.0 * m[(0, 1)],
            m[(1, 1)],
            2.0 * m[(0, 2)],
            2.0 * m[(1, 2)],
            m[(2, 2)],
        ]
    }

    /// `x̃ᵀ C x̃` at the pixel `p`.
    pub fn eval(&self, p: Vector2<f64>) -> f64 {
        let x = Vector3::new(p.x, p.y, 1.0);
        x.dot(&(self.0 * x))
    }

    /// `1` when `C₁₁ + C₂₂ ≥ 0` (the constructors' sign), else `−1`.
    fn orientation(&self) -> f64 {
        if self.0[(0, 0)] + self.0[(1, 1)] >= 0.0 {
            1.0
        } else {
            -1.0
        }
    }

    /// Whether `p` lies inside the ellipse (`x̃ᵀ C x̃ < 0` for the constructors' sign).
    pub fn inside(&self, p: Vector2<f64>) -> bool {
        self.eval(p) * self.orientation() < 0.0
    }

    /// The Sampson (first-order geometric) distance of `p` from the conic, in pixels
    /// ([`sampson`], unsigned).
    pub fn sampson_distance(&self, p: Vector2<f64>) -> f64 {
        sampson(&self.0, &p).abs()
    }

    /// The first-order signed distance of `p` from an ellipse (px), [`sampson`]
    /// positive outside whatever the sign of `C`.
    pub fn signed_distance(&self, p: Vector2<f64>) -> f64 {
        sampson(&self.0, &p) * self.orientation()
    }

    /// The outward unit normal of the ellipse's level set through `p` ([`normal`]
    /// towards the outside whatever the sign of `C`).
    pub fn outward_normal(&self, p: Vector2<f64>) -> Vector2<f64> {
        normal(&self.0, &p) * self.orientation()
    }

    /// The pole of the line `l` ([`pole`]), as a pixel.
    pub fn pole(&self, line: &Vector3<f64>) -> Option<Vector2<f64>> {
        pole(&self.0, line)
    }

    /// The centre: the pole of the line at infinity ([`centre`]).
    pub fn centre(&self) -> Option<Vector2<f64>> {
        centre(&self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_round_trip_and_the_sign_convention() {
        let k = [2.0, -0.5, 1.0, 0.3, -4.0, -7.0];
        let c = Conic::from_coefficients(k);
        assert!((c.0.norm() - 1.0).abs() < 1e-15);
        let back = c.coefficients();
        let s = k[0] / back[0];
        for (a, b) in k.iter().zip(back) {
            assert!((a - b * s).abs() < 1e-12);
        }
        // The same conic with the opposite sign: every method agrees.
        let neg = Conic(-c.0);
        assert_eq!(Conic::from_matrix(neg.0), c);
        for p in [Vector2::new(0.1, 2.0), Vector2::new(5.0, -1.0)] {
            assert_eq!(c.inside(p), neg.inside(p));
            assert_eq!(c.signed_distance(p), neg.signed_distance(p));
            assert_eq!(c.sampson_distance(p), neg.sampson_distance(p));
            assert_eq!(c.outward_normal(p), neg.outward_normal(p));
        }
        let centre = c.centre().unwrap();
        assert!(c.inside(centre));
        assert!(c.signed_distance(centre) < 0.0);
        assert!(!c.inside(centre + Vector2::new(100.0, 0.0)));
    }
}
