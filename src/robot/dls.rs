//! Joint velocities from an end-effector twist by damped least squares (thesis §4.2.2:
//! inverting (4.28) "far from kinematic singularities"): the damping grows as the
//! smallest singular value of J falls (slowing the arm near singularities), joints
//! heading into a limit are weighted down, and the result is scaled into the velocity
//! limits. A redundant arm (more than six joints) also moves in the null space of J
//! by gradient projection, `q̇ = J⁺ ẋ + (I − J⁺J) z` ([`super::redundancy`] gives `z`).

use nalgebra::{DMatrix, Matrix6, MatrixXx6, Vector6};

use super::kinematics::{Jacobian, JointVector};

/// Settings of the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct DlsSettings {
    /// Largest damping λ (at σ_min = 0).
    pub lambda_max: f64,
    /// Below this smallest singular value of J the damping is switched on.
    pub sigma_threshold: f64,
    /// Joints closer than this to a limit (rad), and moving towards it, are weighted down.
    pub limit_margin: f64,
    /// Gain of the joint-limit term of a redundant arm's null-space motion (rad²/s,
    /// [`super::redundancy`]).
    pub null_space_limit_gain: f64,
    /// Gain of the manipulability term of a redundant arm's null-space motion (rad²/s
    /// per unit of `√det(J Jᵀ)`).
    pub null_space_manipulability_gain: f64,
}

impl Default for DlsSettings {
    fn default() -> Self {
        Self {
            lambda_max: 0.05,
            sigma_threshold: 0.05,
            limit_margin: 10f64.to_radians(),
            null_space_limit_gain: 0.5,
            null_space_manipulability_gain: 0.5,
        }
    }
}

/// What the solver did.
#[derive(Debug, Clone, PartialEq)]
pub struct DlsOutput {
    pub qd: JointVector,
    /// Smallest singular value of J.
    pub sigma_min: f64,
    /// The damping used.
    pub lambda: f64,
    /// The factor (≤ 1) applied to respect the velocity limits.
    pub velocity_scale: f64,
}

/// Solve `J q̇ = ẋ` for `q̇`; `null_space`, when given, is the joint velocity `z` whose
/// projection `(I − J⁺J) z` onto the null space of J is added (it leaves the tip's
/// twist unchanged, to first order).
#[allow(clippy::too_many_arguments)]
pub fn dls_solve(
    j: &Jacobian,
    xd: &Vector6<f64>,
    q: &JointVector,
    lower: &JointVector,
    upper: &JointVector,
    velocity_limit: &JointVector,
    s: &DlsSettings,
    null_space: Option<&JointVector>,
) -> DlsOutput {
    let n = j.ncols();
    let sv = j.singular_values();
    // The sixth singular value: the smallest of a 6 × n Jacobian with n ≥ 6.
    let sigma_min = sv.iter().take(6).copied().fold(f64::INFINITY, f64::min);
    let lambda = if sigma_min < s.sigma_threshold {
        let r = sigma_min / s.sigma_threshold;
        s.lambda_max * (1.0 - r * r).sqrt()
    } else {
        0.0
    };
    // J⁺ = W Jᵀ (J W Jᵀ + λ² I)⁻¹, the weighted damped pseudo-inverse.
    let pinv = |w: &JointVector| -> Option<MatrixXx6<f64>> {
        let wj = DMatrix::from_diagonal(w) * j.transpose();
        let a: Matrix6<f64> = j * &wj + Matrix6::identity() * (lambda * lambda);
        let inv = a.try_inverse()?;
        Some(wj * inv)
    };
    let solve = |w: &JointVector| -> (JointVector, Option<MatrixXx6<f64>>) {
        if null_space.is_none() {
            // The square case, as one LU solve.
            let wm = DMatrix::from_diagonal(w);
            let a: Matrix6<f64> = j * &wm * j.transpose() + Matrix6::identity() * (lambda * lambda);
            return match a.lu().solve(xd) {
                Some(y) => (&wm * j.transpose() * y, None),
                None => (JointVector::zeros(n), None),
            };
        }
        match pinv(w) {
            Some(p) => (&p * xd, Some(p)),
            None => (JointVector::zeros(n), None),
        }
    };
    let mut w = JointVector::repeat(n, 1.0);
    let (mut qd, mut p) = solve(&w);
    // Weight down joints that head into a nearby limit, then solve again.
    let mut changed = false;
    for i in 0..n {
        let room = if qd[i] > 0.0 {
            upper[i] - q[i]
        } else {
            q[i] - lower[i]
        };
        if room < s.limit_margin {
            w[i] = (room / s.limit_margin).clamp(1e-3, 1.0);
            changed = true;
        }
    }
    if changed {
        (qd, p) = solve(&w);
    }
    if let (Some(z), Some(p)) = (null_space, p) {
        let projector = DMatrix::identity(n, n) - p * j;
        qd += projector * z;
    }
    let mut velocity_scale: f64 = 1.0;
    for i in 0..n {
        if qd[i].abs() > velocity_limit[i] {
            velocity_scale = velocity_scale.min(velocity_limit[i] / qd[i].abs());
        }
    }
    DlsOutput {
        qd: qd * velocity_scale,
        sigma_min,
        lambda,
        velocity_scale,
    }
}
