//! A run folder is the run's alone: one writer at a time (a second run on the folder is
//! refused naming the holder, and a killed holder's lock is gone with it), nothing written,
//! read or deleted through a symlinked checkpoint folder, what an evaluation writes before the
//! checkpoint that says it is done, checkpoints bound to their run's params.json and their own
//! bytes, a resume that names the algorithm and settings its folder records, and no policy
//! with non-finite weights or size this machine cannot hold taken.
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{expert, mjil_bin, root, run_hw1_bin, tempdir};
use crate::stops::{only_dir, wait_until};

pub(crate) fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("metrics.csv"))
        .map_or(0, |t| t.lines().count().saturating_sub(1))
}

pub(crate) fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill {sig}");
}

fn resume(dir: &Path) -> std::process::Output {
    Command::new(run_hw1_bin())
        .args(["--resume", dir.to_str().unwrap()])
        .stdout(Stdio::null())
        .output()
        .unwrap()
}

/// A short DAgger run on Hopper-v4 (4 iterations of 200 training steps), quiet.
pub(crate) fn small_dagger(epf: &Path, ed: &Path, out: &Path) -> Command {
    let mut c = Command::new(run_hw1_bin());
    c.args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args([
            "-env",
            "Hopper-v4",
            "-exp",
            "small",
            "--do_dagger",
            "-n",
            "4",
        ])
        .args([
            "--num_agent_train_steps_per_iter",
            "200",
            "--video_log_freq",
            "-1",
        ])
        .args(["--num_threads", "1", "--output_dir", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    c
}

#[test]
fn one_writer_per_run_folder_and_no_write_or_delete_through_a_symlinked_checkpoint() {
    let (Some(epf), Some(ed)) = (expert("Hopper.pkl"), expert("expert_data_Hopper-v4.pkl")) else {
        return;
    };
    let out = tempdir();
    let mut child = small_dagger(&epf, &ed, out.path()).spawn().unwrap();
    wait_until("two logged iterations", || {
        only_dir(out.path()).is_some_and(|d| rows(&d) >= 2)
    });
    // Stopped, the run still holds its folder: a resume beside it is refused, naming it.
    signal(&child, "-STOP");
    let dir = only_dir(out.path()).unwrap();
    let before = std::fs::read(dir.join("metrics.csv")).unwrap();
    let o = resume(&dir);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("process {} is writing this folder", child.id())),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read(dir.join("metrics.csv")).unwrap(),
        before,
        "the refused resume wrote nothing"
    );
    signal(&child, "-KILL");
    child.wait().unwrap();

    // The checkpoint folder replaced by a symlink to another folder: refused, the other
    // folder's files untouched.
    let other = tempdir();
    let ck = dir.join("checkpoint");
    for e in std::fs::read_dir(&ck).unwrap().flatten() {
        std::fs::rename(e.path(), other.path().join(e.file_name())).unwrap();
    }
    std::fs::write(other.path().join("keep.txt"), "not the run's").unwrap();
    std::fs::remove_dir(&ck).unwrap();
    std::os::unix::fs::symlink(other.path(), &ck).unwrap();
    let listed = |p: &Path| {
        let mut v: Vec<_> = std::fs::read_dir(p)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        v.sort();
        v
    };
    let files = listed(other.path());
    let o = resume(&dir);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("checkpoint") && stderr.contains("is a symlink"),
        "{stderr}"
    );
    assert_eq!(
        listed(other.path()),
        files,
        "nothing deleted through the link"
    );

    // Put back, and with the killed holder gone, the resume finishes the run.
    std::fs::remove_file(&ck).unwrap();
    std::fs::create_dir(&ck).unwrap();
    for e in std::fs::read_dir(other.path()).unwrap().flatten() {
        if e.file_name() != "keep.txt" {
            std::fs::rename(e.path(), ck.join(e.file_name())).unwrap();
        }
    }
    // run_hw1's checkpoint is bound to its run too: params.json edited (its seed) is refused.
    let params = dir.join("params.json");
    let original = std::fs::read(&params).unwrap();
    let mut p: serde_json::Value = serde_json::from_slice(&original).unwrap();
    p["args"]["seed"] = 7.into();
    std::fs::write(&params, serde_json::to_vec_pretty(&p).unwrap()).unwrap();
    let o = resume(&dir);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("params.json was edited after the run started"),
        "{stderr}"
    );
    std::fs::write(&params, &original).unwrap();
    let o = resume(&dir);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(rows(&dir), 4);
}

