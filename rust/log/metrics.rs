//! The metrics CSV log: a fixed header of the caller's columns, one row per iteration,
//! synced after each so an interrupted run leaves a valid file; read back as numbers.
use std::path::Path;

use super::csv_file::{parse_records, read_numbers, record_bytes};
use crate::error::{Error, Result};
use crate::outputs::{AppendLog, write_atomic};

/// The CSV log; every line is appended whole and synced, so a stop or a full disk leaves the
/// file ending at a complete row.
pub struct MetricsCsv {
    out: AppendLog,
    columns: Vec<&'static str>,
}

impl MetricsCsv {
    /// Creates a new `metrics.csv` (never an existing file, never through a symlink), which
    /// appears with its header (a kill right after its creation left an empty file).
    pub fn create(path: &Path, columns: &[&'static str]) -> Result<MetricsCsv> {
        Ok(MetricsCsv {
            out: AppendLog::create(path, &header(columns))?,
            columns: columns.to_vec(),
        })
    }

    /// Reopens a run's `metrics.csv` to continue it at iteration `itr`: rows of `itr` and
    /// later (an iteration that was logged but not checkpointed) are dropped, atomically.
    /// The header must be `columns`'.
    pub fn resume(path: &Path, columns: &[&'static str], itr: usize) -> Result<MetricsCsv> {
        if !path.exists() {
            // Stopped before the file was made.
            return MetricsCsv::create(path, columns);
        }
        // The run's own file only: one that links elsewhere is neither read nor shown.
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(Error::BadFile {
                path: path.to_path_buf(),
                field: "(file)".into(),
                message: "is a symlink: a resumed run reads and rewrites only its own metrics.csv"
                    .into(),
            });
        }
        let text = crate::input_file::read_input(path)?;
        let want = header(columns);
        if !text.starts_with(&want) {
            let first = String::from_utf8_lossy(&text);
            return Err(Error::BadFile {
                path: path.to_path_buf(),
                field: "header".into(),
                message: format!(
                    "expected {:?}, found {:?}",
                    String::from_utf8_lossy(&want).trim_end(),
                    first.lines().next().unwrap_or("")
                ),
            });
        }
        let mut kept = want.clone();
        for line in text[want.len()..].split_inclusive(|&b| b == b'\n') {
            // A row cut by a stop has no newline; keep only whole rows of done iterations.
            if line.last() != Some(&b'\n') {
                continue;
            }
            let cells = parse_records(&String::from_utf8_lossy(line), path)?;
            let Some(cells) = cells.first() else { continue };
            let itr_of: Option<usize> = cells.first().and_then(|c| c.parse().ok());
            if itr_of.is_some_and(|r| r < itr) && cells.len() == columns.len() + 1 {
                kept.extend_from_slice(line);
            }
        }
        if kept != text {
            write_atomic(path, &kept)?;
        }
        Ok(MetricsCsv {
            out: AppendLog::open_end(path)?,
            columns: columns.to_vec(),
        })
    }

    /// Appends the row of iteration `itr`; a column missing from `values` is left empty.
    pub fn row(&mut self, itr: usize, values: &[(&str, f64)]) -> Result<()> {
        let cells = std::iter::once(itr.to_string()).chain(self.columns.iter().map(|col| {
            values
                .iter()
                .find(|(k, _)| k == col)
                .map_or(String::new(), |(_, v)| format!("{v:?}"))
        }));
        self.out.append(&record_bytes(cells))
    }
}

fn header(columns: &[&str]) -> Vec<u8> {
    record_bytes(std::iter::once("itr").chain(columns.iter().copied()))
}

/// Reads a `metrics.csv` back: the header and the rows as numbers (empty cells are NaN).
pub fn read_metrics_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    read_numbers(path)
}
