//! `mjil iqlearn`, `mjil sqil` and `mjil dac`: a short run of each writes one metrics.csv row
//! per evaluation with its losses and the demonstrations' return, a run killed with kill -9
//! resumes to the uninterrupted run's numbers, bad inputs are refused naming them, and a
//! demonstration's last step is a termination only where the env fell (for DAC: leads to the
//! absorbing state).
use std::path::{Path, PathBuf};
use std::process::Command;

use mjil::log::read_metrics_csv;

use crate::common::{mjil_bin, only_logdir, root, tempdir};
use crate::run_folder::each_checkpoint_follows;

/// One Hopper-v4 trajectory of the lab's expert (`mjil collect`), in `dir`.
fn demonstrations(dir: &Path) -> PathBuf {
    let out = dir.join("hopper_1.pkl");
    let o = Command::new(mjil_bin())
        .args(["collect", "--expert_policy_file"])
        .arg(root().join("experts/Hopper-v4.safetensors"))
        .args(["--env_name", "Hopper-v4", "--num_trajs", "1", "--output"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

fn command(method: &str, data: &Path, out: &Path) -> Command {
    let mut c = Command::new(mjil_bin());
    c.arg(method)
        .args(["--env_name", "Hopper-v4", "--expert_data"])
        .arg(data)
        .args(["--total_timesteps", "1200", "--buffer_size", "700"])
        .args(["--learning_starts", "200", "--eval_freq", "400"])
        .args(["--eval_episodes", "1", "--batch_size", "32"])
        .args(["--hidden_size", "32", "--num_threads", "2"])
        .arg("--output_dir")
        .arg(out)
        .stdout(std::process::Stdio::null());
    c
}

/// A run's settings past `command`'s: DAC's discriminator at 32-32 (its default 256-256 is
/// most of a debug build's time here).
fn small(method: &str) -> &'static [&'static str] {
    if method == "dac" {
        &["--disc_hidden_size", "32"]
    } else {
        &[]
    }
}

/// Metrics rows without `TimeSinceStart`, NaN as its bits.
fn numbers(run: &Path) -> (Vec<String>, Vec<Vec<u64>>) {
    let (header, rows) = read_metrics_csv(&run.join("metrics.csv")).unwrap();
    let t = header.iter().position(|h| h == "TimeSinceStart").unwrap();
    let rows = rows
        .iter()
        .map(|r| {
            (r.iter().enumerate())
                .filter(|&(c, _)| c != t)
                .map(|(_, v)| if v.is_nan() { u64::MAX } else { v.to_bits() })
                .collect()
        })
        .collect();
    (header, rows)
}

/// The whole run, each of its checkpoints seen to follow the policy its evaluation saved;
/// then one killed with kill -9 after its second checkpoint and resumed: the same numbers.
/// Returns the whole run's folder.
fn kill_and_resume(method: &str, data: &Path, out: &Path) -> PathBuf {
    let whole = out.join("whole");
    let mut child = command(method, data, &whole)
        .args(small(method))
        .arg("--save_params")
        .spawn()
        .unwrap();
    let seen = each_checkpoint_follows(&mut child, &whole, |d, k| {
        d.join(format!("policy_step_{}.safetensors", 400 * k))
    });
    assert!(
        seen.iter().all(|&p| p),
        "a {method} checkpoint came before its policy: {seen:?}"
    );
    let whole_run = only_logdir(&whole);
    let cut = out.join("cut");
    let mut child = command(method, data, &cut)
        .args(small(method))
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let run = loop {
        // Two replay chunks: the second checkpoint (a chunk is named by its first transition,
        // which DAC's absorbing ones move past the step count).
        let chunks = |run: &Path| {
            std::fs::read_dir(run.join("checkpoint")).map_or(0, |d| {
                d.flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with("replay_"))
                    .count()
            })
        };
        let found = std::fs::read_dir(&cut)
            .ok()
            .and_then(|d| d.flatten().map(|e| e.path()).find(|d| chunks(d) >= 2));
        if let Some(run) = found {
            break run;
        }
        assert!(std::time::Instant::now() < deadline, "no second checkpoint");
        std::thread::sleep(std::time::Duration::from_millis(1));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !run.join("checkpoint/complete").exists(),
        "the kill landed mid-run"
    );
    let o = Command::new(mjil_bin())
        .args([method, "--resume"])
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("of 1200 steps were done"), "{said}");
    assert_eq!(
        numbers(&run),
        numbers(&whole_run),
        "resumed vs uninterrupted"
    );
    whole_run
}

fn column(run: &Path, name: &str) -> Vec<f64> {
    let (header, rows) = read_metrics_csv(&run.join("metrics.csv")).unwrap();
    let c = header.iter().position(|h| h == name).expect(name);
    rows.iter().map(|r| r[c]).collect()
}

