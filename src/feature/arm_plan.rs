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
use crate::planning::{
    HomographyPath, ImagePlan, PlanningError, QuinticTimeLaw, ReferencePath, VariantChoice,
};
use crate::robot::{check_camera_path, JointCheck, Kinematics, PlanCheckSettings};
use crate::scenario::{RobotScenario, Scenario};

/// Check `task`'s plan on the scenario's arm (nothing without an arm or a plan): fills
/// `task.joint_check`, replaces the plan by the first variant that passes, or ends the
/// run as `plan_infeasible`. With `planner.duration_s = "auto"` each variant's duration
/// is first lengthened for the arm's joint speeds ([`ArmPath::within_joint_speeds`]),
/// with the check off too.
pub(crate) fn check_on_the_arm(scenario: &Scenario, task: &mut OfflineTask) -> Result<(), Ending> {
    let (Some(robot), Some(choice)) = (&scenario.robot, task.plan.as_mut()) else {
        return Ok(());
    };
    let path = &choice.plan.path;
    let r_f_i = path.rotation(1.0);
    let ts = path.goal_translation();
    let n_i = path.normal();
    let arm = ArmPath::new(robot, ts.norm());
    let auto = scenario.planner().duration_s.seconds().is_none();
    if robot.plan_check.is_none() {
        if auto {
            let mut plan = choice.plan.clone();
            if let Some(bound) = arm
                .within_joint_speeds(scenario, &mut plan)
                .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?
            {
                lengthen(choice, plan, &bound);
            }
        }
        return Ok(());
    }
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
    for variant in order {
        let mut plan: ImagePlan = if variant == chosen {
            choice.plan.clone()
        } else {
            // Another variant keeps the chosen plan's points (and their depths, for a
            // target in 3D) and takes its own duration (`auto` finds one per variant).
            let duration = choice
                .reports
                .iter()
                .find(|r| r.variant == variant)
                .map_or(choice.plan.duration(), |r| r.duration_s);
            ImagePlan {
                path: ReferencePath::new(&r_f_i, &ts, &n_i, variant),
                time_law: QuinticTimeLaw::new(duration)
                    .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?,
                ..choice.plan.clone()
            }
        };
        let lengthened = if auto {
            arm.within_joint_speeds(scenario, &mut plan)
                .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?
        } else {
            None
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
            }
            match lengthened {
                Some(bound) => lengthen(choice, plan, &bound),
                None => choice.plan = plan,
            }
            return Ok(());
        }
    }
    Err(infeasible(&task.joint_check))
}

/// Execute `plan`, `choice`'s plan (or a variant of it) lengthened by `bound`: the
/// reason, the automatic duration's report and the variant's prediction say so.
fn lengthen(choice: &mut crate::planning::PlanChoice, plan: ImagePlan, bound: &JointSpeedBound) {
    choice.reason.push_str(&format!(" {}", bound.sentence()));
    if let Some(a) = choice.auto_duration.as_mut() {
        let slower = bound.from_s / bound.duration_s;
        a.duration_s = bound.duration_s;
        a.limited_by = "joint_speed";
        a.peak_linear_m_s *= slower;
        a.peak_angular_rad_s *= slower;
    }
    let variant = plan.path.variant();
    if let Some(r) = choice.reports.iter_mut().find(|r| r.variant == variant) {
        // The same path in space, slower: its worst point comes later in proportion.
        r.worst_time_s *= bound.duration_s / r.duration_s;
        r.duration_s = bound.duration_s;
    }
    choice.plan = plan;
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
        self.check_with(
            scenario,
            initial_from_planned,
            duration,
            variant,
            settings,
            self.robot.collision.as_ref(),
        )
    }

    fn check_with(
        &self,
        scenario: &Scenario,
        initial_from_planned: &dyn Fn(f64) -> Isometry3<f64>,
        duration: f64,
        variant: &str,
        settings: &PlanCheckSettings,
        collision: Option<&crate::robot::CollisionModel>,
    ) -> JointCheck {
        let world_from_camera = |t: f64| -> Isometry3<f64> {
            let mut pose = initial_from_planned(t);
            pose.translation.vector *= self.d_i;
            self.world_from_initial * pose
        };
        check_camera_path(
            &self.robot.config,
            collision,
            &self.robot.q_initial,
            &world_from_camera,
            duration,
            scenario.control().rate_hz,
            settings,
            variant,
        )
    }

    /// `planner.duration_s = "auto"` on an arm: lengthen `plan` until the joint speeds of
    /// the resolved-rate solution along it stay within `speed_factor` of the joints'
    /// velocity limits (`[robot.plan_check]`; the whole limit when the check is off). The
    /// twist-limited duration (`planning::duration`) is the start. The solution follows
    /// the same camera path whatever `t_f`, so its joint speeds fall as `1 / t_f`: a peak
    /// ratio `r` to the limits at `t_f` asks for `t_f r / f`. The resolved rate's
    /// correction term is not exactly proportional, so the step is repeated (at most
    /// [`JOINT_SPEED_ROUNDS`] times) with 0.1 % to spare. `None`: the joint speeds were
    /// already within the limits.
    pub(crate) fn within_joint_speeds<P: HomographyPath>(
        &self,
        scenario: &Scenario,
        plan: &mut ImagePlan<P>,
    ) -> Result<Option<JointSpeedBound>, PlanningError> {
        let cfg = &self.robot.config;
        let allowed = self
            .robot
            .plan_check
            .as_ref()
            .map_or(1.0, |s| s.speed_factor);
        // Every other test off: only the speeds the path asks for are wanted, over all of it.
        let speeds_only = PlanCheckSettings {
            limit_margin: f64::NEG_INFINITY,
            limit_margin_m: f64::NEG_INFINITY,
            min_singular_value: 0.0,
            speed_factor: f64::INFINITY,
            torque_factor: f64::INFINITY,
            max_position_error_m: f64::INFINITY,
            max_rotation_error_rad: f64::INFINITY,
            ..PlanCheckSettings::for_config(cfg)
        };
        let from_s = plan.duration();
        let mut bound = None;
        for _ in 0..JOINT_SPEED_ROUNDS {
            let speeds = self.check_with(
                scenario,
                &|t| plan.path.scaled_pose(plan.time_law.s(t)),
                plan.duration(),
                "",
                &speeds_only,
                None,
            );
            let ratio = speeds.max_speed_ratio;
            if !ratio.is_finite() || ratio <= allowed {
                break;
            }
            let duration_s = plan.duration() * ratio / allowed * 1.001;
            plan.time_law = QuinticTimeLaw::new(duration_s)?;
            bound = Some(JointSpeedBound {
                from_s,
                duration_s,
                joint: speeds.max_speed_joint.unwrap_or_default(),
                ratio_at_start: bound.map_or(ratio, |b: JointSpeedBound| b.ratio_at_start),
                allowed,
            });
        }
        Ok(bound)
    }
}

