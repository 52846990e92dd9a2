//! No file of a run is read, written or removed through a link planted at its name: each
//! file a resume reads (params.json, metrics.csv, the checkpoint's state, a replay chunk,
//! DAgger's paths, the finished marker) is refused unread, naming it; each file a run writes
//! (a policy, a replay chunk) replaces the link; the finished run's clean-up removes a link,
//! never its target. The link's target, outside the run, is never changed or shown.
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::common::{expert, mjil_bin, run_hw1_bin, tempdir};
use crate::run_folder::{exit2, rows, signal, small_dagger, small_sac};
use crate::stops::{only_dir, wait_until};

/// What a link planted in a run points at: a file outside the run holding `SECRET`.
const SECRET: &str = "outside the run: never read, written or removed by it\n";

/// Moves `dir/name` (when there) out of the run and puts a link to a file outside in its
/// place; returns the link's target.
fn plant(dir: &Path, name: &str, outside: &Path) -> PathBuf {
    let target = outside.join(name.replace('/', "_"));
    let from = dir.join(name);
    if from.exists() {
        std::fs::rename(
            &from,
            outside.join(format!("{}.orig", name.replace('/', "_"))),
        )
        .unwrap();
    }
    std::fs::write(&target, SECRET).unwrap();
    std::os::unix::fs::symlink(&target, &from).unwrap();
    target
}

/// Puts back what `plant` moved out of the run.
fn unplant(dir: &Path, name: &str, outside: &Path) {
    let from = dir.join(name);
    std::fs::remove_file(&from).unwrap();
    let orig = outside.join(format!("{}.orig", name.replace('/', "_")));
    if orig.exists() {
        std::fs::rename(orig, from).unwrap();
    }
}

fn untouched(target: &Path) {
    assert_eq!(
        std::fs::read_to_string(target).unwrap(),
        SECRET,
        "{} was changed through a link",
        target.display()
    );
}

fn sac_resume(dir: &Path) -> Command {
    let mut c = Command::new(mjil_bin());
    c.args(["sac", "--resume", dir.to_str().unwrap()])
        .stdout(Stdio::null());
    c
}

#[test]
fn no_file_of_a_sac_run_is_read_written_or_removed_through_a_link() {
    let (out, outside) = (tempdir(), tempdir());
    let mut child = small_sac(out.path(), "1")
        .arg("--save_params")
        .spawn()
        .unwrap();
    wait_until("the first checkpoint", || {
        only_dir(out.path()).is_some_and(|d| d.join("checkpoint/state.safetensors").is_file())
    });
    signal(&child, "-KILL");
    child.wait().unwrap();
    let run = only_dir(out.path()).unwrap();
    let o = outside.path();
    for name in [
        "params.json",
        "metrics.csv",
        "checkpoint/state.safetensors",
        "checkpoint/replay_0.safetensors",
    ] {
        let target = plant(&run, name, o);
        exit2(
            &mut sac_resume(&run),
            &format!("{name}: field '(file)': is a symlink"),
        );
        let said = sac_resume(&run).output().unwrap();
        assert!(!String::from_utf8_lossy(&said.stderr).contains("never read"));
        untouched(&target);
        unplant(&run, name, o);
    }
    // Files the resume writes (the next policy and replay chunk), and a link left in the
    // checkpoint folder that the finished run's clean-up removes: links replaced or removed,
    // their targets kept.
    let written = [
        "policy_step_2000.safetensors",
        "checkpoint/replay_1000.safetensors",
        "checkpoint/planted",
    ];
    let targets: Vec<PathBuf> = written.iter().map(|n| plant(&run, n, o)).collect();
    let done = sac_resume(&run).output().unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert_eq!(rows(&run), 3);
    for t in &targets {
        untouched(t);
    }
    let policy = run.join(written[0]);
    assert!(
        !policy.symlink_metadata().unwrap().file_type().is_symlink() && policy.is_file(),
        "the policy replaced the link"
    );
    let mut left: Vec<_> = std::fs::read_dir(run.join("checkpoint"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    left.sort();
    assert_eq!(left, ["complete"], "the clean-up removed the links");
    // A finished run's marker is read from the run's own file only.
    let target = plant(&run, "checkpoint/complete", o);
    exit2(
        &mut sac_resume(&run),
        "checkpoint/complete: field '(file)': is a symlink",
    );
    untouched(&target);
}

/// A stopped DAgger run reads its paths from its own file only, and only the one it wrote:
/// another run's paths of the same iteration are refused.
#[test]
fn dagger_paths_of_a_stopped_run_are_read_from_its_own_file_only() {
    let (Some(epf), Some(ed)) = (expert("Hopper.pkl"), expert("expert_data_Hopper-v4.pkl")) else {
        return;
    };
    let (out, outside) = (tempdir(), tempdir());
    let mut child = small_dagger(&epf, &ed, out.path()).spawn().unwrap();
    // Iteration 2's row follows the checkpoint that counts iteration 1's paths.
    wait_until("three logged iterations", || {
        only_dir(out.path()).is_some_and(|d| rows(&d) >= 3)
    });
    signal(&child, "-KILL");
    child.wait().unwrap();
    let run = only_dir(out.path()).unwrap();
    let target = plant(&run, "checkpoint/paths_itr_1.npz", outside.path());
    exit2(
        Command::new(run_hw1_bin()).args(["--resume", run.to_str().unwrap()]),
        "checkpoint/paths_itr_1.npz: field '(file)': is a symlink",
    );
    untouched(&target);
    unplant(&run, "checkpoint/paths_itr_1.npz", outside.path());
    // Another run's paths of the same iteration (seed 5): refused, not trained on.
    let other_out = tempdir();
    let mut other = small_dagger(&epf, &ed, other_out.path())
        .args(["--seed", "5"])
        .spawn()
        .unwrap();
    wait_until("the other run's checkpoint after iteration 1", || {
        only_dir(other_out.path()).is_some_and(|d| rows(&d) >= 3)
    });
    signal(&other, "-KILL");
    other.wait().unwrap();
    let own = run.join("checkpoint/paths_itr_1.npz");
    let kept = std::fs::read(&own).unwrap();
    let theirs = only_dir(other_out.path())
        .unwrap()
        .join("checkpoint/paths_itr_1.npz");
    std::fs::copy(theirs, &own).unwrap();
    exit2(
        Command::new(run_hw1_bin()).args(["--resume", run.to_str().unwrap()]),
        "it was edited or comes from another run",
    );
    // 900 MB of zeros in its place: refused by its size (larger than the file the run
    // wrote), before it is read.
    std::fs::File::create(&own)
        .unwrap()
        .set_len(900 << 20)
        .unwrap();
    let t = std::time::Instant::now();
    let o = Command::new(run_hw1_bin())
        .args(["--resume", run.to_str().unwrap()])
        .output()
        .unwrap();
    let took = t.elapsed();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("holds more than"), "{stderr}");
    assert!(took < std::time::Duration::from_secs(10), "took {took:?}");
    std::fs::write(&own, kept).unwrap();
    let o = Command::new(run_hw1_bin())
        .args(["--resume", run.to_str().unwrap()])
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(rows(&run), 4);
}
