//! The `Env` interface every env implements, with its step result and spec.

use super::info::{Info, InfoKind};
use super::state::EnvState;
use crate::error::Result;

/// Static facts about an env, as Gymnasium's spaces and `MujocoEnv` attributes state them.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvSpec {
    /// The registry id, e.g. `Hopper-v4`.
    pub id: String,
    pub obs_dim: usize,
    pub act_dim: usize,
    /// `action_space.low` / `.high`: the model's `actuator_ctrlrange` (as float32 in Gymnasium).
    pub action_low: Vec<f64>,
    pub action_high: Vec<f64>,
    pub frame_skip: usize,
    /// `model.opt.timestep * frame_skip`.
    pub dt: f64,
    /// Gymnasium's `TimeLimit` (1000 for these envs); CS285's `--ep_len` overrides it.
    pub max_episode_steps: usize,
    pub nq: usize,
    pub nv: usize,
    /// Whether a step ends with `mj_rnePostConstraint`, as Gymnasium's always do: only where
    /// contact forces are observed or charged (Ant-v5, Ant-v4 with `use_contact_forces`).
    pub runs_rne_post_constraint: bool,
}

/// What `step` returns; the observation and info are borrowed from the env's own buffers so
/// a step allocates nothing.
#[derive(Debug)]
pub struct Step<'a> {
    pub obs: &'a [f64],
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: &'a Info,
}

/// A Gymnasium-style env. `reset(Some(seed))` reseeds the reset-noise generator; `reset(None)`
/// continues its stream.
pub trait Env: Send {
    fn spec(&self) -> &EnvSpec;
    fn reset(&mut self, seed: Option<u64>) -> &[f64];
    /// Gymnasium's `reset` info (empty for the v4 envs).
    fn reset_info(&self) -> &Info;
    fn step(&mut self, action: &[f64]) -> Result<Step<'_>>;
    /// `step` with a float32 action, as Gymnasium's `action_space.sample()` gives: the same
    /// physics, with the control cost computed in float32 as numpy does for it.
    fn step_f32(&mut self, action: &[f32]) -> Result<Step<'_>>;
    /// The info of the last step (as `step` returned it).
    fn last_info(&self) -> &Info;
    /// The Python type Gymnasium gives info value `key` in this config.
    fn info_kind(&self, key: &str) -> InfoKind;
    /// The current observation (the last one `reset` or `step` returned).
    fn obs(&self) -> &[f64];
    fn qpos(&self) -> &[f64];
    fn qvel(&self) -> &[f64];
    /// Gymnasium's `set_state`: writes `qpos` and `qvel`, then `mj_forward`, and refreshes the
    /// observation. Does not touch the step counter.
    fn set_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<()>;
    /// Gymnasium's `init_qpos`/`init_qvel`, which each `reset` adds its noise to (an edit of
    /// them on Gymnasium's env takes effect at its next reset, as here).
    fn set_init_state(&mut self, qpos: &[f64], qvel: &[f64]) -> Result<()>;
    /// The whole state between steps, for a copy or a checkpoint (see `EnvState`).
    fn state(&self) -> EnvState;
    /// Continues from `state` (taken from an env of the same id and options): the steps
    /// that follow are those the saved env would have taken.
    fn restore(&mut self, state: &EnvState) -> Result<()>;
    /// Gymnasium's `is_healthy` and `healthy_reward` of the current state (Hopper, Walker2d,
    /// Ant and Humanoid have them; None for the others).
    fn health(&self) -> Option<(bool, f64)>;
    /// Steps taken since the last reset (Gymnasium's `TimeLimit._elapsed_steps`).
    fn elapsed_steps(&self) -> usize;
    /// CPU seconds (of the thread stepping it) inside MuJoCo's stepping (`mj_step`, and
    /// `mj_rnePostConstraint` where run) over this env's life: the physics share of a run.
    fn physics_seconds(&self) -> f64;
    /// The MuJoCo state the env steps (and through it the model), for a face that shares
    /// them: Python's `unwrapped.model` and `unwrapped.data`.
    fn data_mut(&mut self) -> &mut mjil_bindings::mujoco::Data;
}
