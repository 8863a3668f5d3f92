//! The one servo loop (thesis §4.3, "Off-Line Steps" and "On-Line Steps";
//! ARCHITECTURE.md, "The servo loop"): the target kind's front-end
//! ([`crate::feature`]) takes the off-line views — on the robot after the arm reached
//! each view's joint configuration, §4.1.1 — and plans; then at each visual period the
//! loop measures → updates the depth estimates → the reference `x_d(t)`, `ẋ_d(t)` → the
//! IBVS law (4.32) → the platform holds the twist for one period, until a stop test
//! ends the run. Every target kind runs through this loop, with one set of statuses,
//! one summary and the same observers.

mod runner;

use std::time::Instant;

use crate::feature::coaxial::CoaxialFrontEnd;
use crate::feature::points::PointsFrontEnd;
use crate::feature::{Ending, FeatureFrontEnd, Prepared, Reference, View};
use crate::observe::RunObserver;
use crate::outcome::{RunTiming, StepRecord, Summary};
use crate::platform::{FreeCamera, Platform};
use crate::robot::RobotPlatform;
use crate::scenario::Scenario;

use runner::Runner;

/// Switches given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Run without planning: `x_d = x_f`, `ẋ_d = 0`.
    pub no_plan: bool,
    /// Graphics backend of `sensing = rendered` (overrides the scenario's).
    pub backend: Option<crate::render::BackendChoice>,
    /// Keep every step's record in [`RunOutput::trace`] (a sweep's trials keep none).
    pub keep_trace: bool,
    /// When it asks to stop, the run ends at its next control step as
    /// [`crate::outcome::Status::Interrupted`] (`None`: nothing stops it).
    pub interrupt: Option<&'static crate::interrupt::Interrupt>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            no_plan: false,
            backend: None,
            keep_trace: true,
            interrupt: None,
        }
    }
}

/// Everything a run produced.
#[derive(Debug)]
pub struct RunOutput {
    pub summary: Summary,
    pub trace: Vec<StepRecord>,
    /// The loop's reference, when the off-line stage succeeded (the plan the recorders
    /// draw).
    pub reference: Option<Reference>,
    /// The pixels of the off-line initial and goal views, when taken.
    pub views: Option<[Vec<nalgebra::Vector2<f64>>; 2]>,
    /// Where the wall time went (not in the summary: it depends on the machine).
    pub timing: RunTiming,
}

/// Run a scenario end to end. Never panics on a valid [`Scenario`]: every failure ends
/// with a [`crate::outcome::Status`] in the summary.
pub fn run(scenario: &Scenario, options: &RunOptions) -> RunOutput {
    run_observed(scenario, options, &mut ())
}

/// [`run`], telling `observer` about the run as it goes (recorders, progress): its
/// context after the off-line stage, every step, and the summary. The observer is told
/// `on_end` on every exit path.
pub fn run_observed(
    scenario: &Scenario,
    options: &RunOptions,
    observer: &mut dyn RunObserver,
) -> RunOutput {
    let wall = Instant::now();
    let planning = scenario.planner().enabled && !options.no_plan;
    let mut run = Runner::new(scenario, planning, options.keep_trace, options.interrupt);
    let mut front = front_end(scenario, options);
    let setup = Instant::now();
    let set_up = front.set_up();
    run.timing.setup_s = setup.elapsed().as_secs_f64();
    run.render = front.render_info();
    if let Err(ending) = set_up {
        return run.stop_before_the_loop(front.as_ref(), ending, observer, wall);
    }
    let offline_start = Instant::now();
    let prepared = offline_stage(scenario, &mut run, front.as_mut(), planning);
    run.timing.offline_s = offline_start.elapsed().as_secs_f64();
    match prepared {
        Ok(p) => run.servo(front, p, observer, wall),
        Err(ending) => run.stop_before_the_loop(front.as_ref(), ending, observer, wall),
    }
}

