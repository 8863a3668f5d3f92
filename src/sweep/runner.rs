//! Running a sweep's rows on every core (rayon) into the trials file, durably: each
//! row appended and flushed the moment its trial ends, so an interrupted, killed or
//! pre-empted sweep keeps every trial done, and the same command resumes it.

use std::io::Write;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::{aggregate, plots, trials_file, GroupAggregate, Shard, Sweep, SweepError, TrialResult};
use crate::servo::RunOptions;

/// What [`Sweep::run_into`] wrote.
#[derive(Debug, Clone)]
pub enum SweepWritten {
    /// One shard's trials file and its row count; `kept`: rows already in the file
    /// (of an interrupted run), not run again.
    Shard {
        path: PathBuf,
        trials: usize,
        kept: usize,
    },
    /// The whole sweep: `trials.csv`, `aggregate.csv`/`.json`, the plots; its groups.
    Whole {
        groups: Vec<GroupAggregate>,
        kept: usize,
    },
    /// An interrupt stopped the sweep: `written` of `total` rows are in `path` (in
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

impl Sweep {
    /// The rows of `shard` (all when `None`).
    pub fn rows_of(&self, shard: Option<Shard>) -> Vec<usize> {
        let s = shard.unwrap_or(Shard::WHOLE);
        (0..self.len()).filter(|&i| s.holds(i)).collect()
    }

    /// How many rows `shard` (all when `None`) runs.
    pub fn trial_count(&self, shard: Option<Shard>) -> usize {
        self.rows_of(shard).len()
    }

    /// Run the rows of `shard` (all when `None`) on every core; `progress` is called
    /// once per finished trial. Results come back in index order.
    pub fn run(&self, shard: Option<Shard>, progress: &(dyn Fn() + Sync)) -> Vec<TrialResult> {
        let options = RunOptions {
            keep_trace: false,
            ..RunOptions::default()
        };
        let mut out: Vec<TrialResult> = self
            .rows_of(shard)
            .par_iter()
            .map(|&i| {
                let r = self.run_trial_with(i, &options);
                progress();
                r
            })
            .collect();
        out.sort_by_key(|r| r.index);
        out
    }

    /// `servocell sweep`: run the rows of `shard` (all when `None`) into `dir`: a
    /// shard's `trials-K-of-N.csv`, or the whole sweep's `trials.csv`, aggregate and
    /// plots.
    ///
    /// The rows already in the trials file (of this sweep: same columns, indices,
    /// seeds, arms and bins) are kept and their trials not run again
    /// (`options.restart` runs them all); the finished file is rewritten in index
    /// order, whole, so a resumed sweep's files are byte-identical to an uninterrupted
    /// one's. `progress` is called once per row kept or finished.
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
        let columns = self.columns();
        let mine = self.rows_of(shard);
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
        trials_file::write_trials(&path, &columns, &kept)
            .map_err(|e| output(&path, e, "nothing written".into()))?;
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
        trials_file::write_trials(&path, &columns, &rows).map_err(|e| {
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
                let groups = aggregate(&rows);
                write_results(dir, &rows, &groups).map_err(|e| {
                    output(
                        dir,
                        e,
                        format!("the trials file holds all {total} trials; the aggregate or the plots are not written whole"),
                    )
                })?;
                Ok(SweepWritten::Whole {
                    groups,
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
        let rows = trials_file::parse_trials(path, whole, Some(&self.columns()))?;
        let shard = shard.unwrap_or(Shard::WHOLE);
        let arms = self.arms.len();
        let mut seen = std::collections::BTreeSet::new();
        for (n, r) in rows.iter().enumerate() {
            let ours = r.index < self.len()
                && shard.holds(r.index)
                && r.task == r.index / arms
                && r.seed == self.seed_of(r.index)
                && r.arm == self.arms[r.index % arms].name
                && r.bins == self.bin_values(&self.cell(r.task / self.trials));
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
}

/// Write `aggregate.csv`, `aggregate.json` and the plots of `rows` into `dir`.
pub fn write_results(
    dir: &Path,
    rows: &[TrialResult],
    groups: &[GroupAggregate],
) -> std::io::Result<()> {
    super::aggregate::write_aggregate(dir, groups)?;
    plots::write_plots(dir, rows).map(|_| ())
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
        trials_file::write_row(&mut line, r).expect("a row formats into memory");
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
