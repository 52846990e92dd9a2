//! Every input through one bounded reader: a link to /dev/zero, a FIFO and a folder given as
//! any input (expert, expert data, SAC's starting actor and clone data) are refused at once,
//! by kind, and a 9-byte pickle whose memo index asks for 2^27 entries is refused before the
//! unpickler grows its table; each with exit 2 naming the file, under `hostile::bounded`'s
//! 2 GB address-space limit.
use std::path::{Path, PathBuf};

use crate::common::{mjil_bin, root, run_hw1_bin, tempdir};
use crate::hostile::{bounded, check_refused, expert_args};

/// The hostile inputs, each with what its refusal says.
fn hostile(dir: &Path, ext: &str) -> Vec<(PathBuf, &'static str)> {
    let zero = dir.join(format!("zero.{ext}"));
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let fifo = dir.join(format!("fifo.{ext}"));
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
    let folder = dir.join(format!("folder.{ext}"));
    std::fs::create_dir(&folder).unwrap();
    vec![
        (zero, "is a character device"),
        (fifo, "is a FIFO"),
        (folder, "is a folder"),
    ]
}

#[test]
fn devices_fifos_folders_and_memo_bombs_are_refused_at_once_as_any_input() {
    let dir = tempdir();
    let d = dir.path();
    let marker = d.join("never");
    let actor = root().join("experts/Hopper-v4.safetensors");
    let actor = actor.to_str().unwrap();
    // PROTO 4, NONE, LONG_BINPUT 2^27, STOP: nine bytes.
    let memo = d.join("memo.pkl");
    let mut bomb = vec![0x80, 4, b'N', b'r'];
    bomb.extend_from_slice(&(1u32 << 27).to_le_bytes());
    bomb.push(b'.');
    assert_eq!(bomb.len(), 9);
    std::fs::write(&memo, &bomb).unwrap();
    let mut pickles = hostile(d, "pkl");
    pickles.push((memo, "memo index 134217728"));
    for (file, needle) in &pickles {
        let f = file.to_str().unwrap();
        let name = file.file_name().unwrap().to_str().unwrap();
        let (out, took) = bounded(mjil_bin(), &expert_args(f), d);
        check_refused(name, needle, &out, took, &marker);
        let hw1 = [
            "-epf",
            actor,
            "-ed",
            f,
            "-env",
            "Hopper-v4",
            "-exp",
            "x",
            "--output_dir",
            "out",
        ];
        let (out, took) = bounded(run_hw1_bin(), &hw1, d);
        check_refused(name, needle, &out, took, &marker);
        let sac = [
            "sac",
            "--env_name",
            "Hopper-v4",
            "--bc_data",
            f,
            "--output_dir",
            "out",
        ];
        let (out, took) = bounded(mjil_bin(), &sac, d);
        check_refused(name, needle, &out, took, &marker);
    }
    for (file, needle) in hostile(d, "safetensors") {
        let f = file.to_str().unwrap();
        let name = file.file_name().unwrap().to_str().unwrap();
        let sac = [
            "sac",
            "--env_name",
            "Hopper-v4",
            "--init_policy",
            f,
            "--output_dir",
            "out",
        ];
        let (out, took) = bounded(mjil_bin(), &sac, d);
        check_refused(name, needle, &out, took, &marker);
    }
    assert!(!d.join("out").exists(), "no run folder was made");
}
