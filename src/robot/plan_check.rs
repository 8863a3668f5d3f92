//! The plan checked in joint space before the arm moves: the planned camera path
//! (thesis §4.3: `R_d(s)`, `ts_d(s)` of (4.53)–(4.77) under the time law (5.13), in
//! metres through `d_i`) is mapped through the arm's resolved-rate solution, the same
//! damped least squares on (4.28) the run uses (with the null-space motion of a redundant
//! arm), stepped at the control rate from the joint configuration of the initial view.
//! Along the way the check looks for what would end the run, earliest first:
//!
//! - a joint within `limit_margin` of a limit (`joint_limit`);
//! - σ_min(J) below the run's `min_singular_value` (`singularity`);
//! - the tip unable to follow the path by more than `max_position_error_m` or
//!   `max_rotation_error_rad` (`reach`: outside the workspace, or held back by the
//!   damping or a limit);
//! - a joint asked for more than its velocity limit (`speed`);
//! - a joint torque `g(q) + (I_axis(q) + armature) q̈` above its effort limit (`torque`;
//!   the diagonal inertia bound of [`DynamicsModel::axis_inertias`]);
//! - two bodies closer than `clearance_m` (`collision`): the arm with itself, the camera
//!   body, the workcell's bodies (obstacles, the target) — the pairs and exclusions of
//!   [`CollisionModel`], at the same samples as the joint limits.

use nalgebra::{Isometry3, Vector6};
use serde::Serialize;

use super::collision::CollisionModel;
use super::dls::dls_solve;
use super::kinematics::{jacobian_of, pose_error, JointVector, Kinematics};
use super::model::JointKind;
use super::pd::DynamicsModel;
use super::platform::RobotConfig;
use super::redundancy::null_space_motion;

/// The check's default margin to a joint limit beyond the run's `limit_tolerance` (deg):
/// on experiment I of §6.2 the check predicts the closest approach of A5 to its limit
/// (0.774°) within 0.013° of the run's (0.761°, `docs/scenarios.md`), so a fifth of a
/// degree is ample.
pub const PLAN_LIMIT_MARGIN_DEG: f64 = 0.2;

/// The check's default clearance between two bodies (mm): closer is a collision.
pub const PLAN_CLEARANCE_MM: f64 = 10.0;

/// Margins of the check.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanCheckSettings {
    /// A revolute joint closer than this to a limit (rad) is a violation.
    pub limit_margin: f64,
    /// The same for a prismatic joint (m).
    pub limit_margin_m: f64,
    /// σ_min(J) below this is a `singularity`.
    pub min_singular_value: f64,
    /// The fraction of a joint's velocity limit (`speed`) and effort limit (`torque`)
    /// the path may ask for.
    pub speed_factor: f64,
    pub torque_factor: f64,
    /// The tip may trail the planned path by this much (m, rad).
    pub max_position_error_m: f64,
    pub max_rotation_error_rad: f64,
    /// Two bodies closer than this (m) collide.
    pub clearance_m: f64,
}

impl PlanCheckSettings {
    /// The defaults for a run with `cfg`: [`PLAN_LIMIT_MARGIN_DEG`] (that many mm for a
    /// prismatic joint) beyond the run's own limit tolerance, the run's σ_min bound, the
    /// full velocity and effort limits, 2 mm / 0.5° of path following and
    /// [`PLAN_CLEARANCE_MM`] between bodies (scenarios set each: `[robot.plan_check]`).
    pub fn for_config(cfg: &RobotConfig) -> Self {
        Self {
            limit_margin: cfg.limit_tolerance + PLAN_LIMIT_MARGIN_DEG.to_radians(),
            limit_margin_m: cfg.limit_tolerance_m + PLAN_LIMIT_MARGIN_DEG / 1000.0,
            min_singular_value: cfg.min_singular_value,
            speed_factor: 1.0,
            torque_factor: 1.0,
            max_position_error_m: 0.002,
            max_rotation_error_rad: 0.5f64.to_radians(),
            clearance_m: PLAN_CLEARANCE_MM / 1000.0,
        }
    }
}

/// What the check found first.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanViolation {
    /// `joint_limit`, `singularity`, `reach`, `speed`, `torque` or `collision`.
    pub kind: &'static str,
    /// The joint at fault (none for `singularity`, `reach` and `collision`).
    pub joint: Option<String>,
    /// The two bodies of a `collision`.
    pub bodies: Option<[String; 2]>,
    /// Time along the plan (s).
    pub time_s: f64,
    /// In words, with the numbers.
    pub reason: String,
}

