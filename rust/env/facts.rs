//! What each env declares about itself (`EnvFacts`): its id and version, XML, time limit,
//! constructor options with Gymnasium's defaults, observation layout and info keys with their
//! Python types. The registry, the data check, bench and the Python faces read these.
use std::path::Path;

use super::core::Env;
use super::info::InfoKind;
use super::mujoco_env::{MujocoEnv, Task};
use super::options::{EnvOptions, Opt, OptValue, apply};
use crate::error::Result;

/// Which of Gymnasium's env versions to reproduce.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    V4,
    V5,
}

impl Version {
    /// Gymnasium's `healthy_reward` property: v4's
    /// `float(is_healthy or terminate_when_unhealthy) * healthy_reward`, v5's
    /// `is_healthy * healthy_reward`.
    pub fn healthy_reward(
        self,
        is_healthy: bool,
        terminate_when_unhealthy: bool,
        weight: f64,
    ) -> f64 {
        let paid = match self {
            Version::V4 => is_healthy || terminate_when_unhealthy,
            Version::V5 => is_healthy,
        };
        paid as u8 as f64 * weight
    }
}

/// Gymnasium's registered `max_episode_steps` of most of its MuJoCo envs (Reacher's is 50,
/// Pusher's 100: each env declares its own), and CS285's default episode length.
pub const MAX_EPISODE_STEPS: usize = 1000;

/// What an env's observation is made of, as far as the data check needs to know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObsLayout {
    /// `qpos[k:]` then all of `qvel` (k = `excluded_positions`), maybe followed by more: a
    /// state can be restored from it.
    State,
    /// Functions of the state (sines and cosines of angles, body positions, a part of `qvel`):
    /// no state can be restored from it.
    Features,
}

/// One registered id. A task file declares one per version it reproduces; `registry.rs`
/// lists them.
pub struct EnvFacts {
    /// Gymnasium's id, e.g. `Hopper-v4`.
    pub id: &'static str,
    pub version: Version,
    /// The default `xml_file`, inside gymnasium's assets.
    pub xml_file: &'static str,
    /// Gymnasium's registered `TimeLimit`.
    pub max_episode_steps: usize,
    /// How many leading `qpos` entries the observation leaves out while
    /// `exclude_current_positions_from_observation` is true (its default): the positions the
    /// dynamics on flat ground do not depend on (x, and y for Ant and Swimmer). After them an
    /// `ObsLayout::State` observation is `qpos[k:]` then `qvel`; 0 for the envs without the
    /// option.
    pub excluded_positions: usize,
    pub obs_layout: ObsLayout,
    /// The Python type of a step's reward (numpy float64 for most; InvertedPendulum's is a
    /// Python float in v4 and a Python int in v5).
    pub reward: InfoKind,
    /// The step info's keys in Gymnasium's order, each with the Python type Gymnasium gives its
    /// value under the default options (found by running Gymnasium's envs with float32 and
    /// float64 actions). A task may override a type for other options (`Task::info_kind`).
    pub info: &'static [(&'static str, InfoKind)],
    /// The task with these defaults, and its options.
    pub task: &'static dyn TaskFactory,
}

impl EnvFacts {
    /// The declared type of info value `key` (float64 for a key not declared).
    pub fn info_kind(&self, key: &str) -> InfoKind {
        self.info
            .iter()
            .find(|(k, _)| *k == key)
            .map_or(InfoKind::F64, |&(_, kind)| kind)
    }
    /// The leading `qpos` entries the observation leaves out, given
    /// `exclude_current_positions_from_observation`.
    pub fn skipped(&self, exclude_current_positions: bool) -> usize {
        self.excluded_positions * exclude_current_positions as usize
    }
    /// The info keys, in Gymnasium's order.
    pub fn info_keys(&self) -> impl Iterator<Item = &'static str> + use<> {
        self.info.iter().map(|&(k, _)| k)
    }
    /// The constructor options by Gymnasium's names, each with its default as `make` parses it
    /// (`0.001`, `true`, `0.7,inf`).
    pub fn options(&'static self) -> Vec<(&'static str, String)> {
        self.defaults()
            .into_iter()
            .map(|(name, v)| (name, v.to_string()))
            .collect()
    }
    /// The constructor arguments with their defaults, typed, in Gymnasium's order.
    pub fn defaults(&'static self) -> Vec<(&'static str, OptValue)> {
        self.task.defaults(self)
    }
    /// Builds the env with `options` (the time limit defaults to `max_episode_steps`).
    pub fn make(&'static self, options: &EnvOptions, assets: &Path) -> Result<Box<dyn Env>> {
        let steps = options.max_episode_steps.unwrap_or(self.max_episode_steps);
        self.task.make(self, &options.args, assets, steps)
    }
}

impl std::fmt::Debug for EnvFacts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvFacts").field("id", &self.id).finish()
    }
}

/// Ids are unique in the registry, so an id names its facts.
impl PartialEq for EnvFacts {
    fn eq(&self, other: &Self) -> bool {
        self.id == other.id
    }
}

/// A task whose fields are Gymnasium's constructor arguments.
pub trait Configurable: Task + Sized {
    /// This config's constructor arguments (those of its version), each bound to its field,
    /// in the order an unknown option's error lists them.
    fn options(&mut self) -> Vec<(&'static str, Opt<'_>)>;
}

/// Builds an env from its facts, erasing the task's type so the registry can list every env.
pub trait TaskFactory: Sync {
    fn make(
        &self,
        facts: &'static EnvFacts,
        args: &[(String, String)],
        assets: &Path,
        max_episode_steps: usize,
    ) -> Result<Box<dyn Env>>;
    fn defaults(&self, facts: &'static EnvFacts) -> Vec<(&'static str, OptValue)>;
}

/// A task's constructor, which takes Gymnasium's defaults from the facts it is given.
pub struct Ctor<T>(pub fn(&'static EnvFacts) -> T);

impl<T: Configurable> TaskFactory for Ctor<T> {
    fn make(
        &self,
        facts: &'static EnvFacts,
        args: &[(String, String)],
        assets: &Path,
        max_episode_steps: usize,
    ) -> Result<Box<dyn Env>> {
        let mut task = (self.0)(facts);
        apply(facts.id, args, task.options())?;
        Ok(Box::new(MujocoEnv::new(task, assets, max_episode_steps)?))
    }
    fn defaults(&self, facts: &'static EnvFacts) -> Vec<(&'static str, OptValue)> {
        let mut task = (self.0)(facts);
        task.options()
            .iter()
            .map(|(name, opt)| (*name, opt.value()))
            .collect()
    }
}
