//! The lab's run_hw1 flags end to end: validation split and loss, history windows, β
//! schedules, expert data amount and `mjil collect`, warm start, `--resume` after `kill -9`,
//! and bad values (exit 2 naming the flag).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mjil::il::{
    Actor, BetaSchedule, ExpertPolicy, Policy, ReplayBuffer, TIMING_COLUMNS, Trajectory, held_out,
    load_paths, sample_trajectory, window_into,
};
use mjil::log::read_metrics_csv;
use mjil::nn::{Workspace, load_policy};

use crate::common::{expert, mjil_bin, only_logdir, run_hw1_bin, tempdir};

fn hopper() -> Option<(PathBuf, PathBuf)> {
    Some((expert("Hopper.pkl")?, expert("expert_data_Hopper-v4.pkl")?))
}

/// A small Hopper-v4 run (200-step episodes, 100 train steps unless `extra` says) into
/// `out` with `extra` flags.
fn command(out: &Path, extra: &[&str]) -> Command {
    let (epf, ed) = hopper().expect("Hopper files");
    // Absolute, so a test may run it from another folder.
    let (epf, ed) = (epf.canonicalize().unwrap(), ed.canonicalize().unwrap());
    let mut c = Command::new(run_hw1_bin());
    c.args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args(["-env", "Hopper-v4", "-exp", "lab", "--ep_len", "200"])
        .args(["--batch_size", "400", "--eval_batch_size", "400"])
        .args(["--video_log_freq", "-1", "--num_threads", "2"])
        .arg("--output_dir")
        .arg(out)
        .args(extra);
    if !extra.contains(&"--num_agent_train_steps_per_iter") {
        c.args(["--num_agent_train_steps_per_iter", "100"]);
    }
    c
}

fn hw1(out: &Path, extra: &[&str]) -> Output {
    command(out, extra).output().expect("start run_hw1")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// One metrics.csv column, by name, one value per row.
fn column(dir: &Path, name: &str) -> Vec<f64> {
    let (header, rows) = read_metrics_csv(&dir.join("metrics.csv")).unwrap();
    let i = header.iter().position(|h| h == name).expect(name);
    rows.iter().map(|r| r[i]).collect()
}

#[test]
fn held_out_trajectories_are_whole_disjoint_and_sized_by_the_fraction() {
    for n in 2..40 {
        for f in [0.1, 0.25, 0.5, 0.9] {
            let h = held_out(n, f, 7, 3);
            let want = ((f * n as f64).round() as usize).clamp(1, n - 1);
            assert_eq!(h.len(), want, "n {n} fraction {f}");
            assert!(h.windows(2).all(|w| w[0] < w[1]), "sorted, distinct: {h:?}");
            assert!(h.iter().all(|&i| i < n));
            assert_eq!(h, held_out(n, f, 7, 3), "the same seed, the same split");
        }
    }
    assert!(
        held_out(1, 0.5, 7, 0).is_empty(),
        "one trajectory is never held out"
    );
    assert!(held_out(10, 0.0, 7, 0).is_empty());
    assert_ne!(
        held_out(20, 0.5, 7, 1),
        held_out(20, 0.5, 7, 2),
        "each iteration draws anew"
    );
}

#[test]
fn validation_loss_is_the_training_loss_on_the_held_out_paths() {
    let Some((_, ed)) = hopper() else { return };
    let dir = tempdir();
    let o = hw1(
        dir.path(),
        &["--validation_fraction", "0.5", "--save_params"],
    );
    ok(&o);
    let run = only_logdir(dir.path());
    let split = std::fs::read_to_string(run.join("validation_split.csv")).unwrap();
    let row: Vec<&str> = split
        .lines()
        .nth(1)
        .expect("iteration 0's row")
        .split(',')
        .collect();
    assert_eq!(row[..2], ["0", "2"], "{split}");
    let held: usize = row[2].parse().unwrap();
    // The expert data's two episodes: one held out, one trained on.
    let paths = load_paths(&ed).unwrap();
    let val = &paths[held];
    let policy = load_policy(&run.join("policy_itr_0.safetensors"), None).unwrap();
    let obs: Vec<f32> = val.observation.iter().map(|&x| x as f32).collect();
    let mut ws = Workspace::default();
    let pred = policy.mlp.forward(&obs, &mut ws);
    let by_hand = pred
        .iter()
        .zip(&val.action)
        .map(|(&p, &a)| (p as f64 - a).abs())
        .sum::<f64>()
        / pred.len() as f64;
    let logged = column(&run, "Validation_Loss")[0];
    assert!(
        ((logged - by_hand) / by_hand).abs() < 1e-6,
        "Validation_Loss {logged} vs L1 by hand on trajectory {held}: {by_hand}"
    );
    // The training loss is on the other trajectory only: different from the held-out one.
    let train = column(&run, "Training_Loss_Avg100")[0];
    assert!(train.is_finite() && train != logged);
    let bc = tempdir();
    ok(&hw1(bc.path(), &[]));
    assert!(
        column(&only_logdir(bc.path()), "Validation_Loss")[0].is_nan(),
        "no split, no Validation_Loss"
    );
}

#[test]
fn dagger_batches_are_split_by_trajectory_each_iteration() {
    if hopper().is_none() {
        return;
    }
    let dir = tempdir();
    // 400-step batches of episodes up to 200 steps: at least two trajectories each.
    let o = hw1(
        dir.path(),
        &[
            "--do_dagger",
            "--n_iter",
            "3",
            "--validation_fraction",
            "0.4",
        ],
    );
    ok(&o);
    let run = only_logdir(dir.path());
    let split = std::fs::read_to_string(run.join("validation_split.csv")).unwrap();
    let rows: Vec<Vec<String>> = split
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 3, "{split}");
    for (itr, r) in rows.iter().enumerate() {
        assert_eq!(r[0], itr.to_string());
        let n: usize = r[1].parse().unwrap();
        let ids: Vec<usize> = r[2].split(' ').map(|x| x.parse().unwrap()).collect();
        assert_eq!(ids, held_out(n, 0.4, 1, itr), "iteration {itr}: {split}");
    }
    let v = column(&run, "Validation_Loss");
    assert!(v.iter().all(|x| x.is_finite() && *x > 0.0), "{v:?}");
}

