//! `mjil bench`: throughput measurements (not tests), each against its anchor in the same run.
use std::time::Instant;

use anyhow::Result;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use crate::env::vec_env::{Actions, VecStep};
use crate::env::{EnvOptions, VecEnv, assets_dir, make, registered};
use crate::nn::{Adam, Loss, Mlp, Workspace};

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// envs | single | vec | train | expert | sac_update | iq_update | dac_update
    pub what: String,
    /// For `expert`: the Ant expert policy.
    #[arg(long = "expert_policy_file")]
    pub expert_policy_file: Option<std::path::PathBuf>,
    /// For `expert`: the expert data whose observations are relabelled.
    #[arg(long = "expert_data")]
    pub expert_data: Option<std::path::PathBuf>,
    /// Env steps (per env) or train steps to time.
    #[arg(long, default_value_t = 20000)]
    pub steps: usize,
    /// For `sac_update`, `iq_update` and `dac_update`: updates to time (after 20 of warm-up).
    #[arg(long, default_value_t = 200)]
    pub updates: usize,
    /// Print JSON lines instead of a table.
    #[arg(long)]
    pub json: bool,
    /// For `vec`: the env to time.
    #[arg(long = "env", default_value = "Hopper-v4")]
    pub env: String,
    /// For `vec`: the numbers of envs to time, comma-separated.
    #[arg(long = "num_envs", value_delimiter = ',', default_values_t = [8usize, 64])]
    pub num_envs: Vec<usize>,
    /// For `vec`: the thread counts to time, comma-separated.
    #[arg(long = "threads", value_delimiter = ',', default_values_t = [1usize, 2])]
    pub threads: Vec<usize>,
    /// For `vec`: float32 actions `[rounds, num_envs, act_dim]` (.npy) to step instead of
    /// random ones, so a Python benchmark can time the same trajectories (one env count).
    #[arg(long)]
    pub actions: Option<std::path::PathBuf>,
}

fn random_actions(n: usize, low: &[f64], high: &[f64], seed: u64) -> Vec<f64> {
    let mut rng = Pcg64::seed_from_u64(seed);
    (0..n * low.len())
        .map(|i| {
            let j = i % low.len();
            low[j] + (high[j] - low[j]) * rng.random::<f64>()
        })
        .collect()
}

/// Env steps/s of the Rust env, of a bare `mj_step × frame_skip` loop on the same model, and
/// of the vectorized env at 1 and 2 threads (8 envs).
fn envs(steps: usize, json: bool) -> Result<()> {
    if !json {
        println!(
            "{:<26} {:>12} {:>12} {:>7} {:>12} {:>12} {:>7}",
            "env", "rust env/s", "mj_step/s", "ratio", "vec 1 thr/s", "vec 2 thr/s", "2t/1t"
        );
    }
    let assets = assets_dir()?;
    for facts in registered() {
        let id = facts.id;
        let mut env = make(id, &EnvOptions::with_max_episode_steps(Some(usize::MAX)))?;
        let spec = env.spec().clone();
        let actions = random_actions(steps, &spec.action_low, &spec.action_high, 0);
        // Best of 3 alternating rounds: these machines are noisy.
        let (mut rust, mut floor) = (0.0f64, 0.0f64);
        for _round in 0..3 {
            env.reset(Some(0));
            // Resets (state after each) so the floor loop can replay the very same trajectory:
            // MuJoCo's cost depends on the state (contacts), so only the same states compare.
            let mut resets: Vec<(usize, Vec<f64>, Vec<f64>)> =
                vec![(0, env.qpos().to_vec(), env.qvel().to_vec())];
            let t = Instant::now();
            for (i, a) in actions.chunks(spec.act_dim).enumerate() {
                let s = env.step(a)?;
                if s.terminated {
                    env.reset(None);
                    resets.push((i + 1, env.qpos().to_vec(), env.qvel().to_vec()));
                }
            }
            rust = rust.max(steps as f64 / t.elapsed().as_secs_f64());
            // The floor: the same physics with nothing around it.
            let model = mjil_bindings::mujoco::Model::from_xml(&assets.join(facts.xml_file))?;
            let mut data = mjil_bindings::mujoco::Data::new(model.clone())?;
            let mut next_reset = resets.iter().peekable();
            let t = Instant::now();
            for (i, a) in actions.chunks(spec.act_dim).enumerate() {
                if let Some((_, qpos, qvel)) = next_reset.next_if(|r| r.0 == i) {
                    data.reset()?;
                    data.qpos_mut().copy_from_slice(qpos);
                    data.qvel_mut().copy_from_slice(qvel);
                    data.forward()?;
                }
                data.ctrl_mut().copy_from_slice(a);
                data.step(spec.frame_skip)?;
                if spec.runs_rne_post_constraint {
                    data.rne_post_constraint()?;
                }
            }
            floor = floor.max(steps as f64 / t.elapsed().as_secs_f64());
        }
        let mut vec_rate = [0.0; 2];
        for (k, threads) in [1usize, 2].into_iter().enumerate() {
            vec_rate[k] = vec_env_rate(id, 8, threads, steps, usize::MAX)?;
        }
        if json {
            println!(
                "{}",
                serde_json::json!({"env": id, "obs_dim": spec.obs_dim, "act_dim": spec.act_dim,
                    "max_episode_steps": facts.max_episode_steps, "rust_env_steps_per_s": rust,
                    "mj_step_floor_per_s": floor, "vec_1_thread": vec_rate[0], "vec_2_threads": vec_rate[1]})
            );
        } else {
            println!(
                "{:<26} {:>12.0} {:>12.0} {:>7.3} {:>12.0} {:>12.0} {:>7.2}",
                id,
                rust,
                floor,
                rust / floor,
                vec_rate[0],
                vec_rate[1],
                vec_rate[1] / vec_rate[0]
            );
        }
    }
    Ok(())
}