#[test]
fn an_iqlearn_run_logs_its_losses_and_resumes_exactly_after_kill_9() {
    let dir = tempdir();
    let data = demonstrations(dir.path());
    let run = kill_and_resume("iqlearn", &data, dir.path());
    assert_eq!(column(&run, "Train_EnvstepsSoFar"), [400.0, 800.0, 1200.0]);
    // The lab's Hopper expert: its trajectory's return, which the run states beside its own.
    let expert = column(&run, "Expert_AverageReturn");
    assert!(
        expert.iter().all(|&r| r > 3000.0 && r == expert[0]),
        "{expert:?}"
    );
    // Hopper's loss is v0 (run_mujoco.sh), so value_loss stays empty; every row has losses.
    assert!(column(&run, "v0_loss").iter().all(|v| v.is_finite()));
    assert!(column(&run, "value_loss").iter().all(|v| v.is_nan()));
    let corr = column(&run, "reward_corr_expert");
    assert!(corr.iter().all(|r| (-1.0..=1.0).contains(r)), "{corr:?}");
    assert!(
        column(&run, "alpha")
            .iter()
            .all(|&a| (a - 0.01).abs() < 1e-8)
    );
    let params: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("params.json")).unwrap()).unwrap();
    assert_eq!(params["algorithm"], "iqlearn", "{params}");
    // The report knows the run: its method, its own settings, no `?`.
    let o = Command::new(mjil_bin())
        .arg("report")
        .arg(&run)
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(table.contains("| Hopper-v4 | IQ-Learn |"), "{table}");
    assert!(table.contains("32-32 ReLU actor and critics"), "{table}");
    assert!(
        table.contains("policy_lr 3e-5") && table.contains("expert data 1000"),
        "{table}"
    );
    assert!(!table.contains('?'), "{table}");
}

#[test]
fn a_sqil_run_logs_sacs_losses_and_resumes_exactly_after_kill_9() {
    let dir = tempdir();
    let data = demonstrations(dir.path());
    let run = kill_and_resume("sqil", &data, dir.path());
    assert_eq!(column(&run, "Train_EnvstepsSoFar"), [400.0, 800.0, 1200.0]);
    assert!(column(&run, "qf1_loss").iter().all(|v| v.is_finite()));
    // The critics learn rewards in [0, 1]: their values stay within 1 / (1 − γ).
    let q = column(&run, "qf1_values");
    assert!(q.iter().all(|v| (-1.0..=100.0).contains(v)), "{q:?}");
    assert!(column(&run, "Expert_AverageReturn")[0] > 3000.0);
}

