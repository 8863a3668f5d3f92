//! `servocell sweep merge DIR`: the shards' trials files combined into the files of one
//! unsharded sweep, byte for byte (the rows in index order, the same aggregate and
//! plots), whatever the number of shards.

use std::path::{Path, PathBuf};

use super::{aggregate, runner, trials_file, GroupAggregate, SweepError};

/// Read every `trials-K-of-N.csv` in `dir`, check that they are of one sweep and
/// complete (every index once), write `trials.csv`, the aggregate and the plots.
pub fn merge(dir: &Path) -> Result<Vec<GroupAggregate>, SweepError> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("trials-") && n.ends_with(".csv"))
        })
        .collect();
    entries.sort();
    let bad = |message: String| SweepError::File {
        file: dir.to_owned(),
        message,
    };
    if entries.is_empty() {
        return Err(bad(
            "no shard files `trials-K-of-N.csv` in this folder".into()
        ));
    }
    let mut rows = Vec::new();
    for p in &entries {
        let mine = trials_file::read_trials(p)?;
        if let (Some(a), Some(b)) = (rows.first(), mine.first()) {
            let (a, b): (&super::TrialResult, &super::TrialResult) = (a, b);
            if a.columns != b.columns {
                return Err(SweepError::File {
                    file: p.clone(),
                    message: format!(
                        "its columns are not those of {}: the shards are of different sweeps",
                        entries[0].display()
                    ),
                });
            }
        }
        rows.extend(mine);
    }
    rows.sort_by_key(|r| r.index);
    for (expected, r) in rows.iter().enumerate() {
        if r.index != expected {
            return Err(bad(format!(
                "the shards are incomplete or overlap: trial index {} found where {expected} was expected ({} rows from {} files)",
                r.index,
                rows.len(),
                entries.len()
            )));
        }
    }
    let Some(first) = rows.first() else {
        return Err(bad("the shard files hold no trial".into()));
    };
    let columns = (*first.columns).clone();
    let trials = dir.join("trials.csv");
    let output = |file: &Path, e: std::io::Error, written: &str| SweepError::Output {
        file: file.to_owned(),
        reason: e.to_string(),
        written: written.to_owned(),
    };
    trials_file::write_trials(&trials, &columns, &rows)
        .map_err(|e| output(&trials, e, "the shard files are untouched"))?;
    let groups = aggregate(&rows);
    runner::write_results(dir, &rows, &groups).map_err(|e| {
        output(
            dir,
            e,
            "trials.csv is written whole; the aggregate or the plots are not",
        )
    })?;
    Ok(groups)
}
