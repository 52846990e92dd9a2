//! Output files that survive any stop: atomic replacement (temp file, fsync, rename), folders
//! created exclusively, files created without following symlinks, appends of whole records.
use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// How many numbered suffixes (`_1`, `_2`, ...) an exclusive folder name tries before giving up.
const MAX_SUFFIX: usize = 1000;

/// An I/O error on `path`, with a full disk said plainly (the usual cause, and what to fix).
pub fn io_error(path: &Path, e: &std::io::Error) -> Error {
    let message = match e.raw_os_error() {
        Some(28) => "no space left on device (earlier copies of this file are intact)".to_string(),
        Some(122) => "disk quota exceeded (earlier copies of this file are intact)".to_string(),
        _ => e.to_string(),
    };
    Error::Io {
        path: path.to_path_buf(),
        message,
    }
}

/// Opens a new file for writing: fails if anything, a symlink included, is already at `path`.
pub fn create_new(path: &Path) -> Result<File> {
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(O_NOFOLLOW | O_CLOEXEC)
        .open(path)
        .map_err(|e| io_error(path, &e))
}

// From libc: the values differ between architectures (aarch64's O_NOFOLLOW is x86's
// O_LARGEFILE), and a wrong one would follow a planted symlink silently.
use libc::{O_CLOEXEC, O_NOFOLLOW};

/// A temporary name beside `path` that keeps its extension (plotters and ffmpeg choose the
/// format by it) and is unique to this process and call.
pub fn temp_beside(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    path.with_file_name(temp_name(&name))
}

/// The temporary name beside a file called `name` (`temp_beside`'s).
pub fn temp_name(name: &str) -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let (stem, ext) = match name.rsplit_once('.') {
        Some((s, e)) if !s.is_empty() => (s.to_string(), format!(".{e}")),
        _ => (name.to_string(), String::new()),
    };
    format!(".{stem}.tmp{}_{n}{ext}", std::process::id())
}

fn sync_dir(dir: &Path) {
    // Makes the rename itself durable; a folder that cannot be opened (odd file systems) only
    // loses that guarantee against power loss, never the file's contents.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

fn parent_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Replaces `path` with `bytes` atomically: a stop at any moment leaves the old file or the
/// new one, never a truncated mix. A symlink at `path` is replaced, not followed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = create_new(tmp)?;
        f.write_all(bytes).map_err(|e| io_error(path, &e))
    })
}

/// As `write_atomic`, for writers that want a path (plotters, ffmpeg): `write` fills the
/// temporary file it is given, which is then fsynced and renamed onto `path`.
pub fn write_atomic_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_beside(path);
    write(&tmp)
        .and_then(|()| commit(&tmp, path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
}

/// Puts a complete temporary file (from `temp_beside(path)`) in place: fsync, rename over
/// `path`, fsync the folder.
pub fn commit(tmp: &Path, path: &Path) -> Result<()> {
    let f = File::open(tmp).map_err(|e| io_error(path, &e))?;
    f.sync_all().map_err(|e| io_error(path, &e))?;
    std::fs::rename(tmp, path).map_err(|e| io_error(path, &e))?;
    sync_dir(parent_of(path));
    Ok(())
}

/// Creates `<parent>/<name>` as a new folder, never one that exists: when `name` is taken it
/// tries `<name>_1`, `<name>_2`, ... Returns the folder made.
pub fn create_dir_exclusive(parent: &Path, name: &str) -> Result<PathBuf> {
    if name.is_empty() || name.contains('/') || name == "." || name == ".." {
        return Err(Error::Config {
            name: "logdir".into(),
            message: format!("folder name {name:?} must be one plain path component"),
        });
    }
    std::fs::create_dir_all(parent).map_err(|e| io_error(parent, &e))?;
    for i in 0..MAX_SUFFIX {
        let candidate = if i == 0 {
            parent.join(name)
        } else {
            parent.join(format!("{name}_{i}"))
        };
        match std::fs::create_dir(&candidate) {
            Ok(()) => return Ok(candidate),
            Err(e) if e.kind() == ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io_error(&candidate, &e)),
        }
    }
    Err(Error::Io {
        path: parent.join(name),
        message: format!("{MAX_SUFFIX} folders of this name exist already"),
    })
}

