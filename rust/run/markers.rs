//! A run folder's checkpoint markers, what every algorithm's `--resume` reads first: the
//! checkpoint folder (the run's own, never through a symlink), and the `complete` marker a
//! finished run keeps in place of its state.
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::outputs::write_atomic;

/// The checkpoint's folder inside the log folder.
pub const DIR: &str = "checkpoint";
/// The checkpoint's state file (BC/DAgger's and the off-policy loop's alike).
pub const STATE: &str = "state.safetensors";

/// The run's checkpoint folder, made when `create` and missing. Anything else at its name (a
/// symlink to another folder, a file) is refused: a run writes and deletes only inside its
/// own folder, and reads its state from there alone.
pub fn own_dir(logdir: &Path, create: bool) -> Result<PathBuf> {
    let dir = logdir.join(DIR);
    match std::fs::symlink_metadata(&dir) {
        Ok(m) if m.file_type().is_dir() => Ok(dir),
        Ok(m) => Err(Error::BadFile {
            path: dir,
            field: "(kind)".into(),
            message: format!(
                "is a {}, not a folder of the run's own: mjil writes, reads and deletes a run's \
                 checkpoint only inside the run's folder (remove it to start the run over)",
                if m.file_type().is_symlink() {
                    "symlink"
                } else {
                    "file"
                }
            ),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if create {
                std::fs::create_dir(&dir).map_err(|e| Error::io(&dir, e))?;
            }
            Ok(dir)
        }
        Err(e) => Err(Error::io(&dir, e)),
    }
}

/// The marker of a finished run: its iteration count, all a resume needs to know.
const COMPLETE: &str = "complete";

/// A run that finished all its `n_iter` iterations keeps only the marker: the state and the
/// DAgger paths (megabytes: a default Ant DAgger run's are 4.2 MB) or SAC's replay chunks would
/// otherwise stay in every log folder, and in the homework's submission. The marker is written first, so a stop
/// in between leaves a run that still reads as finished.
pub fn finish(logdir: &Path, n_iter: usize) -> Result<()> {
    // A run whose only checkpoint would have been its last (SAC with one evaluation) has none.
    let dir = own_dir(logdir, true)?;
    write_atomic(&dir.join(COMPLETE), format!("{n_iter}\n").as_bytes())?;
    for entry in std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .flatten()
    {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        // Everything but the marker: the state and what it refers to (DAgger's paths, SAC's
        // replay chunks).
        if name != COMPLETE {
            std::fs::remove_file(entry.path()).map_err(|e| Error::io(entry.path(), e))?;
        }
    }
    Ok(())
}

/// Whether the run finished (`finish` wrote its marker) all its `total` iterations (or steps),
/// its metrics.csv holding `rows` rows: a marker of another count, or a finished run with
/// fewer rows, is refused (a marker is no proof of its own).
pub fn finished_run(logdir: &Path, total: usize, rows: usize) -> Result<bool> {
    let Some(n) = finished(logdir)? else {
        return Ok(false);
    };
    let path = logdir.join(DIR).join(COMPLETE);
    if n != total {
        return Err(Error::BadFile {
            path,
            field: "(contents)".into(),
            message: format!("says {n} were done; the run's settings have {total}"),
        });
    }
    let csv = logdir.join("metrics.csv");
    let have = logged_rows(logdir);
    if have < rows {
        return Err(Error::BadFile {
            path: csv,
            field: "rows".into(),
            message: format!(
                "holds {have} rows, but {} says the run finished all {rows}",
                path.display()
            ),
        });
    }
    Ok(true)
}

/// The rows of the run's metrics.csv past its header (none when it cannot be read).
fn logged_rows(logdir: &Path) -> usize {
    crate::input_file::read_input(&logdir.join("metrics.csv"))
        .map_or(0, |t| t.split(|&b| b == b'\n').count().saturating_sub(2))
}

/// The iterations of a finished run (`finish`), `None` for one that stopped before its end.
/// A resume's first look at the checkpoint: a folder whose checkpoint is gone (neither the
/// marker nor a state) although it logged rows that a checkpoint followed is refused rather
/// than trained again from scratch over its rows.
pub fn finished(logdir: &Path) -> Result<Option<usize>> {
    let dir = own_dir(logdir, false)?;
    let path = dir.join(COMPLETE);
    match std::fs::read_to_string(&path) {
        Ok(text) => text.trim().parse().map(Some).map_err(|_| Error::BadFile {
            path: path.clone(),
            field: "(contents)".into(),
            message: format!("expected a number of iterations, found {:?}", text.trim()),
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            // The first checkpoint follows the first row; one row may be a run stopped between.
            let rows = logged_rows(logdir);
            if rows >= 2 && !dir.join(STATE).exists() {
                return Err(Error::BadFile {
                    path: dir,
                    field: "(contents)".into(),
                    message: format!(
                        "holds neither {COMPLETE} nor {STATE}, but metrics.csv has {rows} rows: \
                         the run's checkpoint was removed, and a resume would train it again \
                         from scratch over them; start a new run instead"
                    ),
                });
            }
            Ok(None)
        }
        Err(e) => Err(Error::io(&path, e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The marker of a finished run is taken only with the run's own count and all its rows.
    #[test]
    fn a_finished_marker_must_match_the_run() {
        let dir = tempfile::tempdir().unwrap();
        let logdir = dir.path();
        std::fs::write(logdir.join("metrics.csv"), "itr,a\n0,1\n1,1\n").unwrap();
        finish(logdir, 600).unwrap();
        assert!(finished_run(logdir, 600, 2).unwrap());
        let e = finished_run(logdir, 20_000, 2).unwrap_err().to_string();
        assert!(e.contains("says 600 were done"), "{e}");
        let e = finished_run(logdir, 600, 3).unwrap_err().to_string();
        assert!(e.contains("holds 2 rows"), "{e}");
    }
}
