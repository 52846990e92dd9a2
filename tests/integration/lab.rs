//! The lab's run_hw1 flags end to end: validation split and loss, history windows and β
//! schedules (lab_data.rs: expert data, warm start, resume; lab_flags.rs: bad values and
//! the typed config); the small Hopper run they all share.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mjil::il::{BetaSchedule, ReplayBuffer, held_out};
use mjil::log::read_metrics_csv;
use mjil::nn::{Workspace, load_policy};
use mjil::run::{Policy, RolloutActor, Trajectory, load_paths, sample_trajectory, window_into};

use crate::common::{expert, mjil_bin, only_logdir, run_hw1_bin, tempdir};

pub fn hopper() -> Option<(PathBuf, PathBuf)> {
    Some((expert("Hopper.pkl")?, expert("expert_data_Hopper-v4.pkl")?))
}

/// A small Hopper-v4 run (200-step episodes, 100 train steps unless `extra` says) into
/// `out` with `extra` flags.
pub fn command(out: &Path, extra: &[&str]) -> Command {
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

pub fn hw1(out: &Path, extra: &[&str]) -> Output {
    command(out, extra).output().expect("start run_hw1")
}

pub fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// One metrics.csv column, by name, one value per row.
pub fn column(dir: &Path, name: &str) -> Vec<f64> {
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
    let actor = RolloutActor {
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