/// A short SAC run of small networks on InvertedPendulum-v4 (3 evaluations, 1000 steps apart).
pub(crate) fn small_sac(out: &Path, seed: &str) -> Command {
    let mut c = Command::new(mjil_bin());
    c.args([
        "sac",
        "--env_name",
        "InvertedPendulum-v4",
        "--total_timesteps",
        "3000",
    ])
    .args([
        "--learning_starts",
        "200",
        "--eval_freq",
        "1000",
        "--eval_episodes",
        "1",
    ])
    .args([
        "--hidden_size",
        "32",
        "--batch_size",
        "32",
        "--num_threads",
        "1",
    ])
    .args(["--seed", seed, "--output_dir", out.to_str().unwrap()])
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    c
}

/// Whether, each time the run's checkpoint state appeared or was replaced while `child`
/// ran, the file `made(dir, k)` its k-th checkpoint (from 1) follows was already there. A
/// checkpoint the polling misses only makes it look for an earlier file, never a later one.
pub(crate) fn each_checkpoint_follows(
    child: &mut Child,
    out: &Path,
    made: impl Fn(&Path, usize) -> PathBuf,
) -> Vec<bool> {
    let mut seen = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    while child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the run did not end");
        let Some(dir) = only_dir(out) else { continue };
        let Ok(meta) = std::fs::metadata(dir.join("checkpoint/state.safetensors")) else {
            continue;
        };
        let stamp = meta.modified().unwrap();
        if seen.last().is_some_and(|(s, _)| *s == stamp) {
            continue;
        }
        let there = made(&dir, seen.len() + 1).is_file();
        seen.push((stamp, there));
    }
    assert!(child.wait().unwrap().success());
    assert!(
        !seen.is_empty(),
        "no checkpoint was seen while the run went on"
    );
    seen.into_iter().map(|(_, there)| there).collect()
}

#[test]
fn what_an_iteration_writes_lands_before_the_checkpoint_that_says_it_is_done() {
    // SAC: evaluation k (every 1000 steps) writes policy_step_<1000k>.
    let out = tempdir();
    let mut child = small_sac(out.path(), "1")
        .arg("--save_params")
        .spawn()
        .unwrap();
    let seen = each_checkpoint_follows(&mut child, out.path(), |d, k| {
        d.join(format!("policy_step_{}.safetensors", 1000 * k))
    });
    assert!(
        seen.iter().all(|&p| p),
        "a SAC checkpoint came before its policy: {seen:?}"
    );
    // run_hw1: iteration k − 1 writes policy_itr_<k−1> (and its DAgger paths) first.
    let (Some(epf), Some(ed)) = (expert("Hopper.pkl"), expert("expert_data_Hopper-v4.pkl")) else {
        return;
    };
    let out = tempdir();
    let mut child = small_dagger(&epf, &ed, out.path())
        .arg("--save_params")
        .spawn()
        .unwrap();
    let seen = each_checkpoint_follows(&mut child, out.path(), |d, k| {
        d.join(format!("policy_itr_{}.safetensors", k - 1))
    });
    assert!(
        seen.iter().all(|&p| p),
        "a run_hw1 checkpoint came before its policy: {seen:?}"
    );
}

