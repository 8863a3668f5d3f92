//! The planar plan checked on the arm before it moves ([`crate::robot::plan_check`]):
//! every helix variant the field-of-view prediction allows is mapped into joint space,
//! in the order the planner prefers them (the chosen variant first, then the others by
//! their image margin); the first that passes is executed. When none passes the run ends
//! before any motion as `plan_infeasible`, naming what stopped each.
//!
//! The planned path is in the initial camera's frame with its translation over `d_i`
//! (4.43); the arm's encoders at the goal and initial views give the metric distance
//! between the two cameras, hence `d_i = ‖t_f^i‖ / ‖ts_f^i‖`.

use nalgebra::Isometry3;

use super::points::OfflineTask;
use super::Ending;
use crate::outcome::Status;
use crate::planning::{ImagePlan, ReferencePath, VariantChoice};
use crate::robot::{check_camera_path, JointCheck, Kinematics};
use crate::scenario::{RobotScenario, Scenario};

/// Check `task`'s plan on the scenario's arm (nothing without an arm or a plan): fills
/// `task.joint_check`, replaces the plan by the first variant that passes, or ends the
/// run as `plan_infeasible`.
pub(crate) fn check_on_the_arm(scenario: &Scenario, task: &mut OfflineTask) -> Result<(), Ending> {
    let (Some(robot), Some(choice)) = (&scenario.robot, task.plan.as_mut()) else {
        return Ok(());
    };
    if robot.plan_check.is_none() {
        return Ok(());
    }
    let path = &choice.plan.path;
    let r_f_i = path.rotation(1.0);
    let ts = path.goal_translation();
    let n_i = path.normal();
    let arm = ArmPath::new(robot, ts.norm());
    // The variants to try: the chosen one, then (when the planner chose) the others the
    // field of view allows, by their margin.
    let chosen = choice.plan.path.variant();
    let mut order = vec![chosen];
    if matches!(scenario.planner().variant, VariantChoice::Auto) {
        let mut others: Vec<_> = choice
            .reports
            .iter()
            .filter(|r| r.variant != chosen && r.feasible)
            .collect();
        others.sort_by(|a, b| b.min_margin_px.total_cmp(&a.min_margin_px));
        order.extend(others.into_iter().map(|r| r.variant));
    }
    let m_i = task.initial_normalized.clone();
    for variant in order {
        let plan: ImagePlan = if variant == chosen {
            choice.plan.clone()
        } else {
            ImagePlan::new(
                ReferencePath::new(&r_f_i, &ts, &n_i, variant),
                choice.plan.time_law,
                &m_i,
            )
        };
        let check = arm.check(
            scenario,
            &|t| plan.path.scaled_pose(plan.time_law.s(t)),
            plan.duration(),
            variant.name(),
        );
        let feasible = check.feasible;
        task.joint_check.push(check);
        if feasible {
            if variant != chosen {
                choice.reason = format!(
                    "{}; on the arm the {} variant is infeasible ({}), the {} variant is taken",
                    choice.reason,
                    chosen.name(),
                    why(&task.joint_check[0]),
                    variant.name()
                );
                choice.plan = plan;
            }
            return Ok(());
        }
    }
    Err(infeasible(&task.joint_check))
}

/// A planned camera path as the arm would follow it: the initial camera's pose in W (at
/// the joints of the initial view) and the metric scale `d_i` of the path's translation.
pub(crate) struct ArmPath<'a> {
    robot: &'a RobotScenario,
    world_from_initial: Isometry3<f64>,
    d_i: f64,
}

impl<'a> ArmPath<'a> {
    /// `ts_norm` is `‖ts_f^i‖`, the planned goal translation in units of `d_i` (4.43); the
    /// encoders at the two views give the metric `‖t_f^i‖`, hence `d_i`.
    pub(crate) fn new(robot: &'a RobotScenario, ts_norm: f64) -> Self {
        let cfg = &robot.config;
        let kin = Kinematics::new(&cfg.model);
        let world_from_initial = kin.forward(&robot.q_initial) * cfg.tip_from_camera;
        let world_from_goal = kin.forward(&robot.q_goal) * cfg.tip_from_camera;
        let metric = (world_from_initial.inverse() * world_from_goal)
            .translation
            .vector
            .norm();
        let d_i = if ts_norm > 1e-9 {
            metric / ts_norm
        } else {
            1.0
        };
        Self {
            robot,
            world_from_initial,
            d_i,
        }
    }

    /// The joint-space check ([`check_camera_path`]) of the path whose pose at time `t`
    /// is `initial_from_planned(t)` (translation in units of `d_i`), `t ∈ [0, duration]`.
    /// Call only with the plan check on.
    pub(crate) fn check(
        &self,
        scenario: &Scenario,
        initial_from_planned: &dyn Fn(f64) -> Isometry3<f64>,
        duration: f64,
        variant: &str,
    ) -> JointCheck {
        let settings = self
            .robot
            .plan_check
            .as_ref()
            .expect("the plan check is on");
        let world_from_camera = |t: f64| -> Isometry3<f64> {
            let mut pose = initial_from_planned(t);
            pose.translation.vector *= self.d_i;
            self.world_from_initial * pose
        };
        check_camera_path(
            &self.robot.config,
            self.robot.collision.as_ref(),
            &self.robot.q_initial,
            &world_from_camera,
            duration,
            scenario.control().rate_hz,
            settings,
            variant,
        )
    }
}

/// The ending of a run none of whose planned paths passes the check.
pub(crate) fn infeasible(checks: &[JointCheck]) -> Ending {
    let reasons: Vec<String> = checks
        .iter()
        .map(|c| format!("{}: {}", c.variant, why(c)))
        .collect();
    Ending::new(
        Status::PlanInfeasible,
        format!(
            "no planned path passes the joint-space check before the arm moves ({})",
            reasons.join("; ")
        ),
    )
}

/// The pairs of bodies the scenario's collision test leaves out (none without the check).
pub(crate) fn excluded_pairs(scenario: &Scenario) -> Vec<crate::robot::ExcludedPair> {
    scenario
        .robot
        .as_ref()
        .and_then(|r| r.collision.as_ref())
        .map(|c| c.excluded.clone())
        .unwrap_or_default()
}

/// What stopped a check, in words.
fn why(c: &JointCheck) -> String {
    match &c.violation {
        Some(v) => format!(
            "{}{} at t = {:.2} s along the plan: {}",
            v.kind,
            v.joint
                .as_ref()
                .map(|j| format!(" of joint `{j}`"))
                .or_else(|| v.bodies.as_ref().map(|[a, b]| format!(" of {a} and {b}")))
                .unwrap_or_default(),
            v.time_s,
            v.reason
        ),
        None => "passes".to_owned(),
    }
}
