//! One trial: its scenario (the cell's parameters, the arm's fields, the drawn task),
//! its run through the library's [`crate::servo::run`], and its row.

use std::sync::Arc;

use nalgebra::Point3;

use super::{task, Sweep};
use crate::servo::{run, RunOptions};

/// Measures of every run: the final pose error (6.6)–(6.7), the final image error, the
/// simulated time, and `retreat_m`: how much farther from the target's origin the
/// camera went than the farther of its initial and goal poses (plain IBVS's retreat
/// along the optical axis under large rotations about it).
pub const RUN_MEASURES: [&str; 5] = [
    "translation_error_mm",
    "rotation_error_deg",
    "final_image_rms_px",
    "sim_time_s",
    "retreat_m",
];
/// Bin columns of a sweep with a task generator.
pub const TASK_BINS: [&str; 3] = ["rotation_axis", "rotation_bin_deg", "translation_bin_m"];
/// Measures of a drawn task: its rotation angle and translation magnitude, and the
/// draws it took.
pub const TASK_MEASURES: [&str; 3] = ["rotation_deg", "translation_m", "draws"];
/// Measures of a coaxial target's run: the errors in % of the camera displacement
/// (§6.1.2.2) and the self-calibrated `K̂`'s relative errors.
pub const COAXIAL_MEASURES: [&str; 7] = [
    "translation_error_percent",
    "rotation_error_percent",
    "fx_rel_error",
    "fy_rel_error",
    "skew_rel_error",
    "cx_rel_error",
    "cy_rel_error",
];

/// The status of a trial whose task generator found no valid initial pose.
pub const NO_TASK: &str = "no_task";

/// The columns of a trials file between `seed` and `status` (`bins`: the parameters
/// and the task's bins) and between `status` and `detail` (`measures`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Columns {
    pub bins: Vec<String>,
    pub measures: Vec<String>,
}

/// One trial's result (a row of `trials.csv`).
#[derive(Debug, Clone)]
pub struct TrialResult {
    pub index: usize,
    pub task: usize,
    pub arm: String,
    pub seed: u64,
    pub columns: Arc<Columns>,
    /// One per `columns.bins`.
    pub bins: Vec<String>,
    pub status: String,
    /// One per `columns.measures` (NaN when the run has none).
    pub measures: Vec<f64>,
    /// How the run ended, in words (the run's `detail`).
    pub detail: String,
}