/// Train steps/s at batch 100, single-threaded, for the homework and a Humanoid-sized net.
fn train(steps: usize, json: bool) -> Result<()> {
    for (ob, ac, layers, size) in [(27usize, 8usize, 2usize, 64usize), (376, 17, 2, 256)] {
        let mut rng = Pcg64::seed_from_u64(0);
        let mut mlp = Mlp::new(ob, ac, layers, size, &mut rng);
        let obs: Vec<f32> = (0..100 * ob)
            .map(|i| ((i % 97) as f32 / 50.0) - 1.0)
            .collect();
        let act: Vec<f32> = (0..100 * ac)
            .map(|i| ((i % 89) as f32 / 45.0) - 1.0)
            .collect();
        let mut ws = Workspace::default();
        let mut adam = Adam::new(5e-3);
        for _ in 0..50 {
            mlp.train_step(Loss::L1, &obs, &act, &mut ws, &mut adam);
        }
        let t = Instant::now();
        for _ in 0..steps {
            mlp.train_step(Loss::L1, &obs, &act, &mut ws, &mut adam);
        }
        let rate = steps as f64 / t.elapsed().as_secs_f64();
        // Where a step's time goes: forward alone, forward+loss+backward, the rest is Adam.
        let t = Instant::now();
        for _ in 0..steps {
            std::hint::black_box(mlp.forward(&obs, &mut ws));
        }
        let fwd = t.elapsed().as_secs_f64() / steps as f64;
        let t = Instant::now();
        for _ in 0..steps {
            std::hint::black_box(mlp.loss_and_backward(Loss::L1, &obs, &act, &mut ws));
        }
        let fb = t.elapsed().as_secs_f64() / steps as f64;
        let t = Instant::now();
        for _ in 0..steps {
            mlp.adam_step(Loss::L1, &mut adam);
        }
        let step = t.elapsed().as_secs_f64() / steps as f64;
        if !json {
            // Each part timed alone (the backward as forward+loss+backward less the forward).
            println!(
                "    forward {:.1} µs, backward {:.1} µs, adam {:.1} µs",
                fwd * 1e6,
                (fb - fwd) * 1e6,
                step * 1e6
            );
        }
        if json {
            println!(
                "{}",
                serde_json::json!({"net": format!("{ob}->{layers}x{size}->{ac}"), "batch": 100, "train_steps_per_s": rate})
            );
        } else {
            println!(
                "{ob:>4} -> {layers}x{size:<4} -> {ac:<3} batch 100: {rate:>10.0} train steps/s ({:.1} µs/step)",
                1e6 / rate
            );
        }
    }
    Ok(())
}

/// Relabelling `steps` Ant-v4 observations (the expert data's, tiled) in one batched call.
fn expert(args: &BenchArgs) -> Result<()> {
    let (Some(epf), Some(ed)) = (&args.expert_policy_file, &args.expert_data) else {
        anyhow::bail!("bench expert needs --expert_policy_file and --expert_data");
    };
    let t = Instant::now();
    let policy = crate::il::ExpertPolicy::load(epf)?;
    let load_s = t.elapsed().as_secs_f64();
    let paths = crate::run::load_paths(ed)?;
    let width = paths[0].ob_dim;
    let pool: Vec<f64> = paths
        .iter()
        .flat_map(|p| p.observation.iter().copied())
        .collect();
    let obs: Vec<f64> = pool
        .iter()
        .copied()
        .cycle()
        .take(args.steps * width)
        .collect();
    let mut actions = Vec::new();
    let t = Instant::now();
    policy.act_batch(&obs, width, &mut actions);
    let s = t.elapsed().as_secs_f64();
    if args.json {
        println!(
            "{}",
            serde_json::json!({"rust_relabel_s": s, "n": args.steps, "load_s": load_s})
        );
    } else {
        println!(
            "relabel {} observations: {:.4} s ({:.0} obs/s); expert load (starts Python) {:.3} s",
            args.steps,
            s,
            args.steps as f64 / s,
            load_s
        );
    }
    Ok(())
}

