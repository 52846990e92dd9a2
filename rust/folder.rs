//! A run's folder held open for the run's life: its lock, and every file the run creates,
//! replaces, reads or removes there, named relative to the open folder and never through a
//! symlink. A path swapped after the folder was opened (the folder renamed, a parent replaced
//! by a link) cannot redirect a write or a delete, and a link planted at a file's name is
//! replaced or removed itself, never followed.
use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use libc::{O_CLOEXEC, O_DIRECTORY, O_NOFOLLOW, O_NONBLOCK};

use crate::error::{Error, Result};
use crate::outputs::{AppendLog, io_error, temp_name};

/// An open folder: its descriptor, and the path it was opened by (for messages).
#[derive(Debug)]
pub struct Folder {
    dir: File,
    shown: PathBuf,
}

impl Folder {
    /// Opens the folder at `path` (the path may pass through links: it is the user's).
    pub fn open(path: &Path) -> Result<Folder> {
        let dir = OpenOptions::new()
            .read(true)
            .custom_flags(O_DIRECTORY | O_CLOEXEC)
            .open(path)
            .map_err(|e| io_error(path, &e))?;
        Ok(Folder {
            dir,
            shown: path.to_path_buf(),
        })
    }

    /// The path the folder was opened by.
    pub fn path(&self) -> &Path {
        &self.shown
    }

    /// `name` in the folder, as messages show it.
    pub fn join(&self, name: &str) -> PathBuf {
        self.shown.join(name)
    }

    /// `name` resolved through the open folder's descriptor: the kernel's `/proc/self/fd`
    /// link is the folder itself, whatever its path has become, so this names what
    /// `openat(fd, name)` would. Also the path handed to writers that want one (ffmpeg).
    pub fn at(&self, name: &str) -> PathBuf {
        assert!(
            !name.is_empty() && !name.contains('/') && name != "." && name != "..",
            "{name:?} is not one file name"
        );
        PathBuf::from(format!("/proc/self/fd/{}/{name}", self.dir.as_raw_fd()))
    }