/// `path`'s copy at `to` with the first value of its first tensor (in the header's order)
/// set to `value`.
fn with_first_value(path: &Path, to: &Path, value: f32) -> String {
    let mut bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    let (name, start) = header
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| *k != "__metadata__")
        .map(|(k, v)| (k.clone(), v["data_offsets"][0].as_u64().unwrap() as usize))
        .min_by_key(|(_, s)| *s)
        .unwrap();
    bytes[8 + n + start..8 + n + start + 4].copy_from_slice(&value.to_le_bytes());
    std::fs::write(to, bytes).unwrap();
    name
}

#[test]
fn a_policy_with_a_non_finite_weight_is_refused_naming_the_tensor() {
    let dir = tempdir();
    let bad = dir.path().join("nan_actor.safetensors");
    let tensor = with_first_value(
        &root().join("experts/Hopper-v4.safetensors"),
        &bad,
        f32::NAN,
    );
    let o = Command::new(mjil_bin())
        .args([
            "expert",
            "--env",
            "Hopper-v4",
            "--episodes",
            "1",
            "--expert_policy_file",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&tensor) && stderr.contains("must be finite"),
        "{stderr}"
    );
    // The same file as SAC's starting actor.
    let o = Command::new(mjil_bin())
        .args([
            "sac",
            "--env_name",
            "Hopper-v4",
            "--output_dir",
            dir.path().to_str().unwrap(),
        ])
        .arg("--init_policy")
        .arg(&bad)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("must be finite"), "{stderr}");
    assert!(
        !std::fs::read_dir(dir.path())
            .unwrap()
            .flatten()
            .any(|e| e.path().is_dir()),
        "no run folder"
    );
}

pub(crate) fn exit2(cmd: &mut Command, needle: &str) {
    let o = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{needle}: {stderr}");
    assert!(stderr.contains(needle), "expected {needle:?} in: {stderr}");
}

#[test]
fn a_resume_names_the_algorithm_and_settings_its_folder_records() {
    let (Some(epf), Some(ed)) = (expert("Hopper.pkl"), expert("expert_data_Hopper-v4.pkl")) else {
        return;
    };
    let out = tempdir();
    let o = Command::new(run_hw1_bin())
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args([
            "-env",
            "Hopper-v4",
            "-exp",
            "dagger",
            "--do_dagger",
            "-n",
            "2",
        ])
        .args([
            "--batch_size",
            "200",
            "--num_agent_train_steps_per_iter",
            "10",
        ])
        .args(["--eval_batch_size", "100", "--video_log_freq", "-1"])
        .args(["--output_dir", out.path().to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = only_dir(out.path()).unwrap();
    let d = dir.to_str().unwrap();
    // A finished run resumed has nothing to do, and leaves nothing (no empty event file).
    let listed = || {
        let mut v: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        v.sort();
        v
    };
    let before = listed();
    let o = Command::new(run_hw1_bin())
        .args(["--resume", d])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(listed(), before, "a finished run's resume added files");
    // Its checkpoint's marker deleted: refused, not trained again over its two rows.
    let marker = dir.join("checkpoint/complete");
    let kept = std::fs::read(&marker).unwrap();
    std::fs::remove_file(&marker).unwrap();
    exit2(
        Command::new(run_hw1_bin()).args(["--resume", d]),
        "the run's checkpoint was removed",
    );
    std::fs::write(&marker, kept).unwrap();
    exit2(
        Command::new(mjil_bin()).args(["sac", "--resume", d]),
        &format!("records a run of hw1, not of sac: continue it with run_hw1 --resume {d}"),
    );
    let params = dir.join("params.json");
    let mut p: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&params).unwrap()).unwrap();
    p["args"]["buffer_size"] = 5.into();
    std::fs::write(&params, serde_json::to_vec(&p).unwrap()).unwrap();
    exit2(
        Command::new(run_hw1_bin()).args(["--resume", d]),
        "records a setting 'buffer_size' that run_hw1 does not have",
    );
    // A value of the wrong type: the message names the file as well as the setting.
    p["args"].as_object_mut().unwrap().remove("buffer_size");
    p["args"]["size"] = "abc".into();
    std::fs::write(&params, serde_json::to_vec(&p).unwrap()).unwrap();
    exit2(
        Command::new(run_hw1_bin()).args(["--resume", d]),
        &format!("{}: invalid setting size", params.display()),
    );
    // A folder a kill -9 left before its settings were written: say what to do with it.
    std::fs::remove_file(&params).unwrap();
    exit2(
        Command::new(run_hw1_bin()).args(["--resume", d]),
        "the run stopped before it wrote its settings",
    );
}