#[test]
fn history_windows_repeat_the_first_observation_at_an_episode_start() {
    // Rows 0..4 of width 2: [0,0], [1,1], ...
    let rows: Vec<f64> = (0..5).flat_map(|r| [r as f64, r as f64 + 0.5]).collect();
    let window = |t: usize, k: usize| {
        let mut w = Vec::new();
        window_into(&rows, 2, t, k, &mut w);
        w.chunks(2).map(|c| c[0] as usize).collect::<Vec<_>>()
    };
    assert_eq!(window(0, 3), [0, 0, 0]);
    assert_eq!(window(1, 3), [0, 0, 1]);
    assert_eq!(window(2, 3), [0, 1, 2]);
    assert_eq!(window(4, 3), [2, 3, 4], "the episode's end");
    assert_eq!(window(4, 1), [4]);
    assert_eq!(window(3, 5), [0, 0, 1, 2, 3]);

    // The buffer builds the same windows, also after evicting the oldest transitions.
    let path = |len: usize, base: f64| {
        let mut p = Trajectory::new(1, 1);
        for t in 0..len {
            p.observation.push(base + t as f64);
            p.next_observation.push(base + t as f64 + 1.0);
            p.action.push(t as f64);
            p.reward.push(0.0);
            p.terminal.push((t + 1 == len) as u8 as f64);
        }
        p
    };
    let mut buf = ReplayBuffer::new(1, 1, 6, 3);
    buf.add_rollouts(&[path(4, 100.0), path(4, 200.0)]);
    assert_eq!(buf.len(), 6, "the two oldest evicted");
    let all: Vec<Vec<f32>> = (0..6)
        .map(|i| {
            let mut w = Vec::new();
            buf.window(i, &mut w);
            w
        })
        .collect();
    assert_eq!(
        all,
        [
            vec![100.0, 101.0, 102.0],
            vec![101.0, 102.0, 103.0],
            vec![200.0, 200.0, 200.0],
            vec![200.0, 200.0, 201.0],
            vec![200.0, 201.0, 202.0],
            vec![201.0, 202.0, 203.0],
        ]
    );
}

/// Records every window it is asked to act on; acts zeros.
struct Recorder {
    k: usize,
    seen: std::sync::Mutex<Vec<Vec<f64>>>,
}

impl Policy for Recorder {
    fn act_batch(&self, obs: &[f64], _: usize, actions: &mut Vec<f64>) {
        self.seen.lock().unwrap().push(obs.to_vec());
        actions.clear();
        actions.extend([0.0; 3]);
    }
    fn history_len(&self) -> usize {
        self.k
    }
}