impl PartialEq for TrialResult {
    /// Equal rows: equal fields, the measures bit for bit (NaN equals NaN).
    fn eq(&self, o: &Self) -> bool {
        self.index == o.index
            && self.task == o.task
            && self.arm == o.arm
            && self.seed == o.seed
            && *self.columns == *o.columns
            && self.bins == o.bins
            && self.status == o.status
            && self.detail == o.detail
            && self.measures.len() == o.measures.len()
            && self
                .measures
                .iter()
                .zip(&o.measures)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

impl TrialResult {
    /// The measure `name` (NaN when the sweep has no such column).
    pub fn measure(&self, name: &str) -> f64 {
        self.columns
            .measures
            .iter()
            .position(|m| m == name)
            .map_or(f64::NAN, |i| self.measures[i])
    }

    /// The bin column `name`'s value.
    pub fn bin(&self, name: &str) -> Option<&str> {
        self.columns
            .bins
            .iter()
            .position(|m| m == name)
            .map(|i| self.bins[i].as_str())
    }

    /// The bin column `name` as a number.
    pub fn bin_number(&self, name: &str) -> Option<f64> {
        self.bin(name).and_then(task::column_number)
    }

    /// A run that ended with a final pose to measure (`converged` or `timeout`).
    pub fn has_final_pose(&self) -> bool {
        self.status == "converged" || self.status == "timeout"
    }
}

/// What a trial runs: the scenario, or why its task has none.
pub struct TrialSetup {
    pub index: usize,
    pub task: usize,
    pub arm: usize,
    pub seed: u64,
    pub bins: Vec<String>,
    pub draw: Option<(task::TaskDraw, usize)>,
    pub scenario: Result<crate::scenario::Scenario, String>,
}

impl Sweep {
    /// The scenario of row `index`: its cell's parameter values, its arm's fields, its
    /// seed, and its drawn initial pose (the first of up to `max_draws` draws that the
    /// scenario's validation accepts and that sees a planar target from the goal's
    /// side).
    pub fn trial_setup(&self, index: usize) -> TrialSetup {
        let arms = self.arms.len();
        let (task_index, arm) = (index / arms, index % arms);
        let cell = self.cell(task_index / self.trials);
        let seed = self.seed_of(index);
        let bins = self.bin_values(&cell);
        let mut setup = TrialSetup {
            index,
            task: task_index,
            arm,
            seed,
            bins,
            draw: None,
            scenario: Err(String::new()),
        };
        let plain = self.scenario_of(&cell, arm, seed);
        let (Some(generator), Ok(plain)) = (&self.task, &plain) else {
            setup.scenario = plain;
            return setup;
        };
        let goal = plain.target_from_goal;
        let target_in_goal = goal.inverse() * Point3::origin();
        let planar = plain.points.iter().all(|p| p.z.abs() < 1e-9);
        let goal_side = goal.translation.vector.z.signum();
        let mut why = String::new();
        for attempt in 0..generator.max_draws {
            let d = task::draw(
                seed,
                attempt,
                cell.axis.expect("a task cell"),
                cell.rotation.expect("a task cell"),
                cell.translation.expect("a task cell"),
                &target_in_goal,
            );
            setup.draw = Some((d, attempt + 1));
            let initial = goal * d.goal_from_initial;
            if planar && initial.translation.vector.z.signum() != goal_side {
                why = "the camera is behind the target's plane".into();
                continue;
            }
            let mut file = plain.file.clone();
            file.poses.initial = task::pose_table(&initial)
                .try_into()
                .expect("a pose table is a pose");
            match crate::scenario::Scenario::from_file(file, &self.base_path) {
                Ok(s) => {
                    setup.scenario = Ok(s);
                    return setup;
                }
                Err(e) => why = e.to_string(),
            }
        }
        setup.scenario = Err(format!(
            "no valid initial pose in {} draws; the last: {why}",
            generator.max_draws
        ));
        setup
    }

    /// Run row `index` with `options` (an interrupt ends it as `interrupted`).
    pub fn run_trial_with(&self, index: usize, options: &RunOptions) -> TrialResult {
        let setup = self.trial_setup(index);
        let columns = Arc::new(self.columns());
        let arm = &self.arms[setup.arm];
        let mut row = TrialResult {
            index,
            task: setup.task,
            arm: arm.name.clone(),
            seed: setup.seed,
            measures: vec![f64::NAN; columns.measures.len()],
            columns,
            bins: setup.bins,
            status: String::new(),
            detail: String::new(),
        };
        let put = |row: &mut TrialResult, name: &str, x: f64| {
            if let Some(i) = row.columns.measures.iter().position(|m| m == name) {
                row.measures[i] = x;
            }
        };
        if let Some((d, draws)) = setup.draw {
            put(&mut row, "rotation_deg", d.rotation_deg);
            put(&mut row, "translation_m", d.translation_m);
            put(&mut row, "draws", draws as f64);
        }
        let sc = match setup.scenario {
            Ok(sc) => sc,
            Err(why) => {
                row.status = NO_TASK.into();
                row.detail = why;
                return row;
            }
        };
        let options = RunOptions {
            no_plan: options.no_plan || arm.no_plan,
            keep_trace: true,
            ..*options
        };
        let out = run(&sc, &options);
        let farthest = out
            .trace
            .iter()
            .map(|s| s.target_from_camera.translation.vector.norm())
            .fold(f64::NAN, f64::max);
        let ends = sc
            .target_from_initial
            .translation
            .vector
            .norm()
            .max(sc.target_from_goal.translation.vector.norm());
        put(&mut row, "retreat_m", (farthest - ends).max(0.0));
        let r = out.summary;
        put(
            &mut row,
            "translation_error_mm",
            r.final_error.translation_norm_mm,
        );
        put(
            &mut row,
            "rotation_error_deg",
            r.final_error.rotation_angle_deg,
        );
        put(&mut row, "final_image_rms_px", r.image_error_px.final_rms);
        put(&mut row, "sim_time_s", r.sim_time_s);
        if let Some(c) = &r.coaxial {
            put(
                &mut row,
                "translation_error_percent",
                c.translation_error_percent,
            );
            put(&mut row, "rotation_error_percent", c.rotation_error_percent);
            for (name, x) in COAXIAL_MEASURES[2..].iter().zip(c.k_relative_error) {
                put(&mut row, name, x);
            }
        }
        row.status = r.status.name().to_owned();
        row.detail = r.status_detail;
        row
    }

    /// Run row `index`.
    pub fn run_trial(&self, index: usize) -> TrialResult {
        self.run_trial_with(index, &RunOptions::default())
    }
}
