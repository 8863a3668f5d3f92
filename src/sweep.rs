//! Monte Carlo sweeps over pixel noise (thesis §6.1.2.2, Fig. 6.18): a base coaxial
//! scenario is run `trials` times at each noise level σ, every trial with its own seed
//! `stream_seed(seed, index)` where `index = level · trials + trial`, so the results do
//! not depend on the number of threads nor on how the trials are split into shards.
//!
//! A sweep file (TOML, paths relative to it):
//!
//! ```toml
//! scenario = "../coaxial_online_noise.toml"
//! sigmas_px = [0.0, 0.1, 0.2]
//! trials = 1000
//! seed = 2026
//! noise = "both"        # "both" (off-line and on-line), "offline" or "online"
//! ```
//!
//! Outputs (in the output folder): `trials.csv` (or `trials-K-of-N.csv` for a shard),
//! one row per trial; `aggregate.csv` and `aggregate.json`, the mean and standard
//! deviation of the translational and rotational positioning errors in % of the camera
//! displacement per σ; `monte_carlo.svg` and `monte_carlo.png`, the plot of Fig. 6.18.
//! Every trial's row is appended to the trials file the moment the trial ends; an
//! interrupted sweep run again resumes from the rows there ([`Sweep::run_into`]).
//! `docs/sweeps.md` explains sharding on a cluster and resuming.

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::outcome::stream_seed;
use crate::scenario::{Scenario, SelfCalibrationSpec};
use crate::sensing::SensingKind;
use crate::servo::{run, RunOptions};

/// Which measurements the swept σ applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseTarget {
    #[default]
    Both,
    Offline,
    Online,
}

/// The sweep file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base scenario (a coaxial target), relative to the sweep file.
    pub scenario: PathBuf,
    /// The noise levels σ (px).
    pub sigmas_px: Vec<f64>,
    /// Trials per level.
    pub trials: usize,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub noise: NoiseTarget,
    /// Overrides the base scenario's `self_calibration.principal_point_prior_px`: the
    /// standard deviation (px) of the refinement's prior on the principal point about
    /// the image centre (`coaxial::refine::PrincipalPointPrior`).
    pub principal_point_prior_px: Option<f64>,
}

/// A loaded, checked sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub source: PathBuf,
    pub file: SweepFile,
    /// The base scenario, with the sweep file's overrides.
    pub base: Scenario,
}

/// What [`Sweep::run_into`] wrote.
#[derive(Debug, Clone)]
pub enum SweepWritten {
    /// One shard's trials file and its trial count; `kept`: trials already in the file
    /// (of an interrupted run), not run again.
    Shard {
        path: PathBuf,
        trials: usize,
        kept: usize,
    },
    /// The whole sweep: `trials.csv`, `aggregate.csv`/`.json`, the figure; its levels.
    Whole {
        levels: Vec<LevelAggregate>,
        kept: usize,
    },
    /// An interrupt stopped the sweep: `written` of `total` trials are in `path` (in
    /// the order they ended); running the same command again resumes it.
    Interrupted {
        path: PathBuf,
        written: usize,
        total: usize,
        signal: crate::interrupt::Signal,
    },
}

/// How [`Sweep::run_into`] runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct SweepOptions {
    /// When it asks to stop, trials in flight end at their next step and are
    /// abandoned, no trial starts, and the trials done stay in the trials file.
    pub interrupt: Option<&'static crate::interrupt::Interrupt>,
    /// Run every trial again, ignoring the rows already in the trials file.
    pub restart: bool,
}

/// A `K/N` shard: this process runs the trials whose index `i` has `i mod N = K`
/// (`0 ≤ K < N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("`{s}`: a shard is written K/N, e.g. 0/8"))?;
        let index: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("`{k}` is not a shard index"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("`{n}` is not a shard count"))?;
        if count == 0 || index >= count {
            return Err(format!("shard {index}/{count}: need 0 ≤ K < N"));
        }
        Ok(Shard { index, count })
    }
}

