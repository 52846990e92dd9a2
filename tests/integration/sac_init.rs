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
        (&hw1, "32", "a run_hw1 policy (a tanh MLP"),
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
