//! `mjil replay`: replays an action sequence from a reset or a given state and writes the
//! trajectory as `.npz` (the tool for comparing against another simulator).
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use mjil_bindings::python::{NdArray, load_npy, load_npz, npz_bytes};

use crate::env::{EnvOptions, make};

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// Env id, e.g. Hopper-v4.
    #[arg(long)]
    pub env: String,
    /// Seed of the reset the replay starts from (as gymnasium.make(ID).reset(seed=S)).
    #[arg(long, default_value_t = 0, conflicts_with = "init", value_parser = parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Start from this state instead: an .npz holding `qpos` and `qvel`.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// float64 array `[T, act_dim]` (.npy).
    #[arg(long)]
    pub actions: PathBuf,
    /// Where to write the trajectory (.npz).
    #[arg(long)]
    pub out: PathBuf,
    /// Env constructor argument, Gymnasium's name: `--env_arg ctrl_cost_weight=0.1` (repeatable).
    #[arg(long = "env_arg")]
    pub env_args: Vec<String>,
    /// Override max_episode_steps (1000).
    #[arg(long = "max_episode_steps")]
    pub max_episode_steps: Option<usize>,
}

/// A reset seed as Gymnasium takes it: a non-negative integer (numpy's SeedSequence refuses
/// negative ones); mjil's seeds go up to 2^64 − 1.
pub use crate::exp::setting::parse_seed;

fn vector(arrays: &[(String, NdArray)], key: &str, path: &Path) -> Result<Vec<f64>> {
    let a = arrays
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, a)| a)
        .with_context(|| format!("{}: no array '{key}'", path.display()))?;
    if a.shape.len() != 1 {
        bail!(
            "{}: '{key}' has shape {:?}, expected one dimension",
            path.display(),
            a.shape
        );
    }
    Ok(a.data.clone())
}

pub fn run(args: &ReplayArgs) -> Result<()> {
    let options = EnvOptions {
        args: EnvOptions::parse_args(&args.env_args)?,
        max_episode_steps: args.max_episode_steps,
    };
    let mut env = make(&args.env, &options)?;
    let spec = env.spec().clone();
    let actions = load_npy(&args.actions)?;
    if actions.shape.len() != 2 || actions.shape[1] != spec.act_dim {
        bail!(
            "{}: actions have shape {:?}, expected [T, {}] for {}",
            args.actions.display(),
            actions.shape,
            spec.act_dim,
            spec.id
        );
    }
    env.reset(Some(args.seed));
    if let Some(init) = &args.init {
        let arrays = load_npz(init)?;
        let qpos = vector(&arrays, "qpos", init)?;
        let qvel = vector(&arrays, "qvel", init)?;
        env.set_state(&qpos, &qvel)
            .with_context(|| format!("{}: state does not fit {}", init.display(), spec.id))?;
    }
    let mut obs = env.obs().to_vec();
    let mut qpos = env.qpos().to_vec();
    let mut qvel = env.qvel().to_vec();
    let (mut reward, mut terminated, mut truncated) = (vec![], vec![], vec![]);
    // Each key's values, and the shape of one (none for a number, [w] for an array).
    let mut info: Vec<(&'static str, Vec<usize>, Vec<f64>)> = Vec::new();
    for (t, action) in actions.data.chunks(spec.act_dim).enumerate() {
        let step = env
            .step(action)
            .with_context(|| format!("{}: row {t}", args.actions.display()))?;
        obs.extend_from_slice(step.obs);
        reward.push(step.reward);
        terminated.push(step.terminated as u8 as f64);
        truncated.push(step.truncated as u8 as f64);
        for (k, v) in step.info.iter() {
            let shape = match v {
                crate::env::InfoValue::Number(_) => vec![],
                crate::env::InfoValue::Array(a) => vec![a.len()],
            };
            match info.iter_mut().find(|(name, ..)| *name == k) {
                Some((_, _, col)) => col.extend_from_slice(&v.values()),
                None => info.push((k, shape, v.values().into_owned())),
            }
        }
        let done = step.terminated || step.truncated;
        qpos.extend_from_slice(env.qpos());
        qvel.extend_from_slice(env.qvel());
        if done {
            break;
        }
    }
    let t = reward.len();
    let mut out = vec![
        (
            "obs".to_string(),
            NdArray::new("<f8", vec![t + 1, spec.obs_dim], obs),
        ),
        (
            "qpos".to_string(),
            NdArray::new("<f8", vec![t + 1, spec.nq], qpos),
        ),
        (
            "qvel".to_string(),
            NdArray::new("<f8", vec![t + 1, spec.nv], qvel),
        ),
        ("reward".to_string(), NdArray::new("<f8", vec![t], reward)),
        (
            "terminated".to_string(),
            NdArray::new("|b1", vec![t], terminated),
        ),
        (
            "truncated".to_string(),
            NdArray::new("|b1", vec![t], truncated),
        ),
    ];
    for (k, shape, col) in info {
        let rows = col.len() / shape.iter().product::<usize>();
        let shape = [vec![rows], shape].concat();
        out.push((k.to_string(), NdArray::new("<f8", shape, col)));
    }
    crate::outputs::write_atomic(&args.out, &npz_bytes(&out)?)?;
    eprintln!(
        "replay: {} steps of {} written to {}",
        t,
        spec.id,
        args.out.display()
    );
    Ok(())
}
