//! Distances of a pixel to a conic: the Sampson (first-order geometric) distance
//! `x̃ᵀCx̃ / ‖∇(x̃ᵀCx̃)‖`, exact to second order near the curve, its gradient with respect
//! to the conic's entries (the maximum-likelihood refinement of the coaxial targets
//! differentiates it), and the normal of the level set through the pixel.

use nalgebra::{Matrix3, SVector, Vector2, Vector3};

/// The signed Sampson distance (px) of `p` to the conic `c`: `x̃ᵀCx̃ / (2 ‖(Cx̃)₁,₂‖)`, of
/// the sign of `x̃ᵀCx̃` (negative inside the images of [`super::circle_image`]). The
/// gradient's norm is floored at the smallest positive `f64`, so the value stays
/// defined (and huge) at the conic's centre.
///
/// The norm is `√(u₀² + u₁²)`, not `hypot`: the refinement's conics have unit Frobenius
/// norm and pixels are below 10⁵, so the squares neither overflow nor lose precision
/// before the floor applies, and libm's `hypot` was 13 % of the Fig. 6.18 sweep's time
/// (`docs/sweeps.md`).
pub fn sampson(c: &Matrix3<f64>, p: &Vector2<f64>) -> f64 {
    let x = Vector3::new(p.x, p.y, 1.0);
    let cx = c * x;
    let grad = 2.0 * (cx.x * cx.x + cx.y * cx.y).sqrt();
    x.dot(&cx) / grad.max(f64::MIN_POSITIVE)
}

/// The gradient of [`sampson`]'s `r = x̃ᵀCx̃ / (2 ‖(Cx̃)₁,₂‖)` at `p` with respect to the
/// symmetric entries `[c₀₀, c₁₁, c₂₂, c₀₁, c₀₂, c₁₂]` of `c`: with `u = Cx̃`,
/// `s = x̃ᵀu`, `g = 2 ‖(u₀, u₁)‖`, `dr = aᵀ dC x̃` for `a = x̃ / g − 4 s / g³ [u₀, u₁, 0]`.
pub fn sampson_gradient(c: &Matrix3<f64>, p: &Vector2<f64>) -> SVector<f64, 6> {
    let x = Vector3::new(p.x, p.y, 1.0);
    let u = c * x;
    let s = x.dot(&u);
    let g = (2.0 * (u.x * u.x + u.y * u.y).sqrt()).max(f64::MIN_POSITIVE);
    let f = 4.0 * s / (g * g * g);
    let a = Vector3::new(x.x / g - f * u.x, x.y / g - f * u.y, x.z / g);
    SVector::<f64, 6>::new(
        a.x * x.x,
        a.y * x.y,
        a.z * x.z,
        a.x * x.y + a.y * x.x,
        a.x * x.z + a.z * x.x,
        a.y * x.z + a.z * x.y,
    )
}

/// The unit normal at `p` of the level set of `x̃ᵀCx̃` through it, pointing to where the
/// form grows (outwards for the sign of [`super::Conic`]'s constructors): the first two
/// entries of the polar `Cx̃` (Theorem 2.1.3.1), normalized.
pub fn normal(c: &Matrix3<f64>, p: &Vector2<f64>) -> Vector2<f64> {
    let x = Vector3::new(p.x, p.y, 1.0);
    (c * x).xy().normalize()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::conic::{Conic, Ellipse};
    use proptest::prelude::*;

    fn ellipse(cx: f64, cy: f64, a: f64, ratio: f64, angle: f64) -> Ellipse {
        Ellipse {
            centre: Vector2::new(cx, cy),
            semi_major: a,
            semi_minor: a * ratio,
            angle,
        }
    }

    proptest! {
        /// Off a circle of radius `R` by `δ` along the normal, the Sampson distance is
        /// `δ (2R + δ) / (2 (R + δ))`: `δ` to first order, and exactly signed.
        #[test]
        fn sampson_distance_off_a_circle(
            r in 1.0..300.0f64,
            t in -3.2..3.2f64,
            delta_frac in -0.5..0.5f64,
        ) {
            let e = ellipse(320.0, 240.0, r, 1.0, 0.0);
            let c = e.conic();
            let delta = delta_frac * r;
            let p = e.point(t) + e.normal(t) * delta;
            let want = delta * (2.0 * r + delta) / (2.0 * (r + delta));
            let got = c.signed_distance(p);
            let tol = 1e-9 * r + 1e-8;
            prop_assert!((got - want).abs() < tol, "{got} vs {want}");
            prop_assert!((sampson(&c.0, &p) - want).abs() < tol);
            prop_assert!((c.outward_normal(p) - e.normal(t)).norm() < 1e-9);
        }

        /// The gradient of the Sampson distance with respect to the conic's entries
        /// matches central differences.
        #[test]
        fn sampson_gradient_matches_differences(
            a in 10.0..100.0f64,
            ratio in 0.2..1.0f64,
            angle in -1.5..1.5f64,
            t in -3.2..3.2f64,
            off in -3.0..3.0f64,
        ) {
            let e = ellipse(300.0, 200.0, a, ratio, angle);
            let c = e.conic().0;
            let p = e.point(t) + e.normal(t) * off;
            let g = sampson_gradient(&c, &p);
            let idx = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
            for (k, &(i, j)) in idx.iter().enumerate() {
                let h = 1e-6 * c[(i, j)].abs().max(1e-9);
                let bump = |s: f64| {
                    let mut m = c;
                    m[(i, j)] += s * h;
                    if i != j {
                        m[(j, i)] += s * h;
                    }
                    sampson(&m, &p)
                };
                let fd = (bump(1.0) - bump(-1.0)) / (2.0 * h);
                let scale = g.norm().max(fd.abs());
                prop_assert!((g[k] - fd).abs() < 1e-5 * scale, "entry {k}: {} vs {fd}", g[k]);
            }
        }
    }

    #[test]
    fn points_of_an_ellipse_are_at_distance_zero() {
        let e = ellipse(312.4, 205.7, 40.0, 0.55, 0.6);
        let c = Conic::from_matrix(e.conic().0);
        for k in 0..24 {
            let p = e.point(k as f64 * 0.26);
            assert!(c.sampson_distance(p) < 1e-9);
        }
    }
}
