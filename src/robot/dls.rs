//! Joint velocities from an end-effector twist by damped least squares (thesis §4.2.2:
//! inverting (4.28) "far from kinematic singularities"): the damping grows as the
//! smallest singular value of J falls (slowing the arm near singularities), joints
//! heading into a limit are weighted down, and the result is scaled into the velocity
//! limits.

use nalgebra::{Matrix6, Vector6};

use super::kinematics::JointVector;

/// Settings of the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct DlsSettings {
    /// Largest damping λ (at σ_min = 0).
    pub lambda_max: f64,
    /// Below this smallest singular value of J the damping is switched on.
    pub sigma_threshold: f64,
    /// Joints closer than this to a limit (rad), and moving towards it, are weighted down.
    pub limit_margin: f64,
}

impl Default for DlsSettings {
    fn default() -> Self {
        Self {
            lambda_max: 0.05,
            sigma_threshold: 0.05,
            limit_margin: 10f64.to_radians(),
        }
    }
}

/// What the solver did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DlsOutput {
    pub qd: JointVector,
    /// Smallest singular value of J.
    pub sigma_min: f64,
    /// The damping used.
    pub lambda: f64,
    /// The factor (≤ 1) applied to respect the velocity limits.
    pub velocity_scale: f64,
}

/// Solve `J q̇ = ẋ` for `q̇`.
pub fn dls_solve(
    j: &Matrix6<f64>,
    xd: &Vector6<f64>,
    q: &JointVector,
    lower: &JointVector,
    upper: &JointVector,
    velocity_limit: &JointVector,
    s: &DlsSettings,
) -> DlsOutput {
    let sv = j.singular_values();
    let sigma_min = sv.min();
    let lambda = if sigma_min < s.sigma_threshold {
        let r = sigma_min / s.sigma_threshold;
        s.lambda_max * (1.0 - r * r).sqrt()
    } else {
        0.0
    };
    let solve = |w: &JointVector| -> JointVector {
        let wm = Matrix6::from_diagonal(w);
        let a = j * wm * j.transpose() + Matrix6::identity() * (lambda * lambda);
        match a.lu().solve(xd) {
            Some(y) => wm * j.transpose() * y,
            None => JointVector::zeros(),
        }
    };
    let mut w = JointVector::repeat(1.0);
    let mut qd = solve(&w);
    // Weight down joints that head into a nearby limit, then solve again.
    let mut changed = false;
    for i in 0..6 {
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
        qd = solve(&w);
    }
    let mut velocity_scale: f64 = 1.0;
    for i in 0..6 {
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
