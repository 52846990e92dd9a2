//! What a SAC run reads before its folder exists (`SacInputs`): its env, the evaluation's
//! envs, the actor `--init_policy` starts from and the expert data `--bc_data` clones, each
//! checked against the env.
use std::path::Path;

use super::actor::Actor;
use super::bc::BcData;
use super::config::SacConfig;
use crate::env::{Env, EnvOptions, EnvSpec, make};
use crate::error::{Error, Result};
use crate::nn::actor_file::{FORMAT as ACTOR_FORMAT, file_format, load_actor};
use crate::nn::io::FORMAT as POLICY_FORMAT;
use crate::run::Roller;

/// What a SAC run reads before its folder exists: its env, the evaluation's envs and the
/// actor to start from.
pub struct SacInputs {
    pub(super) env: Box<dyn Env>,
    pub(super) eval: Roller,
    pub(super) init_actor: Option<Actor>,
    pub(super) bc_data: Option<BcData>,
    /// `--bc_data` as transitions, when `--bc_data_ratio` draws from them, and their
    /// paths' average return.
    pub(super) demos: Option<(super::replay::TransitionReplay, f64)>,
}

impl SacInputs {
    /// The env, the evaluation envs, and `--init_policy`/`--bc_data` checked; the notes
    /// the console prints.
    pub fn load(cfg: &SacConfig) -> Result<(SacInputs, Vec<String>)> {
        let env = make(&cfg.env_name, &EnvOptions::default())?;
        let sizes = super::memory::Sizes::of(cfg);
        super::memory::check_memory(&sizes, env.spec().obs_dim, env.spec().act_dim)?;
        let eval = Roller::new(&cfg.env_name, &EnvOptions::default(), cfg.num_threads)?;
        let mut notes = Vec::new();
        let init_actor = match &cfg.init_policy {
            Some(p) => {
                notes.push(format!(
                    "init_policy: the actor starts from {}",
                    p.display()
                ));
                Some(load_init_actor(p, cfg, env.spec())?)
            }
            None => None,
        };
        // `--bc_data`'s paths, read and checked once: the clone's data, and with
        // --bc_data_ratio the transitions batches draw from.
        let paths = match &cfg.bc_data {
            Some(p) => Some((
                p,
                super::demos::checked_paths(p, None, env.spec(), "bc_data")?,
            )),
            None => None,
        };
        let spec = env.spec();
        let bc_data = paths.as_ref().map(|(p, paths)| {
            let data = BcData::new(paths, &spec.action_low, &spec.action_high);
            notes.push(format!(
                "bc_data: the actor first clones {} transitions of {} ({} steps)",
                data.rows(),
                p.display(),
                cfg.bc_steps
            ));
            data
        });
        let demos = match paths.filter(|_| cfg.bc_data_ratio > 0.0) {
            Some((_, paths)) => {
                let d = super::demos::from_paths(&paths, spec)?;
                notes.push(format!(
                    "bc_data_ratio: {} of every batch from its {} transitions ({} ending in a \
                     termination)",
                    cfg.bc_data_ratio,
                    d.replay.len(),
                    d.terminated
                ));
                Some((d.replay, d.average_return))
            }
            None => None,
        };
        let inputs = SacInputs {
            env,
            eval,
            init_actor,
            bc_data,
            demos,
        };
        Ok((inputs, notes))
    }
}

/// `--init_policy`: a SAC actor file of this run's widths, bounds and hidden size; anything
/// else (run_hw1's policies above all) is refused, saying why.
fn load_init_actor(path: &Path, cfg: &SacConfig, spec: &EnvSpec) -> Result<Actor> {
    let bad = |message: String| Error::Config {
        name: "init_policy".into(),
        message: format!("{}: {message}", path.display()),
    };
    // A folder, a FIFO or a device is refused by kind (and at once) before its format is read.
    crate::input_file::open_regular(path)?;
    match file_format(path).as_deref() {
        Some(ACTOR_FORMAT) => {}
        Some(POLICY_FORMAT) => {
            return Err(bad(
                "a run_hw1 policy (a tanh MLP from observations to actions) is not SAC's actor \
                 (two ReLU layers of --hidden_size with mean and log-std heads, squashed by \
                 tanh to the action bounds): start from a SAC actor file (mjil sac \
                 --save_params), or start SAC from a clone with --bc_data (the expert data \
                 run_hw1 cloned, cloned into SAC's own actor)"
                    .into(),
            ));
        }
        _ => return Err(bad("not a SAC actor file (mjil sac --save_params)".into())),
    }
    let file = load_actor(path)?;
    if let Some(note) = crate::nn::actor_file::check_env(path, &file.env, &spec.id)? {
        eprintln!("{note}");
    }
    let (low, high) = (&spec.action_low, &spec.action_high);
    Actor::from_file(file, spec.obs_dim, cfg.hidden_size, low, high).map_err(bad)
}
