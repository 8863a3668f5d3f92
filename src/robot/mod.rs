//! The robot workcell (thesis §4.1, §4.2.2, §6.2): a URDF serial arm as a rapier
//! multibody with a fixed base, its kinematics in f64, numerical IK for scenario poses,
//! a 100 Hz joint PD loop with gravity compensation, and the look-and-move platform that
//! turns camera twists into joint references.

pub(crate) mod collision;
pub(crate) mod dls;
pub(crate) mod ik;
pub(crate) mod inertia;
pub mod kinematics;
pub(crate) mod lumped;
pub(crate) mod meshes;
pub mod model;
pub(crate) mod pd;
pub(crate) mod plan_check;
pub(crate) mod platform;
pub(crate) mod recording;
pub(crate) mod redundancy;
pub(crate) mod shapes;
pub mod world;
pub(crate) mod xml;

pub use collision::{
    BodyKind, CameraBody, CollisionBody, CollisionModel, ExcludedPair, Proximity,
    DEFAULT_CAMERA_BODY_M,
};
pub use dls::{dls_solve, DlsOutput, DlsSettings};
pub use ik::{solve_ik, Unreachable};
pub use kinematics::{jacobian_of, pose_error, ChainPoses, Jacobian, JointVector, Kinematics};
pub(crate) use meshes::shown as shown_path;
pub use model::{
    JointKind, LinkFrame, LoadOptions, PackagePaths, RobotModel, UrdfError, DEFAULT_DENSITY_KG_M3,
    DEFAULT_EFFORT_NM, MIN_CHAIN_JOINTS,
};
pub use pd::{pd_torques, DynamicsModel, PdGains, PdOutput};
pub use plan_check::{
    check_camera_path, ClosestPair, JointCheck, PlanCheckSettings, PlanViolation,
    PLAN_CLEARANCE_MM, PLAN_LIMIT_MARGIN_DEG,
};
pub use platform::{RobotConfig, RobotPlatform};
pub use redundancy::{manipulability, null_space_motion};
pub use world::{RobotWorld, WorldError};
