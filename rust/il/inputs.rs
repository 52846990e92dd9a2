//! What a run reads and checks before it writes anything: the env, the expert and the expert
//! data (checked against each other and against the env's physics), and whether the run fits
//! in memory; bad input fails here, before a log folder exists.
use super::config::BcDaggerConfig;
use super::expert::ExpertPolicy;
use super::trainer::STREAM_EXPERT_CHECK;
use crate::env::EnvOptions;
use crate::error::{Error, Result};
use crate::nn::{Mlp, load_policy};
use crate::run::paths::{Trajectory, check_widths, load_paths};
use crate::run::rollout::{Roller, RolloutActor, derive_seed};

/// What a run reads before it writes anything — the env, the expert and the expert data, all
/// checked against each other — so that bad input fails before a log folder exists.
pub struct Inputs {
    pub(crate) roller: Roller,
    pub(crate) expert: ExpertPolicy,
    pub(crate) expert_paths: Vec<Trajectory>,
    /// `--init_policy`, checked against the run's architecture.
    pub(crate) init_policy: Option<Mlp>,
    /// What the checks found worth saying but not refusing (the caller prints them).
    pub warnings: Vec<String>,
    /// What the run takes from its lab settings, one line each, for the console.
    pub notes: Vec<String>,
}

impl Inputs {
    /// The checks that need no file: the flags, the env id, the memory the run will need.
    pub fn check_config(cfg: &BcDaggerConfig) -> Result<crate::env::EnvSpec> {
        cfg.validate()?;
        let spec = crate::env::make(&cfg.env_name, &EnvOptions::default())?
            .spec()
            .clone();
        check_memory(cfg, spec.obs_dim, spec.act_dim)?;
        Ok(spec)
    }

    pub fn load(cfg: &BcDaggerConfig) -> Result<Inputs> {
        let spec = Inputs::check_config(cfg)?;
        let options = EnvOptions::with_max_episode_steps(cfg.ep_len);
        let roller = Roller::new(&cfg.env_name, &options, cfg.num_threads)?;
        let expert = ExpertPolicy::load(&cfg.expert_policy_file)?;
        let env_note = expert.check_env(&cfg.env_name)?;
        if expert.act_dim() != spec.act_dim {
            return Err(Error::WidthMismatch {
                path: cfg.expert_policy_file.clone(),
                what: "action",
                env: spec.id.clone(),
                expected: spec.act_dim,
                actual: expert.act_dim(),
                hint: " (the expert was trained for another env)".into(),
            });
        }
        let mut expert_paths = load_paths(&cfg.expert_data)?;
        check_widths(&cfg.expert_data, &expert_paths, &spec)?;
        let in_file = expert_paths.len();
        if let Some(n) = cfg.num_expert_trajs {
            if n > expert_paths.len() {
                return Err(Error::Config {
                    name: "num_expert_trajs".into(),
                    message: format!(
                        "{n} trajectories asked for, but {} holds {}",
                        cfg.expert_data.display(),
                        expert_paths.len()
                    ),
                });
            }
            expert_paths.truncate(n);
        }
        if cfg.validation_fraction > 0.0 && expert_paths.len() < 2 {
            return Err(Error::Config {
                name: "validation_fraction".into(),
                message: format!(
                    "holding out whole trajectories needs at least 2 expert trajectories, and \
                     {} gives {} (make more with `mjil collect`)",
                    cfg.expert_data.display(),
                    expert_paths.len()
                ),
            });
        }
        let init_policy = cfg
            .init_policy
            .as_deref()
            .map(|p| load_init_policy(p, cfg, &spec))
            .transpose()?;
        if !cfg.allow_env_mismatch {
            crate::run::data_check::check_physics(&cfg.expert_data, &expert_paths, &spec.id)?;
        }
        let mut roller = roller;
        let warnings = expert_below_data(cfg, &mut roller, &expert, &expert_paths)?
            .into_iter()
            .collect();
        let mut notes = notes(cfg, &expert_paths, in_file, spec.obs_dim);
        notes.extend(env_note);
        Ok(Inputs {
            roller,
            expert,
            expert_paths,
            init_policy,
            warnings,
            notes,
        })
    }
}

/// The lab settings a run takes, confirmed: the expert data it trains on when
/// `--num_expert_trajs` cuts it, the warm start, the observation history.
fn notes(
    cfg: &BcDaggerConfig,
    paths: &[Trajectory],
    in_file: usize,
    obs_dim: usize,
) -> Vec<String> {
    let mut notes = Vec::new();
    if cfg.num_expert_trajs.is_some() {
        notes.push(format!(
            "num_expert_trajs: training on the first {} of the {in_file} trajectories of {} \
             ({} transitions)",
            paths.len(),
            cfg.expert_data.display(),
            paths.iter().map(Trajectory::len).sum::<usize>()
        ));
    }
    if let Some(p) = &cfg.init_policy {
        notes.push(format!(
            "init_policy: starting from {} (n_layers {}, size {}, history_len {})",
            p.display(),
            cfg.n_layers,
            cfg.size,
            cfg.history_len
        ));
    }
    if cfg.history_len > 1 {
        notes.push(format!(
            "history_len: the policy reads the last {} observations ({} inputs)",
            cfg.history_len,
            cfg.history_len * obs_dim
        ));
    }
    notes
}

