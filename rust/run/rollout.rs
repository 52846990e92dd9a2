//! Rollouts as CS285's `sample_trajectories`: whole episodes until a step budget is met, run
//! in parallel with one env per thread. Episode k is reset with its own seed and draws from
//! its own RNG, so the paths are the same whatever the thread count.
use std::sync::atomic::{AtomicBool, Ordering};

use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;
use rayon::prelude::*;

use super::paths::Trajectory;
use super::policy::{Policy, window_into};
use crate::env::{Env, EnvOptions, make};
use crate::error::{Error, Result};

/// A seed for stream `stream` (train, eval, ...) and index `k`, from the run seed: a
/// SplitMix64 mix, so nearby seeds give unrelated streams.
pub fn derive_seed(seed: u64, stream: u64, k: u64) -> u64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(stream.wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(k.wrapping_mul(0xBF58_476D_1CE4_E5B9));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Who acts: the learner, or with probability `beta` per step the expert (DAgger's β-mixture).
pub struct RolloutActor<'a> {
    pub learner: &'a dyn Policy,
    pub expert: Option<&'a dyn Policy>,
    pub beta: f64,
    /// DART-style supervisor noise: the env is given the action plus N(0, σ²) per dimension,
    /// and the path records the clean action as the label (`mjil collect --action_noise`).
    pub action_noise: f64,
    /// When set (Ctrl-C), a rollout stops at its next step with `Error::Interrupted`.
    pub stop: Option<&'a AtomicBool>,
}

impl<'a> RolloutActor<'a> {
    /// `policy` alone: no expert, no noise, no stop (evaluations, expert rollouts).
    pub fn of(policy: &'a dyn Policy) -> RolloutActor<'a> {
        RolloutActor {
            learner: policy,
            expert: None,
            beta: 0.0,
            action_noise: 0.0,
            stop: None,
        }
    }
}

/// One `sample_trajectories` request: who acts, how many steps, which seed stream.
pub struct RolloutBatch<'a, 'b> {
    pub actor: &'a RolloutActor<'b>,
    pub min_timesteps: usize,
    pub stream: u64,
}

/// One env per worker thread, reused across rollouts.
pub struct Roller {
    envs: Vec<Box<dyn Env>>,
    pool: rayon::ThreadPool,
    /// Advanced by each finished episode's length (hidden unless `set_progress` gives one).
    progress: indicatif::ProgressBar,
}

impl Roller {
    pub fn new(env_id: &str, options: &EnvOptions, num_threads: usize) -> Result<Roller> {
        let n = num_threads.max(1);
        let envs = (0..n)
            .map(|_| make(env_id, options))
            .collect::<Result<Vec<_>>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| Error::Config {
                name: "num_threads".into(),
                message: e.to_string(),
            })?;
        Ok(Roller {
            envs,
            pool,
            progress: indicatif::ProgressBar::hidden(),
        })
    }

    pub fn env(&self) -> &dyn Env {
        self.envs[0].as_ref()
    }

    pub fn env_mut(&mut self) -> &mut dyn Env {
        self.envs[0].as_mut()
    }

    /// Shows env steps as episodes finish; returns the bar that was there.
    pub fn set_progress(&mut self, bar: indicatif::ProgressBar) -> indicatif::ProgressBar {
        std::mem::replace(&mut self.progress, bar)
    }

    /// Seconds all this roller's envs spent in MuJoCo's stepping.
    pub fn physics_seconds(&self) -> f64 {
        self.envs.iter().map(|e| e.physics_seconds()).sum()
    }

    /// Whole episodes (each at most `max_path_length` steps) until they hold at least
    /// `min_timesteps` steps; episode k resets with `derive_seed(seed, stream, k)`.
    pub fn sample_trajectories(
        &mut self,
        actor: &RolloutActor<'_>,
        min_timesteps: usize,
        max_path_length: usize,
        seed: u64,
        stream: u64,
    ) -> Result<Vec<Trajectory>> {
        let batch = RolloutBatch {
            actor,
            min_timesteps,
            stream,
        };
        Ok(self
            .sample_batches(&[batch], max_path_length, seed)?
            .remove(0))
    }

    /// Several `sample_trajectories` batches at once, sharing the threads (e.g. one iteration's
    /// eval and the next one's DAgger collection, which use the same policy). Each batch's
    /// paths are exactly those it would get alone.
    pub fn sample_batches(
        &mut self,
        batches: &[RolloutBatch<'_, '_>],
        max_path_length: usize,
        seed: u64,
    ) -> Result<Vec<Vec<Trajectory>>> {
        let ep_len = max_path_length.max(1);
        let mut out: Vec<Vec<Trajectory>> = batches.iter().map(|_| Vec::new()).collect();
        let mut totals = vec![0usize; batches.len()];
        let mut next = vec![0u64; batches.len()];
        loop {
            // Episodes are at most ep_len long, so at least `needed` more are certain to be
            // used: running only those wastes none, and results do not depend on threads.
            let mut jobs: Vec<(usize, u64)> = Vec::new();
            for (b, batch) in batches.iter().enumerate() {
                let needed = batch
                    .min_timesteps
                    .saturating_sub(totals[b])
                    .div_ceil(ep_len);
                let room = self.envs.len() - jobs.len();
                for j in 0..needed.min(room) {
                    jobs.push((b, next[b] + j as u64));
                }
            }
            if jobs.is_empty() {
                return Ok(out);
            }
            let envs = &mut self.envs[..jobs.len()];
            let wave: Vec<Result<Trajectory>> = self.pool.install(|| {
                envs.par_iter_mut()
                    .zip(jobs.par_iter())
                    .map(|(env, &(b, k))| {
                        let batch = &batches[b];
                        let seed = derive_seed(seed, batch.stream, k);
                        sample_trajectory(env.as_mut(), batch.actor, max_path_length, seed)
                    })
                    .collect()
            });
            for (path, &(b, _)) in wave.into_iter().zip(&jobs) {
                let path = path?;
                totals[b] += path.len();
                next[b] += 1;
                // Whole episodes overshoot the batch; the bar stops at its total.
                let left = self.progress.length().unwrap_or(u64::MAX) - self.progress.position();
                self.progress.inc((path.len() as u64).min(left));
                out[b].push(path);
            }
        }
    }

    /// `n` whole episodes of at most `max_path_length` steps (for videos and `mjil expert`).
    pub fn sample_n_trajectories(
        &mut self,
        actor: &RolloutActor<'_>,
        n: usize,
        max_path_length: usize,
        seed: u64,
        stream: u64,
    ) -> Result<Vec<Trajectory>> {
        let mut paths = Vec::with_capacity(n);
        let envs = &mut self.envs;
        let threads = envs.len();
        for start in (0..n).step_by(threads) {
            let count = threads.min(n - start);
            let wave: Vec<Result<Trajectory>> = self.pool.install(|| {
                envs[..count]
                    .par_iter_mut()
                    .enumerate()
                    .map(|(i, env)| {
                        let k = (start + i) as u64;
                        sample_trajectory(
                            env.as_mut(),
                            actor,
                            max_path_length,
                            derive_seed(seed, stream, k),
                        )
                    })
                    .collect()
            });
            for p in wave {
                paths.push(p?);
            }
        }
        Ok(paths)
    }
}

/// One episode: reset with `seed`, act until terminated, truncated or `max_path_length`.
pub fn sample_trajectory(
    env: &mut dyn Env,
    actor: &RolloutActor<'_>,
    max_path_length: usize,
    seed: u64,
) -> Result<Trajectory> {
    sample_trajectory_states(env, actor, max_path_length, seed, None)
}

/// What a video needs of an episode, one row per step: the state before the action, and the
/// action exactly as `step` was given it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StateLog {
    pub qpos: Vec<f64>,
    pub qvel: Vec<f64>,
    pub ctrl: Vec<f64>,
}

