//! The env registry: every env's declared facts in one list (an env is registered by one line
//! here), and `make("Hopper-v4", options)` with Gymnasium's ids, constructor-argument names and
//! `max_episode_steps`.
use std::path::PathBuf;

use super::core::Env;
use super::facts::EnvFacts;
use super::options::EnvOptions;
use super::{ant, half_cheetah, humanoid, inverted_pendulum, pusher, reacher, swimmer, walker};
use crate::error::{Error, Result};

/// Every registered env, one line an env (its versions), in the order of `ENV_IDS`.
const REGISTERED: &[&[EnvFacts]] = &[
    ant::ANT,
    half_cheetah::HALF_CHEETAH,
    walker::HOPPER,
    walker::WALKER2D,
    inverted_pendulum::INVERTED_PENDULUM,
    inverted_pendulum::INVERTED_DOUBLE_PENDULUM,
    swimmer::SWIMMER,
    reacher::REACHER,
    pusher::PUSHER,
    humanoid::HUMANOID,
    humanoid::HUMANOID_STANDUP,
];

/// How many ids `REGISTERED` holds.
const fn id_count() -> usize {
    let (mut n, mut i) = (0, 0);
    while i < REGISTERED.len() {
        n += REGISTERED[i].len();
        i += 1;
    }
    n
}

/// The ids of `REGISTERED`, flattened at compile time so `ENV_IDS` stays a constant.
const IDS: [&str; id_count()] = {
    let mut ids = [""; id_count()];
    let (mut n, mut i) = (0, 0);
    while i < REGISTERED.len() {
        let mut j = 0;
        while j < REGISTERED[i].len() {
            ids[n] = REGISTERED[i][j].id;
            n += 1;
            j += 1;
        }
        i += 1;
    }
    ids
};

/// Every id `make` knows, in Gymnasium's naming.
pub const ENV_IDS: &[&str] = &IDS;

/// Every registered env's facts, in the order of `ENV_IDS`.
pub fn registered() -> impl Iterator<Item = &'static EnvFacts> {
    REGISTERED.iter().flat_map(|versions| versions.iter())
}

/// The facts of `id`; an unknown id is an error listing the known ones.
pub fn facts(id: &str) -> Result<&'static EnvFacts> {
    registered()
        .find(|f| f.id == id)
        .ok_or_else(|| Error::UnknownEnv {
            id: id.into(),
            known: ENV_IDS.join(", "),
        })
}

/// gymnasium/envs/mujoco/assets: of `.venv`, or of the host's gymnasium inside Python.
pub fn assets_dir() -> Result<PathBuf> {
    let dir = mjil_bindings::python::gymnasium_assets().map_err(|_| Error::MissingAssets {
        path: mjil_bindings::python::venv_dir().join("lib"),
    })?;
    if !dir.is_dir() {
        return Err(Error::MissingAssets { path: dir });
    }
    Ok(dir)
}

/// Builds the env `id` with `options`; an unknown id or option is an error listing the known ones.
pub fn make(id: &str, options: &EnvOptions) -> Result<Box<dyn Env>> {
    let facts = facts(id)?;
    facts.make(options, &assets_dir()?)
}