    /// The subfolder `name` (made first when `create`), `None` when it is missing. Anything
    /// else at its name (a symlink to another folder, a file) is refused: a run writes,
    /// reads and deletes only inside its own folder.
    pub fn sub(&self, name: &str, create: bool) -> Result<Option<Folder>> {
        let (at, shown) = (self.at(name), self.join(name));
        if create {
            match std::fs::create_dir(&at) {
                Ok(()) => self.sync(),
                Err(e) if e.kind() == ErrorKind::AlreadyExists => {}
                Err(e) => return Err(io_error(&shown, &e)),
            }
        }
        let opened = OpenOptions::new()
            .read(true)
            .custom_flags(O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC)
            .open(&at);
        match opened {
            Ok(dir) => Ok(Some(Folder { dir, shown })),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) if matches!(e.raw_os_error(), Some(libc::ELOOP | libc::ENOTDIR)) => {
                let what = match self.kind(name) {
                    Ok(Some(t)) if t.is_symlink() => "symlink",
                    _ => "file",
                };
                Err(Error::BadFile {
                    path: shown,
                    field: "(kind)".into(),
                    message: format!(
                        "is a {what}, not a folder of the run's own: mjil writes, reads and \
                         deletes a run's files only inside the run's folder (remove it to \
                         start over)"
                    ),
                })
            }
            Err(e) => Err(io_error(&shown, &e)),
        }
    }

    /// What is at `name` (a link not followed), `None` when nothing is.
    pub fn kind(&self, name: &str) -> Result<Option<std::fs::FileType>> {
        match std::fs::symlink_metadata(self.at(name)) {
            Ok(m) => Ok(Some(m.file_type())),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_error(&self.join(name), &e)),
        }
    }

    /// Whether something (a link included) is at `name`.
    pub fn has(&self, name: &str) -> bool {
        matches!(self.kind(name), Ok(Some(_)))
    }

    /// The names in the folder, `.`/`..` aside.
    pub fn names(&self) -> Result<Vec<String>> {
        let here = PathBuf::from(format!("/proc/self/fd/{}", self.dir.as_raw_fd()));
        let entries = std::fs::read_dir(&here).map_err(|e| io_error(&self.shown, &e))?;
        Ok(entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect())
    }

    /// The run's own regular file `name`, at most `limit` bytes; `None` when it is missing.
    /// A symlink is refused unread (its target is never shown), as is a FIFO or a device.
    pub fn read(&self, name: &str, limit: u64) -> Result<Option<Vec<u8>>> {
        match self.open_own(name)? {
            Some(f) => crate::input_file::read_open(f, &self.join(name), limit).map(Some),
            None => Ok(None),
        }
    }

    /// A path through the folder's descriptor (`at`) as messages show it; any other path as
    /// it is.
    pub fn shown_of(&self, path: PathBuf) -> PathBuf {
        let fd = format!("/proc/self/fd/{}", self.dir.as_raw_fd());
        match path.strip_prefix(&fd) {
            Ok(rest) => self.shown.join(rest),
            Err(_) => path,
        }
    }

    /// `name` opened for reading without following a link (refused as such); `None` when
    /// missing.
    pub fn open_own(&self, name: &str) -> Result<Option<File>> {
        let shown = self.join(name);
        let opened = OpenOptions::new()
            .read(true)
            .custom_flags(O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC)
            .open(self.at(name));
        match opened {
            Ok(f) => Ok(Some(f)),
            Err(e) if e.kind() == ErrorKind::NotFound => Ok(None),
            Err(e) if e.raw_os_error() == Some(libc::ELOOP) => Err(Error::BadFile {
                path: shown,
                field: "(file)".into(),
                message: "is a symlink: a run reads and rewrites only its own files".into(),
            }),
            Err(e) => Err(io_error(&shown, &e)),
        }
    }

    /// Replaces `name` with `bytes` atomically (temp file, fsync, rename, fsync of the
    /// folder): a stop at any moment leaves the old file or the new one. A link at `name` is
    /// replaced, not followed.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        self.write_with(name, |tmp| {
            let mut f = create_new(tmp, &self.join(name))?;
            f.write_all(bytes)
                .map_err(|e| io_error(&self.join(name), &e))
        })
    }

    /// As `write`, for writers that want a path: `write` fills the temporary file whose
    /// path (through the folder's descriptor) it is given.
    pub fn write_with(&self, name: &str, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        let tmp = self.at(&temp_name(name));
        let shown = self.join(name);
        let put = || -> Result<()> {
            let f = File::open(&tmp).map_err(|e| io_error(&shown, &e))?;
            f.sync_all().map_err(|e| io_error(&shown, &e))?;
            std::fs::rename(&tmp, self.at(name)).map_err(|e| io_error(&shown, &e))?;
            self.sync();
            Ok(())
        };
        write(&tmp).and_then(|()| put()).inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
    }

    /// Removes `name` (a link itself, never its target); nothing there is no error.
    pub fn remove(&self, name: &str) -> Result<()> {
        match std::fs::remove_file(self.at(name)) {
            Err(e) if e.kind() != ErrorKind::NotFound => Err(io_error(&self.join(name), &e)),
            _ => Ok(()),
        }
    }

    /// A new log `name` that appears holding `first` whole (`AppendLog::create`).
    pub fn append_new(&self, name: &str, first: &[u8]) -> Result<AppendLog> {
        let shown = self.join(name);
        let tmp = self.at(&temp_name(name));
        let made = create_new(&tmp, &shown)
            .and_then(|mut f| {
                f.write_all(first)
                    .and_then(|()| f.sync_all())
                    .map_err(|e| io_error(&shown, &e))
            })
            .and_then(|()| {
                std::fs::hard_link(&tmp, self.at(name)).map_err(|e| io_error(&shown, &e))
            });
        let _ = std::fs::remove_file(&tmp);
        made?;
        self.sync();
        self.append_end(name)
    }

    /// The existing log `name`, to append after its last byte; a link is refused.
    pub fn append_end(&self, name: &str) -> Result<AppendLog> {
        let shown = self.join(name);
        let file = OpenOptions::new()
            .append(true)
            .custom_flags(O_NOFOLLOW | O_CLOEXEC)
            .open(self.at(name))
            .map_err(|e| io_error(&shown, &e))?;
        AppendLog::from_file(file, shown)
    }

    /// Makes renames and creations in the folder durable (a file system that cannot sync a
    /// folder only loses that guarantee against power loss, never a file's contents).
    fn sync(&self) {
        let _ = self.dir.sync_all();
    }

    /// Locks the folder for as long as the value lives: one writer per folder. A `flock` on
    /// the folder itself, so no lock file is left behind and a killed holder's lock is gone
    /// with it; a second holder is refused naming the first's process.
    pub fn lock(self) -> Result<Folder> {
        match self.dir.try_lock() {
            Ok(()) => Ok(self),
            Err(std::fs::TryLockError::WouldBlock) => Err(Error::Busy {
                path: self.shown.clone(),
                holder: holder_words(lock_holder(&self.dir)),
            }),
            Err(std::fs::TryLockError::Error(e)) => Err(io_error(&self.shown, &e)),
        }
    }
}