/// The front-end of the scenario's target kind.
pub fn front_end<'a>(
    scenario: &'a Scenario,
    options: &RunOptions,
) -> Box<dyn FeatureFrontEnd + 'a> {
    match scenario.coaxial {
        Some(_) => Box::new(CoaxialFrontEnd::new(scenario, options.backend)),
        None => Box::new(PointsFrontEnd::new(scenario, options.backend)),
    }
}

/// The off-line stage: the front-end's views, each from the scenario's pose or, on the
/// robot, from the pose the arm reached at the view's joint configuration (thesis
/// §4.1.1: the goal view first, the loop starts at the initial one); then the
/// reconstruction and the plan.
fn offline_stage(
    scenario: &Scenario,
    run: &mut Runner<'_>,
    front: &mut dyn FeatureFrontEnd,
    planning: bool,
) -> Result<Prepared, Ending> {
    match &scenario.robot {
        None => {
            for &view in front.views() {
                let pose = match view {
                    View::Goal => scenario.target_from_goal,
                    View::Initial => scenario.target_from_initial,
                    View::Auxiliary => scenario
                        .target_from_auxiliary
                        .expect("validated: a front-end asks for the views the scenario has"),
                };
                front.acquire(view, &pose)?;
            }
        }
        Some(r) => {
            let mut robot = RobotPlatform::new(r.config.clone(), &r.q_goal).map_err(|e| {
                Ending::new(crate::outcome::Status::RobotSetupFailed, e.to_string())
            })?;
            let mut views = front.views().to_vec();
            // The loop starts where the last view was taken.
            views.sort_by_key(|v| *v == View::Initial);
            let acquire = || -> Result<(), Ending> {
                for view in views {
                    let q = match view {
                        View::Goal => &r.q_goal,
                        View::Initial => &r.q_initial,
                        View::Auxiliary => r
                            .q_auxiliary
                            .as_ref()
                            .expect("validated: a front-end asks for the views the scenario has"),
                    };
                    robot.move_to(q).map_err(|f| {
                        Ending::new(
                            crate::outcome::Status::from(&f),
                            format!("moving the robot to the {} view: {f}", view.name()),
                        )
                    })?;
                    front.acquire(view, &robot.target_from_camera())?;
                }
                Ok(())
            };
            let acquired = acquire();
            // The summary of a run that ends here is the arm's, where it stopped.
            run.platform = Box::new(robot);
            acquired?;
        }
    }
    let prepared = front.prepare(planning)?;
    run.timing.reconstruction_s = prepared.timing.reconstruction_s;
    run.timing.planning_s = prepared.timing.planning_s;
    Ok(prepared)
}

/// The free-flying camera at the scenario's initial pose (the platform before the
/// off-line stage says otherwise).
fn free_camera(scenario: &Scenario) -> Box<dyn Platform> {
    Box::new(FreeCamera::new(scenario.target_from_initial))
}

/// Why `servocell plan` wrote no plan.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    #[error("off-line stage failed ({}): {}", .0.status.name(), .0.detail)]
    Offline(Ending),
    #[error("planning is disabled ([planner] enabled = false)")]
    Disabled,
    #[error("{}: cannot write the plan: {source}", dir.display())]
    Write {
        dir: std::path::PathBuf,
        source: std::io::Error,
    },
}

/// `servocell plan`: the off-line stage alone, with the views `run` takes (on the robot,
/// from the poses the arm reaches), and the plan files of the scenario's target kind
/// written into `dir`. Returns the line that says which plan was chosen and why.
pub fn plan(
    scenario: &Scenario,
    options: &RunOptions,
    dir: &std::path::Path,
) -> Result<String, PlanError> {
    if !scenario.planner().enabled {
        return Err(PlanError::Disabled);
    }
    let mut run = Runner::new(scenario, true, false, None);
    let mut front = front_end(scenario, options);
    front.set_up().map_err(PlanError::Offline)?;
    let prepared =
        offline_stage(scenario, &mut run, front.as_mut(), true).map_err(PlanError::Offline)?;
    front
        .write_plan(&prepared.reference, dir)
        .map_err(|source| PlanError::Write {
            dir: dir.to_owned(),
            source,
        })
}
