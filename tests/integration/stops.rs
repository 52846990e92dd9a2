//! Stops and collisions: SIGTERM and kill -9 in the middle of a DAgger run (each triggered
//! by the state of the run's folder, and checked to have hit it), a full disk, runs started in the same second, a symlink planted where
//! the next log folder will be, and sweeps started together.
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mjil::log::read_metrics_csv;
use mjil::run::load_paths;

use crate::common::{expert, mjil_bin, run_hw1_bin, tempdir};

fn hopper() -> Option<(PathBuf, PathBuf)> {
    expert("Hopper.pkl").zip(expert("expert_data_Hopper-v4.pkl"))
}

fn hw1(epf: &Path, ed: &Path, out: &Path, exp: &str, extra: &[&str]) -> Command {
    let mut c = Command::new(run_hw1_bin());
    c.args(["--expert_policy_file", epf.to_str().unwrap()])
        .args(["--expert_data", ed.to_str().unwrap()])
        .args(["--env_name", "Hopper-v4", "--exp_name", exp])
        .args(["--video_log_freq", "-1", "--num_threads", "1"])
        .args(["--output_dir", out.to_str().unwrap()])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn dagger(n_iter: &'static str, eval_batch_size: &'static str) -> Vec<&'static str> {
    vec![
        "--do_dagger",
        "--save_dagger_data",
        "--n_iter",
        n_iter,
        "--num_agent_train_steps_per_iter",
        "300",
        "--eval_batch_size",
        eval_batch_size,
    ]
}

pub(crate) fn only_dir(out: &Path) -> Option<PathBuf> {
    std::fs::read_dir(out)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .next()
}

pub(crate) fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(120);
    while !f() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Every file of a stopped run is valid: metrics.csv rows complete, the dataset loads, no