/// One trial's result (a row of `trials.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    pub index: usize,
    pub sigma_px: f64,
    pub trial: usize,
    pub seed: u64,
    pub status: String,
    pub translation_error_mm: f64,
    pub rotation_error_deg: f64,
    pub translation_error_percent: f64,
    pub rotation_error_percent: f64,
    pub fx_rel_error: f64,
    pub fy_rel_error: f64,
    pub skew_rel_error: f64,
    pub cx_rel_error: f64,
    pub cy_rel_error: f64,
    /// How the run ended, in words (the run's `detail`).
    pub detail: String,
}

/// Statistics of one noise level.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LevelAggregate {
    pub sigma_px: f64,
    pub trials: usize,
    pub converged: usize,
    /// Trials that ended without a final pose to measure (off-line failure, lost
    /// features, divergence): excluded from the statistics.
    pub failed: usize,
    pub translation_percent_mean: f64,
    pub translation_percent_std: f64,
    pub rotation_percent_mean: f64,
    pub rotation_percent_std: f64,
    pub translation_mm_mean: f64,
    pub rotation_deg_mean: f64,
    pub fx_rel_error_std: f64,
    pub fy_rel_error_std: f64,
}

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

impl Sweep {
    /// Read and check a sweep file and its base scenario.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let bad = |message: String| SweepError::File {
            file: path.to_owned(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
        let file: SweepFile =
            toml::from_str(&text).map_err(|e| bad(format!("parse error: {}", e.message())))?;
        if file.trials == 0 {
            return Err(bad("field `trials`: must be at least 1".into()));
        }
        if file.sigmas_px.is_empty() {
            return Err(bad(
                "field `sigmas_px`: give at least one noise level".into()
            ));
        }
        if let Some(s) = file
            .sigmas_px
            .iter()
            .find(|s| !(s.is_finite() && **s >= 0.0))
        {
            return Err(bad(format!(
                "field `sigmas_px`: {s} is not a noise level (finite, ≥ 0)"
            )));
        }
        if let Some(s) = file
            .principal_point_prior_px
            .filter(|s| !(s.is_finite() && *s > 0.0))
        {
            return Err(bad(format!(
                "field `principal_point_prior_px`: {s} is not a standard deviation in pixels (finite, > 0)"
            )));
        }
        let scenario_path = path.parent().unwrap_or(Path::new(".")).join(&file.scenario);
        let sc = Scenario::load(&scenario_path)?;
        let mut base = sc;
        if base.coaxial.is_none() {
            return Err(bad(format!(
                "field `scenario`: {} is not a coaxial-target scenario (this build sweeps coaxial targets only)",
                scenario_path.display()
            )));
        }
        if base.sensing().kind == SensingKind::Rendered {
            return Err(bad(format!(
                "field `scenario`: {} has `sensing.kind = \"rendered\"`; the sweep draws the pixel noise of projected views (σ is its variable): use a projected scenario",
                scenario_path.display()
            )));
        }
        if let Some(sigma) = file.principal_point_prior_px {
            base.file.self_calibration = Some(SelfCalibrationSpec {
                principal_point_prior_px: Some(sigma),
            });
        }
        Ok(Self {
            source: path.to_owned(),
            file,
            base,
        })
    }

