//! `mjil sac` started from a cloned policy: `--init_policy` takes a SAC actor file (and
//! refuses others), `--bc_data` clones expert paths into the actor before RL.
use std::path::Path;
use std::process::Command;

use mjil::log::read_metrics_csv;

use crate::common::{mjil_bin, only_logdir, tempdir};
use crate::sac::sac;

/// `--init_policy` starts the actor from a SAC actor file: before learning starts, the actor
/// the run saves is the file's, tensor for tensor. run_hw1's policies and actors of another
/// width are refused (exit 2) before a folder is made, saying why.
#[test]
fn init_policy_starts_the_actor_from_a_sac_actor_file_and_refuses_others() {
    let dir = tempdir();
    let first = dir.path().join("first");
    let o = sac(&first, "2", &["--save_params"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trained = only_logdir(&first).join("policy_step_1200.safetensors");
    // Its curve is drawn at env steps (its TensorBoard steps), not evaluation indices.
    let svg = dir.path().join("curve.svg");
    let o = Command::new(mjil_bin())
        .arg("plot")
        .arg(only_logdir(&first))
        .arg("-o")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let texts = crate::figures::svg_texts(&std::fs::read_to_string(&svg).unwrap());
    assert!(texts.iter().any(|t| t == "Env steps"), "{texts:?}");
    assert!(
        texts.iter().any(|t| t == "1200" || t == "1000"),
        "{texts:?}"
    );
    let again = dir.path().join("again");
    let init = ["--init_policy", trained.to_str().unwrap()];
    let o = Command::new(mjil_bin())
        .args([
            "sac",
            "--env_name",
            "HalfCheetah-v4",
            "--total_timesteps",
            "400",
        ])
        .args(["--learning_starts", "1000", "--eval_freq", "400"])
        .args([
            "--eval_episodes",
            "1",
            "--hidden_size",
            "32",
            "--save_params",
        ])
        .args(init)
        .arg("--output_dir")
        .arg(&again)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = only_logdir(&again);
    let saved = mjil::nn::actor_file::load_actor(&run.join("policy_step_400.safetensors"));
    let mut want = mjil::nn::actor_file::load_actor(&trained).unwrap();
    want.env = "HalfCheetah-v4".into();
    assert_eq!(saved.unwrap(), want, "no update before learning_starts");
    let params = std::fs::read_to_string(run.join("params.json")).unwrap();
    assert!(params.contains(trained.to_str().unwrap()), "{params}");
    // A critic warm-up holds the actor while the critics learn.
    let warm = dir.path().join("warm");
    let o = Command::new(mjil_bin())
        .args([
            "sac",
            "--env_name",
            "HalfCheetah-v4",
            "--total_timesteps",
            "400",
        ])
        .args(["--learning_starts", "100", "--critic_warmup_steps", "1000"])
        .args([
            "--eval_freq",
            "400",
            "--eval_episodes",
            "1",
            "--hidden_size",
            "32",
        ])
        .args(["--batch_size", "64", "--save_params"])
        .args(init)
        .arg("--output_dir")
        .arg(&warm)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = only_logdir(&warm);
    let saved = mjil::nn::actor_file::load_actor(&run.join("policy_step_400.safetensors"));
    assert_eq!(
        saved.unwrap(),
        want,
        "the actor is held while the critics warm up"
    );
    let (header, rows) = read_metrics_csv(&run.join("metrics.csv")).unwrap();
    let col = |n: &str| rows[0][header.iter().position(|h| h == n).unwrap()];
    assert!(col("qf1_loss").is_finite() && col("actor_loss").is_nan());

    // Refused: another hidden size, and a run_hw1 policy (a tanh MLP).
    let hw1 = dir.path().join("bc.safetensors");
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(1);
    let mlp = mjil::nn::Mlp::new(17, 6, 2, 64, &mut rng);
    mjil::nn::save_policy(&hw1, &mlp, mjil::nn::Loss::L1, 1).unwrap();
    let refused = dir.path().join("refused");
    for (file, hidden, says) in [
        (&trained, "64", "hidden size 32"),
        (&hw1, "32", "or start SAC from a clone with --bc_data"),
    ] {
        let o = Command::new(mjil_bin())
            .args([
                "sac",
                "--env_name",
                "HalfCheetah-v4",
                "--hidden_size",
                hidden,
            ])
            .arg("--init_policy")
            .arg(file)
            .arg("--output_dir")
            .arg(&refused)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("init_policy") && err.contains(says), "{err}");
        assert!(err.contains(file.to_str().unwrap()), "{err}");
    }
    assert!(!refused.exists(), "no folder for a refused run");
}

/// `--bc_data` clones expert paths into the actor before RL (its first evaluation, before
/// learning starts, is the cloned actor's, not the fresh one's); another env's data is
/// refused with exit 2, naming the file.
#[test]
fn bc_data_clones_the_expert_into_the_actor_first_and_refuses_another_envs_data() {
    let dir = tempdir();
    let experts = crate::common::root().join("experts");
    let collect = |env: &str, file: &str| {
        let out = dir.path().join(format!("{env}.pkl"));
        let o = Command::new(mjil_bin())
            .args([
                "collect",
                "--env_name",
                env,
                "--num_trajs",
                "2",
                "--ep_len",
                "200",
            ])
            .arg("--expert_policy_file")
            .arg(experts.join(file))
            .arg("--output")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let cheetah = collect("HalfCheetah-v4", "HalfCheetah-v4.safetensors");
    let hopper = collect("Hopper-v4", "Hopper-v4.safetensors");
    let first_eval = |out: &Path| {
        let (header, rows) = read_metrics_csv(&only_logdir(out).join("metrics.csv")).unwrap();
        let col = header.iter().position(|h| h == "Eval_AverageReturn");
        rows[0][col.unwrap()]
    };
    let plain = dir.path().join("plain");
    assert!(sac(&plain, "2", &[]).status.success());
    let cloned = dir.path().join("cloned");
    let bc = ["--bc_data", cheetah.to_str().unwrap(), "--bc_steps", "300"];
    let o = sac(&cloned, "2", &bc);
    let out = String::from_utf8_lossy(&o.stdout) + String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("bc_data: the actor first clones 400 transitions"),
        "{out}"
    );
    let (before, after) = (first_eval(&plain), first_eval(&cloned));
    assert!(after > before + 50.0, "{before} -> {after}");
    // Fine-tuning with the demonstrations in every batch and a cloning term in the actor's
    // loss, the clone collecting from the first step, α starting small.
    let tuned = dir.path().join("tuned");
    let mut args = bc.to_vec();
    args.extend(["--bc_data_ratio", "0.5", "--bc_weight", "10"]);
    args.extend(["--actor_warmup", "--init_alpha", "0.01"]);
    let o = sac(&tuned, "2", &args);
    let out = String::from_utf8_lossy(&o.stdout) + String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("bc_data_ratio: 0.5 of every batch from its 400 transitions"),
        "{out}"
    );
    let (header, rows) = read_metrics_csv(&only_logdir(&tuned).join("metrics.csv")).unwrap();
    let alpha = header.iter().position(|h| h == "alpha").unwrap();
    assert_eq!(rows[0][alpha], 0.01f32 as f64, "α starts at --init_alpha");
    let refused = dir.path().join("refused");
    let o = sac(&refused, "2", &["--bc_data", hopper.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(hopper.to_str().unwrap()), "{err}");
    assert!(!refused.exists());
}

/// `--bc_normalize` divides the actor's Q term by the batch's mean |min Q| (TD3+BC's λ): the
/// actor's step is then the same whatever the critics' scale, where without it a critic ten
/// times larger pulls the actor ten times harder from its demonstrations.
#[test]
fn bc_normalize_makes_the_actors_step_independent_of_the_critics_scale() {
    use mjil::rl::SacConfig;
    use mjil::rl::update::{Agent, Minibatch, RngNoise};
    let (ob, ac, rows) = (5, 2, 64);
    let step = |normalize: bool, q_scale: f32| -> Vec<f32> {
        let given = serde_json::json!({
            "env_name": "Hopper-v4", "hidden_size": 16, "batch_size": rows,
            "q_lr": 1e-30, "bc_weight": 0.4, "bc_normalize": normalize,
        });
        let cfg: SacConfig =
            mjil::exp::setting::from_given(SacConfig::SETTINGS, given.as_object().unwrap())
                .unwrap();
        let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(7);
        let mut agent = Agent::new(&cfg, ob, &[-1.0; 2], &[1.0; 2], &mut rng);
        // The same critics, their values times q_scale: the last layer scaled.
        for q in [&mut agent.qf1, &mut agent.qf2] {
            let last = q.net.layers.last_mut().unwrap();
            last.weight.iter_mut().for_each(|w| *w *= q_scale);
            last.bias.iter_mut().for_each(|b| *b *= q_scale);
        }
        let data = |n: usize, k: u64| -> Vec<f32> {
            (0..n)
                .map(|i| ((i as u64 * 7919 + k) % 97) as f32 / 48.5 - 1.0)
                .collect()
        };
        let (obs, next_obs, actions) = (data(rows * ob, 1), data(rows * ob, 2), data(rows * ac, 3));
        let (rewards, terminations) = (data(rows, 4), vec![0.0; rows]);
        let batch = Minibatch {
            rows,
            obs: &obs,
            next_obs: &next_obs,
            actions: &actions,
            rewards: &rewards,
            terminations: &terminations,
        };
        let mut noise = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(8);
        // Rows from 32 on are the demonstrations; step 0 takes the actor's steps.
        agent.update_with_demos(&cfg, 0, &batch, rows / 2, &mut RngNoise(&mut noise));
        agent
            .actor
            .params_mut()
            .into_iter()
            .flat_map(|(p, _)| p.clone())
            .collect()
    };
    let moved = |a: &[f32], b: &[f32]| -> f32 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f32::max)
    };
    let (one, ten) = (step(true, 1.0), step(true, 10.0));
    assert!(
        moved(&one, &ten) < 1e-6,
        "normalized: {}",
        moved(&one, &ten)
    );
    let (one, ten) = (step(false, 1.0), step(false, 10.0));
    assert!(
        moved(&one, &ten) > 1e-5,
        "unnormalized: {}",
        moved(&one, &ten)
    );
}
