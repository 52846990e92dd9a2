//! SAC's replay buffer: transitions (obs, next obs, action, reward, termination) in float32
//! rings of a fixed capacity, sampled uniformly with replacement (Stable-Baselines3's
//! `ReplayBuffer`, which CleanRL uses, draws indices the same way).
use rand::{Rng, RngExt};

use super::update::Batch;

#[derive(Debug, Clone)]
pub struct Replay {
    obs_dim: usize,
    act_dim: usize,
    capacity: usize,
    len: usize,
    next: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    terminations: Vec<f32>,
}

/// A sampled minibatch's storage, reused between steps.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    rows: usize,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    terminations: Vec<f32>,
}

impl Sample {
    pub fn batch(&self) -> Batch<'_> {
        Batch {
            rows: self.rows,
            obs: &self.obs,
            next_obs: &self.next_obs,
            actions: &self.actions,
            rewards: &self.rewards,
            terminations: &self.terminations,
        }
    }
}

impl Replay {
    /// An empty buffer; its storage grows with what is added, up to `capacity` transitions.
    pub fn new(obs_dim: usize, act_dim: usize, capacity: usize) -> Replay {
        Replay {
            obs_dim,
            act_dim,
            capacity,
            len: 0,
            next: 0,
            obs: Vec::new(),
            next_obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            terminations: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Adds one transition; when full, it replaces the oldest.
    pub fn add(
        &mut self,
        obs: &[f64],
        next_obs: &[f64],
        action: &[f32],
        reward: f64,
        terminated: bool,
    ) {
        let (o, a) = (self.obs_dim, self.act_dim);
        let put =
            |v: &mut Vec<f32>, at: usize, width: usize, src: &mut dyn Iterator<Item = f32>| {
                if v.len() < (at + 1) * width {
                    v.extend(src);
                } else {
                    v[at * width..(at + 1) * width]
                        .iter_mut()
                        .zip(src)
                        .for_each(|(d, s)| *d = s);
                }
            };
        let at = self.next;
        put(&mut self.obs, at, o, &mut obs.iter().map(|&x| x as f32));
        put(
            &mut self.next_obs,
            at,
            o,
            &mut next_obs.iter().map(|&x| x as f32),
        );
        put(&mut self.actions, at, a, &mut action.iter().copied());
        put(
            &mut self.rewards,
            at,
            1,
            &mut std::iter::once(reward as f32),
        );
        put(
            &mut self.terminations,
            at,
            1,
            &mut std::iter::once(if terminated { 1.0 } else { 0.0 }),
        );
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// `rows` transitions drawn uniformly (with replacement) into `out`.
    pub fn sample_into(&self, rows: usize, rng: &mut impl Rng, out: &mut Sample) {
        assert!(self.len > 0, "sampling an empty buffer");
        let (o, a) = (self.obs_dim, self.act_dim);
        out.rows = rows;
        for v in [
            &mut out.obs,
            &mut out.next_obs,
            &mut out.actions,
            &mut out.rewards,
            &mut out.terminations,
        ] {
            v.clear();
        }
        for _ in 0..rows {
            let i = rng.random_range(0..self.len);
            out.obs.extend_from_slice(&self.obs[i * o..(i + 1) * o]);
            out.next_obs
                .extend_from_slice(&self.next_obs[i * o..(i + 1) * o]);
            out.actions
                .extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            out.rewards.push(self.rewards[i]);
            out.terminations.push(self.terminations[i]);
        }
    }
}