    /// Total number of trials.
    pub fn len(&self) -> usize {
        self.file.sigmas_px.len() * self.file.trials
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The scenario of trial `index`: the base with the trial's seed and the level's
    /// noise; with the level σ and the trial's number within its level.
    pub fn trial_scenario(&self, index: usize) -> (f64, usize, Scenario) {
        let level = index / self.file.trials;
        let trial = index % self.file.trials;
        let sigma = self.file.sigmas_px[level];
        let mut sc = self.base.clone();
        sc.file.seed = stream_seed(self.file.seed, index as u64);
        let (off, on) = match self.file.noise {
            NoiseTarget::Both => (sigma, sigma),
            NoiseTarget::Offline => (sigma, 0.0),
            NoiseTarget::Online => (0.0, sigma),
        };
        sc.file.sensing.offline_pixel_noise_px = Some(off);
        sc.file.sensing.pixel_noise_px = on;
        (sigma, trial, sc)
    }

    /// Run trial `index`.
    pub fn run_trial(&self, index: usize) -> TrialResult {
        let options = RunOptions {
            keep_trace: false,
            ..RunOptions::default()
        };
        self.run_trial_with(index, &options)
    }

    /// Run trial `index` with `options` (an interrupt ends it as `interrupted`).
    pub fn run_trial_with(&self, index: usize, options: &RunOptions) -> TrialResult {
        let (sigma, trial, sc) = self.trial_scenario(index);
        let r = run(&sc, options).summary;
        let (tp, rp, ke) = match &r.coaxial {
            Some(c) => (
                c.translation_error_percent,
                c.rotation_error_percent,
                c.k_relative_error,
            ),
            None => (f64::NAN, f64::NAN, [f64::NAN; 5]),
        };
        TrialResult {
            index,
            sigma_px: sigma,
            trial,
            seed: sc.file.seed,
            status: r.status.name().to_owned(),
            translation_error_mm: r.final_error.translation_norm_mm,
            rotation_error_deg: r.final_error.rotation_angle_deg,
            translation_error_percent: tp,
            rotation_error_percent: rp,
            fx_rel_error: ke[0],
            fy_rel_error: ke[1],
            skew_rel_error: ke[2],
            cx_rel_error: ke[3],
            cy_rel_error: ke[4],
            detail: r.status_detail,
        }
    }

    /// How many trials `shard` (all when `None`) runs.
    pub fn trial_count(&self, shard: Option<Shard>) -> usize {
        match shard {
            Some(s) => (0..self.len()).filter(|i| i % s.count == s.index).count(),
            None => self.len(),
        }
    }

    /// `servocell sweep`: run the trials of `shard` (all when `None`) into `dir`: a
    /// shard's `trials-K-of-N.csv`, or the whole sweep's `trials.csv` and aggregate.
    ///
    /// Each trial's row is appended to the trials file and flushed the moment the trial
    /// ends, so an interrupted or killed sweep keeps every trial done. The rows already
    /// in the file (of this sweep: same indices, seeds and σ) are kept and their trials
    /// not run again (`options.restart` runs them all); the finished file is rewritten
    /// in index order, whole, so a resumed sweep's files are byte-identical to an
    /// uninterrupted one's. `progress` is called once per trial kept or finished.
    pub fn run_into(
        &self,
        shard: Option<Shard>,
        dir: &Path,
        progress: &(dyn Fn() + Sync),
        options: SweepOptions,
    ) -> Result<SweepWritten, SweepError> {
        let output = |file: &Path, e: std::io::Error, written: String| SweepError::Output {
            file: file.to_owned(),
            reason: e.to_string(),
            written,
        };
        std::fs::create_dir_all(dir).map_err(|e| output(dir, e, "nothing written".into()))?;
        let path = match shard {
            Some(s) => dir.join(format!("trials-{}-of-{}.csv", s.index, s.count)),
            None => dir.join("trials.csv"),
        };
        let mine: Vec<usize> = {
            let s = shard.unwrap_or(Shard { index: 0, count: 1 });
            (0..self.len()).filter(|i| i % s.count == s.index).collect()
        };
        let mut kept = match options.restart {
            true => Vec::new(),
            false => self.trials_done(&path, shard)?,
        };
        kept.sort_by_key(|r| r.index);
        for _ in &kept {
            progress();
        }
        // The file as the rows kept (a partial last line of a killed run dropped),
        // then each trial appended as it ends.
        write_trials(&path, &kept).map_err(|e| output(&path, e, "nothing written".into()))?;
        let file = crate::output_file::OutputFile::append(&path)
            .map_err(|e| output(&path, e, format!("{} trials written", kept.len())))?;
        let done: std::collections::BTreeSet<usize> = kept.iter().map(|r| r.index).collect();
        let todo: Vec<usize> = mine.iter().copied().filter(|i| !done.contains(i)).collect();
        let appended = Appender {
            file: std::sync::Mutex::new(file),
            written: std::sync::atomic::AtomicUsize::new(kept.len()),
            error: std::sync::Mutex::new(None),
        };
        let run_options = RunOptions {
            keep_trace: false,
            interrupt: options.interrupt,
            ..RunOptions::default()
        };
        let stop = || crate::interrupt::requested(options.interrupt).is_some() || appended.failed();
        let mut rows: Vec<TrialResult> = todo
            .par_iter()
            .filter_map(|&i| {
                if stop() {
                    return None;
                }
                let r = self.run_trial_with(i, &run_options);
                // A trial the interrupt stopped is abandoned.
                if r.status == crate::outcome::Status::Interrupted.name() {
                    return None;
                }
                appended.append(&r);
                progress();
                Some(r)
            })
            .collect();
        if let Some(e) = appended.error.lock().map(|mut e| e.take()).unwrap_or(None) {
            let written = appended.written.load(std::sync::atomic::Ordering::SeqCst);
            return Err(output(
                &path,
                e,
                format!("its first {written} rows are whole trials; running the same command again resumes"),
            ));
        }
        if let Some(signal) = crate::interrupt::requested(options.interrupt) {
            if kept.len() + rows.len() < mine.len() {
                return Ok(SweepWritten::Interrupted {
                    path,
                    written: kept.len() + rows.len(),
                    total: mine.len(),
                    signal,
                });
            }
        }
        let kept_count = kept.len();
        rows.extend(kept);
        rows.sort_by_key(|r| r.index);
        let total = rows.len();
        let all_trials =
            |reason: &str| format!("{reason}; the trials file holds all {total} trials");
        write_trials(&path, &rows).map_err(|e| {
            output(
                &path,
                e,
                format!("{total} trials appended whole, in the order they ended"),
            )
        })?;
        match shard {
            Some(_) => Ok(SweepWritten::Shard {
                path,
                trials: total,
                kept: kept_count,
            }),
            None => {
                let levels = aggregate(&rows);
                write_aggregate(dir, &levels, None).map_err(|e| {
                    output(dir, e, all_trials("the aggregate is not written whole"))
                })?;
                Ok(SweepWritten::Whole {
                    levels,
                    kept: kept_count,
                })
            }
        }
    }

    /// The rows of `path` (absent: none) that are trials of this sweep's `shard`, in
    /// the file's order; a last line without its line break (a killed run's) is
    /// dropped. A row of another sweep is refused, by line.
    pub fn trials_done(
        &self,
        path: &Path,
        shard: Option<Shard>,
    ) -> Result<Vec<TrialResult>, SweepError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => {
                return Err(SweepError::File {
                    file: path.to_owned(),
                    message: format!("cannot read: {e}"),
                })
            }
        };
        let whole = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
        if whole.is_empty() {
            return Ok(Vec::new());
        }
        let rows = parse_trials(path, whole)?;
        let shard = shard.unwrap_or(Shard { index: 0, count: 1 });
        let mut seen = std::collections::BTreeSet::new();
        for (n, r) in rows.iter().enumerate() {
            let ours = r.index < self.len()
                && r.index % shard.count == shard.index
                && r.seed == stream_seed(self.file.seed, r.index as u64)
                && r.trial == r.index % self.file.trials
                && r.sigma_px == self.file.sigmas_px[r.index / self.file.trials];
            if !ours || !seen.insert(r.index) {
                return Err(SweepError::File {
                    file: path.to_owned(),
                    message: format!(
                        "line {}: trial {} is not one of this sweep's{} (another sweep file, seed, trial count or shard wrote it): use another --out, or --restart to run every trial again",
                        n + 2,
                        r.index,
                        if ours { " once (it appears twice)" } else { "" }
                    ),
                });
            }
        }
        Ok(rows)
    }

    /// Run the trials of `shard` (all when `None`) on every core; `progress` is called
    /// once per finished trial. Results come back in index order.
    pub fn run(&self, shard: Option<Shard>, progress: &(dyn Fn() + Sync)) -> Vec<TrialResult> {
        let shard = shard.unwrap_or(Shard { index: 0, count: 1 });
        let indices: Vec<usize> = (0..self.len())
            .filter(|i| i % shard.count == shard.index)
            .collect();
        let mut out: Vec<TrialResult> = indices
            .par_iter()
            .map(|&i| {
                let r = self.run_trial(i);
                progress();
                r
            })
            .collect();
        out.sort_by_key(|r| r.index);
        out
    }
}

