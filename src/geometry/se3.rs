//! Rigid motions on SE(3): the skew operator, axis–angle extraction and the exponential
//! map that integrates a constant camera twist exactly over one control period.

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3, Vector6};

/// Camera twist `w = [v; ω]` (thesis (4.10)): linear velocity of the frame origin and
/// angular velocity, both expressed in the moving frame itself (a *body* twist), SI units.
pub type Twist = Vector6<f64>;

/// Eq. (4.8): the skew-symmetric matrix with `[u]× a = u ∧ a`.
pub fn skew(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -u.z, u.y, u.z, 0.0, -u.x, -u.y, u.x, 0.0)
}

/// Angle in `[0, π]` of a rotation matrix, robust near 0 and π (uses both the trace and
/// the antisymmetric part, so it keeps full precision at both ends).
pub fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    let c = 0.5 * (r.trace() - 1.0);
    let s = 0.5
        * Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        )
        .norm();
    s.atan2(c)
}

/// Eqs. (4.54)–(4.55), sign of (4.55) corrected (THESIS-ERRATA): axis `u` and angle
/// `θ ∈ [0, π]` with `R = I + sin θ [u]× + (1 − cos θ)[u]×²`.
///
/// `[u]× = (R − Rᵀ)/(2 sin θ)` as corrected; at θ = π, where that divides by zero, `u`
/// comes from `(R + Rᵀ)/2 − cos θ I = (1 − cos θ) u uᵀ` (the column of largest norm),
/// with its sign fixed by the small antisymmetric part when it is still informative.
/// Returns `None` for the axis when θ is 0 (any axis is valid).
pub fn axis_angle(r: &Matrix3<f64>) -> (Option<Vector3<f64>>, f64) {
    let theta = rotation_angle(r);
    let anti = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    if theta < 1e-12 {
        return (None, theta);
    }
    if theta < std::f64::consts::PI - 1e-4 {
        // (R − Rᵀ)/2 = sin θ [u]×
        return (Some(anti / (2.0 * theta.sin())), theta);
    }
    // Near π: symmetric part gives u uᵀ up to sign.
    let sym = (r + r.transpose()) * 0.5 - Matrix3::identity() * theta.cos();
    let m = sym / (1.0 - theta.cos());
    let mut best = 0;
    for j in 1..3 {
        if m[(j, j)] > m[(best, best)] {
            best = j;
        }
    }
    let mut u: Vector3<f64> = m.column(best).into_owned();
    u /= u.norm();
    if anti.dot(&u) < 0.0 {
        u = -u;
    }
    (Some(u), theta)
}

/// Rodrigues' formula (4.51): rotation of `theta` about the unit axis `u`.
pub fn rodrigues(u: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let k = skew(u);
    Matrix3::identity() + k * theta.sin() + k * k * (1.0 - theta.cos())
}

/// Exponential map of se(3): the displacement `from_start` obtained by holding the body
/// twist `w` constant for `dt` seconds, so that `world_from_frame(t + dt) =
/// world_from_frame(t) * twist_exp(w, dt)`. Exact for any rotation angle.
pub fn twist_exp(w: &Twist, dt: f64) -> Isometry3<f64> {
    let v = Vector3::new(w[0], w[1], w[2]) * dt;
    let phi = Vector3::new(w[3], w[4], w[5]) * dt;
    let theta = phi.norm();
    let k = skew(&phi);
    // V = I + (1 − cos θ)/θ² [φ]× + (θ − sin θ)/θ³ [φ]×²  (series below 1e-4 rad)
    let (a, b) = if theta < 1e-4 {
        let t2 = theta * theta;
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        (
            (1.0 - theta.cos()) / (theta * theta),
            (theta - theta.sin()) / (theta * theta * theta),
        )
    };
    let vmat = Matrix3::identity() + k * a + k * k * b;
    let rot = UnitQuaternion::from_scaled_axis(phi);
    Isometry3::from_parts(Translation3::from(vmat * v), rot)
}