/// A file that only grows by whole records: each `append` either lands completely or, on a
/// write error such as a full disk, is cut back so the file ends at the previous record.
pub struct AppendLog {
    path: PathBuf,
    file: File,
    len: u64,
}

impl AppendLog {
    /// Creates a new log file that appears holding `first` (its header) whole: written to a
    /// temporary file and synced, then linked into place, which fails if `path` exists (a
    /// planted symlink included), so a stop at any moment leaves it absent or valid, never
    /// empty. Then opened for appending: after a cut-back the next record lands at the new
    /// end, not after a hole.
    pub fn create(path: &Path, first: &[u8]) -> Result<AppendLog> {
        let tmp = temp_beside(path);
        let made = create_new(&tmp)
            .and_then(|mut f| {
                f.write_all(first)
                    .and_then(|()| f.sync_all())
                    .map_err(|e| io_error(path, &e))
            })
            .and_then(|()| std::fs::hard_link(&tmp, path).map_err(|e| io_error(path, &e)));
        let _ = std::fs::remove_file(&tmp);
        made?;
        sync_dir(parent_of(path));
        AppendLog::open_end(path)
    }

    /// Opens an existing log (a resumed run's) to append after its last byte.
    pub fn open_end(path: &Path) -> Result<AppendLog> {
        let file = OpenOptions::new()
            .append(true)
            .custom_flags(O_NOFOLLOW | O_CLOEXEC)
            .open(path)
            .map_err(|e| io_error(path, &e))?;
        AppendLog::from_file(file, path.to_path_buf())
    }

    /// A log over `file`, open for appending, named `path` in messages.
    pub fn from_file(file: File, path: PathBuf) -> Result<AppendLog> {
        let len = file.metadata().map_err(|e| io_error(&path, &e))?.len();
        Ok(AppendLog { path, file, len })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one record and syncs it to disk.
    pub fn append(&mut self, record: &[u8]) -> Result<()> {
        let written = self
            .file
            .write_all(record)
            .and_then(|()| self.file.sync_data());
        match written {
            Ok(()) => {
                self.len += record.len() as u64;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.len);
                Err(io_error(&self.path, &e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_appears_with_its_first_record_and_never_over_a_file_or_symlink() {
        let dir = std::env::temp_dir().join(format!("mjil-create-with-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("metrics.csv");
        let mut log = AppendLog::create(&path, b"a,b\n").unwrap();
        log.append(b"1,2\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
        assert!(AppendLog::create(&path, b"x\n").is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n1,2\n");
        let link = dir.join("link.csv");
        std::os::unix::fs::symlink(dir.join("elsewhere.csv"), &link).unwrap();
        assert!(AppendLog::create(&link, b"x\n").is_err());
        assert!(!dir.join("elsewhere.csv").exists());
        // No temporary file is left beside them.
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_cut_back_append_leaves_no_hole() {
        let dir = std::env::temp_dir().join(format!("mjil-append-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.csv");
        let mut log = AppendLog::create(&path, b"a,b\n").unwrap();
        // As a failed write leaves it: a partial record, then the cut back to the last whole one.
        use std::io::Write;
        log.file.write_all(b"1,").unwrap();
        log.file.set_len(log.len).unwrap();
        log.append(b"2,3\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"a,b\n2,3\n");
        assert!(
            AppendLog::create(&path, b"x\n").is_err(),
            "an existing file is never reused"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_existing_log_behind_a_symlink_is_not_opened() {
        // O_NOFOLLOW is what refuses it (create_new's O_EXCL would refuse any existing path):
        // with the wrong architecture's value the symlink would be followed and appended to.
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("precious.txt");
        std::fs::write(&target, "keep me").unwrap();
        let link = dir.path().join("metrics.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let err = AppendLog::open_end(&link)
            .err()
            .expect("the symlink was followed");
        assert!(err.to_string().contains("metrics.csv"), "{err}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
    }

    #[test]
    fn temp_names_keep_the_extension_and_differ() {
        let a = temp_beside(Path::new("/x/sweep.png"));
        let b = temp_beside(Path::new("/x/sweep.png"));
        assert_ne!(a, b);
        assert_eq!(a.extension().unwrap(), "png");
        assert_eq!(a.parent().unwrap(), Path::new("/x"));
        assert!(
            a.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with(".sweep.tmp")
        );
    }
}