const HEADER: &str = "index,sigma_px,trial,seed,status,translation_error_mm,rotation_error_deg,translation_error_percent,rotation_error_percent,fx_rel_error,fy_rel_error,skew_rel_error,cx_rel_error,cy_rel_error,detail";

/// Columns of a row; the last, `detail`, is free text in CSV quotes (RFC 4180).
const COLUMNS: usize = 15;

/// `text` as one CSV field: in double quotes, inner quotes doubled, line breaks as spaces.
fn quoted(text: &str) -> String {
    format!(
        "\"{}\"",
        text.replace('"', "\"\"").replace(['\n', '\r'], " ")
    )
}

/// The inverse of [`quoted`]: `None` when `field` is not one quoted CSV field.
fn unquoted(field: &str) -> Option<String> {
    let inner = field.strip_prefix('"')?.strip_suffix('"')?;
    let text = inner.replace("\"\"", "\"");
    // A lone quote left inside means the field was not one quoted field.
    (text.matches('"').count() * 2 == inner.matches('"').count()).then_some(text)
}

/// One row of `trials.csv`.
fn write_trial_row(f: &mut dyn Write, r: &TrialResult) -> std::io::Result<()> {
    writeln!(
        f,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        r.index,
        r.sigma_px,
        r.trial,
        r.seed,
        r.status,
        r.translation_error_mm,
        r.rotation_error_deg,
        r.translation_error_percent,
        r.rotation_error_percent,
        r.fx_rel_error,
        r.fy_rel_error,
        r.skew_rel_error,
        r.cx_rel_error,
        r.cy_rel_error,
        quoted(&r.detail)
    )
}

