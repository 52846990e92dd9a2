//! The metrics CSV log: a fixed header of the caller's columns, one row per iteration,
//! synced after each so an interrupted run leaves a valid file; read back as numbers.
use std::path::Path;

use super::csv_file::{parse_records, read_numbers, record_bytes};
use crate::error::{Error, Result};
use crate::folder::Folder;
use crate::outputs::AppendLog;

/// The file's name in a run's folder.
pub const METRICS_CSV: &str = "metrics.csv";

/// The CSV log; every line is appended whole and synced, so a stop or a full disk leaves the
/// file ending at a complete row.
pub struct MetricsCsv {
    out: AppendLog,
    columns: Vec<&'static str>,
}

impl MetricsCsv {
    /// Creates the run's new `metrics.csv` (never over an existing file, never through a
    /// symlink), which appears with its header (a kill right after its creation left an
    /// empty file).
    pub fn create(run: &Folder, columns: &[&'static str]) -> Result<MetricsCsv> {
        Ok(MetricsCsv {
            out: run.append_new(METRICS_CSV, &header(columns))?,
            columns: columns.to_vec(),
        })
    }

    /// Reopens the run's `metrics.csv` to continue it at iteration `itr`: rows of `itr` and
    /// later (an iteration that was logged but not checkpointed) are dropped, atomically.
    /// The header must be `columns'`. One that links elsewhere is neither read nor shown.
    pub fn resume(run: &Folder, columns: &[&'static str], itr: usize) -> Result<MetricsCsv> {
        let path = &run.join(METRICS_CSV);
        let Some(text) = run.read(METRICS_CSV, crate::input_file::MAX_INPUT_BYTES)? else {
            if itr == 0 {
                // Stopped before the file was made.
                return MetricsCsv::create(run, columns);
            }
            return Err(Error::bad_file(path, "(file)", "no such file"));
        };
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
        let mut kept_itrs = Vec::new();
        for line in text[want.len()..].split_inclusive(|&b| b == b'\n') {
            // A row cut by a stop has no newline; keep only whole rows of done iterations.
            if line.last() != Some(&b'\n') {
                continue;
            }
            let cells = parse_records(&String::from_utf8_lossy(line), path)?;
            let Some(cells) = cells.first() else { continue };
            let itr_of: Option<usize> = cells.first().and_then(|c| c.parse().ok());
            if let Some(r) = itr_of.filter(|&r| r < itr && cells.len() == columns.len() + 1) {
                kept.extend_from_slice(line);
                kept_itrs.push(r);
            }
        }
        // Each row lands before the checkpoint that counts it: rows 0..itr, each once, in
        // order, are all there, or the file was changed since.
        if !kept_itrs.iter().copied().eq(0..itr) {
            return Err(Error::BadFile {
                path: path.to_path_buf(),
                field: "rows".into(),
                message: format!(
                    "expected the rows of iterations 0 to {} (each once, in order) that the \
                     checkpoint says were logged, found {} rows of them: the file was changed \
                     after the run wrote it",
                    itr.saturating_sub(1),
                    kept_itrs.len()
                ),
            });
        }
        if kept != text {
            run.write(METRICS_CSV, &kept)?;
        }
        Ok(MetricsCsv {
            out: run.append_end(METRICS_CSV)?,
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A resume at iteration 3 takes a file whose rows are iterations 0, 1 and 2 (a later,
    /// unchecked row dropped), and refuses one that lost, repeated or reordered a row, or
    /// that is gone.
    #[test]
    fn a_resume_refuses_rows_changed_since_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("metrics.csv");
        let run = &Folder::open(dir.path()).unwrap();
        let columns = ["a"];
        let write = |rows: &[usize]| {
            let mut text = String::from("itr,a\n");
            for r in rows {
                text += &format!("{r},1.5\n");
            }
            std::fs::write(&path, text).unwrap();
        };
        write(&[0, 1, 2, 3]);
        assert!(MetricsCsv::resume(run, &columns, 3).is_ok());
        let kept = std::fs::read_to_string(&path).unwrap();
        assert_eq!(kept, "itr,a\n0,1.5\n1,1.5\n2,1.5\n");
        for rows in [&[0, 1][..], &[0, 1, 1, 2], &[0, 2, 1], &[1, 2]] {
            write(rows);
            let e = MetricsCsv::resume(run, &columns, 3).err().expect("refused");
            assert!(e.to_string().contains("rows"), "{rows:?}: {e}");
        }
        std::fs::remove_file(&path).unwrap();
        assert!(MetricsCsv::resume(run, &columns, 3).is_err());
        assert!(MetricsCsv::resume(run, &columns, 0).is_ok());
    }
}
