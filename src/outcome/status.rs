//! How a run ended: [`Status`], with the one table of its names (as written in
//! `summary.json`, in `[expect] status` and in the sweeps' `trials.csv`).

use serde::{Serialize, Serializer};

use crate::platform::PlatformFault;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// After the planned duration the image error averaged over `stop.settle_s` was below
    /// `stop.image_rms_px`, up to its scatter (`control::convergence`).
    Converged,
    /// `stop.max_time_s` was reached first.
    Timeout,
    /// A feature left the image or went behind the camera (`lost_feature` says which).
    FeaturesLost,
    /// What diverges: the control input or the twist became non-finite, or a depth
    /// estimate ran to a bound of the depth filter (`control::divergence`).
    Diverged,
    /// The interaction matrix lost rank (condition number above `control.max_condition`).
    Singular,
    /// The two-view reconstruction failed (degenerate views, ambiguous decomposition).
    ReconstructionFailed,
    /// The planner refused its inputs.
    PlanningFailed,
    /// Robot: no planned path passes the joint-space check before the arm moves (a joint
    /// limit, a singularity, the reach, a joint's speed or torque: `plan.joint_check`).
    PlanInfeasible,
    /// Robot: a joint reference reached a joint limit (within `robot.limit_tolerance_deg`).
    JointLimit,
    /// Robot: the arm's Jacobian lost rank (σ_min < `robot.min_singular_value`).
    KinematicSingularity,
    /// Robot: a joint torque held its effort limit for longer than
    /// `robot.torque_saturation_s`.
    TorqueLimit,
    /// Robot: the rapier model could not be built from the URDF.
    RobotSetupFailed,
    /// The sensor could not produce a measurement: the camera image could not be
    /// rendered, or its dots could not be labelled with the target's points.
    SensingFailed,
    /// The commanded twist exceeded `control.max_linear_speed` or `max_angular_speed`
    /// with `control.on_limit = "stop"`, or on an arm a joint speed its velocity limit.
    SpeedLimit,
    /// SIGINT or SIGTERM asked the run to stop (`crate::interrupt`): it stopped at the
    /// next control step; `sim_time_s` is the simulated time reached.
    Interrupted,
}

/// Every status with its name, in declaration order: the one source of the names.
const TABLE: [(Status, &str); 15] = [
    (Status::Converged, "converged"),
    (Status::Timeout, "timeout"),
    (Status::FeaturesLost, "features_lost"),
    (Status::Diverged, "diverged"),
    (Status::Singular, "singular"),
    (Status::ReconstructionFailed, "reconstruction_failed"),
    (Status::PlanningFailed, "planning_failed"),
    (Status::PlanInfeasible, "plan_infeasible"),
    (Status::JointLimit, "joint_limit"),
    (Status::KinematicSingularity, "kinematic_singularity"),
    (Status::TorqueLimit, "torque_limit"),
    (Status::RobotSetupFailed, "robot_setup_failed"),
    (Status::SensingFailed, "sensing_failed"),
    (Status::SpeedLimit, "speed_limit"),
    (Status::Interrupted, "interrupted"),
];

impl Status {
    /// Every status name, as written in `summary.json`.
    pub const NAMES: [&'static str; TABLE.len()] = {
        let mut names = [""; TABLE.len()];
        let mut i = 0;
        while i < TABLE.len() {
            names[i] = TABLE[i].1;
            i += 1;
        }
        names
    };

    /// The status' name in `summary.json`.
    pub fn name(self) -> &'static str {
        TABLE[self as usize].1
    }

    /// The status of a name (the inverse of [`Self::name`]).
    pub fn from_name(name: &str) -> Option<Status> {
        TABLE.iter().find(|(_, n)| *n == name).map(|(s, _)| *s)
    }
}

impl Serialize for Status {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl From<&PlatformFault> for Status {
    /// The status a run ends with when its platform cannot follow.
    fn from(f: &PlatformFault) -> Self {
        match f {
            PlatformFault::JointLimit(_) => Status::JointLimit,
            PlatformFault::Singularity(_) => Status::KinematicSingularity,
            PlatformFault::TorqueLimit(_) => Status::TorqueLimit,
            PlatformFault::SpeedLimit(_) => Status::SpeedLimit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_lists_every_status_once_in_declaration_order() {
        for (i, (status, name)) in TABLE.iter().enumerate() {
            assert_eq!(*status as usize, i, "{name}");
            assert_eq!(Status::from_name(name), Some(*status));
            assert_eq!(
                serde_json::to_string(status).unwrap(),
                format!("\"{name}\"")
            );
        }
        let mut names = Status::NAMES.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), TABLE.len());
    }
}