/// Write per-trial rows, whole or not at all ([`crate::output_file::write_atomically`]).
pub fn write_trials(path: &Path, rows: &[TrialResult]) -> std::io::Result<()> {
    crate::output_file::write_atomically(path, |f| {
        writeln!(f, "{HEADER}")?;
        for r in rows {
            write_trial_row(f, r)?;
        }
        Ok(())
    })
}

/// The trials file of a running sweep: each finished trial's row appended and flushed.
struct Appender {
    file: std::sync::Mutex<crate::output_file::OutputFile>,
    /// Rows in the file.
    written: std::sync::atomic::AtomicUsize,
    /// The first write error (no row is appended after it).
    error: std::sync::Mutex<Option<std::io::Error>>,
}

impl Appender {
    fn failed(&self) -> bool {
        self.error.lock().map(|e| e.is_some()).unwrap_or(true)
    }

    /// Append `r` as one write of its whole line, and flush it.
    fn append(&self, r: &TrialResult) {
        let mut line = Vec::with_capacity(256);
        write_trial_row(&mut line, r).expect("a row formats into memory");
        let Ok(mut file) = self.file.lock() else {
            return;
        };
        if self.failed() {
            return;
        }
        match file.write_all(&line).and_then(|()| file.flush()) {
            Ok(()) => {
                self.written
                    .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            }
            Err(e) => {
                if let Ok(mut slot) = self.error.lock() {
                    slot.get_or_insert(e);
                }
            }
        }
    }
}

/// Read rows written by [`write_trials`].
pub fn read_trials(path: &Path) -> Result<Vec<TrialResult>, SweepError> {
    let text = std::fs::read_to_string(path)?;
    parse_trials(path, &text)
}