/// Lets the child `cmd` starts (ffmpeg) open `paths` named through a folder's descriptor
/// (`Folder::at`): the child's `/proc/self/fd/N` must be the same folder, so each such `N`
/// stays open across its exec (every descriptor here is opened close-on-exec).
pub fn pass_to_child(cmd: &mut std::process::Command, paths: &[&Path]) {
    use std::os::unix::process::CommandExt;
    let mut fds: Vec<libc::c_int> = paths
        .iter()
        .filter_map(|p| {
            let rest = p.to_str()?.strip_prefix("/proc/self/fd/")?;
            rest.split('/').next()?.parse().ok()
        })
        .collect();
    fds.sort_unstable();
    fds.dedup();
    if fds.is_empty() {
        return;
    }
    // SAFETY: the closure runs in the forked child before exec; it only reads the moved
    // list (no allocation) and calls fcntl, which is async-signal-safe. A descriptor that is
    // not open gives -1 and is left alone (the child's open then fails, naming the file).
    unsafe {
        cmd.pre_exec(move || {
            for &fd in &fds {
                let flags = libc::fcntl(fd, libc::F_GETFD);
                if flags >= 0 {
                    libc::fcntl(fd, libc::F_SETFD, flags & !libc::FD_CLOEXEC);
                }
            }
            Ok(())
        });
    }
}

/// Where an output file goes: a path (figures, exports), or a name in a run's open folder.
#[derive(Clone, Copy)]
pub enum Dest<'a> {
    Path(&'a Path),
    In(&'a Folder, &'a str),
}

impl Dest<'_> {
    /// The file as messages name it.
    pub fn shown(&self) -> PathBuf {
        match self {
            Dest::Path(p) => p.to_path_buf(),
            Dest::In(f, name) => f.join(name),
        }
    }

    /// Replaces the file with `bytes` atomically.
    pub fn write(&self, bytes: &[u8]) -> Result<()> {
        match self {
            Dest::Path(p) => crate::outputs::write_atomic(p, bytes),
            Dest::In(f, name) => f.write(name, bytes),
        }
    }
}

/// A new file at `at` for writing: fails if anything, a symlink included, is there.
fn create_new(at: &Path, shown: &Path) -> Result<File> {
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(O_NOFOLLOW | O_CLOEXEC)
        .open(at)
        .map_err(|e| io_error(shown, &e))
}

/// Locks the folder at `dir` for the value's life (`Folder::lock`).
pub fn lock_folder(dir: &Path) -> Result<Folder> {
    Folder::open(dir)?.lock()
}

/// Who holds the lock on `dir`, in words (`process 1234`), for a message.
pub fn folder_holder(dir: &Path) -> String {
    holder_words(File::open(dir).ok().as_ref().and_then(lock_holder))
}

fn holder_words(pid: Option<u32>) -> String {
    pid.map_or_else(
        || "another mjil process".to_string(),
        |pid| format!("process {pid}"),
    )
}

