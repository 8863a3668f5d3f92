//! Sweeps of any scenario (`servocell sweep`, `docs/sweeps.md`): a sweep file names a
//! base scenario and what varies — parameters by dotted path (lists or ranges), a
//! seeded random task generator (initial poses drawn about the goal in rotation and
//! translation bins, [`task`]) and the arms compared on the same tasks (`planned`,
//! `no_plan`, another gain…). The cells are the Cartesian product of the parameters'
//! values and the task's bins, each run `trials` times per arm.
//!
//! Trial task `t = cell · trials + trial` runs with the seed `stream_seed(seed, t)` in
//! every arm (the same task and the same noise draws), and is row
//! `index = t · arms + arm` of `trials.csv`, so the results do not depend on the number
//! of threads nor on how the rows are split into shards ([`Shard`]). The Monte Carlo
//! of thesis Fig. 6.18 (§6.1.2.2) is one such sweep: one parameter, the pixel noise σ
//! on the off-line and on-line views, one arm (`scenarios/sweeps/coaxial_noise.toml`).
//!
//! Outputs: [`trials_file`] (one row per trial, appended as each ends, resumed from
//! after an interruption: [`runner`]), [`aggregate`] per (cell, arm), [`plots`];
//! [`merge`] combines the shards.

pub mod aggregate;
pub mod dotted_path;
pub mod file;
pub mod merge;
pub mod plots;
pub mod runner;
pub mod shard;
pub mod task;
pub mod trial;
pub mod trials_file;

use std::path::{Path, PathBuf};

pub use aggregate::{aggregate, GroupAggregate};
pub use file::{AxisKind, SweepFile};
pub use merge::merge;
pub use runner::{SweepOptions, SweepWritten};
pub use shard::Shard;
pub use trial::{Columns, TrialResult};

use crate::scenario::Scenario;
use task::Bin;

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("{file}: {message}")]
    File { file: PathBuf, message: String },
    #[error(transparent)]
    Scenario(#[from] crate::scenario::ScenarioError),
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// An output could not be written; `written` says what was written completely.
    #[error("{}: {reason} ({written})", file.display())]
    Output {
        file: PathBuf,
        reason: String,
        written: String,
    },
}

/// A swept parameter, its values resolved.
#[derive(Debug, Clone)]
pub struct Parameter {
    pub name: String,
    pub values: Vec<toml::Value>,
    /// Fields set to the value.
    pub paths: Vec<String>,
    /// Fields set to `base · (1 + sign · value / 100)`: (path, base, sign).
    pub percent_of: Vec<(String, f64, f64)>,
}

/// The task generator, checked.
#[derive(Debug, Clone)]
pub struct TaskGenerator {
    pub axes: Vec<AxisKind>,
    pub rotation: Vec<Bin>,
    pub translation: Vec<Bin>,
    pub max_draws: usize,
}

/// One arm.
#[derive(Debug, Clone)]
pub struct Arm {
    pub name: String,
    pub no_plan: bool,
    pub set: Vec<(String, toml::Value)>,
}

/// One cell: a value of every parameter and a bin of every task dimension.
#[derive(Debug, Clone)]
pub struct Cell {
    pub values: Vec<toml::Value>,
    pub axis: Option<AxisKind>,
    pub rotation: Option<Bin>,
    pub translation: Option<Bin>,
}

/// A loaded, checked sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub source: PathBuf,
    /// The base scenario's path (relative paths in it are its own).
    pub base_path: PathBuf,
    /// The base scenario's table with the sweep's `set`.
    pub base: toml::Table,
    /// Trials per cell and arm.
    pub trials: usize,
    pub seed: u64,
    pub parameters: Vec<Parameter>,
    pub task: Option<TaskGenerator>,
    pub arms: Vec<Arm>,
    /// The base scenario's target is coaxial (its rows carry the self-calibration's
    /// errors and the errors in % of the displacement).
    pub coaxial: bool,
}

/// Column names that parameters and arms cannot take.
const RESERVED: [&str; 8] = [
    "index",
    "task",
    "arm",
    "seed",
    "status",
    "detail",
    "rotation_axis",
    "rotation_bin_deg",
];

