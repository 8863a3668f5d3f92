//! Numerical inverse kinematics: place the tip at a scenario's end-effector pose
//! (thesis §6.2 gives poses, not joint values). Damped Gauss–Newton on the pose error
//! from several seeds, inside the joint limits; the solution nearest the seed wins.

use std::f64::consts::PI;

use nalgebra::{DMatrix, Isometry3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::kinematics::{pose_error, JointVector, Kinematics};
use super::model::RobotModel;

/// Why a pose could not be reached.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unreachable: the closest configuration found within the joint limits misses the pose by {position_mm:.1} mm and {rotation_deg:.2}°")]
pub struct Unreachable {
    pub position_mm: f64,
    pub rotation_deg: f64,
}

/// Tolerances of the solver.
pub const IK_POSITION_TOL: f64 = 1e-9;
pub const IK_ROTATION_TOL: f64 = 1e-9;

/// Solve `k(q) = pose` (4.2) for `q` within the model's joint limits, preferring the
/// solution closest to `seed`.
pub fn solve_ik(
    model: &RobotModel,
    kin: &Kinematics,
    pose: &Isometry3<f64>,
    seed: &JointVector,
) -> Result<JointVector, Unreachable> {
    let n = model.joints.len();
    let lower = JointVector::from_iterator(n, model.joints.iter().map(|j| j.lower));
    let upper = JointVector::from_iterator(n, model.joints.iter().map(|j| j.upper));
    let clamp = |q: &JointVector| q.zip_zip_map(&lower, &upper, |v, l, u| v.clamp(l, u));
    // Seeds: the given one, then the facing angle of joint 1 combined with elbow and
    // wrist flips (joints 2, 3 and 5 of a six-axis arm; the other joints at 0, or at the
    // middle of their range when 0 is outside it).
    let rest = JointVector::from_fn(n, |i, _| {
        if lower[i] <= 0.0 && 0.0 <= upper[i] {
            0.0
        } else {
            0.5 * (lower[i] + upper[i])
        }
    });
    let mut seeds = vec![seed.clone()];
    let p = pose.translation.vector;
    let a1 = kin.poses(&JointVector::zeros(n)).axes_world[0];
    let facing = p.y.atan2(p.x) * a1.z.signum();
    for s2 in [-1.2, -0.6, 0.0] {
        for s3 in [0.5, 1.2, -0.5] {
            for s5 in [0.8, -0.8] {
                for q1 in [
                    facing,
                    facing - std::f64::consts::TAU,
                    facing + std::f64::consts::TAU,
                ] {
                    let mut s = rest.clone();
                    for (i, v) in [(0, q1), (1, s2), (2, s3), (4, s5)] {
                        s[i] = v;
                    }
                    seeds.push(s);
                }
            }
        }
    }
    // Then seeded random configurations inside the limits (deterministic), used only when
    // the structured seeds found nothing.
    let structured = seeds.len();
    let mut rng = ChaCha8Rng::seed_from_u64(0x1c0ffee);
    for _ in 0..400 {
        seeds.push(JointVector::from_fn(n, |i, _| {
            let (l, u) = (lower[i].max(-PI), upper[i].min(PI));
            rng.random_range(l..u)
        }));
    }
    let mut best: Option<(f64, JointVector)> = None;
    let mut closest = (f64::INFINITY, f64::INFINITY);
    for (k, s) in seeds.into_iter().enumerate() {
        if k >= structured && best.is_some() {
            break;
        }
        let mut q = clamp(&s);
        let mut lambda = 1e-2;
        let mut err = pose_error(pose, &kin.forward(&q));
        for _ in 0..200 {
            if err.fixed_rows::<3>(0).norm() < IK_POSITION_TOL
                && err.fixed_rows::<3>(3).norm() < IK_ROTATION_TOL
            {
                break;
            }
            let j = kin.jacobian(&q);
            let a = j.transpose() * &j + DMatrix::identity(n, n) * lambda;
            let Some(dq) = a.lu().solve(&(j.transpose() * err)) else {
                break;
            };
            let cand = clamp(&(&q + dq));
            let e2 = pose_error(pose, &kin.forward(&cand));
            if e2.norm() < err.norm() {
                q = cand;
                err = e2;
                lambda = (lambda * 0.3).max(1e-9);
            } else {
                lambda *= 10.0;
                if lambda > 1e6 {
                    break;
                }
            }
        }
        let pe = err.fixed_rows::<3>(0).norm();
        let re = err.fixed_rows::<3>(3).norm();
        if pe + re < closest.0 + closest.1 {
            closest = (pe, re);
        }
        if pe < 1e-7 && re < 1e-7 {
            let d = (&q - seed).norm();
            if best.as_ref().map(|b| d < b.0).unwrap_or(true) {
                best = Some((d, q));
            }
        }
    }
    best.map(|b| b.1).ok_or(Unreachable {
        position_mm: closest.0 * 1000.0,
        rotation_deg: closest.1.to_degrees(),
    })
}
