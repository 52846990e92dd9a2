//! The lab's data flags end to end: `mjil collect`'s data, fewer expert trajectories and a
//! warm start, and `--resume` after `kill -9`.
use std::path::Path;
use std::process::Command;

use mjil::il::{ExpertPolicy, TIMING_COLUMNS};
use mjil::log::read_metrics_csv;
use mjil::run::load_paths;

use crate::common::{mjil_bin, only_logdir, run_hw1_bin, tempdir};
use crate::lab::{column, command, hopper, hw1, ok};

#[test]
fn collected_data_round_trips_and_gives_mjil_expert_s_returns() {
    let Some((epf, _)) = hopper() else { return };
    let dir = tempdir();
    let out = dir.path().join("hopper_3.pkl");
    let collect = |out: &Path, noise: &str| {
        Command::new(mjil_bin())
            .args(["collect", "--expert_policy_file"])
            .arg(&epf)
            .args(["--env_name", "Hopper-v4", "--num_trajs", "3", "--seed", "5"])
            .args(["--ep_len", "300", "--action_noise", noise, "--output"])
            .arg(out)
            .output()
            .unwrap()
    };
    ok(&collect(&out, "0"));
    let paths = load_paths(&out).unwrap();
    assert_eq!(paths.len(), 3);
    let o = Command::new(mjil_bin())
        .args(["expert", "--env", "Hopper-v4", "--expert_policy_file"])
        .arg(&epf)
        .args([
            "--episodes",
            "3",
            "--seed",
            "5",
            "--ep_len",
            "300",
            "--json",
        ])
        .output()
        .unwrap();
    ok(&o);
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let returns: Vec<f64> = paths.iter().map(|p| p.total_reward()).collect();
    let mean = returns.iter().sum::<f64>() / 3.0;
    let max = returns.iter().cloned().fold(f64::MIN, f64::max);
    let min = returns.iter().cloned().fold(f64::MAX, f64::min);
    // Equal to the printed precision (JSON's decimal text may come back an ulp away).
    for (ours, key) in [
        (mean, "mean_return"),
        (max, "max_return"),
        (min, "min_return"),
    ] {
        let theirs = report[key].as_f64().unwrap();
        assert!(
            (ours - theirs).abs() <= 1e-12 * theirs.abs(),
            "{key}: collected {ours}, mjil expert {theirs}"
        );
    }
    assert!(max - min > 1.0, "three different episodes: {returns:?}");
    assert_eq!(
        paths[0].dtypes[1], "<f4",
        "actions as CS285's expert data stores them"
    );
    assert!(
        collect(&out, "0").status.code() == Some(2),
        "an existing file is not overwritten"
    );

    assert!(paths.iter().all(|p| p.executed_action.is_none()));

    // With noise: other states, every label is the expert's clean action there, and the noisy
    // actions the env was given are kept, so the data passes run_hw1's physics check.
    let noisy = dir.path().join("noisy.pkl");
    ok(&collect(&noisy, "0.3"));
    let np = load_paths(&noisy).unwrap();
    assert_ne!(np[0].observation, paths[0].observation);
    let expert = ExpertPolicy::load(&epf).unwrap();
    let mut labels = Vec::new();
    expert.act_batch(&np[0].observation, 11, &mut labels);
    let clean: Vec<f64> = labels.iter().map(|&a| a as f32 as f64).collect();
    assert_eq!(np[0].action, clean);
    let executed = np[0].executed_action.as_ref().expect("executed_action");
    let moved: f64 = executed
        .iter()
        .zip(&clean)
        .map(|(e, c)| (e - c).abs())
        .sum();
    assert!(
        moved / (executed.len() as f64) > 0.1,
        "noise of σ 0.3: {moved}"
    );
    let mismatch = mjil::run::data_check::physics_mismatch("Hopper-v4", &np)
        .unwrap()
        .unwrap();
    assert!(
        mismatch < 1e-6,
        "replaying the executed actions: {mismatch}"
    );
    let mut labels_only = np.clone();
    labels_only[0].executed_action = None;
    let off = mjil::run::data_check::physics_mismatch("Hopper-v4", &labels_only)
        .unwrap()
        .unwrap();
    assert!(
        off > mismatch,
        "replaying the labels lands elsewhere: {off}"
    );
    let out = tempdir();
    ok(&Command::new(run_hw1_bin())
        .args([
            "-epf",
            epf.to_str().unwrap(),
            "-ed",
            noisy.to_str().unwrap(),
        ])
        .args([
            "-env",
            "Hopper-v4",
            "-exp",
            "dart",
            "--num_agent_train_steps_per_iter",
            "10",
        ])
        .args([
            "--eval_batch_size",
            "200",
            "--ep_len",
            "200",
            "--video_log_freq",
            "-1",
        ])
        .arg("--output_dir")
        .arg(out.path())
        .output()
        .unwrap());
}

