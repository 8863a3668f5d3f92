//! Forward kinematics and the geometric Jacobian of the serial chain, in f64, from the
//! URDF description (thesis (4.2) `r = k(q)` and (4.28) `w_w^e = J(q) q̇`).
//!
//! Frames: W is the base link's frame (z up). Joint frame `j` is the frame in which joint
//! `j`'s axis is given, after its rotation by `q_j`.

use nalgebra::{
    DVector, Isometry3, Matrix6xX, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
    Vector6,
};

use super::model::{JointKind, RobotModel};

/// Joint positions (rad for revolute joints, m for prismatic ones), one per actuated
/// joint of the chain, in chain order.
pub type JointVector = DVector<f64>;

/// The geometric Jacobian (4.28) of an `n`-joint chain: 6 rows `[v; ω]`, `n` columns.
pub type Jacobian = Matrix6xX<f64>;

/// The chain's geometry, ready for evaluation.
#[derive(Debug, Clone)]
pub struct Kinematics {
    parent_from_joint: Vec<Isometry3<f64>>,
    axes: Vec<Unit<Vector3<f64>>>,
    kinds: Vec<JointKind>,
    last_from_tip: Isometry3<f64>,
}

/// Every joint frame and the tip, at one configuration.
#[derive(Debug, Clone)]
pub struct ChainPoses {
    /// `world_from_joint[j]`, after the rotation `q_j`.
    pub world_from_joint: Vec<Isometry3<f64>>,
    /// Joint axes in W.
    pub axes_world: Vec<Vector3<f64>>,
    /// What each joint is (a revolute joint turns about its axis, a prismatic one slides
    /// along it).
    pub kinds: Vec<JointKind>,
    pub world_from_tip: Isometry3<f64>,
}

impl Kinematics {
    pub fn new(model: &RobotModel) -> Self {
        Self {
            parent_from_joint: model.joints.iter().map(|j| j.parent_from_joint).collect(),
            axes: model
                .joints
                .iter()
                .map(|j| Unit::new_normalize(j.axis))
                .collect(),
            kinds: model.joints.iter().map(|j| j.kind).collect(),
            last_from_tip: model.last_from_tip,
        }
    }

    /// The number of actuated joints.
    pub fn dof(&self) -> usize {
        self.axes.len()
    }

    /// All joint frames and the tip pose at `q` (one entry per joint).
    pub fn poses(&self, q: &JointVector) -> ChainPoses {
        let n = self.dof();
        let mut t = Isometry3::identity();
        let mut world_from_joint = Vec::with_capacity(n);
        let mut axes_world = Vec::with_capacity(n);
        for (j, (p, a)) in self.parent_from_joint.iter().zip(&self.axes).enumerate() {
            t = match self.kinds[j] {
                JointKind::Revolute => t * p * UnitQuaternion::from_axis_angle(a, q[j]),
                JointKind::Prismatic => t * p * Translation3::from(a.into_inner() * q[j]),
            };
            axes_world.push(t.rotation * a.into_inner());
            world_from_joint.push(t);
        }
        ChainPoses {
            world_from_tip: t * self.last_from_tip,
            world_from_joint,
            axes_world,
            kinds: self.kinds.clone(),
        }
    }

    /// (4.2): the tip pose `world_from_tip` at `q`.
    pub fn forward(&self, q: &JointVector) -> Isometry3<f64> {
        self.poses(q).world_from_tip
    }

    /// (4.28): the geometric Jacobian `[v; ω] = J(q) q̇` of the tip, with `v` the velocity
    /// of the tip's origin and `ω` the angular velocity, both in W.
    pub fn jacobian(&self, q: &JointVector) -> Jacobian {
        jacobian_of(&self.poses(q))
    }
}

/// The geometric Jacobian from already evaluated poses: a revolute joint's column is
/// `[z × (p_tip − o); z]`, a prismatic joint's `[z; 0]`.
pub fn jacobian_of(p: &ChainPoses) -> Jacobian {
    let tip = p.world_from_tip.translation.vector;
    let mut j = Jacobian::zeros(p.axes_world.len());
    for (i, (t, z)) in p.world_from_joint.iter().zip(&p.axes_world).enumerate() {
        match p.kinds[i] {
            JointKind::Revolute => {
                let lin = z.cross(&(tip - t.translation.vector));
                j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
                j.fixed_view_mut::<3, 1>(3, i).copy_from(z);
            }
            JointKind::Prismatic => j.fixed_view_mut::<3, 1>(0, i).copy_from(z),
        }
    }
    j
}

/// Pose error `[Δp; Δφ]` in W that takes `from` to `to` (`Δφ` the rotation vector of
/// `R_to R_fromᵀ`).
pub fn pose_error(to: &Isometry3<f64>, from: &Isometry3<f64>) -> Vector6<f64> {
    let dp = to.translation.vector - from.translation.vector;
    let dr = (to.rotation * from.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// A rotation about a unit axis by `angle` (helper for tests and IK seeds).
pub fn axis_rotation(axis: &Vector3<f64>, angle: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(*axis), angle)
}

/// A point of a link frame carried by the chain, in W.
pub fn carried_point(
    p: &ChainPoses,
    carrier: Option<usize>,
    carrier_from_point: &Isometry3<f64>,
    point: &Point3<f64>,
) -> Point3<f64> {
    match carrier {
        Some(k) => p.world_from_joint[k] * (carrier_from_point * point),
        None => carrier_from_point * point,
    }
}