/// The rows of `text`, the content of the trials file `path`.
fn parse_trials(path: &Path, text: &str) -> Result<Vec<TrialResult>, SweepError> {
    let bad = |line: usize, message: String| SweepError::File {
        file: path.to_owned(),
        message: format!("line {line}: {message}"),
    };
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(bad(1, "not a trials file (unexpected header)".into()));
    }
    let mut out = Vec::new();
    for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        // The numeric columns hold no commas; the last one is the quoted detail.
        let c: Vec<&str> = line.splitn(COLUMNS, ',').collect();
        if c.len() != COLUMNS {
            return Err(bad(
                n + 2,
                format!("{} columns, expected {COLUMNS}", c.len()),
            ));
        }
        let detail = unquoted(c[COLUMNS - 1]).ok_or_else(|| {
            bad(
                n + 2,
                format!(
                    "column {}: `{}` is not a quoted text field",
                    COLUMNS - 1,
                    c[COLUMNS - 1]
                ),
            )
        })?;
        let f = |i: usize| {
            c[i].parse::<f64>()
                .map_err(|_| bad(n + 2, format!("column {i}: `{}` is not a number", c[i])))
        };
        let u = |i: usize| {
            c[i].parse::<u64>()
                .map_err(|_| bad(n + 2, format!("column {i}: `{}` is not an integer", c[i])))
        };
        out.push(TrialResult {
            index: u(0)? as usize,
            sigma_px: f(1)?,
            trial: u(2)? as usize,
            seed: u(3)?,
            status: c[4].to_owned(),
            translation_error_mm: f(5)?,
            rotation_error_deg: f(6)?,
            translation_error_percent: f(7)?,
            rotation_error_percent: f(8)?,
            fx_rel_error: f(9)?,
            fy_rel_error: f(10)?,
            skew_rel_error: f(11)?,
            cx_rel_error: f(12)?,
            cy_rel_error: f(13)?,
            detail,
        });
    }
    Ok(out)
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = if x.len() > 1 {
        x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, v.sqrt())
}

/// Per-σ statistics (levels in increasing σ). Trials whose status is not `converged`
/// or `timeout` have no meaningful final pose and are counted in `failed`.
pub fn aggregate(rows: &[TrialResult]) -> Vec<LevelAggregate> {
    let mut sigmas: Vec<f64> = rows.iter().map(|r| r.sigma_px).collect();
    sigmas.sort_by(f64::total_cmp);
    sigmas.dedup();
    sigmas
        .iter()
        .map(|&s| {
            let level: Vec<&TrialResult> = rows.iter().filter(|r| r.sigma_px == s).collect();
            let ok: Vec<&&TrialResult> = level
                .iter()
                .filter(|r| {
                    (r.status == "converged" || r.status == "timeout")
                        && r.translation_error_percent.is_finite()
                })
                .collect();
            let col =
                |f: fn(&TrialResult) -> f64| -> Vec<f64> { ok.iter().map(|r| f(r)).collect() };
            let (tm, ts) = mean_std(&col(|r| r.translation_error_percent));
            let (rm, rs) = mean_std(&col(|r| r.rotation_error_percent));
            LevelAggregate {
                sigma_px: s,
                trials: level.len(),
                converged: level.iter().filter(|r| r.status == "converged").count(),
                failed: level.len() - ok.len(),
                translation_percent_mean: tm,
                translation_percent_std: ts,
                rotation_percent_mean: rm,
                rotation_percent_std: rs,
                translation_mm_mean: mean_std(&col(|r| r.translation_error_mm)).0,
                rotation_deg_mean: mean_std(&col(|r| r.rotation_error_deg)).0,
                fx_rel_error_std: mean_std(&col(|r| r.fx_rel_error)).1,
                fy_rel_error_std: mean_std(&col(|r| r.fy_rel_error)).1,
            }
        })
        .collect()
}

/// A plot of the aggregate; `None` draws the default, [`monte_carlo_plot`] (Fig. 6.18).
pub type PlotHook<'a> = Option<&'a dyn Fn(&[LevelAggregate], &Path) -> std::io::Result<()>>;

/// Fig. 6.18 (thesis §6.1.2.2): mean ± one standard deviation of the translational and
/// rotational positioning errors, in % of the camera displacement, against σ; written
/// as `dir/monte_carlo.svg` and `dir/monte_carlo.png` by
/// [`crate::record::write_monte_carlo_plot`]. Levels without a single measurable trial
/// (NaN statistics) are left out of the curves.
pub fn monte_carlo_plot(agg: &[LevelAggregate], dir: &Path) -> std::io::Result<()> {
    let points: Vec<crate::record::MonteCarloPoint> = agg
        .iter()
        .filter(|a| {
            [
                a.translation_percent_mean,
                a.translation_percent_std,
                a.rotation_percent_mean,
                a.rotation_percent_std,
            ]
            .iter()
            .all(|x| x.is_finite())
        })
        .map(|a| crate::record::MonteCarloPoint {
            sigma_px: a.sigma_px,
            translation_mean: a.translation_percent_mean,
            translation_std: a.translation_percent_std,
            rotation_mean: a.rotation_percent_mean,
            rotation_std: a.rotation_percent_std,
        })
        .collect();
    if points.is_empty() {
        return Ok(());
    }
    crate::record::write_monte_carlo_plot(dir, &points, "%", "%").map(|_| ())
}