/// Rounds of [`ArmPath::within_joint_speeds`].
const JOINT_SPEED_ROUNDS: usize = 4;

/// An automatic duration lengthened for the arm's joint speeds.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct JointSpeedBound {
    /// The twist-limited duration (s) and the one taken.
    pub from_s: f64,
    pub duration_s: f64,
    /// The joint that asked most of its velocity limit.
    pub joint: String,
    /// Its ratio to the limit at `from_s`, and the ratio allowed.
    pub ratio_at_start: f64,
    pub allowed: f64,
}

impl JointSpeedBound {
    /// For the plan's reason.
    pub(crate) fn sentence(&self) -> String {
        format!(
            "On the arm: lengthened from {:.2} s to {:.2} s by joint `{}`'s velocity limit (at {:.2} s the path would ask {:.0} % of a joint's limit; allowed: {:.0} %).",
            self.from_s,
            self.duration_s,
            self.joint,
            self.from_s,
            self.ratio_at_start * 100.0,
            self.allowed * 100.0
        )
    }
}

/// A plan with a single path (the coaxial helix of §5.1.3.2) on the arm.
#[derive(Default)]
pub(crate) struct SingleArmCheck {
    /// The joint check of the path (none without an arm or with the check off).
    pub joint_check: Vec<JointCheck>,
    /// What an automatic duration became on the arm, in words.
    pub note: Option<String>,
    /// The ending when the path does not pass.
    pub refused: Option<Ending>,
}

/// [`check_on_the_arm`] for a plan of one path: with `duration_s = "auto"` lengthened
/// for the joint speeds ([`ArmPath::within_joint_speeds`]), then checked.
pub(crate) fn check_single_on_the_arm<P: HomographyPath>(
    scenario: &Scenario,
    plan: &mut ImagePlan<P>,
    name: &str,
) -> Result<SingleArmCheck, Ending> {
    let Some(robot) = &scenario.robot else {
        return Ok(SingleArmCheck::default());
    };
    let arm = ArmPath::new(robot, plan.path.scaled_pose(1.0).translation.vector.norm());
    let mut out = SingleArmCheck::default();
    if scenario.planner().duration_s.seconds().is_none() {
        out.note = arm
            .within_joint_speeds(scenario, plan)
            .map_err(|e| Ending::new(Status::PlanningFailed, e.to_string()))?
            .map(|b| b.sentence());
    }
    if robot.plan_check.is_some() {
        let check = arm.check(
            scenario,
            &|t| plan.path.scaled_pose(plan.time_law.s(t)),
            plan.duration(),
            name,
        );
        let feasible = check.feasible;
        out.joint_check.push(check);
        if !feasible {
            out.refused = Some(infeasible(&out.joint_check));
        }
    }
    Ok(out)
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