impl Sweep {
    /// Read and check a sweep file and its base scenario.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::File {
            file: path.to_owned(),
            message: format!("cannot read: {e}"),
        })?;
        Self::from_toml(&text, path)
    }

    /// Parse and check sweep text; `path` names it in errors and anchors the base
    /// scenario's path. Every cell of every arm (with the base's initial pose) is
    /// validated as a scenario.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, SweepError> {
        let bad = |message: String| SweepError::File {
            file: path.to_owned(),
            message,
        };
        let file: SweepFile = toml::from_str(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| format!(" (line {})", text[..s.start].lines().count().max(1)))
                .unwrap_or_default();
            bad(format!("parse error{at}: {}", e.message().trim()))
        })?;
        if file.trials == 0 {
            return Err(bad("field `trials`: must be at least 1".into()));
        }
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&file.scenario);
        let base_text = std::fs::read_to_string(&base_path).map_err(|e| {
            bad(format!(
                "field `scenario`: cannot read {}: {e}",
                base_path.display()
            ))
        })?;
        // The base as a scenario first: its own errors by its own fields.
        let plain = Scenario::from_toml(&base_text, &base_path)?;
        let mut base: toml::Table = toml::from_str(&base_text)
            .map_err(|e| bad(format!("field `scenario`: {}", e.message())))?;
        for (p, v) in &file.set {
            dotted_path::set(&mut base, p, v.clone())
                .map_err(|e| bad(format!("field `set`: {e}")))?;
        }
        let parameters = file
            .parameter
            .iter()
            .enumerate()
            .map(|(i, p)| check_parameter(p, i, &base))
            .collect::<Result<Vec<_>, String>>()
            .map_err(bad)?;
        let mut names: Vec<&str> = parameters.iter().map(|p| p.name.as_str()).collect();
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(bad(format!(
                "field `parameter`: two parameters are named `{}`",
                w[0]
            )));
        }
        let task = file
            .task
            .as_ref()
            .map(check_task)
            .transpose()
            .map_err(bad)?;
        if task.is_some() && plain.robot.is_some() {
            return Err(bad(
                "field `task`: drawn initial poses are camera poses w.r.t. the target; this build draws them for `platform = \"free_camera\"` scenarios only".into(),
            ));
        }
        let mut arms = Vec::new();
        for (i, a) in file.arm.iter().enumerate() {
            let field = format!("arm[{i}]");
            if dotted_path::column_text(&toml::Value::String(a.name.clone())).as_deref()
                != Some(a.name.as_str())
                || a.name.contains(char::is_whitespace)
            {
                return Err(bad(format!(
                    "field `{field}.name`: `{}` cannot name a column value (give a word without spaces, commas or quotes)",
                    a.name
                )));
            }
            if arms.iter().any(|b: &Arm| b.name == a.name) {
                return Err(bad(format!(
                    "field `{field}.name`: two arms are named `{}`",
                    a.name
                )));
            }
            arms.push(Arm {
                name: a.name.clone(),
                no_plan: a.no_plan,
                set: a.set.iter().map(|(k, v)| (k.clone(), v.clone())).collect(),
            });
        }
        if arms.is_empty() {
            arms.push(Arm {
                name: "base".into(),
                no_plan: false,
                set: Vec::new(),
            });
        }
        let sweep = Self {
            source: path.to_owned(),
            base_path,
            base,
            trials: file.trials,
            seed: file.seed,
            parameters,
            task,
            arms,
            coaxial: plain.coaxial.is_some(),
        };
        // Every cell's parameter values and every arm make a valid scenario.
        let mut seen = std::collections::BTreeSet::new();
        for c in 0..sweep.cells() {
            let cell = sweep.cell(c);
            let key = format!("{:?}", cell.values);
            if !seen.insert(key) {
                continue;
            }
            for (a, arm) in sweep.arms.iter().enumerate() {
                sweep.scenario_of(&cell, a, 0).map_err(|e| {
                    bad(format!(
                        "{}arm `{}`: {e}",
                        sweep
                            .parameters
                            .iter()
                            .zip(&cell.values)
                            .map(|(p, v)| format!("{} = {v}, ", p.name))
                            .collect::<String>(),
                        arm.name
                    ))
                })?;
            }
        }
        Ok(sweep)
    }

    /// The number of cells.
    pub fn cells(&self) -> usize {
        self.dimensions().iter().product()
    }

    /// The sizes of the cell dimensions: the parameters, then the task's axes, rotation
    /// bins and translation bins (the last varying fastest).
    fn dimensions(&self) -> Vec<usize> {
        let mut d: Vec<usize> = self.parameters.iter().map(|p| p.values.len()).collect();
        if let Some(t) = &self.task {
            d.extend([t.axes.len(), t.rotation.len(), t.translation.len()]);
        }
        d
    }

    /// Cell `c`.
    pub fn cell(&self, c: usize) -> Cell {
        let dims = self.dimensions();
        let mut at = vec![0; dims.len()];
        let mut rest = c;
        for (k, n) in dims.iter().enumerate().rev() {
            at[k] = rest % n;
            rest /= n;
        }
        let np = self.parameters.len();
        let values = self
            .parameters
            .iter()
            .zip(&at)
            .map(|(p, &i)| p.values[i].clone())
            .collect();
        let (axis, rotation, translation) = match &self.task {
            Some(t) => (
                Some(t.axes[at[np]]),
                Some(t.rotation[at[np + 1]]),
                Some(t.translation[at[np + 2]]),
            ),
            None => (None, None, None),
        };
        Cell {
            values,
            axis,
            rotation,
            translation,
        }
    }

    /// Total number of trials (rows).
    pub fn len(&self) -> usize {
        self.cells() * self.trials * self.arms.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The seed of row `index` (its task's: the same in every arm).
    pub fn seed_of(&self, index: usize) -> u64 {
        crate::outcome::stream_seed(self.seed, (index / self.arms.len()) as u64)
    }

    /// The columns of this sweep's trials file.
    pub fn columns(&self) -> Columns {
        let mut bins: Vec<String> = self.parameters.iter().map(|p| p.name.clone()).collect();
        let mut measures: Vec<String> = trial::RUN_MEASURES.iter().map(|s| s.to_string()).collect();
        if self.task.is_some() {
            bins.extend(trial::TASK_BINS.iter().map(|s| s.to_string()));
            measures.extend(trial::TASK_MEASURES.iter().map(|s| s.to_string()));
        }
        if self.coaxial {
            measures.extend(trial::COAXIAL_MEASURES.iter().map(|s| s.to_string()));
        }
        Columns { bins, measures }
    }

    /// The bin columns' values of cell `cell`.
    pub fn bin_values(&self, cell: &Cell) -> Vec<String> {
        let mut v: Vec<String> = cell
            .values
            .iter()
            .map(|x| dotted_path::column_text(x).expect("values checked at load"))
            .collect();
        if let (Some(a), Some(r), Some(t)) = (cell.axis, cell.rotation, cell.translation) {
            v.extend([a.name().to_owned(), r.text(), t.text()]);
        }
        v
    }

    /// The scenario table of `cell` in arm `arm`, before the task.
    fn table_of(&self, cell: &Cell, arm: usize) -> Result<toml::Table, String> {
        let mut t = self.base.clone();
        for (p, v) in self.parameters.iter().zip(&cell.values) {
            for path in &p.paths {
                dotted_path::set(&mut t, path, v.clone())
                    .map_err(|e| format!("parameter `{}`: {e}", p.name))?;
            }
            for (path, base, sign) in &p.percent_of {
                let x = number_of(v).expect("checked at load");
                let value = base * (1.0 + sign * x / 100.0);
                dotted_path::set(&mut t, path, toml::Value::Float(value))
                    .map_err(|e| format!("parameter `{}`: {e}", p.name))?;
            }
        }
        for (path, v) in &self.arms[arm].set {
            dotted_path::set(&mut t, path, v.clone()).map_err(|e| format!("set: {e}"))?;
        }
        Ok(t)
    }

    /// The validated scenario of `cell` in arm `arm` with seed `seed` (the base's
    /// initial pose).
    fn scenario_of(&self, cell: &Cell, arm: usize, seed: u64) -> Result<Scenario, String> {
        let t = self.table_of(cell, arm)?;
        let mut file: crate::scenario::ScenarioFile = toml::Value::Table(t)
            .try_into()
            .map_err(|e: toml::de::Error| e.message().trim().to_owned())?;
        file.seed = seed;
        Scenario::from_file(file, &self.base_path).map_err(|e| e.to_string())
    }
}

/// A TOML number as f64.
fn number_of(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn check_parameter(
    p: &file::ParameterSpec,
    i: usize,
    base: &toml::Table,
) -> Result<Parameter, String> {
    let field = format!("parameter[{i}]");
    if dotted_path::column_text(&toml::Value::String(p.name.clone())).as_deref()
        != Some(p.name.as_str())
        || p.name.contains(char::is_whitespace)
        || RESERVED.contains(&p.name.as_str())
        || trial::RUN_MEASURES.contains(&p.name.as_str())
    {
        return Err(format!(
            "field `{field}.name`: `{}` cannot name a column (a word without spaces, commas or quotes, not one of the trials file's own columns)",
            p.name
        ));
    }
    let values = match (&p.values, &p.range) {
        (Some(v), None) => {
            if v.is_empty() {
                return Err(format!("field `{field}.values`: give at least one value"));
            }
            for x in v {
                if dotted_path::column_text(x).is_none() {
                    return Err(format!(
                        "field `{field}.values`: `{x}` is not a number, a word or a boolean"
                    ));
                }
                if number_of(x).is_some_and(|x| !x.is_finite()) {
                    return Err(format!("field `{field}.values`: `{x}` is not finite"));
                }
            }
            v.clone()
        }
        (None, Some(r)) => {
            if !(r.from.is_finite() && r.to.is_finite() && r.step.is_finite()) || r.step <= 0.0 {
                return Err(format!(
                    "field `{field}.range`: from, to and step must be finite, step > 0"
                ));
            }
            if r.to < r.from {
                return Err(format!("field `{field}.range`: `to` is below `from`"));
            }
            let n = ((r.to - r.from) / r.step + 1e-9).floor() as usize + 1;
            if n > 100_000 {
                return Err(format!(
                    "field `{field}.range`: {n} values (at most 100000)"
                ));
            }
            (0..n)
                .map(|k| {
                    let x = r.from + k as f64 * r.step;
                    toml::Value::Float((x * 1e9).round() / 1e9)
                })
                .collect()
        }
        _ => return Err(format!("field `{field}`: give either `values` or `range`")),
    };
    if p.paths.is_empty() && p.percent_of.is_empty() {
        return Err(format!(
            "field `{field}`: give the scenario fields it sets (`paths` or `percent_of`)"
        ));
    }
    let mut percent_of = Vec::new();
    for (k, q) in p.percent_of.iter().enumerate() {
        if values.iter().any(|v| number_of(v).is_none()) {
            return Err(format!(
                "field `{field}.percent_of`: a relative error needs numeric values"
            ));
        }
        let b = dotted_path::number(base, &q.of)
            .map_err(|e| format!("field `{field}.percent_of[{k}].of`: {e}"))?;
        if !q.sign.is_finite() {
            return Err(format!("field `{field}.percent_of[{k}].sign`: not finite"));
        }
        percent_of.push((q.path.clone(), b, q.sign));
    }
    Ok(Parameter {
        name: p.name.clone(),
        values,
        paths: p.paths.clone(),
        percent_of,
    })
}

fn check_task(t: &file::TaskSpec) -> Result<TaskGenerator, String> {
    if t.axes.is_empty() {
        return Err("field `task.axes`: give at least one of \"optical\", \"random\"".into());
    }
    if t.axes
        .iter()
        .enumerate()
        .any(|(i, a)| t.axes[..i].contains(a))
    {
        return Err("field `task.axes`: an axis kind is given twice".into());
    }
    let edges = |field: &str, e: &[f64], max: f64| -> Result<Vec<Bin>, String> {
        if e.len() < 2 {
            return Err(format!(
                "field `task.{field}`: give the bin edges, at least two"
            ));
        }
        if e.iter().any(|x| !(x.is_finite() && *x >= 0.0 && *x <= max)) {
            return Err(format!(
                "field `task.{field}`: every edge must be in [0, {max}]"
            ));
        }
        if e.windows(2).any(|w| w[1] <= w[0]) {
            return Err(format!("field `task.{field}`: the edges must increase"));
        }
        Ok(Bin::from_edges(e))
    };
    let rotation = edges("rotation_deg", &t.rotation_deg, 180.0)?;
    let translation = match &t.translation_m {
        Some(e) => edges("translation_m", e, f64::MAX)?,
        None => vec![Bin { lo: 0.0, hi: 0.0 }],
    };
    if t.max_draws == 0 {
        return Err("field `task.max_draws`: must be at least 1".into());
    }
    Ok(TaskGenerator {
        axes: t.axes.clone(),
        rotation,
        translation,
        max_draws: t.max_draws,
    })
}