/// Write `aggregate.csv` and `aggregate.json` into `dir`, then the plot (`plot`, or
/// [`monte_carlo_plot`] when `None`) next to them.
/// The two files are each written whole or not at all.
pub fn write_aggregate(dir: &Path, agg: &[LevelAggregate], plot: PlotHook) -> std::io::Result<()> {
    crate::output_file::write_atomically(&dir.join("aggregate.csv"), |f| {
        write_aggregate_csv(f, agg)
    })?;
    let json = serde_json::to_string_pretty(agg).map_err(std::io::Error::other)?;
    crate::output_file::write_atomically(&dir.join("aggregate.json"), |f| {
        f.write_all(json.as_bytes())?;
        f.write_all(b"\n")
    })?;
    match plot {
        Some(plot) => plot(agg, dir),
        None => monte_carlo_plot(agg, dir),
    }
}

/// `aggregate.csv`.
fn write_aggregate_csv(f: &mut dyn Write, agg: &[LevelAggregate]) -> std::io::Result<()> {
    writeln!(f, "sigma_px,trials,converged,failed,translation_percent_mean,translation_percent_std,rotation_percent_mean,rotation_percent_std,translation_mm_mean,rotation_deg_mean,fx_rel_error_std,fy_rel_error_std")?;
    for a in agg {
        writeln!(
            f,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            a.sigma_px,
            a.trials,
            a.converged,
            a.failed,
            a.translation_percent_mean,
            a.translation_percent_std,
            a.rotation_percent_mean,
            a.rotation_percent_std,
            a.translation_mm_mean,
            a.rotation_deg_mean,
            a.fx_rel_error_std,
            a.fy_rel_error_std
        )?;
    }
    Ok(())
}

