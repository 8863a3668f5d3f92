//! The secondary task of a redundant arm (more than six joints): a joint velocity `z`
//! climbing the gradient of
//!
//! `H(q) = k_l H_l(q) + k_m w(q)`,
//!
//! with `H_l = −½ Σ ((q_i − q̄_i) / h_i)²` (the distance from the middle `q̄_i` of each
//! joint's range, in half-ranges `h_i`: joint-limit avoidance) and `w = √det(J Jᵀ)`
//! (Yoshikawa's manipulability: distance from singularities). The damped least squares
//! solver projects `z` onto the null space of J (the gradient projection method,
//! `q̇ = J⁺ ẋ + (I − J⁺J) z`), so the tip's twist is unchanged. Continuous joints have no
//! range and no joint-limit term. The manipulability gradient is taken by central
//! differences.

use nalgebra::Matrix6;

use super::dls::DlsSettings;
use super::kinematics::{JointVector, Kinematics};

/// Step of the central differences of `w(q)` (rad or m).
const GRADIENT_STEP: f64 = 1e-6;

/// Yoshikawa's manipulability `√det(J Jᵀ)` at `q`.
pub fn manipulability(kin: &Kinematics, q: &JointVector) -> f64 {
    let j = kin.jacobian(q);
    let a: Matrix6<f64> = &j * j.transpose();
    a.determinant().max(0.0).sqrt()
}

/// The secondary joint velocity `z = ∇H(q)` of a redundant arm, or `None` when the arm
/// has no redundancy (six joints).
pub fn null_space_motion(
    kin: &Kinematics,
    q: &JointVector,
    lower: &JointVector,
    upper: &JointVector,
    s: &DlsSettings,
) -> Option<JointVector> {
    let n = kin.dof();
    if n <= 6 {
        return None;
    }
    let mut z = JointVector::zeros(n);
    for i in 0..n {
        if lower[i].is_finite() && upper[i].is_finite() {
            let mid = 0.5 * (lower[i] + upper[i]);
            let half = 0.5 * (upper[i] - lower[i]);
            z[i] -= s.null_space_limit_gain * (q[i] - mid) / (half * half);
        }
    }
    if s.null_space_manipulability_gain != 0.0 {
        let mut qq = q.clone();
        for i in 0..n {
            qq[i] = q[i] + GRADIENT_STEP;
            let up = manipulability(kin, &qq);
            qq[i] = q[i] - GRADIENT_STEP;
            let down = manipulability(kin, &qq);
            qq[i] = q[i];
            z[i] += s.null_space_manipulability_gain * (up - down) / (2.0 * GRADIENT_STEP);
        }
    }
    Some(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::kinematics::Jacobian;
    use crate::robot::model::RobotModel;
    use std::path::Path;

    fn seven() -> RobotModel {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/robots/seven_dof.urdf");
        RobotModel::load(&p, "base", "tool").expect("loads")
    }

    #[test]
    fn null_space_motion_leaves_the_tip_still_and_improves_the_cost() {
        let m = seven();
        let kin = Kinematics::new(&m);
        let lower = JointVector::from_iterator(7, m.joints.iter().map(|j| j.lower));
        let upper = JointVector::from_iterator(7, m.joints.iter().map(|j| j.upper));
        let q = JointVector::from_vec(vec![0.4, 0.9, -0.5, -1.6, 0.3, 1.2, 0.2]);
        let s = DlsSettings {
            null_space_manipulability_gain: 0.0,
            ..Default::default()
        };
        let z = null_space_motion(&kin, &q, &lower, &upper, &s).expect("redundant");
        let j: Jacobian = kin.jacobian(&q);
        let out = crate::robot::dls::dls_solve(
            &j,
            &nalgebra::Vector6::zeros(),
            &q,
            &lower,
            &upper,
            &JointVector::repeat(7, 10.0),
            &s,
            Some(&z),
        );
        assert!(
            out.qd.norm() > 1e-3,
            "the null space moves: {}",
            out.qd.norm()
        );
        assert!((&j * &out.qd).norm() < 1e-9 * out.qd.norm().max(1.0));
        // The joint-limit cost falls along the motion.
        let cost = |q: &JointVector| -> f64 {
            (0..7)
                .map(|i| {
                    let mid = 0.5 * (lower[i] + upper[i]);
                    let half = 0.5 * (upper[i] - lower[i]);
                    ((q[i] - mid) / half).powi(2)
                })
                .sum()
        };
        let after = &q + &out.qd * 0.01;
        assert!(cost(&after) < cost(&q));
    }

    #[test]
    fn manipulability_gradient_matches_its_definition() {
        let m = seven();
        let kin = Kinematics::new(&m);
        let inf = JointVector::repeat(7, f64::INFINITY);
        let q = JointVector::from_vec(vec![0.1, 0.7, 0.2, -1.4, -0.3, 1.0, 0.5]);
        let s = DlsSettings {
            null_space_limit_gain: 0.0,
            null_space_manipulability_gain: 1.0,
            ..Default::default()
        };
        let z = null_space_motion(&kin, &q, &(-&inf), &inf, &s).expect("redundant");
        let step = &q + &z * 1e-3;
        assert!(manipulability(&kin, &step) > manipulability(&kin, &q));
    }
}
