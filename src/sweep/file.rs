//! The sweep file as written (TOML, `docs/sweeps.md`); [`super::Sweep::load`] checks it
//! by field.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// A whole sweep file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base scenario, relative to the sweep file.
    pub scenario: PathBuf,
    /// Trials per cell (one combination of the parameters' values and the task's bins).
    pub trials: usize,
    /// Master seed: trial task `t` runs with `stream_seed(seed, t)`.
    #[serde(default)]
    pub seed: u64,
    /// Fields of the base scenario set for every trial, by dotted path.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// The swept parameters (the cells are their Cartesian product, the first
    /// parameter varying slowest).
    #[serde(default)]
    pub parameter: Vec<ParameterSpec>,
    /// The seeded random task generator: initial poses drawn about the goal.
    pub task: Option<TaskSpec>,
    /// The arms compared on the same tasks (default: one arm, `base`).
    #[serde(default)]
    pub arm: Vec<ArmSpec>,
}

/// One swept parameter.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// Its column in `trials.csv` and `aggregate.csv`.
    pub name: String,
    /// The values (numbers, strings or booleans), or
    pub values: Option<Vec<toml::Value>>,
    /// an arithmetic range.
    pub range: Option<RangeSpec>,
    /// The scenario fields set to the value, by dotted path.
    #[serde(default)]
    pub paths: Vec<String>,
    /// The scenario fields set to a relative error of `value` % of another field.
    #[serde(default)]
    pub percent_of: Vec<PercentOfSpec>,
}

/// `from, from + step, …` up to `to` (included when reached up to 1e-9 of a step).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    pub from: f64,
    pub to: f64,
    pub step: f64,
}

/// `path = base(of) · (1 + sign · value / 100)`, `base(of)` the field `of` of the base
/// scenario (with the sweep's `set`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PercentOfSpec {
    pub path: String,
    pub of: String,
    #[serde(default = "one")]
    pub sign: f64,
}

fn one() -> f64 {
    1.0
}

/// Where the initial pose's rotation turns about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisKind {
    /// The goal camera's optical axis.
    Optical,
    /// A direction drawn uniformly on the sphere.
    Random,
}

impl AxisKind {
    pub fn name(self) -> &'static str {
        match self {
            AxisKind::Optical => "optical",
            AxisKind::Random => "random",
        }
    }
}

/// The task generator: each trial's initial camera pose is the goal pose turned by an
/// angle drawn in a rotation bin about an axis through the point of the goal's optical
/// axis at the target's depth, then moved by a translation drawn in a magnitude bin.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// The axis kinds, each a bin dimension.
    pub axes: Vec<AxisKind>,
    /// Edges of the rotation-angle bins (deg), increasing, in [0, 180].
    pub rotation_deg: Vec<f64>,
    /// Edges of the translation-magnitude bins (m), increasing, ≥ 0 (default: no
    /// translation).
    pub translation_m: Option<Vec<f64>>,
    /// Draws per trial before it is given up as `no_task` (a draw is refused when the
    /// scenario's validation refuses the initial view, or when the camera is not on the
    /// goal's side of a planar target).
    #[serde(default = "max_draws")]
    pub max_draws: usize,
}

fn max_draws() -> usize {
    200
}

/// One arm.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    pub name: String,
    /// Run without planning (`servocell run --no-plan`: `x_d = x_f`, `ẋ_d = 0`).
    #[serde(default)]
    pub no_plan: bool,
    /// Scenario fields this arm sets, by dotted path (after the parameters).
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}
