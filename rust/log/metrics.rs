//! CS285's metrics (`compute_metrics` plus the loop's own) and their CSV log: a fixed header,
//! one row per iteration, flushed after each so an interrupted run leaves a valid file.
use std::path::Path;

use crate::error::{Error, Result};
use crate::il::{Trajectory, return_stats};
use crate::outputs::AppendLog;

/// The CSV columns, CS285's names verbatim, in the order CS285 prints them, then mjil's own:
/// `Eval_NumRollouts`, the number of eval episodes behind `Eval_StdReturn`.
pub const COLUMNS: [&str; 15] = [
    "Eval_AverageReturn",
    "Eval_StdReturn",
    "Eval_MaxReturn",
    "Eval_MinReturn",
    "Eval_AverageEpLen",
    "Train_AverageReturn",
    "Train_StdReturn",
    "Train_MaxReturn",
    "Train_MinReturn",
    "Train_AverageEpLen",
    "Training Loss",
    "Train_EnvstepsSoFar",
    "TimeSinceStart",
    "Initial_DataCollection_AverageReturn",
    "Eval_NumRollouts",
];

/// Columns that measure time and so differ between otherwise identical runs.
pub const TIMING_COLUMNS: [&str; 1] = ["TimeSinceStart"];

/// One iteration's metrics, in `COLUMNS` order.
pub fn compute_metrics(
    paths: &[Trajectory],
    eval_paths: &[Trajectory],
) -> Vec<(&'static str, f64)> {
    let e = return_stats(eval_paths);
    let t = return_stats(paths);
    vec![
        ("Eval_AverageReturn", e.mean),
        ("Eval_StdReturn", e.std),
        ("Eval_MaxReturn", e.max),
        ("Eval_MinReturn", e.min),
        ("Eval_AverageEpLen", e.mean_len),
        ("Train_AverageReturn", t.mean),
        ("Train_StdReturn", t.std),
        ("Train_MaxReturn", t.max),
        ("Train_MinReturn", t.min),
        ("Train_AverageEpLen", t.mean_len),
    ]
}

/// The CSV log; every line is appended whole and synced, so a stop or a full disk leaves the
/// file ending at a complete row.
pub struct MetricsCsv {
    out: AppendLog,
}

impl MetricsCsv {
    /// Creates a new `metrics.csv` (never an existing file, never through a symlink).
    pub fn create(path: &Path) -> Result<MetricsCsv> {
        let mut csv = MetricsCsv {
            out: AppendLog::create(path)?,
        };
        let header = std::iter::once("itr")
            .chain(COLUMNS)
            .collect::<Vec<_>>()
            .join(",");
        csv.out.append(format!("{header}\n").as_bytes())?;
        Ok(csv)
    }

    /// Appends the row of iteration `itr`; a column missing from `values` is left empty.
    pub fn row(&mut self, itr: usize, values: &[(&str, f64)]) -> Result<()> {
        let mut line = itr.to_string();
        for col in COLUMNS {
            line.push(',');
            if let Some((_, v)) = values.iter().find(|(k, _)| *k == col) {
                line.push_str(&format!("{v:?}"));
            }
        }
        line.push('\n');
        self.out.append(line.as_bytes())
    }
}

/// Reads a `metrics.csv` back: the header and the rows as numbers (empty cells are NaN).
pub fn read_metrics_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| Error::BadFile {
            path: path.to_path_buf(),
            field: "header".into(),
            message: "file is empty".into(),
        })?
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .enumerate()
        .map(|(i, l)| {
            l.split(',')
                .map(|c| {
                    if c.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        c.parse().map_err(|_| Error::BadFile {
                            path: path.to_path_buf(),
                            field: format!("row {}", i + 1),
                            message: format!("'{c}' is not a number"),
                        })
                    }
                })
                .collect()
        })
        .collect::<Result<Vec<Vec<f64>>>>()?;
    Ok((header, rows))
}