/// The process holding a `flock` on `f`'s inode, from `/proc/locks` (Linux's list of every
/// lock: `1: FLOCK  ADVISORY  WRITE <pid> <major>:<minor>:<inode> 0 EOF`, numbers in hex but
/// the inode).
fn lock_holder(f: &File) -> Option<u32> {
    use std::os::unix::fs::MetadataExt;
    let meta = f.metadata().ok()?;
    let dev = meta.dev();
    let major = ((dev >> 8) & 0xfff) | ((dev >> 32) & !0xfff);
    let minor = (dev & 0xff) | ((dev >> 12) & !0xff);
    let id = format!("{major:02x}:{minor:02x}:{}", meta.ino());
    let locks = std::fs::read_to_string("/proc/locks").ok()?;
    locks.lines().find_map(|line| {
        let fields: Vec<&str> = line.split_whitespace().collect();
        // A waiter's line has "->" after the number; the holder's does not.
        (fields.get(1) == Some(&"FLOCK") && fields.get(5) == Some(&id.as_str()))
            .then(|| fields.get(4)?.parse().ok())
            .flatten()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_locked_folder_is_refused_naming_the_holder_and_free_once_it_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let held = lock_folder(dir.path()).unwrap();
        let err = lock_folder(dir.path()).unwrap_err().to_string();
        assert!(
            err.contains(&format!("process {}", std::process::id())),
            "{err}"
        );
        drop(held);
        lock_folder(dir.path()).expect("free once the holder is gone");
    }

    #[test]
    fn writes_reads_and_removes_stay_in_the_folder_it_was_opened_as() {
        let root = tempfile::tempdir().unwrap();
        let (run, moved, other) = (
            root.path().join("run"),
            root.path().join("moved"),
            root.path().join("other"),
        );
        std::fs::create_dir(&run).unwrap();
        std::fs::create_dir(&other).unwrap();
        std::fs::write(other.join("precious"), "keep me").unwrap();
        let folder = Folder::open(&run).unwrap();
        // The folder renamed and its old path made a link to another folder: writes and
        // removes still land in the folder opened.
        std::fs::rename(&run, &moved).unwrap();
        std::os::unix::fs::symlink(&other, &run).unwrap();
        folder.write("a.txt", b"1").unwrap();
        folder.remove("precious").unwrap();
        assert_eq!(std::fs::read(moved.join("a.txt")).unwrap(), b"1");
        assert!(!other.join("a.txt").exists());
        assert_eq!(
            std::fs::read_to_string(other.join("precious")).unwrap(),
            "keep me"
        );
        // A link planted at a file's name: read refused unread, write replaces the link,
        // remove removes the link.
        std::os::unix::fs::symlink(other.join("precious"), moved.join("b.txt")).unwrap();
        let err = folder.read("b.txt", 100).unwrap_err().to_string();
        assert!(
            err.contains("is a symlink") && !err.contains("keep me"),
            "{err}"
        );
        folder.remove("b.txt").unwrap();
        std::os::unix::fs::symlink(other.join("precious"), moved.join("b.txt")).unwrap();
        folder.write("b.txt", b"2").unwrap();
        assert_eq!(std::fs::read(moved.join("b.txt")).unwrap(), b"2");
        assert_eq!(
            std::fs::read_to_string(other.join("precious")).unwrap(),
            "keep me"
        );
        assert!(folder.append_new("c.csv", b"x\n").is_ok());
        std::os::unix::fs::symlink(other.join("precious"), moved.join("d.csv")).unwrap();
        assert!(folder.append_end("d.csv").is_err());
        assert!(folder.append_new("d.csv", b"x\n").is_err());
        // A subfolder that is a link is refused, never written through.
        std::os::unix::fs::symlink(&other, moved.join("checkpoint")).unwrap();
        let err = folder.sub("checkpoint", true).unwrap_err().to_string();
        assert!(err.contains("is a symlink"), "{err}");
        assert_eq!(folder.read("missing", 10).unwrap(), None);
        let mut names = folder.names().unwrap();
        names.sort();
        assert_eq!(names, ["a.txt", "b.txt", "c.csv", "checkpoint", "d.csv"]);
        assert_eq!(std::fs::read_dir(&other).unwrap().count(), 1);
    }
}