/// The joint check of one planned path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointCheck {
    /// The helix variant checked.
    pub variant: String,
    pub feasible: bool,
    /// The first violation, when there is one (the check stops there).
    pub violation: Option<PlanViolation>,
    /// Over the checked part of the path: the smallest σ_min(J), the smallest distance
    /// of a revolute joint to a limit (deg), and the largest ratio of a joint's speed and
    /// torque to its limit.
    pub min_singular_value: f64,
    pub min_limit_distance_deg: f64,
    pub max_speed_ratio: f64,
    pub max_torque_ratio: f64,
    /// The joint whose speed ratio is `max_speed_ratio` (none before the path moves one).
    pub max_speed_joint: Option<String>,
    /// The closest pair of bodies over the checked part of the path (none without a
    /// collision model or a checked pair).
    pub closest_pair: Option<ClosestPair>,
}

/// The closest approach of two bodies along a path.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClosestPair {
    pub a: String,
    pub b: String,
    /// Their distance (mm); negative: the penetration depth.
    pub distance_mm: f64,
    /// When, along the plan (s).
    pub time_s: f64,
}

/// Check the camera path `world_from_camera(t)`, `t ∈ [0, duration_s]`, from the joint
/// configuration `q0` (the arm at the path's start), at `rate_hz`; collisions with
/// `collision`'s bodies when given.
#[allow(clippy::too_many_arguments)]
pub fn check_camera_path(
    cfg: &RobotConfig,
    collision: Option<&CollisionModel>,
    q0: &JointVector,
    world_from_camera: &dyn Fn(f64) -> Isometry3<f64>,
    duration_s: f64,
    rate_hz: f64,
    settings: &PlanCheckSettings,
    variant: &str,
) -> JointCheck {
    let model = &cfg.model;
    let kin = Kinematics::new(model);
    let dynamics = DynamicsModel::new(model);
    let n = model.joints.len();
    let lower = JointVector::from_iterator(n, model.joints.iter().map(|j| j.lower));
    let upper = JointVector::from_iterator(n, model.joints.iter().map(|j| j.upper));
    let velocity = JointVector::from_iterator(n, model.joints.iter().map(|j| j.velocity));
    let effort = JointVector::from_iterator(n, model.joints.iter().map(|j| j.effort));
    let unbounded = JointVector::repeat(n, f64::INFINITY);
    let camera_from_tip = cfg.tip_from_camera.inverse();
    let dt = 1.0 / rate_hz;
    let steps = (duration_s * rate_hz).ceil().max(1.0) as usize;
    let mut out = JointCheck {
        variant: variant.to_owned(),
        feasible: true,
        violation: None,
        min_singular_value: f64::INFINITY,
        min_limit_distance_deg: f64::INFINITY,
        max_speed_ratio: 0.0,
        max_torque_ratio: 0.0,
        max_speed_joint: None,
        closest_pair: None,
    };
    let mut q = q0.clone();
    let mut qd_prev = JointVector::zeros(n);
    let name = |i: usize| model.joints[i].name.clone();
    for k in 0..steps {
        let t = k as f64 * dt;
        let t_next = ((k + 1) as f64 * dt).min(duration_s);
        let poses = kin.poses(&q);
        let goal_tip = world_from_camera(t_next) * camera_from_tip;
        // The resolved rate: the twist that takes the tip to the next planned pose in one
        // period (feed-forward and correction in one).
        let e: Vector6<f64> = pose_error(&goal_tip, &poses.world_from_tip);
        let xd = e / dt;
        let j = jacobian_of(&poses);
        let z = null_space_motion(&kin, &q, &lower, &upper, &cfg.dls);
        // Unscaled (no velocity limits) to see what the path asks of each joint.
        let sol = dls_solve(
            &j,
            &xd,
            &q,
            &lower,
            &upper,
            &unbounded,
            &cfg.dls,
            z.as_ref(),
        );
        out.min_singular_value = out.min_singular_value.min(sol.sigma_min);
        let stop = |kind: &'static str, joint: Option<usize>, reason: String| {
            Some(PlanViolation {
                kind,
                joint: joint.map(name),
                bodies: None,
                time_s: t,
                reason,
            })
        };
        let mut violation = None;
        if sol.sigma_min < settings.min_singular_value {
            violation = stop(
                "singularity",
                None,
                format!(
                    "smallest singular value of the Jacobian {:.2e} < {:.1e}",
                    sol.sigma_min, settings.min_singular_value
                ),
            );
        }
        for i in 0..n {
            if violation.is_some() {
                break;
            }
            let ratio = sol.qd[i].abs() / velocity[i];
            if ratio > out.max_speed_ratio {
                out.max_speed_ratio = ratio;
                out.max_speed_joint = Some(name(i));
            }
            if ratio > settings.speed_factor {
                let (unit, f) = model.joints[i].kind.file_unit();
                violation = stop(
                    "speed",
                    Some(i),
                    format!(
                        "needs {:.3}{unit}/s, {:.0} % of its velocity limit {:.3}{unit}/s (allowed: {:.0} %)",
                        sol.qd[i].abs() * f,
                        ratio * 100.0,
                        velocity[i] * f,
                        settings.speed_factor * 100.0
                    ),
                );
            }
        }
        let next = &q + &sol.qd * dt;
        for i in 0..n {
            if violation.is_some() {
                break;
            }
            let joint = &model.joints[i];
            let margin = match joint.kind {
                JointKind::Revolute => settings.limit_margin,
                JointKind::Prismatic => settings.limit_margin_m,
            };
            let room = (next[i] - lower[i]).min(upper[i] - next[i]);
            if joint.kind == JointKind::Revolute {
                out.min_limit_distance_deg = out.min_limit_distance_deg.min(room.to_degrees());
            }
            if room < margin {
                let (unit, f) = joint.kind.file_unit();
                violation = stop(
                    "joint_limit",
                    Some(i),
                    format!(
                        "position {:.2}{unit} within {:.1}{unit} of its limits [{:.1}{unit}, {:.1}{unit}]",
                        next[i] * f,
                        margin * f,
                        lower[i] * f,
                        upper[i] * f
                    ),
                );
            }
        }
        if violation.is_none() {
            let qdd = (&sol.qd - &qd_prev) / dt;
            let inertia = dynamics.axis_inertias(&poses) + &cfg.armature;
            let g = dynamics.gravity_torques(&poses);
            for i in 0..n {
                let tau = g[i] + inertia[i] * qdd[i];
                let ratio = tau.abs() / effort[i];
                out.max_torque_ratio = out.max_torque_ratio.max(ratio);
                if ratio > settings.torque_factor {
                    violation = stop(
                        "torque",
                        Some(i),
                        format!(
                            "needs {:.0} N m (gravity {:.0} N m), {:.0} % of its effort limit {:.0} N m (allowed: {:.0} %)",
                            tau.abs(),
                            g[i],
                            ratio * 100.0,
                            effort[i],
                            settings.torque_factor * 100.0
                        ),
                    );
                    break;
                }
            }
        }
        let next_poses = kin.poses(&next);
        if violation.is_none() {
            if let Some(model) = collision {
                let below = out
                    .closest_pair
                    .as_ref()
                    .map_or(f64::INFINITY, |c| c.distance_mm / 1000.0);
                if let Some(p) = model.closest(&next_poses, below) {
                    if p.distance_m < settings.clearance_m {
                        violation = Some(PlanViolation {
                            kind: "collision",
                            joint: None,
                            bodies: Some([p.a.clone(), p.b.clone()]),
                            time_s: t,
                            reason: super::collision::describe_distance(
                                p.distance_m,
                                settings.clearance_m,
                            ),
                        });
                    }
                    out.closest_pair = Some(ClosestPair {
                        a: p.a,
                        b: p.b,
                        distance_mm: p.distance_m * 1000.0,
                        time_s: t,
                    });
                }
            }
        }
        if violation.is_none() {
            let reached = next_poses.world_from_tip;
            let miss = pose_error(&goal_tip, &reached);
            let (dp, dr) = (
                miss.fixed_rows::<3>(0).norm(),
                miss.fixed_rows::<3>(3).norm(),
            );
            if dp > settings.max_position_error_m || dr > settings.max_rotation_error_rad {
                violation = stop(
                    "reach",
                    None,
                    format!(
                        "the tip misses the planned pose by {:.1} mm and {:.2}° (σ_min {:.3})",
                        dp * 1000.0,
                        dr.to_degrees(),
                        sol.sigma_min
                    ),
                );
            }
        }
        if let Some(v) = violation {
            out.feasible = false;
            out.violation = Some(v);
            return out;
        }
        qd_prev = sol.qd;
        q = next;
    }
    out
}
