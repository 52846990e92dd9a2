//! run_hw1 end to end: CS285's flags and log folder, metrics.csv and TensorBoard agree,
//! same seed same numbers at 1 and 2 threads, Ctrl-C leaves valid logs, bad input exits 2.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mjil::il::{COLUMNS, TIMING_COLUMNS};
use mjil::log::read_metrics_csv;

use crate::common::{expert, only_logdir, run_hw1_bin, run_python, tempdir};

fn hopper_files() -> Option<(PathBuf, PathBuf)> {
    Some((expert("Hopper.pkl")?, expert("expert_data_Hopper-v4.pkl")?))
}

/// A small Hopper DAgger run in `out`, CS285 short aliases included.
fn run(out: &Path, extra: &[&str]) -> Output {
    let (epf, ed) = hopper_files().unwrap();
    Command::new(run_hw1_bin())
        .args([
            "-epf",
            epf.to_str().unwrap(),
            "-ed",
            ed.to_str().unwrap(),
            "-env",
            "Hopper-v4",
            "-exp",
            "test",
        ])
        .args([
            "--num_agent_train_steps_per_iter",
            "200",
            "--batch_size",
            "500",
            "--eval_batch_size",
            "600",
        ])
        .args([
            "--video_log_freq",
            "-1",
            "--output_dir",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn dagger_run_writes_cs285s_logs() {
    if hopper_files().is_none() {
        return;
    }
    let out = tempdir();
    let o = run(
        out.path(),
        &[
            "--do_dagger",
            "-n",
            "3",
            "--save_params",
            "--save_dagger_data",
        ],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("********** Iteration 2 ************")
            && stdout.contains("Eval_AverageReturn : "),
        "{stdout}"
    );
    let logdir = only_logdir(out.path());
    let name = logdir.file_name().unwrap().to_string_lossy().to_string();
    assert!(
        name.starts_with("q2_test_Hopper-v4_") && name.len() == "q2_test_Hopper-v4_".len() + 19,
        "{name}"
    );
    let (header, rows) = read_metrics_csv(&logdir.join("metrics.csv")).unwrap();
    assert_eq!(header[0], "itr");
    assert_eq!(&header[1..], &COLUMNS.map(String::from)[..]);
    assert_eq!(rows.len(), 3);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let expert_return = rows[0][col("Initial_DataCollection_AverageReturn")];
    assert!(
        (expert_return - 3772.0).abs() < 100.0,
        "expert data return {expert_return}"
    );
    assert_eq!(rows[0][col("Train_EnvstepsSoFar")], 0.0);
    assert!(rows[2][col("Train_EnvstepsSoFar")] >= 1000.0);
    for r in &rows {
        assert!(r[col("Eval_AverageReturn")].is_finite() && r[col("Training Loss")] > 0.0);
        // Whole episodes until 600 steps: at least one, and one per at most 600 steps.
        let n = r[col("Eval_NumRollouts")];
        let len = r[col("Eval_AverageEpLen")];
        assert!(
            n >= 1.0 && n * len >= 600.0 && (n - 1.0) * len < 600.0 + len,
            "{n} x {len}"
        );
    }
    // eval_batch_size 600 <= ep_len 1000: said at the start.
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("warning: --eval_batch_size 600 <= ep_len 1000"),
        "{stderr}"
    );
    for i in 0..3 {
        assert!(logdir.join(format!("policy_itr_{i}.safetensors")).is_file());
    }
    // The DAgger dataset: CS285's paths format, expert data plus two collected batches.
    let paths = mjil::run::load_paths(&logdir.join("dagger_data.pkl")).unwrap();
    let steps: usize = paths.iter().map(|p| p.len()).sum();
    assert!(
        steps >= 2000 + 2 * 500,
        "{steps} steps in the DAgger dataset"
    );
    let params: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(logdir.join("params.json")).unwrap())
            .unwrap();
    assert_eq!(params["args"]["n_iter"], 3);
    assert_eq!(params["args"]["learning_rate"], 5e-3);
    assert_eq!(params["versions"]["mujoco"], "3.17.0");
    assert_eq!(params["versions"]["gymnasium"], "1.4.0");
    // TensorBoard: the same scalars, read back with tensorboard's reader.
    let script = crate::common::root().join("tests/read_events.py");
    let tb = run_python(&[script.to_str().unwrap(), logdir.to_str().unwrap()]);
    let eval: Vec<&str> = tb
        .lines()
        .find(|l| l.starts_with("Eval_AverageReturn\t"))
        .unwrap()
        .split('\t')
        .nth(1)
        .unwrap()
        .split(',')
        .collect();
    assert_eq!(eval.len(), 3);
    for (i, entry) in eval.iter().enumerate() {
        let (step, value) = entry.split_once(':').unwrap();
        assert_eq!(step, i.to_string());
        let v: f64 = value.parse().unwrap();
        assert!(
            (v - rows[i][col("Eval_AverageReturn")]).abs() <= 1e-3 * v.abs().max(1.0),
            "tensorboard {v} vs csv"
        );
    }
    assert!(
        tb.contains("Training Loss\t") && tb.contains("Initial_DataCollection_AverageReturn\t")
    );
}

#[test]
fn same_seed_same_metrics_with_one_or_two_threads() {
    if hopper_files().is_none() {
        return;
    }
    let mut results = Vec::new();
    for threads in ["1", "2"] {
        let out = tempdir();
        let o = run(
            out.path(),
            &[
                "--do_dagger",
                "-n",
                "2",
                "--num_threads",
                threads,
                "--seed",
                "7",
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // MuJoCo's share compares thread CPU time with process CPU time: never over 100%.
        let stdout = String::from_utf8_lossy(&o.stdout);
        let share: f64 = stdout
            .lines()
            .find_map(|l| l.strip_prefix("MuJoCo stepping: "))
            .and_then(|l| l.split('(').nth(1))
            .and_then(|p| p.split('%').next())
            .and_then(|p| p.parse().ok())
            .unwrap_or_else(|| panic!("no MuJoCo share in {stdout}"));
        assert!((0.0..=100.0).contains(&share), "{share}%");
        let (header, rows) =
            read_metrics_csv(&only_logdir(out.path()).join("metrics.csv")).unwrap();
        let keep: Vec<usize> = (0..header.len())
            .filter(|&i| !TIMING_COLUMNS.contains(&header[i].as_str()))
            .collect();
        results.push(
            rows.iter()
                .map(|r| keep.iter().map(|&i| r[i].to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(results[0], results[1]);
}

#[test]
fn ctrl_c_stops_with_valid_logs() {
    if hopper_files().is_none() {
        return;
    }
    let out = tempdir();
    let (epf, ed) = hopper_files().unwrap();
    let child = Command::new(run_hw1_bin())
        .args([
            "-epf",
            epf.to_str().unwrap(),
            "-ed",
            ed.to_str().unwrap(),
            "-env",
            "Hopper-v4",
            "-exp",
            "sig",
        ])
        .args([
            "--do_dagger",
            "-n",
            "1000",
            "--video_log_freq",
            "-1",
            "--output_dir",
            out.path().to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first metrics row, then interrupt.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let csv = loop {
        let first = std::fs::read_dir(out.path())
            .ok()
            .and_then(|mut entries| entries.next())
            .and_then(|e| e.ok());
        if let Some(e) = first {
            let p = e.path().join("metrics.csv");
            let rows = std::fs::read_to_string(&p).map_or(0, |t| t.lines().count());
            if rows >= 2 {
                break p;
            }
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no metrics row within 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("stopped by Ctrl-C after"), "{stderr}");
    let (header, rows) = read_metrics_csv(&csv).unwrap();
    assert!(!rows.is_empty() && rows.len() < 1000);
    assert!(rows.iter().all(|r| r.len() == header.len()));
    let params = std::fs::read_to_string(csv.with_file_name("params.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&params).unwrap();
}

#[test]
fn bad_input_exits_2_with_a_clear_message() {
    let Some((epf, ed)) = hopper_files() else {
        return;
    };
    let out = tempdir();
    let base = |env: &str, epf: &Path, ed: &Path| {
        let mut c = Command::new(run_hw1_bin());
        c.args([
            "-epf",
            epf.to_str().unwrap(),
            "-ed",
            ed.to_str().unwrap(),
            "-env",
            env,
            "-exp",
            "bad",
        ]);
        c.args([
            "--video_log_freq",
            "-1",
            "--num_agent_train_steps_per_iter",
            "1",
            "--eval_batch_size",
            "10",
        ]);
        c.args(["--output_dir", out.path().to_str().unwrap()]);
        c
    };
    let ant_data = expert("expert_data_Ant-v4.pkl").unwrap();
    let cases: Vec<(Command, &str)> = vec![
        (
            {
                let mut c = base("Hopper-v4", &epf, &ed);
                c.args(["-n", "3"]);
                c
            },
            "n_iter == 1",
        ),
        (
            {
                let mut c = base("Hopper-v4", &epf, &ed);
                c.args(["--do_dagger"]);
                c
            },
            "n_iter > 1",
        ),
        (
            base("Humanoid-v9", &epf, &ed),
            "unknown env id 'Humanoid-v9'",
        ),
        (
            base("Hopper-v4", Path::new("/nope/Hopper.pkl"), &ed),
            "/nope/Hopper.pkl",
        ),
        (
            base("Hopper-v4", &epf, &ant_data),
            "observation width is 27, but Hopper-v4 expects 11",
        ),
        (
            {
                let mut c = base("Hopper-v4", &epf, &ed);
                c.args(["--size", "0"]);
                c
            },
            "size",
        ),
        (
            {
                let mut c = base("Hopper-v4", &epf, &ed);
                c.args(["--batch_size", "-5"]);
                c
            },
            "-5",
        ),
    ];
    for (mut cmd, needle) in cases {
        let o = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{needle}: {stderr}");
        assert!(stderr.contains(needle), "expected '{needle}' in: {stderr}");
    }
}

/// The homework's paths (`cs285/policies/experts/Hopper.pkl`) and bare names resolve through
/// the expert folders; a miss lists where it looked.
#[test]
fn course_paths_and_bare_names_find_the_expert_files() {
    if hopper_files().is_none() {
        return;
    }
    let experts = mjil::experts_dir().unwrap();
    let dir = tempdir();
    let run = |epf: &str, ed: &str| {
        Command::new(run_hw1_bin())
            .current_dir(dir.path())
            .env("MJIL_EXPERTS", &experts)
            .args([
                "-epf",
                epf,
                "-ed",
                ed,
                "-env",
                "Hopper-v4",
                "-exp",
                "course",
            ])
            .args([
                "--num_agent_train_steps_per_iter",
                "10",
                "--eval_batch_size",
                "100",
            ])
            .args(["--video_log_freq", "-1", "--output_dir", "data"])
            .output()
            .unwrap()
    };
    let o = run(
        "cs285/policies/experts/Hopper.pkl",
        "expert_data_Hopper-v4.pkl",
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let logdir = only_logdir(&dir.path().join("data"));
    let params = std::fs::read_to_string(logdir.join("params.json")).unwrap();
    assert!(
        params.contains(&experts.join("Hopper.pkl").display().to_string()),
        "{params}"
    );
    let o = run(
        "cs285/policies/experts/Nope.pkl",
        "expert_data_Hopper-v4.pkl",
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("looked for Nope.pkl in:")
            && stderr.contains(&experts.join("Nope.pkl").display().to_string()),
        "{stderr}"
    );
}

/// `run_hw1 ... | head`: the reader goes away; run_hw1 stops quietly (141, as a closed pipe
/// stops a Unix tool), no panic, its files valid.
#[test]
fn a_closed_stdout_stops_quietly() {
    let Some((epf, ed)) = hopper_files() else {
        return;
    };
    use std::io::{BufRead, BufReader};
    let out = tempdir();
    let mut child = Command::new(run_hw1_bin())
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args([
            "-env",
            "Hopper-v4",
            "-exp",
            "pipe",
            "--do_dagger",
            "-n",
            "50",
        ])
        .args([
            "--video_log_freq",
            "-1",
            "--output_dir",
            out.path().to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    assert_eq!(first, "########################");
    drop(lines); // as `head -1` does
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(141), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let (header, rows) = read_metrics_csv(&only_logdir(out.path()).join("metrics.csv")).unwrap();
    assert!(rows.len() < 50 && rows.iter().all(|r| r.len() == header.len()));
}

/// Progress bars stop at their totals although whole episodes overshoot a batch.
#[test]
fn progress_bars_end_at_their_totals() {
    let Some((epf, _)) = hopper_files() else {
        return;
    };
    let expert = mjil::il::ExpertPolicy::load(&epf).unwrap();
    let mut roller =
        mjil::run::Roller::new("Hopper-v4", &mjil::env::EnvOptions::default(), 2).unwrap();
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(1500),
        indicatif::ProgressDrawTarget::hidden(),
    );
    roller.set_progress(bar.clone());
    let actor = mjil::run::RolloutActor {
        learner: &expert,
        expert: None,
        beta: 0.0,
        action_noise: 0.0,
        stop: None,
    };
    let paths = roller
        .sample_trajectories(&actor, 1500, 1000, 1, 5)
        .unwrap();
    let steps: usize = paths.iter().map(|p| p.len()).sum();
    assert!(steps > 1500, "the episodes overshoot: {steps}");
    assert_eq!(bar.position(), 1500);
}