#[test]
fn sizes_this_machine_cannot_hold_and_non_finite_numbers_are_refused_before_any_folder() {
    let out = tempdir();
    let o = out.path().to_str().unwrap();
    let sac = |extra: &[&str]| {
        let mut c = Command::new(mjil_bin());
        c.args(["sac", "--env_name", "Hopper-v4", "--output_dir", o])
            .args(extra);
        c
    };
    exit2(
        &mut sac(&["--hidden_size", "1000000"]),
        "hidden_size 1000000",
    );
    exit2(
        &mut sac(&["--batch_size", "100000000", "--buffer_size", "100000000"]),
        "available",
    );
    exit2(&mut sac(&["--num_threads", "1000"]), "must be at most 256");
    for v in ["nan", "inf", "1e400"] {
        exit2(
            &mut sac(&["--q_lr", v]),
            &format!("'{v}' is not a finite number"),
        );
    }
    assert!(
        std::fs::read_dir(out.path()).unwrap().next().is_none(),
        "a folder was made"
    );
}

/// `path`'s byte at `at` bytes past its safetensors header, flipped.
fn flip_data_byte(path: &Path, at: usize) {
    let mut bytes = std::fs::read(path).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    bytes[8 + n + at] ^= 0x40;
    std::fs::write(path, bytes).unwrap();
}

/// A SAC run on InvertedPendulum-v4 with `seed`, killed once its first checkpoint is written.
fn stopped_sac(out: &Path, seed: &str) -> PathBuf {
    let mut child = small_sac(out, seed).spawn().unwrap();
    wait_until("the first checkpoint", || {
        only_dir(out).is_some_and(|d| d.join("checkpoint/state.safetensors").is_file())
    });
    signal(&child, "-KILL");
    child.wait().unwrap();
    only_dir(out).unwrap()
}