/// `sample_trajectory`, also keeping each step's state and action in `states` when given.
pub fn sample_trajectory_states(
    env: &mut dyn Env,
    actor: &RolloutActor<'_>,
    max_path_length: usize,
    seed: u64,
    mut states: Option<&mut StateLog>,
) -> Result<Trajectory> {
    let spec = env.spec().clone();
    let mut rng = Pcg64::seed_from_u64(seed ^ 0x5EED);
    let mut path = Trajectory::new(spec.obs_dim, spec.act_dim);
    let mut ob = env.reset(Some(seed)).to_vec();
    let mut action = Vec::with_capacity(spec.act_dim);
    let (w, k) = (spec.obs_dim, actor.learner.history_len());
    let (mut recent, mut window) = (Vec::new(), Vec::new());
    for steps in 1..=max_path_length.max(1) {
        if actor.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Err(Error::Interrupted);
        }
        let use_expert = actor.beta > 0.0 && rng.random::<f64>() < actor.beta;
        match (use_expert, actor.expert) {
            (true, Some(expert)) => expert.act_batch(&ob, w, &mut action),
            _ if k == 1 => actor.learner.act_batch(&ob, w, &mut action),
            _ => {
                // The learner reads the episode's last k observations (the current one last).
                let t = path.len();
                let back = (k - 1).min(t);
                recent.clear();
                recent.extend_from_slice(&path.observation[(t - back) * w..]);
                recent.extend_from_slice(&ob);
                window.clear();
                window_into(&recent, w, back, k, &mut window);
                actor.learner.act_batch(&window, w * k, &mut action)
            }
        }
        path.action.extend(action.iter().map(|&a| a as f32 as f64));
        if actor.action_noise > 0.0 {
            for a in action.iter_mut() {
                *a += actor.action_noise * rng.sample::<f64, _>(StandardNormal);
            }
            path.executed_action
                .get_or_insert_with(Vec::new)
                .extend_from_slice(&action);
        }
        if let Some(log) = states.as_deref_mut() {
            log.qpos.extend_from_slice(env.qpos());
            log.qvel.extend_from_slice(env.qvel());
            log.ctrl.extend_from_slice(&action);
        }
        if step_into(env, &action, &mut ob, &mut path, steps == max_path_length)? {
            break;
        }
    }
    Ok(path)
}

