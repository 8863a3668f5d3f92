//! The aggregate of a sweep per (cell, arm): trials, converged, the count of every
//! status, and statistics of every error measure over the trials that ended with a
//! final pose (`converged` or `timeout`); `aggregate.csv` and `aggregate.json`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::Serialize;

use super::TrialResult;

/// Statistics of one error measure over a group's trials with a final pose and a
/// finite value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ErrorStats {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
    pub median: f64,
    pub max: f64,
}

impl ErrorStats {
    pub fn of(x: &[f64]) -> Self {
        let n = x.len();
        if n == 0 {
            return Self {
                n,
                mean: f64::NAN,
                std: f64::NAN,
                median: f64::NAN,
                max: f64::NAN,
            };
        }
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            x.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0)
        } else {
            0.0
        };
        let mut s = x.to_vec();
        s.sort_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
        Self {
            n,
            mean,
            std: var.sqrt(),
            median,
            max: s[n - 1],
        }
    }
}

/// One (cell, arm) of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupAggregate {
    /// The bin columns and their values (the parameters, the task's bins).
    pub bins: Vec<(String, String)>,
    pub arm: String,
    pub trials: usize,
    pub converged: usize,
    /// `converged / trials`.
    pub success_rate: f64,
    /// Trials with a final pose to measure (`converged` or `timeout`).
    pub final_pose: usize,
    /// Trials by status.
    pub statuses: BTreeMap<String, usize>,
    /// Every measure whose name holds `error`.
    pub errors: Vec<(String, ErrorStats)>,
}

impl GroupAggregate {
    /// The statistics of error measure `name`.
    pub fn error(&self, name: &str) -> Option<&ErrorStats> {
        self.errors.iter().find(|(n, _)| n == name).map(|(_, s)| s)
    }