#[test]
fn rollouts_give_the_learner_the_windows_the_buffer_trains_on() {
    let mut env = mjil::env::make("Hopper-v4", &Default::default()).unwrap();
    let learner = Recorder {
        k: 3,
        seen: Default::default(),
    };
    let actor = Actor {
        learner: &learner,
        expert: None,
        beta: 0.0,
        action_noise: 0.0,
        stop: None,
    };
    let path = sample_trajectory(env.as_mut(), &actor, 30, 5).unwrap();
    let seen = learner.seen.into_inner().unwrap();
    assert_eq!(seen.len(), path.len());
    let mut buf = ReplayBuffer::new(11, 3, 1000, 3);
    buf.add_rollouts(std::slice::from_ref(&path));
    for (t, got) in seen.iter().enumerate() {
        let mut want = Vec::new();
        window_into(&path.observation, 11, t, 3, &mut want);
        assert_eq!(got, &want, "step {t}");
        let mut from_buffer = Vec::new();
        buf.window(t, &mut from_buffer);
        let as_f32: Vec<f32> = want.iter().map(|&x| x as f32).collect();
        assert_eq!(from_buffer, as_f32, "step {t}");
    }
}

#[test]
fn a_history_policy_saves_its_length_and_replays_through_render_s_loader() {
    if hopper().is_none() {
        return;
    }
    let dir = tempdir();
    ok(&hw1(dir.path(), &["--history_len", "3", "--save_params"]));
    let run = only_logdir(dir.path());
    let p = load_policy(
        &run.join("policy_itr_0.safetensors"),
        Some((11, 3, "Hopper-v4")),
    )
    .unwrap();
    assert_eq!((p.history_len, p.mlp.ob_dim), (3, 33));
    assert_eq!(p.history_len(), 3, "the saved policy acts on windows");
    let params = std::fs::read_to_string(run.join("params.json")).unwrap();
    assert!(params.contains("\"history_len\": 3"), "{params}");
    if crate::common::gl() {
        let mp4 = dir.path().join("h.mp4");
        let o = Command::new(mjil_bin())
            .args(["render", "--env", "Hopper-v4", "--steps", "10", "--policy"])
            .arg(run.join("policy_itr_0.safetensors"))
            .arg("--out")
            .arg(&mp4)
            .output()
            .unwrap();
        ok(&o);
        assert!(mp4.metadata().unwrap().len() > 1000);
    }
}

#[test]
fn the_logged_beta_follows_each_schedule() {
    if hopper().is_none() {
        return;
    }
    for (flags, want) in [
        (
            vec!["--dagger_beta_schedule", "constant:0.3"],
            [0.3, 0.3, 0.3],
        ),
        (
            vec!["--dagger_beta_schedule", "exponential:1.0,0.9"],
            [1.0, 0.9, 0.81],
        ),
        (
            vec!["--dagger_beta", "1.0", "--dagger_beta_decay", "0.9"],
            [1.0, 0.9, 0.81],
        ),
        (vec!["--dagger_beta_schedule", "linear:2"], [1.0, 0.5, 0.0]),
        (vec![], [0.0, 0.0, 0.0]),
    ] {
        let dir = tempdir();
        let mut args = vec![
            "--do_dagger",
            "--n_iter",
            "4",
            "--num_agent_train_steps_per_iter",
            "10",
        ];
        args.extend(&flags);
        ok(&hw1(dir.path(), &args));
        let beta = column(&only_logdir(dir.path()), "DAgger_Beta");
        assert!(
            beta[0].is_nan(),
            "{flags:?}: iteration 0 trains on the expert's data"
        );
        for (i, (got, w)) in beta[1..].iter().zip(want).enumerate() {
            assert!(
                (got - w).abs() < 1e-12,
                "{flags:?}: i = {i}: β {got}, want {w}"
            );
        }
    }
    let s: BetaSchedule = "linear:5".parse().unwrap();
    assert_eq!(
        (0..7).map(|i| s.beta(i)).collect::<Vec<_>>(),
        [1.0, 0.8, 0.6, 0.4, 0.2, 0.0, 0.0]
    );
}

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
    let mismatch = mjil::il::data_check::physics_mismatch("Hopper-v4", &np)
        .unwrap()
        .unwrap();
    assert!(
        mismatch < 1e-6,
        "replaying the executed actions: {mismatch}"
    );
    let mut labels_only = np.clone();
    labels_only[0].executed_action = None;
    let off = mjil::il::data_check::physics_mismatch("Hopper-v4", &labels_only)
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

