//! `mjil sac`: a short run writes one metrics.csv row per evaluation with the losses and α
//! once learning starts, its numbers do not depend on the thread count, a run killed with
//! kill -9 resumes to the uninterrupted run's numbers, and bad settings are refused naming
//! them.
use std::path::Path;
use std::process::{Command, Output};

use mjil::log::read_metrics_csv;

use crate::common::{mjil_bin, only_logdir, tempdir};

pub fn sac(out: &Path, threads: &str, extra: &[&str]) -> Output {
    Command::new(mjil_bin())
        .arg("sac")
        .args(["--env_name", "HalfCheetah-v4", "--total_timesteps", "1200"])
        .args([
            "--learning_starts",
            "400",
            "--eval_freq",
            "400",
            "--eval_episodes",
            "2",
        ])
        .args([
            "--batch_size",
            "64",
            "--hidden_size",
            "32",
            "--num_threads",
            threads,
        ])
        .arg("--output_dir")
        .arg(out)
        .args(extra)
        // The twin critics run side by side on rayon's pool: its size must not matter.
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("start mjil sac")
}

fn column(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let i = header.iter().position(|h| h == name).expect(name);
    rows.iter().map(|r| r[i]).collect()
}

#[test]
fn a_short_sac_run_logs_each_evaluation_the_same_on_any_thread_count() {
    let (one, two) = (tempdir(), tempdir());
    for (dir, threads) in [(&one, "1"), (&two, "2")] {
        let o = sac(dir.path(), threads, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let run = only_logdir(one.path());
    assert!(
        run.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("sac_HalfCheetah-v4_")
    );
    let (header, rows) = read_metrics_csv(&run.join("metrics.csv")).unwrap();
    assert_eq!(rows.len(), 3, "one row per 400 steps");
    assert_eq!(
        column(&header, &rows, "Train_EnvstepsSoFar"),
        [400.0, 800.0, 1200.0]
    );
    assert_eq!(column(&header, &rows, "Eval_NumRollouts"), [2.0; 3]);
    // Before learning starts there are no losses; after, every loss is a number.
    for name in ["qf1_loss", "qf2_loss", "actor_loss", "alpha_loss"] {
        let v = column(&header, &rows, name);
        assert!(v[0].is_nan(), "{name} before learning: {v:?}");
        assert!(v[1..].iter().all(|x| x.is_finite()), "{name}: {v:?}");
    }
    // α is tuned from 1 toward the target entropy.
    let alpha = column(&header, &rows, "alpha");
    assert_eq!(alpha[0], 1.0);
    assert!(alpha[2] < alpha[1] && alpha[1] < 1.0, "{alpha:?}");
    let params: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("params.json")).unwrap()).unwrap();
    assert_eq!(params["args"]["env_name"], "HalfCheetah-v4");
    assert_eq!(params["args"]["hidden_size"], 32);
    let (header2, rows2) = read_metrics_csv(&only_logdir(two.path()).join("metrics.csv")).unwrap();
    assert_eq!(header, header2);
    for (a, b) in rows.iter().zip(&rows2) {
        for (c, name) in header.iter().enumerate() {
            if name != "TimeSinceStart" {
                assert!(
                    a[c] == b[c] || (a[c].is_nan() && b[c].is_nan()),
                    "{name}: 1 thread {} vs 2 threads {}",
                    a[c],
                    b[c]
                );
            }
        }
    }
}

