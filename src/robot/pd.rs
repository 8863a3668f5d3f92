//! The inner joint loop: a PD law with gravity compensation, sampled at 100 Hz with the
//! torques held between samples (thesis §4.1 "dynamic look-and-move", §6.2: the robot's
//! controller runs at 100 Hz under the 60 Hz visual loop):
//!
//! `τ = K_p (q_ref − q) + K_d (q̇_ref − q̇) + g(q)`, clamped to the effort limits.

use nalgebra::Vector3;

use super::kinematics::{carried_point, ChainPoses, JointVector};
use super::model::{JointKind, RobotModel};
use super::world::GRAVITY;

/// The rigid-body model the controller uses for gravity compensation and gain sizing.
#[derive(Debug, Clone)]
pub struct DynamicsModel {
    model: RobotModel,
}

impl DynamicsModel {
    pub fn new(model: &RobotModel) -> Self {
        Self {
            model: model.clone(),
        }
    }

    /// `g(q)`: the joint torques that hold the arm still against gravity,
    /// `g_i = −Σ_b m_b g·(z_i × (c_b − o_i))` over the links `b` that joint `i` carries
    /// (a prismatic joint's force `g_i = −Σ_b m_b g·z_i`).
    pub fn gravity_torques(&self, p: &ChainPoses) -> JointVector {
        let g = Vector3::new(0.0, 0.0, -GRAVITY);
        let mut tau = JointVector::zeros(p.axes_world.len());
        for l in &self.model.links {
            let Some(k) = l.carrier else { continue };
            let c = carried_point(p, l.carrier, &l.carrier_from_link, &l.com).coords;
            for i in 0..=k {
                let o = p.world_from_joint[i].translation.vector;
                let z = p.axes_world[i];
                tau[i] -= match p.kinds[i] {
                    JointKind::Revolute => l.mass * g.dot(&z.cross(&(c - o))),
                    JointKind::Prismatic => l.mass * g.dot(&z),
                };
            }
        }
        tau
    }

    /// The inertia each joint sees about its own axis with the joints after it locked
    /// (the composite rigid body's), an upper bound of the diagonal of M(q); for a
    /// prismatic joint the mass it carries (kg).
    pub fn axis_inertias(&self, p: &ChainPoses) -> JointVector {
        let mut out = JointVector::zeros(p.axes_world.len());
        for l in &self.model.links {
            let Some(k) = l.carrier else { continue };
            let frame = p.world_from_joint[k] * l.carrier_from_link;
            let c = (frame * l.com).coords;
            let r = frame.rotation.to_rotation_matrix().into_inner();
            let inertia = r * l.inertia * r.transpose();
            for i in 0..=k {
                let o = p.world_from_joint[i].translation.vector;
                let z = p.axes_world[i];
                out[i] += match p.kinds[i] {
                    JointKind::Revolute => {
                        let d = z.cross(&(c - o));
                        (z.transpose() * inertia * z)[0] + l.mass * d.norm_squared()
                    }
                    JointKind::Prismatic => l.mass,
                };
            }
        }
        out
    }
}

/// Gains and limits of the joint PD.
#[derive(Debug, Clone, PartialEq)]
pub struct PdGains {
    /// N m / rad.
    pub kp: JointVector,
    /// N m s / rad.
    pub kd: JointVector,
    /// Effort limits (N m).
    pub effort: JointVector,
}

impl PdGains {
    /// Gains placing each joint's closed-loop poles at `bandwidth_hz` with damping ratio
    /// `zeta`, for the inertia `inertia` (kg m²) it sees: `K_p = I ω²`, `K_d = 2 ζ I ω`.
    pub fn from_bandwidth(
        inertia: &JointVector,
        bandwidth_hz: f64,
        zeta: f64,
        effort: JointVector,
    ) -> Self {
        let w = 2.0 * std::f64::consts::PI * bandwidth_hz;
        Self {
            kp: inertia * (w * w),
            kd: inertia * (2.0 * zeta * w),
            effort,
        }
    }
}

/// One PD sample.
#[derive(Debug, Clone, PartialEq)]
pub struct PdOutput {
    /// The torques to hold (clamped).
    pub torque: JointVector,
    /// Which joints hit their effort limit.
    pub saturated: Vec<bool>,
}

/// The PD law with gravity compensation.
pub fn pd_torques(
    gains: &PdGains,
    q: &JointVector,
    qd: &JointVector,
    q_ref: &JointVector,
    qd_ref: &JointVector,
    gravity: &JointVector,
) -> PdOutput {
    let n = q.len();
    let mut torque = JointVector::zeros(n);
    let mut saturated = vec![false; n];
    for i in 0..n {
        let t = gains.kp[i] * (q_ref[i] - q[i]) + gains.kd[i] * (qd_ref[i] - qd[i]) + gravity[i];
        let lim = gains.effort[i];
        saturated[i] = t.abs() > lim;
        torque[i] = t.clamp(-lim, lim);
    }
    PdOutput { torque, saturated }
}