#[test]
fn bad_lab_values_exit_2_naming_the_flag() {
    let Some((_, _)) = hopper() else { return };
    let dir = tempdir();
    for (flags, names) in [
        (vec!["--validation_fraction", "1"], "validation_fraction"),
        (vec!["--validation_fraction", "-0.1"], "validation_fraction"),
        (vec!["--history_len", "0"], "history_len"),
        (vec!["--history_len", "1000"], "history_len"),
        (
            vec!["--dagger_beta_schedule", "cosine:3"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "linear:0"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "exponential:2,0.5"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "exponential:1"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "linear:3", "--dagger_beta", "0.5"],
            "dagger_beta",
        ),
        // β settings on behaviour cloning would be ignored: refused.
        (
            vec!["--dagger_beta", "0.5"],
            "dagger_beta: only DAgger reads it",
        ),
        (
            vec!["--dagger_beta_schedule", "constant:0.3"],
            "dagger_beta_schedule: only DAgger reads it",
        ),
        (
            vec!["--dagger_beta_decay", "0.9"],
            "add --do_dagger, or drop it",
        ),
        (vec!["--num_expert_trajs", "5"], "num_expert_trajs"),
        (vec!["--num_expert_trajs", "0"], "num_expert_trajs"),
        (vec!["--dropout", "1"], "dropout"),
        (vec!["--weight_decay", "-1"], "weight_decay"),
        (
            vec!["--init_policy", "/nonexistent/p.safetensors"],
            "p.safetensors",
        ),
        (vec!["--resume", "/nonexistent/run"], "resume"),
    ] {
        let o = hw1(dir.path(), &flags);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(names), "{flags:?}: {err}");
    }
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "bad flags leave no log folder"
    );
}