#[test]
fn a_saved_actor_is_an_expert_that_acts_as_the_run_evaluated_it() {
    let dir = tempdir();
    let o = sac(dir.path(), "2", &["--save_params"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = only_logdir(dir.path());
    let file = run.join("policy_step_1200.safetensors");
    assert!(run.join("policy_step_400.safetensors").is_file() && file.is_file());
    // `mjil expert` (and so collect, render and run_hw1's --expert_policy_file) reads it.
    let o = Command::new(mjil_bin())
        .args([
            "expert",
            "--env",
            "HalfCheetah-v4",
            "--episodes",
            "1",
            "--json",
        ])
        .arg("--expert_policy_file")
        .arg(&file)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Its actions are the run's deterministic policy's: tanh of the mean head, scaled.
    let expert = mjil::il::ExpertPolicy::load(&file).unwrap();
    let a = mjil::nn::actor_file::load_actor(&file).unwrap();
    assert_eq!(a.env, "HalfCheetah-v4");
    let obs: Vec<f64> = (0..17 * 3)
        .map(|i| ((i * 7 % 11) as f64 - 5.0) / 5.0)
        .collect();
    let mut acts = Vec::new();
    mjil::il::ExpertPolicy::act_batch(&expert, &obs, 17, &mut acts);
    assert_eq!(acts.len(), 3 * 6);
    let relu = |v: Vec<f32>| v.into_iter().map(|x| x.max(0.0)).collect::<Vec<_>>();
    for (r, row) in obs.chunks(17).enumerate() {
        let lin = |l: &mjil::nn::Linear, x: &[f32]| -> Vec<f32> {
            (0..l.out_dim)
                .map(|o| {
                    l.bias[o]
                        + (0..l.in_dim)
                            .map(|i| l.weight[o * l.in_dim + i] * x[i])
                            .sum::<f32>()
                })
                .collect()
        };
        let x: Vec<f32> = row.iter().map(|&v| v as f32).collect();
        let h = relu(lin(&a.layers[1], &relu(lin(&a.layers[0], &x))));
        for (j, m) in lin(&a.layers[2], &h).into_iter().enumerate() {
            let want = (m.tanh() * a.action_scale[j] + a.action_bias[j]) as f64;
            let got = acts[r * 6 + j];
            assert!(
                (want - got).abs() < 1e-4,
                "row {r} action {j}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn a_run_with_one_evaluation_finishes_with_its_marker() {
    let dir = tempdir();
    let o = Command::new(mjil_bin())
        .args(["sac", "--env_name", "Hopper-v4", "--total_timesteps", "600"])
        .args([
            "--learning_starts",
            "300",
            "--eval_freq",
            "600",
            "--eval_episodes",
            "1",
        ])
        .args(["--batch_size", "32", "--hidden_size", "16", "--output_dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = only_logdir(dir.path());
    assert_eq!(
        read_metrics_csv(&run.join("metrics.csv")).unwrap().1.len(),
        1
    );
    assert!(run.join("checkpoint/complete").is_file());
}

#[test]
fn bad_sac_settings_exit_2_naming_them_and_leave_nothing() {
    let dir = tempdir();
    for (extra, name) in [
        (&["--gamma", "2"][..], "gamma"),
        (&["--batch_size", "0"][..], "batch_size"),
        (&["--autotune", "maybe"][..], "autotune"),
        (&["--resume", "nowhere"][..], "nowhere"),
        // The fine-tuning settings need the data they draw from, and sane values.
        (&["--bc_data_ratio", "0.5"][..], "needs --bc_data"),
        (
            &["--bc_data_ratio", "1", "--bc_data", "x.pkl"][..],
            "bc_data_ratio",
        ),
        (&["--bc_weight", "1"][..], "needs --bc_data_ratio"),
        (&["--bc_normalize"][..], "needs --bc_weight"),
        // A share that rounds to no demonstration row (or to no row of the run's).
        (
            &["--bc_data_ratio", "0.001", "--bc_data", "x.pkl"][..],
            "0 demonstration rows",
        ),
        (&["--init_alpha", "0"][..], "init_alpha"),
        // run_hw1's flag for it: SAC's two learning rates named.
        (
            &["--learning_rate", "1e-3"][..],
            "--policy_lr (the actor's and α's) and --q_lr",
        ),
    ] {
        let o = sac(dir.path(), "1", extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(name), "{extra:?}: {err}");
    }
    let o = Command::new(mjil_bin())
        .args(["sac", "--total_timesteps", "10"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("env_name"));
    // An evaluation of a billion episodes, each kept whole: refused by its memory, not an
    // abort on the allocation (exit 134 before).
    let o = Command::new(mjil_bin())
        .args([
            "sac",
            "--env_name",
            "Hopper-v4",
            "--eval_episodes",
            "1000000000",
        ])
        .arg("--output_dir")
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("eval_episodes 1000000000"), "{err}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no folder made"
    );
}

/// Metrics rows without `TimeSinceStart` (wall time differs between runs), NaN as its bits.
fn numbers(run: &Path) -> (Vec<String>, Vec<Vec<u64>>) {
    let (header, rows) = read_metrics_csv(&run.join("metrics.csv")).unwrap();
    let t = header.iter().position(|h| h == "TimeSinceStart").unwrap();
    let rows = rows
        .iter()
        .map(|r| {
            r.iter()
                .enumerate()
                .filter(|&(c, _)| c != t)
                .map(|(_, v)| if v.is_nan() { u64::MAX } else { v.to_bits() })
                .collect()
        })
        .collect();
    (header, rows)
}

#[test]
fn a_sac_run_killed_with_kill_9_resumes_to_the_uninterrupted_runs_numbers() {
    // A buffer smaller than the run, so the resumed buffer has wrapped and old chunks go.
    let extra = ["--total_timesteps", "2400", "--buffer_size", "700"];
    let command = |out: &Path| {
        let mut c = Command::new(mjil_bin());
        c.arg("sac")
            .args(["--env_name", "HalfCheetah-v4", "--learning_starts", "400"])
            .args(["--eval_freq", "400", "--eval_episodes", "1"])
            .args([
                "--batch_size",
                "64",
                "--hidden_size",
                "32",
                "--num_threads",
                "2",
            ])
            .args(extra)
            .arg("--output_dir")
            .arg(out)
            .stdout(std::process::Stdio::null());
        c
    };
    let whole = tempdir();
    let o = command(whole.path()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let whole_run = only_logdir(whole.path());
    assert_eq!(
        std::fs::read_dir(whole_run.join("checkpoint"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect::<Vec<_>>(),
        ["complete"],
        "a finished run keeps only its marker"
    );

    let out = tempdir();
    let mut child = command(out.path()).spawn().unwrap();
    // Kill once the checkpoint of the second evaluation (past the buffer's wrap) is there.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let run = loop {
        let state = std::fs::read_dir(out.path())
            .unwrap()
            .flatten()
            .map(|e| e.path())
            .find(|d| d.join("checkpoint/replay_400.safetensors").exists());
        if let Some(run) = state {
            break run;
        }
        assert!(std::time::Instant::now() < deadline, "no second checkpoint");
        std::thread::sleep(std::time::Duration::from_millis(1));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    let rows_before = read_metrics_csv(&run.join("metrics.csv")).unwrap().1.len();
    assert!(
        (2..6).contains(&rows_before) && !run.join("checkpoint/complete").exists(),
        "the kill landed mid-run ({rows_before} rows)"
    );
    let resume = || {
        let o = Command::new(mjil_bin())
            .args(["sac", "--resume"])
            .arg(&run)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let said = resume();
    assert!(
        said.contains("resuming") && said.contains("of 2400 steps were done"),
        "{said}"
    );
    assert_eq!(
        numbers(&run),
        numbers(&whole_run),
        "resumed vs uninterrupted"
    );
    // Resuming a finished run does nothing and says so.
    assert!(resume().contains("finished all 2400 steps already"));
    assert_eq!(numbers(&run), numbers(&whole_run));
    // A stop between the marker and the cleanup after it (kill -9 there) leaves the state
    // beside the marker: the next resume finishes the cleanup.
    let ckpt = run.join("checkpoint");
    for name in ["state.safetensors", "replay_0.safetensors"] {
        std::fs::write(ckpt.join(name), b"left by a stop").unwrap();
    }
    assert!(resume().contains("finished all 2400 steps already"));
    let left: Vec<String> = std::fs::read_dir(&ckpt)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(left, ["complete"]);
}

#[test]
fn a_sac_sweep_runs_through_the_core_and_each_run_equals_a_lone_run() {
    let out = tempdir();
    let run_flags = [
        "--env_name",
        "HalfCheetah-v4",
        "--total_timesteps",
        "800",
        "--learning_starts",
        "400",
        "--eval_freq",
        "400",
        "--eval_episodes",
        "1",
        "--batch_size",
        "32",
        "--hidden_size",
        "16",
    ];
    let o = Command::new(mjil_bin())
        .args(["sweep", "--algorithm", "sac", "--param", "q_lr"])
        .args([
            "--values",
            "1e-3,3e-3",
            "--seeds",
            "1,2",
            "--jobs",
            "2",
            "--",
        ])
        .args(run_flags)
        .arg("--output_dir")
        .arg(out.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // A line per finished run, with the counts.
    let said = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = said
        .lines()
        .filter(|l| l.starts_with("done sac_"))
        .collect();
    assert_eq!(lines.len(), 4, "{said}");
    assert!(
        lines[3].contains("Eval_AverageReturn")
            && lines[3].contains("(4 done, 0 running, 0 pending, 2 at a time)"),
        "{said}"
    );
    // Never more runs at once than --jobs: the first to finish had at most one beside it and
    // left two pending (a run's rollouts once let a waiting core start every queued run).
    assert!(
        lines[0].contains("(1 done, 1 running, 2 pending, 2 at a time)")
            || lines[0].contains("(1 done, 0 running, 2 pending, 2 at a time)"),
        "{said}"
    );
    let dir = only_logdir(out.path());
    assert!(
        dir.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("sweep_q_lr_HalfCheetah-v4_")
    );
    let spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(spec["algorithm"], "sac");
    let (header, rows) = read_metrics_csv(&dir.join("sweep.csv")).unwrap();
    let want: Vec<&str> = ["q_lr", "seed"]
        .into_iter()
        .chain(mjil::rl::sac::COLUMNS)
        .collect();
    assert_eq!(header, want);
    assert_eq!(rows.len(), 4);
    for name in ["sweep.png", "sweep.svg"] {
        assert!(dir.join(name).is_file(), "{name}");
    }
    // Run q_lr 3e-3, seed 2 alone, single-threaded as a sweep's runs are: the same row.
    let lone = tempdir();
    let o = Command::new(mjil_bin())
        .arg("sac")
        .args(run_flags)
        .args(["--q_lr", "3e-3", "--seed", "2", "--num_threads", "1"])
        .arg("--output_dir")
        .arg(lone.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let member = dir.join("sac_HalfCheetah-v4_q_lr3e-3_seed2");
    assert_eq!(numbers(&member), numbers(&only_logdir(lone.path())));
    let err = Command::new(mjil_bin())
        .args([
            "sweep",
            "--algorithm",
            "ppo",
            "--param",
            "q_lr",
            "--values",
            "1",
            "--",
        ])
        .args(run_flags)
        .output()
        .unwrap();
    assert_eq!(err.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&err.stderr).contains("unknown algorithm 'ppo'; mjil has hw1, sac")
    );
}

/// A recorded setting of the wrong type (params.json's `"seed": "1"`) is named in the error,
/// with its value, not reported as the whole config's.
#[test]
fn a_recorded_setting_of_the_wrong_type_is_named() {
    use mjil::rl::SacConfig;
    let record = serde_json::json!({"env_name": "Hopper-v4", "seed": "1", "tau": 0.01});
    let e = mjil::exp::setting::from_record::<SacConfig>(
        SacConfig::SETTINGS,
        record.as_object().unwrap(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("invalid setting seed") && e.contains("\"1\""),
        "{e}"
    );
}