    /// The value of bin column `name`.
    pub fn bin(&self, name: &str) -> Option<&str> {
        self.bins
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// The groups of `rows` (in index order), in the order they first appear.
pub fn aggregate(rows: &[TrialResult]) -> Vec<GroupAggregate> {
    let mut keys: Vec<(&[String], &str)> = Vec::new();
    let mut members: Vec<Vec<&TrialResult>> = Vec::new();
    for r in rows {
        let key = (r.bins.as_slice(), r.arm.as_str());
        match keys.iter().position(|k| *k == key) {
            Some(i) => members[i].push(r),
            None => {
                keys.push(key);
                members.push(vec![r]);
            }
        }
    }
    members
        .iter()
        .map(|m| {
            let first = m[0];
            let mut statuses = BTreeMap::new();
            for r in m {
                *statuses.entry(r.status.clone()).or_insert(0) += 1;
            }
            let converged = statuses.get("converged").copied().unwrap_or(0);
            let with_pose: Vec<&&TrialResult> = m.iter().filter(|r| r.has_final_pose()).collect();
            let errors = first
                .columns
                .measures
                .iter()
                .enumerate()
                .filter(|(_, n)| n.contains("error"))
                .map(|(i, n)| {
                    let x: Vec<f64> = with_pose
                        .iter()
                        .map(|r| r.measures[i])
                        .filter(|x| x.is_finite())
                        .collect();
                    (n.clone(), ErrorStats::of(&x))
                })
                .collect();
            GroupAggregate {
                bins: first
                    .columns
                    .bins
                    .iter()
                    .cloned()
                    .zip(first.bins.iter().cloned())
                    .collect(),
                arm: first.arm.clone(),
                trials: m.len(),
                converged,
                success_rate: converged as f64 / m.len() as f64,
                final_pose: with_pose.len(),
                statuses,
                errors,
            }
        })
        .collect()
}

/// Write `aggregate.csv` and `aggregate.json` into `dir`, each whole or not at all.
pub fn write_aggregate(dir: &Path, groups: &[GroupAggregate]) -> std::io::Result<()> {
    crate::output_file::write_atomically(&dir.join("aggregate.csv"), |f| {
        write_aggregate_csv(f, groups)
    })?;
    let json = serde_json::to_string_pretty(&json_of(groups)).map_err(std::io::Error::other)?;
    crate::output_file::write_atomically(&dir.join("aggregate.json"), |f| {
        f.write_all(json.as_bytes())?;
        f.write_all(b"\n")
    })
}

/// The groups as JSON objects: `bins`, `statuses` and `errors` as maps.
fn json_of(groups: &[GroupAggregate]) -> serde_json::Value {
    groups
        .iter()
        .map(|g| {
            serde_json::json!({
                "bins": g.bins.iter().map(|(k, v)| (k.clone(), serde_json::Value::from(v.clone()))).collect::<serde_json::Map<_, _>>(),
                "arm": g.arm,
                "trials": g.trials,
                "converged": g.converged,
                "success_rate": g.success_rate,
                "final_pose": g.final_pose,
                "statuses": g.statuses,
                "errors": g.errors.iter().map(|(k, s)| (k.clone(), serde_json::to_value(s).unwrap_or_default())).collect::<serde_json::Map<_, _>>(),
            })
        })
        .collect()
}

/// Every status of any group, by name.
fn all_statuses(groups: &[GroupAggregate]) -> Vec<String> {
    let mut s: Vec<String> = groups
        .iter()
        .flat_map(|g| g.statuses.keys().cloned())
        .collect();
    s.sort();
    s.dedup();
    s
}

/// `aggregate.csv`: the bins, `arm`, `trials`, `converged`, `success_rate`,
/// `final_pose`, one `status_<name>` column per status seen, then `<error>_mean`,
/// `_std`, `_median`, `_max` per error measure.
fn write_aggregate_csv(f: &mut dyn Write, groups: &[GroupAggregate]) -> std::io::Result<()> {
    let Some(first) = groups.first() else {
        return writeln!(f, "arm,trials,converged,success_rate,final_pose");
    };
    let statuses = all_statuses(groups);
    let mut h: Vec<String> = first.bins.iter().map(|(k, _)| k.clone()).collect();
    h.extend(
        ["arm", "trials", "converged", "success_rate", "final_pose"]
            .iter()
            .map(|s| s.to_string()),
    );
    h.extend(statuses.iter().map(|s| format!("status_{s}")));
    for (e, _) in &first.errors {
        h.extend(["mean", "std", "median", "max"].map(|s| format!("{e}_{s}")));
    }
    writeln!(f, "{}", h.join(","))?;
    for g in groups {
        let mut c: Vec<String> = g.bins.iter().map(|(_, v)| v.clone()).collect();
        c.push(g.arm.clone());
        c.extend([
            g.trials.to_string(),
            g.converged.to_string(),
            g.success_rate.to_string(),
            g.final_pose.to_string(),
        ]);
        c.extend(
            statuses
                .iter()
                .map(|s| g.statuses.get(s).copied().unwrap_or(0).to_string()),
        );
        for (_, s) in &g.errors {
            c.extend([s.mean, s.std, s.median, s.max].map(|x| x.to_string()));
        }
        writeln!(f, "{}", c.join(","))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn statistics_per_cell_and_arm() {
        let columns = Arc::new(super::super::Columns {
            bins: vec!["sigma_px".into()],
            measures: vec!["translation_error_percent".into(), "draws".into()],
        });
        let row = |index: usize, sigma: &str, arm: &str, t: f64, status: &str| TrialResult {
            index,
            task: index,
            arm: arm.into(),
            seed: 0,
            columns: columns.clone(),
            bins: vec![sigma.into()],
            status: status.into(),
            measures: vec![t, 1.0],
            detail: String::new(),
        };
        let rows = vec![
            row(0, "0", "a", 0.0, "converged"),
            row(1, "0", "b", 5.0, "diverged"),
            row(2, "0.1", "a", 1.0, "converged"),
            row(3, "0.1", "a", 3.0, "timeout"),
            row(4, "0.1", "a", 100.0, "features_lost"),
            row(5, "0.1", "a", f64::NAN, "converged"),
        ];
        let a = aggregate(&rows);
        assert_eq!(a.len(), 3);
        assert_eq!(
            (a[1].arm.as_str(), a[1].trials, a[1].converged),
            ("b", 1, 0)
        );
        assert_eq!(a[1].statuses["diverged"], 1);
        assert_eq!(a[1].error("translation_error_percent").unwrap().n, 0);
        let g = &a[2];
        assert_eq!(g.bin("sigma_px"), Some("0.1"));
        assert_eq!((g.trials, g.converged, g.final_pose), (4, 2, 3));
        assert_eq!(g.success_rate, 0.5);
        let s = g.error("translation_error_percent").unwrap();
        assert_eq!(s.n, 2);
        assert!((s.mean - 2.0).abs() < 1e-15);
        assert!((s.std - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!((s.median, s.max), (2.0, 3.0));
        assert!(g.error("draws").is_none());
        let dir = std::env::temp_dir().join(format!("servocell-aggregate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        write_aggregate(&dir, &a).unwrap();
        let csv = std::fs::read_to_string(dir.join("aggregate.csv")).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "sigma_px,arm,trials,converged,success_rate,final_pose,status_converged,status_diverged,status_features_lost,status_timeout,translation_error_percent_mean,translation_error_percent_std,translation_error_percent_median,translation_error_percent_max"
        );
        assert!(lines
            .nth(2)
            .unwrap()
            .starts_with("0.1,a,4,2,0.5,3,2,0,1,1,2,"));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("aggregate.json")).unwrap())
                .unwrap();
        assert_eq!(json[2]["statuses"]["timeout"], 1);
        assert_eq!(json[2]["errors"]["translation_error_percent"]["n"], 2);
        std::fs::remove_dir_all(&dir).ok();
    }
}