/// DAC's run: the discriminator's columns, and the absorbing state's reward where the
/// policy's episodes ended in a fall (Hopper's random start falls within 1200 steps).
#[test]
fn a_dac_run_logs_the_discriminators_losses_and_resumes_exactly_after_kill_9() {
    let dir = tempdir();
    let data = demonstrations(dir.path());
    let run = kill_and_resume("dac", &data, dir.path());
    assert_eq!(column(&run, "Train_EnvstepsSoFar"), [400.0, 800.0, 1200.0]);
    for name in [
        "qf1_loss",
        "discriminator_loss",
        "grad_penalty",
        "expert_output",
    ] {
        assert!(column(&run, name).iter().all(|v| v.is_finite()), "{name}");
    }
    let falls: f64 = column(&run, "Train_NumEpisodes").iter().sum();
    assert!(falls > 0.0, "no episode ended");
    let absorbing = column(&run, "absorbing_reward");
    assert!(absorbing.iter().any(|v| v.is_finite()), "{absorbing:?}");
    // The expert never falls: the absorbing state is the policy's alone, so the
    // discriminator's reward for it goes below the policy's average.
    let policy = column(&run, "policy_output");
    let last = absorbing.len() - 1;
    assert!(
        absorbing[last] < policy[last],
        "{absorbing:?} vs {policy:?}"
    );
    // Without absorbing states (--learn_absorbing false) terminations cut the bootstrap, as
    // SAC's: the discriminator learns, and no row has an absorbing reward.
    let out = dir.path().join("plain");
    let o = command("dac", &data, &out)
        .args(small("dac"))
        .args(["--learn_absorbing", "false"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plain = only_logdir(&out);
    assert!(
        column(&plain, "discriminator_loss")
            .iter()
            .all(|v| v.is_finite())
    );
    assert!(
        column(&plain, "absorbing_reward")
            .iter()
            .all(|v| v.is_nan())
    );
}

#[test]
fn bad_imitation_inputs_exit_2_naming_them_and_leave_nothing() {
    let dir = tempdir();
    let data = demonstrations(dir.path());
    let cheetah = dir.path().join("cheetah.pkl");
    let o = Command::new(mjil_bin())
        .args(["collect", "--expert_policy_file"])
        .arg(root().join("experts/HalfCheetah-v4.safetensors"))
        .args([
            "--env_name",
            "HalfCheetah-v4",
            "--num_trajs",
            "1",
            "--ep_len",
            "50",
        ])
        .arg("--output")
        .arg(&cheetah)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("runs");
    for (method, data, extra, said) in [
        (
            "iqlearn",
            &data,
            &["--num_expert_trajs", "2"][..],
            "num_expert_trajs",
        ),
        (
            "sqil",
            &data,
            &["--num_expert_trajs", "0"][..],
            "num_expert_trajs",
        ),
        ("iqlearn", &data, &["--loss", "value_expert"][..], "loss"),
        ("dac", &data, &["--gail_loss", "wgan"][..], "gail_loss"),
        ("dac", &data, &["--lambd", "-1"][..], "lambd"),
        (
            "dac",
            &data,
            &["--disc_hidden_size", "100000000"][..],
            "invalid setting disc_hidden_size",
        ),
        ("dac", &cheetah, &[][..], "cheetah.pkl"),
        ("iqlearn", &cheetah, &[][..], "cheetah.pkl"),
        ("sqil", &cheetah, &[][..], "cheetah.pkl"),
    ] {
        let o = command(method, data, &out).args(extra).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{method} {extra:?}: {err}");
        assert!(err.contains(said), "{method} {extra:?}: {err}");
    }
    let o = Command::new(mjil_bin())
        .args(["iqlearn", "--env_name", "Hopper-v4"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("expert_data"));
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().count() == 0);
}

/// Hopper with no control falls: the env's own termination ends the path, and only that
/// last step is a termination; the same path cut before the fall (a time limit) is not.
#[test]
fn a_demonstration_ends_in_a_termination_only_where_the_env_fell() {
    use mjil::env::{EnvOptions, make};
    let mut env = make("Hopper-v4", &EnvOptions::default()).unwrap();
    env.reset(Some(0));
    let mut path = mjil::run::Trajectory::new(11, 3);
    let action = [0.0, 0.0, -1.0];
    for _ in 0..1000 {
        let ob = env.obs().to_vec();
        let step = env.step(&action).unwrap();
        path.observation.extend(&ob);
        path.action.extend(action);
        path.reward.push(step.reward);
        path.next_observation.extend(step.obs);
        let done = step.terminated || step.truncated;
        path.terminal.push(done as u8 as f64);
        if done {
            assert!(step.terminated, "Hopper fell");
            break;
        }
    }
    let n = path.len();
    assert!(n < 1000, "Hopper fell before the time limit ({n} steps)");
    let terminates = mjil::run::data_check::last_step_terminates("Hopper-v4", &path).unwrap();
    assert_eq!(terminates, Some(true));
    let mut cut = path.clone();
    let k = n / 2;
    cut.observation.truncate(k * 11);
    cut.next_observation.truncate(k * 11);
    cut.action.truncate(k * 3);
    cut.reward.truncate(k);
    cut.terminal.truncate(k);
    let cut_ends = mjil::run::data_check::last_step_terminates("Hopper-v4", &cut).unwrap();
    assert_eq!(cut_ends, Some(false));
    let bounds = ([-1.0; 3], [1.0; 3]);
    let d = mjil::rl::demos::demonstrations(&[path, cut], &[true, false], (&bounds.0, &bounds.1));
    let dones = d.replay.chunk_since(0).terminations;
    assert_eq!(dones.iter().sum::<f32>(), 1.0);
    assert_eq!(dones[n - 1], 1.0);
    // DAC's view: the fall leads to the absorbing state, which leads to itself with a zero
    // action (the transition after it); no transition is done; the cut path's end keeps its
    // observation.
    let c = mjil::rl::absorbing::demonstrations(&d.replay).chunk_since(0);
    assert_eq!(c.len(), d.replay.len() + 1);
    let row = |v: &[f32], i: usize| v[i * 12..(i + 1) * 12].to_vec();
    let absorbing: Vec<f32> = (0..12).map(|j| (j == 11) as u8 as f32).collect();
    assert_eq!(row(&c.next_obs, n - 1), absorbing);
    assert_eq!(row(&c.obs, n), absorbing);
    assert_eq!(row(&c.next_obs, n), absorbing);
    assert!(c.actions[n * 3..(n + 1) * 3].iter().all(|&a| a == 0.0));
    assert_eq!(row(&c.next_obs, c.len() - 1)[11], 0.0);
    assert!(c.terminations.iter().all(|&d| d == 0.0));
}
