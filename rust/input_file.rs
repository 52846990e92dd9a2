//! Every input file mjil reads itself (policy and actor files, checkpoints, replay chunks,
//! metrics and event files of a run) through one bounded reader: a regular file only (a FIFO,
//! a device or a folder is refused at once, by kind, without blocking), and never more than
//! the limit read, whatever `stat` says.
use std::fs::{File, OpenOptions};
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::Path;

use crate::error::{Error, Result};

/// The most bytes one input file may hold: the pickles' limit too (declared in the bindings,
/// which hand it to their Python helper).
pub use mjil_bindings::python::MAX_INPUT_BYTES;

/// What kind of thing `path` is, for a refusal.
fn kind(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "a folder"
    } else if t.is_fifo() {
        "a FIFO (named pipe)"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

fn refused(path: &Path, message: String) -> Error {
    Error::BadFile {
        path: path.to_path_buf(),
        field: "(file)".into(),
        message,
    }
}

/// The regular file at `path` (a symlink to one is followed), open for reading; anything
/// else is refused by kind, at once.
pub fn open_regular(path: &Path) -> Result<File> {
    // O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer forever.
    let f = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => refused(path, "no such file".into()),
            _ => Error::io(path, e),
        })?;
    let meta = f.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.file_type().is_file() {
        return Err(refused(
            path,
            format!("is {}; expected a regular file", kind(meta.file_type())),
        ));
    }
    Ok(f)
}

/// The metadata of `f`, an open file named `path` in messages, when it is a regular file;
/// a folder, FIFO or device is refused by kind.
pub fn regular_metadata(f: &File, path: &Path) -> Result<std::fs::Metadata> {
    let meta = f.metadata().map_err(|e| Error::io(path, e))?;
    if !meta.file_type().is_file() {
        return Err(refused(
            path,
            format!("is {}; expected a regular file", kind(meta.file_type())),
        ));
    }
    Ok(meta)
}

/// The whole of the regular file at `path`, at most `limit` bytes.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>> {
    read_open(open_regular(path)?, path, limit)
}

/// The whole of `f`, an open file named `path` in messages: a regular file only, at most
/// `limit` bytes. One that says it is larger is refused before a byte is read; one whose
/// size `stat` does not tell is stopped at the limit.
pub fn read_open(f: File, path: &Path, limit: u64) -> Result<Vec<u8>> {
    let meta = regular_metadata(&f, path)?;
    let too_big = || {
        refused(
            path,
            format!("holds more than {limit} bytes, the limit of an input file"),
        )
    };
    if meta.len() > limit {
        return Err(too_big());
    }
    let mut raw = Vec::with_capacity(meta.len() as usize);
    f.take(limit + 1)
        .read_to_end(&mut raw)
        .map_err(|e| Error::io(path, e))?;
    if raw.len() as u64 > limit {
        return Err(too_big());
    }
    Ok(raw)
}

/// `read_limited` at `MAX_INPUT_BYTES`.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    read_limited(path, MAX_INPUT_BYTES)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_devices_and_fifos_are_refused_by_kind_and_the_limit_holds_whatever_stat_says() {
        let dir = std::env::temp_dir().join(format!("mjil_input_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let said = |p: &Path| read_input(p).unwrap_err().to_string();
        assert!(said(&dir).contains("is a folder"), "{}", said(&dir));
        // /dev/zero's stat says 0 bytes: the limit stops the read, not the size.
        let zero = dir.join("zero.safetensors");
        std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
        assert!(
            said(&zero).contains("a character device"),
            "{}",
            said(&zero)
        );
        let fifo = dir.join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        assert!(said(&fifo).contains("FIFO"), "{}", said(&fifo));
        let file = dir.join("ten");
        std::fs::write(&file, [7u8; 10]).unwrap();
        assert_eq!(read_limited(&file, 10).unwrap(), vec![7u8; 10]);
        assert!(
            read_limited(&file, 9)
                .unwrap_err()
                .to_string()
                .contains("more than 9 bytes")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