/// `--init_policy`: a saved policy of this run's architecture (env widths, n_layers, size,
/// history_len), else an error naming both.
fn load_init_policy(
    path: &std::path::Path,
    cfg: &BcDaggerConfig,
    spec: &crate::env::EnvSpec,
) -> Result<Mlp> {
    let file = load_policy(path, Some((spec.obs_dim, spec.act_dim, &spec.id)))?;
    let found = (file.mlp.n_layers, file.mlp.size, file.history_len);
    let want = (cfg.n_layers, cfg.size, cfg.history_len);
    if found != want {
        return Err(Error::Config {
            name: "init_policy".into(),
            message: format!(
                "{} has n_layers {}, size {}, history_len {}, but this run has n_layers {}, \
                 size {}, history_len {}",
                path.display(),
                found.0,
                found.1,
                found.2,
                want.0,
                want.1,
                want.2
            ),
        });
    }
    Ok(file.mlp)
}

/// Steps of the expert's check rollout: enough to tell a working expert from one in the
/// wrong env (it falls or stalls at once), at a fraction of a full episode's cost.
const EXPERT_CHECK_STEPS: usize = 200;

/// A short rollout of the expert (its own seed stream, so the run's numbers do not change):
/// a warning when it earns far less per step than the expert data, which usually means a
/// policy and data of different envs or versions.
fn expert_below_data(
    cfg: &BcDaggerConfig,
    roller: &mut Roller,
    expert: &ExpertPolicy,
    paths: &[Trajectory],
) -> Result<Option<String>> {
    let steps: usize = paths.iter().map(|p| p.len()).sum();
    let data = paths.iter().map(|p| p.total_reward()).sum::<f64>() / steps.max(1) as f64;
    if data <= 0.0 {
        return Ok(None);
    }
    let actor = RolloutActor::of(expert);
    let ep_len = roller
        .env()
        .spec()
        .max_episode_steps
        .min(EXPERT_CHECK_STEPS);
    let seed = derive_seed(cfg.seed, STREAM_EXPERT_CHECK, 0);
    let path = crate::run::rollout::sample_trajectory(roller.env_mut(), &actor, ep_len, seed)?;
    let got = path.total_reward() / path.len().max(1) as f64;
    Ok((got < 0.5 * data).then(|| {
        format!(
            "warning: {}'s rollout on {} earns {got:.2} per step over {} steps, far below the \
             expert data's {data:.2} per step ({}): are the policy and the data of the same env?",
            cfg.expert_policy_file.display(),
            cfg.env_name,
            path.len(),
            cfg.expert_data.display()
        )
    }))
}

/// Refuses a run whose policy, optimizer, buffers and rollouts would not fit in the memory
/// this machine has free, before any of it is allocated (`--size 100000` would otherwise
/// abort the process on a failed 40 GB allocation).
pub fn check_memory(cfg: &BcDaggerConfig, obs_dim: usize, act_dim: usize) -> Result<()> {
    let sizes = format!(
        "n_layers {}, size {}, train_batch_size {}, batch_size {}, eval_batch_size {}, ep_len \
         {}, n_iter {}, max_replay_buffer_size {}",
        cfg.n_layers,
        cfg.size,
        cfg.train_batch_size,
        cfg.batch_size,
        cfg.eval_batch_size,
        cfg.episode_limit(),
        cfg.n_iter,
        cfg.max_replay_buffer_size,
    );
    crate::run::resources::fits(
        estimate_bytes(cfg, obs_dim, act_dim),
        "n_layers/size/batch sizes/ep_len/n_iter",
        &sizes,
    )
}

/// An upper estimate of a run's memory, in checked arithmetic (`None`: beyond u128).
fn estimate_bytes(cfg: &BcDaggerConfig, obs_dim: usize, act_dim: usize) -> Option<u128> {
    let u = |x: usize| x as u128;
    let (n_layers, size) = (u(cfg.n_layers), u(cfg.size));
    // The policy reads history_len observations at once.
    let (obs, act) = (u(obs_dim).checked_mul(u(cfg.history_len))?, u(act_dim));
    // Parameters: first layer, n_layers − 1 hidden ones, the output layer.
    let params = if n_layers == 0 {
        obs.checked_mul(act)?.checked_add(act)?
    } else {
        let hidden = size.checked_mul(size)?.checked_add(size)?;
        obs.checked_mul(size)?
            .checked_add(size)?
            .checked_add(hidden.checked_mul(n_layers - 1)?)?
            .checked_add(size.checked_mul(act)?)?
            .checked_add(act)?
    };
    // f32 weights, gradients and Adam's two moments (16 bytes a parameter), and while a
    // checkpoint is written its copies of the policy and the moments, their bytes and the
    // file's (36 more).
    let learner = params.checked_mul(52)?;
    // Activations and their gradients per layer, for one minibatch.
    let widest = size.max(obs).max(act);
    let activations = u(cfg.train_batch_size)
        .checked_mul(widest)?
        .checked_mul(n_layers + 1)?
        .checked_mul(16)?;
    // Rollouts: whole episodes until a batch is full, so up to one episode more; each step
    // keeps two observations, an action, a reward and a terminal flag as f64.
    let step_bytes = obs
        .checked_mul(2)?
        .checked_add(act)?
        .checked_add(2)?
        .checked_mul(8)?;
    let ep_len = u(cfg.episode_limit());
    let per_iter = u(cfg.batch_size)
        .checked_add(u(cfg.eval_batch_size))?
        .checked_add(ep_len.checked_mul(2)?)?;
    // DAgger keeps every iteration's paths for dagger_data.pkl.
    let kept = per_iter.checked_mul(u(cfg.n_iter))?;
    let rollouts = per_iter.checked_add(kept)?.checked_mul(step_bytes)?;
    // The replay buffer holds at most max_replay_buffer_size f32 rows.
    let buffer_rows = u(cfg.max_replay_buffer_size).min(kept.checked_add(1_000_000)?);
    let buffer = buffer_rows.checked_mul(obs.checked_add(act)?.checked_mul(4)?)?;
    learner
        .checked_add(activations)?
        .checked_add(rollouts)?
        .checked_add(buffer)
}
