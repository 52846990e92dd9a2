//! A run folder's checkpoint markers, what every algorithm's `--resume` reads first: the
//! checkpoint folder (the run's own, never through a symlink), and the `complete` marker a
//! finished run keeps in place of its state.
use crate::error::{Error, Result};
use crate::folder::Folder;

/// The checkpoint's folder inside the log folder.
pub const DIR: &str = "checkpoint";
/// The checkpoint's state file (BC/DAgger's and the off-policy loop's alike).
pub const STATE: &str = "state.safetensors";

/// The run's checkpoint folder, made when `create` and missing (`None` when missing and not
/// made). Anything else at its name (a symlink to another folder, a file) is refused: a run
/// writes and deletes only inside its own folder, and reads its state from there alone.
pub fn own_dir(run: &Folder, create: bool) -> Result<Option<Folder>> {
    run.sub(DIR, create)
}

/// The checkpoint folder, made when missing.
pub fn made_dir(run: &Folder) -> Result<Folder> {
    Ok(own_dir(run, true)?.expect("made when missing"))
}

/// The marker of a finished run: its iteration count, all a resume needs to know.
const COMPLETE: &str = "complete";

/// A run that finished all its `n_iter` iterations keeps only the marker: the state and the
/// DAgger paths (megabytes: a default Ant DAgger run's are 4.2 MB) or SAC's replay chunks would
/// otherwise stay in every log folder, and in the homework's submission. The marker is written first, so a stop
/// in between leaves a run that still reads as finished.
pub fn finish(run: &Folder, n_iter: usize) -> Result<()> {
    // A run whose only checkpoint would have been its last (SAC with one evaluation) has none.
    let dir = made_dir(run)?;
    dir.write(COMPLETE, format!("{n_iter}\n").as_bytes())?;
    clear_but_marker(&dir)
}

/// Removes everything in the checkpoint folder but the marker: the state and what it refers
/// to (DAgger's paths, SAC's replay chunks); a link among them is removed itself, never
/// followed.
fn clear_but_marker(dir: &Folder) -> Result<()> {
    for name in dir.names()? {
        if name != COMPLETE {
            dir.remove(&name)?;
        }
    }
    Ok(())
}

/// Whether the run finished (`finish` wrote its marker) all its `total` iterations (or steps),
/// its metrics.csv holding `rows` rows: a marker of another count, or a finished run with
/// fewer rows, is refused (a marker is no proof of its own).
pub fn finished_run(run: &Folder, total: usize, rows: usize) -> Result<bool> {
    let Some(n) = finished(run)? else {
        return Ok(false);
    };
    let path = run.join(DIR).join(COMPLETE);
    if n != total {
        return Err(Error::BadFile {
            path,
            field: "(contents)".into(),
            message: format!("says {n} were done; the run's settings have {total}"),
        });
    }
    let have = logged_rows(run);
    if have < rows {
        return Err(Error::BadFile {
            path: run.join("metrics.csv"),
            field: "rows".into(),
            message: format!(
                "holds {have} rows, but {} says the run finished all {rows}",
                path.display()
            ),
        });
    }
    // A stop between `finish`'s marker and its cleanup left the state beside it: done now.
    if let Some(dir) = own_dir(run, false)? {
        clear_but_marker(&dir)?;
    }
    Ok(true)
}

/// The rows of the run's metrics.csv past its header (none when it cannot be read).
fn logged_rows(run: &Folder) -> usize {
    match run.read("metrics.csv", crate::input_file::MAX_INPUT_BYTES) {
        Ok(Some(t)) => t.split(|&b| b == b'\n').count().saturating_sub(2),
        _ => 0,
    }
}

/// The iterations of a finished run (`finish`), `None` for one that stopped before its end.
/// A resume's first look at the checkpoint: a folder whose checkpoint is gone (neither the
/// marker nor a state) although it logged rows that a checkpoint followed is refused rather
/// than trained again from scratch over its rows.
pub fn finished(run: &Folder) -> Result<Option<usize>> {
    let dir = own_dir(run, false)?;
    let marker = match &dir {
        Some(d) => d.read(COMPLETE, 64)?,
        None => None,
    };
    if let Some(raw) = marker {
        let text = String::from_utf8_lossy(&raw);
        return text.trim().parse().map(Some).map_err(|_| Error::BadFile {
            path: run.join(DIR).join(COMPLETE),
            field: "(contents)".into(),
            message: format!("expected a number of iterations, found {:?}", text.trim()),
        });
    }
    // The first checkpoint follows the first row; one row may be a run stopped between.
    let rows = logged_rows(run);
    if rows >= 2 && !dir.as_ref().is_some_and(|d| d.has(STATE)) {
        return Err(Error::BadFile {
            path: run.join(DIR),
            field: "(contents)".into(),
            message: format!(
                "holds neither {COMPLETE} nor {STATE}, but metrics.csv has {rows} rows: the \
                 run's checkpoint was removed, and a resume would train it again from scratch \
                 over them; start a new run instead"
            ),
        });
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The marker of a finished run is taken only with the run's own count and all its rows.
    #[test]
    fn a_finished_marker_must_match_the_run() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("metrics.csv"), "itr,a\n0,1\n1,1\n").unwrap();
        let logdir = &Folder::open(dir.path()).unwrap();
        finish(logdir, 600).unwrap();
        assert!(finished_run(logdir, 600, 2).unwrap());
        let e = finished_run(logdir, 20_000, 2).unwrap_err().to_string();
        assert!(e.contains("says 600 were done"), "{e}");
        let e = finished_run(logdir, 600, 3).unwrap_err().to_string();
        assert!(e.contains("holds 2 rows"), "{e}");
    }
}