#[test]
fn lab_flags_sweep_and_report_as_columns() {
    let Some((epf, ed)) = hopper() else { return };
    let dir = tempdir();
    let o = Command::new(mjil_bin())
        .args(["sweep", "--param", "dagger_beta_schedule"])
        .args([
            "--values",
            "constant:0.5;exponential:1,0.5",
            "--seeds",
            "1",
            "--",
        ])
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args([
            "-env",
            "Hopper-v4",
            "-exp",
            "beta",
            "--do_dagger",
            "--n_iter",
            "2",
        ])
        .args([
            "--ep_len",
            "200",
            "--batch_size",
            "400",
            "--eval_batch_size",
            "400",
        ])
        .args([
            "--num_agent_train_steps_per_iter",
            "50",
            "--video_log_freq",
            "-1",
        ])
        .arg("--output_dir")
        .arg(dir.path())
        .output()
        .unwrap();
    ok(&o);
    let sweep = only_logdir(dir.path());
    let csv = std::fs::read_to_string(sweep.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let beta = header.iter().position(|h| *h == "DAgger_Beta").unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows[0].starts_with("constant:0.5,1,"), "{csv}");
    assert!(
        rows[1].starts_with("\"exponential:1,0.5\",1,"),
        "a quoted value: {csv}"
    );
    // After the quoted value, the cells line up with the header again.
    let cells = |r: &str| -> Vec<String> {
        let rest = r.rsplit_once("\",").map_or(r, |(_, b)| b);
        let mut v: Vec<String> = rest.split(',').map(String::from).collect();
        if r.starts_with('"') {
            v.insert(0, "value".into());
        }
        v
    };
    assert_eq!(cells(rows[0])[beta], "0.5");
    assert_eq!(cells(rows[1])[beta], "1.0");
    for name in ["sweep.png", "sweep.svg"] {
        assert!(sweep.join(name).metadata().unwrap().len() > 1000, "{name}");
    }
    let out = dir.path().join("beta.png");
    let o = Command::new(mjil_bin())
        .arg("plot")
        .arg(&sweep)
        .args(["-d", "DAgger_Beta", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    ok(&o);
    assert!(out.metadata().unwrap().len() > 1000);
    let o = Command::new(mjil_bin())
        .arg("report")
        .arg(&sweep)
        .output()
        .unwrap();
    ok(&o);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("| dagger_beta_schedule |") && table.contains("| exponential:1,0.5 |"),
        "{table}"
    );
}

#[test]
fn run_hw1_flags_are_one_typed_config_from_every_face() {
    use mjil::exp::setting::{from_given, from_record, given_from_argv};
    use mjil::il::Hw1Config;
    let base = [
        "-epf", "E.pkl", "-ed", "D.pkl", "-env", "Ant-v4", "-exp", "x",
    ];
    for extra in [
        vec![],
        vec!["--do_dagger", "-n", "5", "--dagger_beta", "0.5"],
        vec![
            "--dagger_beta_schedule",
            "linear:3",
            "--history_len",
            "2",
            "--ep_len",
            "300",
        ],
        vec![
            "--loss",
            "nll",
            "-lr",
            "1e-4",
            "--dropout",
            "0.25",
            "--save_params",
        ],
        vec![
            "--num_expert_trajs",
            "3",
            "--init_policy",
            "p.safetensors",
            "--video_free_camera",
        ],
    ] {
        let argv: Vec<String> = base.iter().chain(&extra).map(|s| s.to_string()).collect();
        // The command line (clap, from the declaration).
        let given =
            mjil::cli::hw1::parse(std::iter::once("run_hw1".to_string()).chain(argv.clone()))
                .unwrap_or_else(|e| panic!("{extra:?}: {e}"));
        let cli: Hw1Config = from_given(Hw1Config::SETTINGS, &given).unwrap();
        // Python's list of words, without clap.
        let words: Hw1Config = from_given(
            Hw1Config::SETTINGS,
            &given_from_argv(Hw1Config::SETTINGS, &argv).unwrap(),
        )
        .unwrap();
        assert_eq!(words, cli, "{extra:?}");
        // Ray and Python's keyword arguments: the config as JSON data, by name.
        let json = serde_json::to_value(&cli).unwrap();
        let data: Hw1Config = from_given(Hw1Config::SETTINGS, json.as_object().unwrap()).unwrap();
        assert_eq!(data, cli, "{extra:?}");
        // params.json's record, read back for a resume.
        let record = cli.recorded();
        let again: Hw1Config =
            from_record(Hw1Config::SETTINGS, record.as_object().unwrap()).unwrap();
        assert_eq!(again.beta_schedule(), cli.beta_schedule(), "{extra:?}");
        assert_eq!(again.recorded(), record, "{extra:?}");
    }
    // The values are typed: what a flag said is what the config holds.
    let given = mjil::cli::hw1::parse(
        [
            "run_hw1", "-epf", "E.pkl", "-ed", "D.pkl", "-env", "Ant-v4", "-exp", "x",
        ]
        .into_iter()
        .chain(["--do_dagger", "-n", "5", "-lr", "1e-4", "--loss", "mse"])
        .map(String::from),
    )
    .unwrap();
    let cfg: Hw1Config = from_given(Hw1Config::SETTINGS, &given).unwrap();
    assert!(cfg.do_dagger);
    assert_eq!((cfg.n_iter, cfg.learning_rate), (5, 1e-4));
    assert_eq!(cfg.loss, mjil::nn::Loss::Mse);
    assert_eq!(
        (cfg.batch_size, cfg.size, cfg.seed),
        (1000, 64, 1),
        "CS285's defaults"
    );
    assert_eq!(cfg.expert_policy_file, std::path::PathBuf::from("E.pkl"));
}

#[test]
fn settings_from_data_are_checked_by_name_and_type() {
    use mjil::exp::setting::from_given;
    use mjil::il::Hw1Config;
    let with = |extra: serde_json::Value| {
        let mut m = serde_json::json!({
            "expert_policy_file": "E.pkl", "expert_data": "D.pkl", "env_name": "Ant-v4",
            "exp_name": "x",
        });
        m.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        from_given::<Hw1Config>(Hw1Config::SETTINGS, m.as_object().unwrap())
    };
    let err = with(serde_json::json!({"n_itr": 5})).unwrap_err();
    assert!(
        matches!(err, mjil::Error::UnknownSetting { ref name, .. } if name == "n_itr"),
        "{err}"
    );
    let err = with(serde_json::json!({"n_iter": -5}))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("n_iter") && err.contains("must be positive (got -5)"),
        "{err}"
    );
    let err = with(serde_json::json!({"learning_rate": "fast"}))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("learning_rate") && err.contains("'fast' is not a number"),
        "{err}"
    );
    let err = with(serde_json::json!({"dagger_beta": 0.5, "dagger_beta_schedule": "linear:3"}))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("dagger_beta_schedule") && err.contains("dagger_beta"),
        "{err}"
    );
    // Text where a number is due reads as the command line reads it; None is the default.
    let cfg = with(serde_json::json!({"n_iter": "3", "ep_len": null, "seed": 7})).unwrap();
    assert_eq!((cfg.n_iter, cfg.ep_len, cfg.seed), (3, None, 7));
    let err = from_given::<Hw1Config>(Hw1Config::SETTINGS, &serde_json::Map::new())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("expert_policy_file") && err.contains("required"),
        "{err}"
    );
}