#[test]
fn a_checkpoint_is_bound_to_its_run_and_its_own_bytes() {
    let (a, b) = (tempdir(), tempdir());
    let run = stopped_sac(a.path(), "1");
    let other = stopped_sac(b.path(), "2");
    let resume_sac = |dir: &Path| {
        let mut c = Command::new(mjil_bin());
        c.args(["sac", "--resume", dir.to_str().unwrap()])
            .stdout(Stdio::null());
        c
    };
    let chunk = run.join("checkpoint/replay_0.safetensors");
    let kept = std::fs::read(&chunk).unwrap();
    // Another run's replay chunk of the same transitions' place.
    std::fs::copy(other.join("checkpoint/replay_0.safetensors"), &chunk).unwrap();
    exit2(&mut resume_sac(&run), "this file comes from another run");
    // One byte of the run's own chunk flipped.
    std::fs::write(&chunk, &kept).unwrap();
    flip_data_byte(&chunk, 100);
    exit2(&mut resume_sac(&run), "the file is damaged");
    std::fs::write(&chunk, &kept).unwrap();
    // params.json edited after the run started (its seed), the state then taken as it is.
    let params = run.join("params.json");
    let original = std::fs::read(&params).unwrap();
    let mut p: serde_json::Value = serde_json::from_slice(&original).unwrap();
    p["args"]["seed"] = 7.into();
    std::fs::write(&params, serde_json::to_vec_pretty(&p).unwrap()).unwrap();
    exit2(
        &mut resume_sac(&run),
        "(settings changed: seed 1 → 7): params.json was edited after the run started",
    );
    std::fs::write(&params, &original).unwrap();
    // A logged row edited in place (a digit of its value after itr), or the rows of another
    // seed's run: the checkpoint keeps metrics.csv's checksum as it was.
    let csv = run.join("metrics.csv");
    let rows_kept = std::fs::read(&csv).unwrap();
    let header = rows_kept.iter().position(|&b| b == b'\n').unwrap();
    let comma = header + rows_kept[header..].iter().position(|&b| b == b',').unwrap();
    let mut edited = rows_kept.clone();
    let digit = comma + edited[comma..].iter().position(u8::is_ascii_digit).unwrap();
    edited[digit] = if edited[digit] == b'7' { b'8' } else { b'7' };
    std::fs::write(&csv, &edited).unwrap();
    exit2(
        &mut resume_sac(&run),
        "were changed after the run wrote them",
    );
    std::fs::copy(other.join("metrics.csv"), &csv).unwrap();
    exit2(
        &mut resume_sac(&run),
        "were changed after the run wrote them",
    );
    std::fs::write(&csv, &rows_kept).unwrap();
    let state = run.join("checkpoint/state.safetensors");
    let state_bytes = std::fs::read(&state).unwrap();
    flip_data_byte(&state, 7);
    exit2(&mut resume_sac(&run), "the file is damaged");
    // A folder or a FIFO in the state's place: refused by what it is.
    std::fs::remove_file(&state).unwrap();
    std::fs::create_dir(&state).unwrap();
    exit2(
        &mut resume_sac(&run),
        "is a folder; expected a regular file",
    );
    std::fs::remove_dir(&state).unwrap();
    let made = Command::new("mkfifo").arg(&state).status().unwrap();
    assert!(made.success());
    exit2(&mut resume_sac(&run), "is a FIFO (named pipe)");
    std::fs::remove_file(&state).unwrap();
    // Everything back as the run left it: the resume finishes it.
    std::fs::write(&state, &state_bytes).unwrap();
    let o = resume_sac(&run).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(rows(&run), 3);
}

#[test]
fn an_actor_on_another_task_is_refused_and_on_another_version_is_said() {
    let walker = root().join("experts/Walker2d-v4.safetensors");
    let w = walker.to_str().unwrap();
    // Walker2d-v4's widths are HalfCheetah-v4's (17 and 6): only the recorded env tells.
    let said = "the actor was trained on Walker2d-v4, not on HalfCheetah-v4";
    exit2(
        Command::new(mjil_bin())
            .args(["expert", "--env", "HalfCheetah-v4", "--episodes", "1"])
            .args(["--expert_policy_file", w]),
        said,
    );
    let out = tempdir();
    exit2(
        Command::new(mjil_bin())
            .args(["sac", "--env_name", "HalfCheetah-v4", "--init_policy", w])
            .args(["--output_dir", out.path().to_str().unwrap()]),
        said,
    );
    let hopper = root().join("experts/Hopper-v4.safetensors");
    let o = Command::new(mjil_bin())
        .args([
            "expert",
            "--env",
            "Hopper-v5",
            "--episodes",
            "1",
            "--expert_policy_file",
        ])
        .arg(&hopper)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("used on Hopper-v5 (another version of its task)"),
        "{stderr}"
    );
}

/// `--output_dir` naming a file or a device is refused by the setting's name, before anything
/// is made.
#[test]
fn an_output_dir_that_is_a_file_is_refused_by_name() {
    let dir = crate::common::tempdir();
    let file = dir.path().join("a_file");
    std::fs::write(&file, "x").unwrap();
    for (out, kind) in [
        (file.as_path(), "is a file"),
        (Path::new("/dev/null"), "special file"),
    ] {
        let o = std::process::Command::new(crate::common::mjil_bin())
            .args(["sac", "--env_name", "Hopper-v4", "--output_dir"])
            .arg(out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("invalid setting output_dir") && err.contains(kind),
            "{err}"
        );
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}