/// Logarithm of SE(3), the inverse of [`twist_exp`] with `dt = 1`: the constant body
/// twist that moves a frame by `m` in one second. Rotation angles up to π.
pub fn twist_log(m: &Isometry3<f64>) -> Twist {
    let r = m.rotation.to_rotation_matrix().into_inner();
    let (axis, theta) = axis_angle(&r);
    let phi = axis.map(|u| u * theta).unwrap_or_else(Vector3::zeros);
    let k = skew(&phi);
    // V⁻¹ = I − ½[φ]× + (1/θ²)(1 − (θ sin θ)/(2(1 − cos θ)))[φ]×²
    let c = if theta < 1e-4 {
        1.0 / 12.0 + theta * theta / 720.0
    } else {
        (1.0 - theta * theta.sin() / (2.0 * (1.0 - theta.cos()))) / (theta * theta)
    };
    let vinv = Matrix3::identity() - k * 0.5 + k * k * c;
    let v = vinv * m.translation.vector;
    Twist::new(v.x, v.y, v.z, phi.x, phi.y, phi.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn vec3() -> impl Strategy<Value = Vector3<f64>> {
        (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(a, b, c)| Vector3::new(a, b, c))
    }

    proptest! {
        #[test]
        fn skew_is_cross_product(a in vec3(), b in vec3()) {
            prop_assert!((skew(&a) * b - a.cross(&b)).norm() < 1e-15);
        }

        #[test]
        fn axis_angle_round_trips(axis in vec3(), theta in 0.001..std::f64::consts::PI) {
            prop_assume!(axis.norm() > 0.1);
            let u = axis.normalize();
            let r = rodrigues(&u, theta);
            let (u2, t2) = axis_angle(&r);
            prop_assert!((t2 - theta).abs() < 1e-9);
            let r2 = rodrigues(&u2.unwrap(), t2);
            prop_assert!((r2 - r).norm() < 1e-9);
        }

        #[test]
        fn exp_matches_fine_integration(v in vec3(), w in vec3(), dt in 0.01..2.0f64) {
            let tw = Twist::new(v.x, v.y, v.z, 2.0 * w.x, 2.0 * w.y, 2.0 * w.z);
            let exact = twist_exp(&tw, dt);
            // Compose many tiny steps (first-order integration converges to the exact flow).
            let n = 20000;
            let h = dt / n as f64;
            let mut m = Isometry3::identity();
            for _ in 0..n {
                let step = Isometry3::from_parts(
                    Translation3::new(tw[0] * h, tw[1] * h, tw[2] * h),
                    UnitQuaternion::from_scaled_axis(Vector3::new(tw[3], tw[4], tw[5]) * h),
                );
                m *= step;
            }
            prop_assert!((m.translation.vector - exact.translation.vector).norm() < 1e-3 * dt);
            prop_assert!(m.rotation.angle_to(&exact.rotation) < 1e-9);
        }

        #[test]
        fn log_inverts_exp(v in vec3(), w in vec3()) {
            let tw = Twist::new(v.x, v.y, v.z, 3.0 * w.x, 3.0 * w.y, 3.0 * w.z);
            prop_assume!(tw.fixed_rows::<3>(3).norm() < 3.1);
            let back = twist_log(&twist_exp(&tw, 1.0));
            prop_assert!((back - tw).norm() < 1e-9);
        }
    }

    #[test]
    fn axis_at_pi_is_recovered() {
        let u = Vector3::new(1.0, -2.0, 0.5).normalize();
        let r = rodrigues(&u, std::f64::consts::PI);
        let (u2, t) = axis_angle(&r);
        assert!((t - std::f64::consts::PI).abs() < 1e-9);
        let u2 = u2.unwrap();
        assert!((u2 - u).norm() < 1e-9 || (u2 + u).norm() < 1e-9);
        assert!((rodrigues(&u2, t) - r).norm() < 1e-9);
    }
}