/// Env steps/s of the vector env: `n` envs on `threads` threads, uniform random actions,
/// `steps` env steps in all, best of 3. Episodes end at `max_episode_steps` (and falls).
fn vec_env_rate(
    id: &str,
    n: usize,
    threads: usize,
    steps: usize,
    max_episode_steps: usize,
) -> Result<f64> {
    let spec = make(id, &EnvOptions::default())?.spec().clone();
    let per = (steps / n).max(1);
    let acts = random_actions(per * n, &spec.action_low, &spec.action_high, 1);
    time_vec_env(id, n, threads, max_episode_steps, Actions::F64(&acts))
}

/// Env steps/s of `n` envs on `threads` threads stepping `actions` (`[rounds × n × act_dim]`)
/// from `reset(seed=0)`, best of 3.
fn time_vec_env(
    id: &str,
    n: usize,
    threads: usize,
    max_episode_steps: usize,
    actions: Actions<'_>,
) -> Result<f64> {
    let opts = EnvOptions::with_max_episode_steps(Some(max_episode_steps));
    let mut venv = VecEnv::new(id, &opts, n, threads)?;
    let width = n * venv.spec().act_dim;
    let rounds = actions.len() / width;
    let mut out = VecStep::default();
    let mut best: f64 = 0.0;
    for _round in 0..3 {
        venv.reset(0, &mut out)?;
        let t = Instant::now();
        for r in 0..rounds {
            let bufs = out.buffers(&venv);
            venv.step_into(actions.rows(r * width..(r + 1) * width), bufs)?;
        }
        best = best.max((rounds * n) as f64 / t.elapsed().as_secs_f64());
    }
    Ok(best)
}

/// `mjil bench vec`: the vector env's own rate for each env count and thread count, as JSON
/// lines (the anchor of `./scripts/bench python`, with Gymnasium's 1000-step limit).
fn vec_envs(args: &BenchArgs) -> Result<()> {
    if let Some(path) = &args.actions {
        let (actions, shape) = load_actions(path, "[rounds, num_envs, act_dim]")?;
        for &threads in &args.threads {
            let rate = time_vec_env(&args.env, shape[1], threads, 1000, Actions::F32(&actions))?;
            println!(
                "{}",
                serde_json::json!({"env": args.env, "num_envs": shape[1], "threads": threads, "rust_vec_steps_per_s": rate})
            );
        }
        return Ok(());
    }
    for &n in &args.num_envs {
        for &threads in &args.threads {
            let rate = vec_env_rate(&args.env, n, threads, args.steps, 1000)?;
            println!(
                "{}",
                serde_json::json!({"env": args.env, "num_envs": n, "threads": threads, "rust_vec_steps_per_s": rate})
            );
        }
    }
    Ok(())
}

/// Float32 actions from an `.npy` file with `layout.len()` axes, and their shape.
fn load_actions(path: &std::path::Path, layout: &str) -> Result<(Vec<f32>, Vec<usize>)> {
    let a = mjil_bindings::python::load_npy(path)?;
    let axes = layout.split(',').count();
    anyhow::ensure!(
        a.shape.len() == axes,
        "{}: expected {layout}, got {:?}",
        path.display(),
        a.shape
    );
    Ok((a.data.iter().map(|&x| x as f32).collect(), a.shape))
}

/// `mjil bench single --env ID --actions a.npy`: the Rust env's own time per step over float32
/// actions `[steps, act_dim]`, from `reset(seed=0)`, reset with seeds 1, 2, ... as episodes end
/// (1000-step limit), timing the steps only, best of 3: the anchor of the Python cost per step
/// in `./scripts/bench python`, whose worker steps the same actions with the same seeds.
fn single_env(args: &BenchArgs) -> Result<()> {
    let path = args
        .actions
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("bench single needs --actions"))?;
    let (actions, shape) = load_actions(path, "[steps, act_dim]")?;
    let mut env = make(&args.env, &EnvOptions::with_max_episode_steps(Some(1000)))?;
    let mut best = f64::INFINITY;
    for _round in 0..3 {
        env.reset(Some(0));
        let (mut seed, mut total) = (1u64, std::time::Duration::ZERO);
        for act in actions.chunks(shape[1]) {
            let t = Instant::now();
            let step = env.step_f32(act)?;
            let done = step.terminated || step.truncated;
            total += t.elapsed();
            if done {
                env.reset(Some(seed));
                seed += 1;
            }
        }
        best = best.min(total.as_secs_f64() / shape[0] as f64);
    }
    println!(
        "{}",
        serde_json::json!({"env": args.env, "rust_step_us": best * 1e6})
    );
    Ok(())
}

pub fn run(args: &BenchArgs) -> Result<()> {
    match args.what.as_str() {
        "single" => single_env(args),
        "vec" => vec_envs(args),
        "envs" => envs(args.steps, args.json),
        "train" => train(args.steps, args.json),
        "expert" => expert(args),
        "sac_update" => super::bench_sac::sac_update(args),
        "iq_update" => super::bench_il::iq_update(args),
        "dac_update" => super::bench_il::dac_update(args),
        other => anyhow::bail!(
            "unknown benchmark '{other}'; expected envs, single, vec, train, expert, sac_update, iq_update or dac_update"
        ),
    }
}