/// Steps `env` with `action` from observation `ob` and records the transition in `path`
/// (its action is the caller's to record); `ob` becomes the next observation. Whether the
/// episode is over: terminated, truncated, or at its `last` step.
fn step_into(
    env: &mut dyn Env,
    action: &[f64],
    ob: &mut [f64],
    path: &mut Trajectory,
    last: bool,
) -> Result<bool> {
    let step = env.step(action)?;
    let done = step.terminated || step.truncated || last;
    path.observation.extend_from_slice(ob);
    path.reward.push(step.reward);
    path.next_observation.extend_from_slice(step.obs);
    path.terminal.push(done as u8 as f64);
    ob.copy_from_slice(step.obs);
    Ok(done)
}

/// `n` whole episodes of uniformly random actions in the action bounds (float32, as
/// Gymnasium's `action_space.sample()` gives), of at most `max_path_length` steps: episode k
/// is reset with `derive_seed(seed, stream, k)` and draws from its own generator, so the
/// paths depend on the seed alone.
pub fn uniform_episodes(
    env: &mut dyn Env,
    n: usize,
    max_path_length: usize,
    seed: u64,
    stream: u64,
) -> Result<Vec<Trajectory>> {
    let spec = env.spec().clone();
    let mut paths = Vec::with_capacity(n);
    let mut action = vec![0.0; spec.act_dim];
    for k in 0..n as u64 {
        let seed = derive_seed(seed, stream, k);
        let mut rng = Pcg64::seed_from_u64(seed ^ 0x5EED);
        let mut path = Trajectory::new(spec.obs_dim, spec.act_dim);
        let mut ob = env.reset(Some(seed)).to_vec();
        for steps in 1..=max_path_length.max(1) {
            for (a, (&lo, &hi)) in action
                .iter_mut()
                .zip(spec.action_low.iter().zip(&spec.action_high))
            {
                let u: f64 = rng.random();
                *a = ((lo + (hi - lo) * u) as f32).clamp(lo as f32, hi as f32) as f64;
            }
            path.action.extend_from_slice(&action);
            if step_into(env, &action, &mut ob, &mut path, steps == max_path_length)? {
                break;
            }
        }
        paths.push(path);
    }
    Ok(paths)
}

/// A warning when every one of `policy`'s episodes ended within 5% of the time limit: an
/// expert that falls at once was likely made for another env or another version of it (the
/// course's `Humanoid.pkl` falls in 16 of Humanoid-v4's 1000 steps: its observations differ).
pub fn falls_at_once_warning(
    paths: &[Trajectory],
    max_episode_steps: usize,
    policy: &std::path::Path,
    env: &str,
) -> Option<String> {
    let longest = paths.iter().map(Trajectory::len).max()?;
    (longest * 20 <= max_episode_steps).then(|| {
        format!(
            "warning: every episode of {} on {env} ended within {longest} of its {max_episode_steps} \
             steps: the policy falls at once, as an expert of another env or another version of \
             it does (observations that mean other things)",
            policy.display()
        )
    })
}

/// Mean, std (population, as numpy), max and min of the paths' returns, and mean length.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReturnStats {
    pub mean: f64,
    pub std: f64,
    pub max: f64,
    pub min: f64,
    pub mean_len: f64,
    pub episodes: usize,
}

pub fn return_stats(paths: &[Trajectory]) -> ReturnStats {
    let returns: Vec<f64> = paths.iter().map(|p| p.total_reward()).collect();
    let n = returns.len().max(1) as f64;
    let mean = returns.iter().sum::<f64>() / n;
    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
    ReturnStats {
        mean,
        std: var.sqrt(),
        max: returns.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        min: returns.iter().cloned().fold(f64::INFINITY, f64::min),
        mean_len: paths.iter().map(|p| p.len() as f64).sum::<f64>() / n,
        episodes: returns.len(),
    }
}
