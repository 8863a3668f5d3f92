//! The trials file (`trials.csv`, a shard's `trials-K-of-N.csv`): the header
//! `index,task,arm,seed,<bins…>,status,<measures…>,detail`, one row per trial, `detail`
//! free text in CSV double quotes (RFC 4180). The header says which columns are bins
//! (between `seed` and `status`) and which are measures, so [`super::merge`] needs
//! nothing but the files.

use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use super::{Columns, SweepError, TrialResult};

/// The header line.
pub fn header(c: &Columns) -> String {
    let mut h = vec!["index", "task", "arm", "seed"];
    h.extend(c.bins.iter().map(String::as_str));
    h.push("status");
    h.extend(c.measures.iter().map(String::as_str));
    h.push("detail");
    h.join(",")
}

/// The columns a header line names; `None` when it is not a trials file's header.
pub fn columns_of(header: &str) -> Option<Columns> {
    let h: Vec<&str> = header.split(',').collect();
    if h.len() < 6 || h[..4] != ["index", "task", "arm", "seed"] || h.last() != Some(&"detail") {
        return None;
    }
    let status = h.iter().position(|c| *c == "status")?;
    Some(Columns {
        bins: h[4..status].iter().map(|s| s.to_string()).collect(),
        measures: h[status + 1..h.len() - 1]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    })
}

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

/// One row.
pub fn write_row(f: &mut dyn Write, r: &TrialResult) -> std::io::Result<()> {
    let mut line = format!("{},{},{},{}", r.index, r.task, r.arm, r.seed);
    for b in &r.bins {
        line.push(',');
        line.push_str(b);
    }
    line.push(',');
    line.push_str(&r.status);
    for m in &r.measures {
        line.push_str(&format!(",{m}"));
    }
    line.push(',');
    line.push_str(&quoted(&r.detail));
    writeln!(f, "{line}")
}

/// Write the rows under `columns`' header, whole or not at all
/// ([`crate::output_file::write_atomically`]).
pub fn write_trials(path: &Path, columns: &Columns, rows: &[TrialResult]) -> std::io::Result<()> {
    crate::output_file::write_atomically(path, |f| {
        writeln!(f, "{}", header(columns))?;
        for r in rows {
            write_row(f, r)?;
        }
        Ok(())
    })
}

/// Read a trials file.
pub fn read_trials(path: &Path) -> Result<Vec<TrialResult>, SweepError> {
    let text = std::fs::read_to_string(path)?;
    parse_trials(path, &text, None)
}

/// The rows of `text`, the content of the trials file `path`; with `expected`, its
/// header must name those columns.
pub fn parse_trials(
    path: &Path,
    text: &str,
    expected: Option<&Columns>,
) -> Result<Vec<TrialResult>, SweepError> {
    let bad = |line: usize, message: String| SweepError::File {
        file: path.to_owned(),
        message: format!("line {line}: {message}"),
    };
    let mut lines = text.lines();
    let columns = lines
        .next()
        .and_then(columns_of)
        .ok_or_else(|| bad(1, "not a trials file (unexpected header)".into()))?;
    if let Some(e) = expected.filter(|e| **e != columns) {
        return Err(bad(
            1,
            format!(
                "the columns are not this sweep's (`{}` here, `{}` for this sweep): another sweep wrote it; use another --out, or --restart",
                header(&columns),
                header(e)
            ),
        ));
    }
    let columns = Arc::new(columns);
    let n_cols = 6 + columns.bins.len() + columns.measures.len();
    let mut out = Vec::new();
    for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        // Only the last column, the quoted detail, may hold commas.
        let c: Vec<&str> = line.splitn(n_cols, ',').collect();
        if c.len() != n_cols {
            return Err(bad(
                n + 2,
                format!("{} columns, expected {n_cols}", c.len()),
            ));
        }
        let detail = unquoted(c[n_cols - 1]).ok_or_else(|| {
            bad(
                n + 2,
                format!(
                    "column {}: `{}` is not a quoted text field",
                    n_cols - 1,
                    c[n_cols - 1]
                ),
            )
        })?;
        let u = |i: usize| {
            c[i].parse::<u64>()
                .map_err(|_| bad(n + 2, format!("column {i}: `{}` is not an integer", c[i])))
        };
        let nb = columns.bins.len();
        let measures = (0..columns.measures.len())
            .map(|k| {
                let i = 5 + nb + k;
                c[i].parse::<f64>()
                    .map_err(|_| bad(n + 2, format!("column {i}: `{}` is not a number", c[i])))
            })
            .collect::<Result<Vec<f64>, _>>()?;
        out.push(TrialResult {
            index: u(0)? as usize,
            task: u(1)? as usize,
            arm: c[2].to_owned(),
            seed: u(3)?,
            columns: columns.clone(),
            bins: c[4..4 + nb].iter().map(|s| s.to_string()).collect(),
            status: c[4 + nb].to_owned(),
            measures,
            detail,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_rows_read_back_as_written_whatever_their_detail() {
        let path =
            std::env::temp_dir().join(format!("servocell-trials-{}.csv", std::process::id()));
        let columns = Arc::new(Columns {
            bins: vec!["sigma_px".into(), "rotation_axis".into()],
            measures: vec!["translation_error_mm".into(), "cy_rel_error".into()],
        });
        let row = |index: usize, detail: &str| TrialResult {
            index,
            task: index / 2,
            arm: "no_plan".into(),
            seed: 17 + index as u64,
            columns: columns.clone(),
            bins: vec!["0.3".into(), "random".into()],
            status: "features_lost".into(),
            measures: vec![f64::NAN, -4e-4],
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
        write_trials(&path, &columns, &rows).unwrap();
        let back = read_trials(&path).unwrap();
        assert_eq!(back, rows);
        assert!(back[0].measure("translation_error_mm").is_nan());
        assert_eq!(back[2].bin("rotation_axis"), Some("random"));
        // A detail that is not one quoted field is refused, by line and column.
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replace("\"a \"\"quoted", "\"a \"quoted")).unwrap();
        let e = read_trials(&path).unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("column 9"), "{e}");
        // Another sweep's columns are refused.
        let other = Columns {
            bins: vec!["gain".into()],
            measures: vec![],
        };
        let e = parse_trials(&path, &text, Some(&other))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 1") && e.contains("not this sweep's"),
            "{e}"
        );
        std::fs::remove_file(&path).ok();
    }
}