/// output file truncated (a leftover temporary file from kill -9 is hidden and ignored).
fn check_valid(dir: &Path) -> usize {
    let (header, rows) = read_metrics_csv(&dir.join("metrics.csv")).unwrap();
    assert!(rows.iter().all(|r| r.len() == header.len()), "{rows:?}");
    let data = dir.join("dagger_data.pkl");
    if data.exists() {
        let paths = load_paths(&data).expect("dagger_data.pkl loads");
        assert!(!paths.is_empty());
    }
    let params = std::fs::read_to_string(dir.join("params.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&params).unwrap();
    rows.len()
}

fn signal(child: &Child, sig: &str) {
    Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
}

#[test]
fn sigterm_stops_a_dagger_run_like_ctrl_c() {
    let Some((epf, ed)) = hopper() else { return };
    let out = tempdir();
    let child = hw1(&epf, &ed, out.path(), "term", &dagger("8", "1000"))
        .spawn()
        .unwrap();
    wait_until("two metrics rows", || {
        only_dir(out.path()).is_some_and(|d| {
            std::fs::read_to_string(d.join("metrics.csv")).is_ok_and(|t| t.lines().count() >= 3)
        })
    });
    signal(&child, "-TERM");
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("stopped by SIGTERM"), "{stderr}");
    let rows = check_valid(&only_dir(out.path()).unwrap());
    assert!((2..8).contains(&rows), "{rows} rows");
}

/// The names in the run's folder (empty before it exists).
fn names_in(dir: Option<&Path>) -> Vec<String> {
    dir.and_then(|d| std::fs::read_dir(d).ok())
        .map(|r| {
            r.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default()
}

/// Lines of the run's metrics.csv (0 before it exists).
fn csv_lines(dir: Option<&Path>) -> usize {
    dir.and_then(|d| std::fs::read_to_string(d.join("metrics.csv")).ok())
        .map_or(0, |t| t.lines().count())
}

fn rewriting_dataset(names: &[String]) -> bool {
    names.iter().any(|n| n.starts_with(".dagger_data.tmp"))
}

#[test]
fn kill_9_while_the_dataset_is_rewritten_keeps_the_previous_copy() {
    let Some((epf, ed)) = hopper() else { return };
    // kill -9 as soon as a rewrite of dagger_data.pkl after the first is seen in flight (its
    // temporary file exists). The kill counts only if the temporary file is still there after
    // it (the rename had not happened): else the run is tried again, and never passes unhit.
    for attempt in 1..=5 {
        let out = tempdir();
        let mut child = hw1(&epf, &ed, out.path(), "kill", &dagger("8", "1000"))
            .spawn()
            .unwrap();
        wait_until("a rewrite of the dataset", || {
            let d = only_dir(out.path());
            csv_lines(d.as_deref()) >= 3 && rewriting_dataset(&names_in(d.as_deref()))
        });
        child.kill().unwrap();
        child.wait().unwrap();
        let dir = only_dir(out.path()).unwrap();
        if !rewriting_dataset(&names_in(Some(&dir))) {
            eprintln!("attempt {attempt}: the rewrite finished before the kill landed; again");
            continue;
        }
        assert!(
            dir.join("dagger_data.pkl").exists(),
            "the previous copy is gone"
        );
        check_valid(&dir);
        return;
    }
    panic!("in 5 runs no kill -9 landed while the dataset was rewritten");
}

/// Whether a run's folder is in a state: its file names and metrics.csv's line count.
type Reached = fn(&[String], usize) -> bool;

/// The moments of a DAgger run at which `kill -9` is tried, each a state of its folder.
const MOMENTS: [(&str, Reached); 7] = [
    ("the folder exists", |_, _| true),
    // It appears with its header (it once appeared empty for a moment: caught here).
    ("metrics.csv exists", |n, _| {
        n.iter().any(|n| n == "metrics.csv")
    }),
    ("params.json is written", |n, _| {
        n.iter().any(|n| n == "params.json")
    }),
    ("the event file exists", |n, _| {
        n.iter().any(|n| n.starts_with("events.out.tfevents"))
    }),
    ("the first row is logged", |_, lines| lines >= 2),
    ("the dataset is being rewritten", |n, lines| {
        lines >= 2 && rewriting_dataset(n)
    }),
    ("the fourth row is logged", |_, lines| lines >= 5),
];

/// kill -9 at spread-out moments of a DAgger run (start-up, training, evaluation, the
/// dataset's rewrites), each triggered by the state of the run's folder and checked to have
/// been reached: whatever exists afterwards is valid, nothing is truncated.
#[test]
fn kill_9_at_any_moment_leaves_every_file_valid_or_absent() {
    let Some((epf, ed)) = hopper() else { return };
    for (what, reached) in MOMENTS {
        let out = tempdir();
        let mut child = hw1(&epf, &ed, out.path(), "rand", &dagger("8", "1000"))
            .spawn()
            .unwrap();
        wait_until(what, || {
            only_dir(out.path()).is_some_and(|d| reached(&names_in(Some(&d)), csv_lines(Some(&d))))
        });
        child.kill().unwrap();
        child.wait().unwrap();
        assert!(
            child.try_wait().unwrap().is_some(),
            "{what}: the run still runs"
        );
        let dir = only_dir(out.path()).expect("the folder the moment was seen in");
        let csv = dir.join("metrics.csv");
        if csv.exists() {
            let (header, rows) = read_metrics_csv(&csv).unwrap();
            assert!(
                rows.iter().all(|r| r.len() == header.len()),
                "kill when {what}: {rows:?}"
            );
        }
        let data = dir.join("dagger_data.pkl");
        if data.exists() {
            load_paths(&data).unwrap_or_else(|e| panic!("kill when {what}: {e}"));
        }
        let params = dir.join("params.json");
        if params.exists() {
            let text = std::fs::read_to_string(&params).unwrap();
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("kill when {what}: params.json: {e}"));
        }
    }
}

#[test]
fn runs_in_the_same_second_get_their_own_folders_and_a_planted_symlink_is_not_followed() {
    let Some((epf, ed)) = hopper() else { return };
    let out = tempdir();
    // A symlink planted in the folders the next seconds' runs would use.
    let target = out.path().join("precious.txt");
    std::fs::write(&target, "keep me").unwrap();
    let logs = out.path().join("logs");
    let now = chrono::Local::now();
    for s in 0..5 {
        let t = now + chrono::Duration::seconds(s);
        let d = logs.join(format!(
            "q1_same_Hopper-v4_{}",
            t.format("%d-%m-%Y_%H-%M-%S")
        ));
        std::fs::create_dir_all(&d).unwrap();
        std::os::unix::fs::symlink(&target, d.join("metrics.csv")).unwrap();
    }
    let quick = [
        "--num_agent_train_steps_per_iter",
        "50",
        "--eval_batch_size",
        "200",
    ];
    let a = hw1(&epf, &ed, &logs, "same", &quick).spawn().unwrap();
    let b = hw1(&epf, &ed, &logs, "same", &quick).spawn().unwrap();
    for c in [a, b] {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
    let made: Vec<PathBuf> = std::fs::read_dir(&logs)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("params.json").exists())
        .collect();
    assert_eq!(made.len(), 2, "{made:?}");
    for d in made {
        assert!(!d.join("metrics.csv").is_symlink());
        assert_eq!(check_valid(&d), 1);
    }
}

#[test]
fn a_full_disk_is_exit_2_naming_the_file_with_the_previous_dataset_intact() {
    let Some((epf, ed)) = hopper() else { return };
    let out = tempdir();
    let mnt = out.path().join("small");
    std::fs::create_dir(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1200k", "tmpfs"])
        .arg(&mnt)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        if std::env::var_os("MJIL_REQUIRE_TMPFS").is_some() {
            panic!("mounting a tmpfs is required (MJIL_REQUIRE_TMPFS) but failed");
        }
        eprintln!(
            "SKIPPED: cannot mount a tmpfs here (needs root); the full-disk test did not run"
        );
        return;
    }
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(mnt.clone());
    // The dataset grows by about 200 kB an iteration and is replaced whole (old and new
    // copies side by side), so 1200 kB fills up at the third iteration.
    let o = hw1(&epf, &ed, &mnt, "full", &dagger("20", "200"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no space left on device"), "{stderr}");
    let dir = only_dir(&mnt).unwrap();
    assert!(stderr.contains(dir.to_str().unwrap()), "{stderr}");
    assert!(dir.join("dagger_data.pkl").exists(), "{stderr}");
    check_valid(&dir);
}

fn sweep(out: &Path, epf: &Path, ed: &Path, values: &str) -> Command {
    let mut c = Command::new(mjil_bin());
    c.args([
        "sweep",
        "--param",
        "learning_rate",
        "--values",
        values,
        "--jobs",
        "1",
        "--",
    ])
    .args(["--expert_policy_file", epf.to_str().unwrap()])
    .args(["--expert_data", ed.to_str().unwrap()])
    .args(["--env_name", "Hopper-v4", "--exp_name", "sw"])
    .args([
        "--num_agent_train_steps_per_iter",
        "50",
        "--eval_batch_size",
        "200",
    ])
    .args([
        "--video_log_freq",
        "-1",
        "--output_dir",
        out.to_str().unwrap(),
    ])
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    c
}

#[test]
fn sweeps_started_together_share_nothing_or_wait() {
    let Some((epf, ed)) = hopper() else { return };
    let out = tempdir();
    // Two identical sweeps and a different one, all at once.
    let a = sweep(out.path(), &epf, &ed, "1e-3,2e-3").spawn().unwrap();
    let b = sweep(out.path(), &epf, &ed, "1e-3,2e-3").spawn().unwrap();
    let c = sweep(out.path(), &epf, &ed, "3e-3").spawn().unwrap();
    let mut said = String::new();
    for child in [a, b, c] {
        let o = child.wait_with_output().unwrap();
        said += &String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(out.path())
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    dirs.sort();
    assert_eq!(dirs.len(), 2, "{dirs:?}");
    // The identical sweeps ran each run once: the one that waited found them done.
    assert!(said.contains("2 already done, 0 to run"), "{said}");
    for d in dirs {
        let csv = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
        let runs = csv.lines().count() - 1;
        let folders = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .filter(|e| e.path().join("done").exists())
            .count();
        assert_eq!(runs, folders, "{csv}");
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.path().join("done").exists() {
                assert_eq!(check_valid(&e.path()), 1);
            }
        }
    }
    // A value or seed given twice is refused before anything is made.
    let dup = sweep(&out.path().join("dup"), &epf, &ed, "1e-3,0.001")
        .output()
        .unwrap();
    assert_eq!(dup.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&dup.stderr).contains("are the same value"));
    assert!(!out.path().join("dup").exists());
}

/// A signal while the inputs are being read (as a stalled network file system holds a read)
/// ends the run at once: nothing is written yet, so it exits without a log folder. The run is
/// caught inside the read: stopped (SIGSTOP) while it holds the expert file open, signalled,
/// then continued. (A FIFO, which once stood in for the stalled read, is refused by kind.)
#[test]
fn a_signal_during_the_load_ends_the_run_at_once() {
    let Some((_, ed)) = hopper() else { return };
    for (sig, code) in [("-INT", 130), ("-TERM", 143)] {
        let out = tempdir();
        // 900 MB of zeros, sparse: no disk, and its read takes a while.
        let big = out.path().join("Hopper.pkl");
        std::fs::File::create(&big)
            .unwrap()
            .set_len(900 << 20)
            .unwrap();
        let logs = out.path().join("logs");
        let child = hw1(&big, &ed, &logs, "loading", &[]).spawn().unwrap();
        let fds = format!("/proc/{}/fd", child.id());
        let holds_it = || {
            std::fs::read_dir(&fds).is_ok_and(|rd| {
                rd.flatten()
                    .any(|e| std::fs::read_link(e.path()).is_ok_and(|t| t == big))
            })
        };
        wait_until("the run to open the expert file", || {
            holds_it() && {
                signal(&child, "-STOP");
                // Still inside the read once stopped, else let it go and look again.
                holds_it() || {
                    signal(&child, "-CONT");
                    false
                }
            }
        });
        signal(&child, sig);
        let t = Instant::now();
        signal(&child, "-CONT");
        let o = child.wait_with_output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(code),
            "{sig}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{sig}: {:?}",
            t.elapsed()
        );
        assert!(!logs.exists(), "{sig}: a log folder was made");
    }
}