#[test]
fn fewer_expert_trajectories_and_a_warm_start() {
    let Some((_, ed)) = hopper() else { return };
    let dir = tempdir();
    ok(&hw1(
        dir.path(),
        &["--num_expert_trajs", "1", "--save_params"],
    ));
    let run = only_logdir(dir.path());
    let first = load_paths(&ed).unwrap()[0].total_reward();
    assert_eq!(column(&run, "Train_AverageReturn")[0], first);

    // A warm start at a learning rate too small to move a float32 weight evaluates as the
    // policy it started from.
    let warm = tempdir();
    let policy = run.join("policy_itr_0.safetensors");
    // Given relative to where the run starts.
    let o = command(
        warm.path(),
        &[
            "--num_expert_trajs",
            "1",
            "--init_policy",
            "policy_itr_0.safetensors",
            "-lr",
            "1e-30",
        ],
    )
    .current_dir(&run)
    .output()
    .unwrap();
    ok(&o);
    // The console confirms both, and params.json names the policy by its absolute path.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("num_expert_trajs: training on the first 1 of the 2 trajectories")
            && err.contains("(1000 transitions)"),
        "{err}"
    );
    assert!(err.contains("init_policy: starting from"), "{err}");
    let params: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(only_logdir(warm.path()).join("params.json")).unwrap(),
    )
    .unwrap();
    let recorded = params["args"]["init_policy"].as_str().unwrap();
    assert_eq!(Path::new(recorded), policy, "{recorded}");
    let before = column(&run, "Eval_AverageReturn")[0];
    assert_eq!(
        column(&only_logdir(warm.path()), "Eval_AverageReturn")[0],
        before
    );

    let other = tempdir();
    let o = hw1(
        other.path(),
        &["--init_policy", policy.to_str().unwrap(), "--size", "32"],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("init_policy") && err.contains("size 64") && err.contains("size 32"),
        "{err}"
    );
}

#[test]
fn resume_after_kill_9_gives_the_uninterrupted_runs_metrics() {
    if hopper().is_none() {
        return;
    }
    let flags = [
        "--do_dagger",
        "--n_iter",
        "5",
        "--num_agent_train_steps_per_iter",
        "300",
        "--dagger_beta_schedule",
        "exponential:1,0.7",
        "--validation_fraction",
        "0.3",
        "--dropout",
        "0.1",
        "--history_len",
        "2",
        "--save_dagger_data",
    ];
    let full = tempdir();
    ok(&hw1(full.path(), &flags));
    let full_run = only_logdir(full.path());
    // A finished run keeps only the marker, not megabytes of state and paths.
    let kept: Vec<String> = std::fs::read_dir(full_run.join("checkpoint"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(kept, ["complete"]);

    let cut = tempdir();
    let mut child = command(cut.path(), &flags)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // kill -9 once iteration 2 has logged, before the run ends.
    let start = std::time::Instant::now();
    let rows_at_kill = loop {
        let csv = std::fs::read_dir(cut.path())
            .ok()
            .and_then(|mut d| d.next())
            .and_then(|e| std::fs::read_to_string(e.ok()?.path().join("metrics.csv")).ok());
        if let Some(text) = csv
            && text.lines().any(|l| l.starts_with("2,"))
        {
            child.kill().unwrap();
            break text.lines().count() - 1;
        }
        assert!(start.elapsed().as_secs() < 120, "iteration 2 never logged");
        std::thread::sleep(std::time::Duration::from_millis(2));
    };
    child.wait().unwrap();
    assert!(rows_at_kill < 5, "the run ended before the kill");
    let cut_run = only_logdir(cut.path());

    let dir = cut_run.to_str().unwrap();
    // `--resume DIR` alone: every setting comes from the run's params.json.
    let o = Command::new(run_hw1_bin())
        .args(["--resume", dir])
        .current_dir(cut.path())
        .output()
        .unwrap();
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("resuming"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let (header, want) = read_metrics_csv(&full_run.join("metrics.csv")).unwrap();
    let (header2, got) = read_metrics_csv(&cut_run.join("metrics.csv")).unwrap();
    assert_eq!(header, header2);
    assert_eq!(got.len(), 5, "every iteration once");
    for (r, (a, b)) in want.iter().zip(&got).enumerate() {
        for (c, name) in header.iter().enumerate() {
            if TIMING_COLUMNS.contains(&name.as_str()) {
                continue;
            }
            assert!(
                a[c] == b[c] || (a[c].is_nan() && b[c].is_nan()),
                "row {r} {name}: uninterrupted {} vs resumed {}",
                a[c],
                b[c]
            );
        }
    }
    let data = |d: &Path| std::fs::read(d.join("dagger_data.pkl")).unwrap();
    assert_eq!(data(&full_run), data(&cut_run), "dagger_data.pkl");

    // Resuming a finished run does nothing, with the run's own flags given again too; with
    // other flags it is refused, naming them.
    let mut resumed = flags.to_vec();
    resumed.extend(["--resume", dir]);
    ok(&hw1(cut.path(), &resumed));
    assert_eq!(
        read_metrics_csv(&cut_run.join("metrics.csv"))
            .unwrap()
            .1
            .len(),
        5
    );
    let mut other = resumed.clone();
    other.extend(["--seed", "9"]);
    let o = hw1(cut.path(), &other);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--seed (the run had 1, now 9)"), "{err}");
    let o = Command::new(run_hw1_bin())
        .args(["--resume", dir, "--n_iter", "8", "--num_threads", "1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--n_iter (the run had 5, now 8)"), "{err}");
    assert!(
        !err.contains("num_threads"),
        "a resume may change it: {err}"
    );
}