/// `servocell sweep merge`: read every `trials-*-of-N.csv` in `dir`, check that the
/// shards are complete (every index once), write `trials.csv` and the aggregate.
pub fn merge(dir: &Path, plot: PlotHook) -> Result<Vec<LevelAggregate>, SweepError> {
    let mut rows = Vec::new();
    let mut files = 0;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("trials-") && n.ends_with(".csv"))
        })
        .collect();
    entries.sort();
    for p in &entries {
        rows.extend(read_trials(p)?);
        files += 1;
    }
    let bad = |message: String| SweepError::File {
        file: dir.to_owned(),
        message,
    };
    if files == 0 {
        return Err(bad(
            "no shard files `trials-K-of-N.csv` in this folder".into()
        ));
    }
    rows.sort_by_key(|r| r.index);
    for (expected, r) in rows.iter().enumerate() {
        if r.index != expected {
            return Err(bad(format!(
                "the shards are incomplete or overlap: trial index {} found where {expected} was expected ({} rows from {files} files)",
                r.index,
                rows.len()
            )));
        }
    }
    let trials = dir.join("trials.csv");
    let output = |file: &Path, e: std::io::Error, written: &str| SweepError::Output {
        file: file.to_owned(),
        reason: e.to_string(),
        written: written.to_owned(),
    };
    write_trials(&trials, &rows)
        .map_err(|e| output(&trials, e, "the shard files are untouched"))?;
    let agg = aggregate(&rows);
    write_aggregate(dir, &agg, plot)
        .map_err(|e| output(dir, e, "trials.csv is written whole; the aggregate is not"))?;
    Ok(agg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_parsing() {
        assert_eq!(
            "2/8".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 8 }
        );
        assert!("8/8".parse::<Shard>().is_err());
        assert!("1".parse::<Shard>().is_err());
        assert!("a/2".parse::<Shard>().is_err());
    }

    #[test]
    fn statistics() {
        let row = |sigma: f64, t: f64, status: &str| TrialResult {
            index: 0,
            sigma_px: sigma,
            trial: 0,
            seed: 0,
            status: status.into(),
            translation_error_mm: t,
            rotation_error_deg: t,
            translation_error_percent: t,
            rotation_error_percent: t,
            fx_rel_error: 0.0,
            fy_rel_error: 0.0,
            skew_rel_error: 0.0,
            cx_rel_error: 0.0,
            cy_rel_error: 0.0,
            detail: String::new(),
        };
        let rows = vec![
            row(0.1, 1.0, "converged"),
            row(0.1, 3.0, "timeout"),
            row(0.1, 100.0, "features_lost"),
            row(0.0, 0.0, "converged"),
        ];
        let a = aggregate(&rows);
        assert_eq!(a.len(), 2);
        assert_eq!(a[1].sigma_px, 0.1);
        assert_eq!((a[1].trials, a[1].converged, a[1].failed), (3, 1, 1));
        assert!((a[1].translation_percent_mean - 2.0).abs() < 1e-15);
        assert!((a[1].translation_percent_std - 2f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn trial_rows_read_back_as_written_whatever_their_detail() {
        let path =
            std::env::temp_dir().join(format!("servocell-trials-{}.csv", std::process::id()));
        let row = |index: usize, detail: &str| TrialResult {
            index,
            sigma_px: 0.3,
            trial: index,
            seed: 17 + index as u64,
            status: "features_lost".into(),
            translation_error_mm: f64::NAN,
            rotation_error_deg: 1.5,
            translation_error_percent: 2.25,
            rotation_error_percent: -0.125,
            fx_rel_error: 1e-3,
            fy_rel_error: -2e-3,
            skew_rel_error: 0.0,
            cx_rel_error: 3e-4,
            cy_rel_error: -4e-4,
            detail: detail.into(),
        };
        let rows = vec![
            row(0, ""),
            row(
                1,
                "frame 12 (t = 0.120 s): rim 2: only 3 of its sample points, 7 hidden",
            ),
            row(2, "a \"quoted\" word, and \"\" two quotes"),
        ];
        write_trials(&path, &rows).unwrap();
        let back = read_trials(&path).unwrap();
        assert_eq!(back.len(), 3);
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!(a.detail, b.detail);
            assert_eq!(a.seed, b.seed);
            assert!(b.translation_error_mm.is_nan());
            assert_eq!(a.cy_rel_error, b.cy_rel_error);
        }
        // A detail that is not one quoted field is refused, by line and column.
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replace("\"a \"\"quoted", "\"a \"quoted")).unwrap();
        let e = read_trials(&path).unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("column 14"), "{e}");
        std::fs::remove_file(&path).ok();
    }

    #[test]
    fn the_aggregate_comes_with_the_fig_6_18_plot() {
        let dir = std::env::temp_dir().join(format!("servocell-sweep-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let level = |sigma_px: f64, m: f64| LevelAggregate {
            sigma_px,
            trials: 10,
            converged: 10,
            failed: 0,
            translation_percent_mean: m,
            translation_percent_std: m / 3.0,
            rotation_percent_mean: m / 2.0,
            rotation_percent_std: m / 6.0,
            translation_mm_mean: m,
            rotation_deg_mean: m,
            fx_rel_error_std: 0.0,
            fy_rel_error_std: 0.0,
        };
        let agg = [level(0.0, 0.0), level(0.5, 2.0), level(1.0, f64::NAN)];
        write_aggregate(&dir, &agg, None).unwrap();
        for f in [
            "aggregate.csv",
            "aggregate.json",
            "monte_carlo.svg",
            "monte_carlo.png",
        ] {
            let len = std::fs::metadata(dir.join(f)).map(|m| m.len()).unwrap_or(0);
            assert!(len > 0, "{f} not written");
        }
        let svg = std::fs::read_to_string(dir.join("monte_carlo.svg")).unwrap();
        assert!(svg.contains("translational error") && svg.contains("rotational error"));
        std::fs::remove_dir_all(&dir).ok();
    }
}
