//! SAC's replay buffer: transitions (obs, next obs, action, reward, termination) in float32
//! rings of a fixed capacity, sampled uniformly with replacement (Stable-Baselines3's
//! `ReplayBuffer`, which CleanRL uses, draws indices the same way).
use rand::{Rng, RngExt};

use super::update::Minibatch;

/// Transitions `start..start + len` (global indices) in float32, as a checkpoint keeps them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Chunk {
    pub start: usize,
    pub obs: Vec<f32>,
    pub next_obs: Vec<f32>,
    pub actions: Vec<f32>,
    pub rewards: Vec<f32>,
    pub terminations: Vec<f32>,
}

impl Chunk {
    pub fn len(&self) -> usize {
        self.rewards.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rewards.is_empty()
    }
}

#[derive(Debug, Clone)]
pub struct TransitionReplay {
    obs_dim: usize,
    act_dim: usize,
    capacity: usize,
    len: usize,
    /// Transitions ever added: transition `t` lives at `t % capacity` while it is kept.
    total: usize,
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
    /// Empties it (its storage kept).
    pub fn clear(&mut self) {
        self.rows = 0;
        for v in [
            &mut self.obs,
            &mut self.next_obs,
            &mut self.actions,
            &mut self.rewards,
            &mut self.terminations,
        ] {
            v.clear();
        }
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Sets every reward of rows `from..` to `reward` (SQIL's 0 for the agent's, 1 for the
    /// expert's).
    pub fn set_rewards(&mut self, from: usize, reward: f32) {
        self.rewards[from..].iter_mut().for_each(|r| *r = reward);
    }

    /// Sets row i's reward to `rewards[i]` (DAC's discriminator's).
    pub fn set_reward_rows(&mut self, rewards: &[f32]) {
        self.rewards.copy_from_slice(rewards);
    }

    pub fn batch(&self) -> Minibatch<'_> {
        Minibatch {
            rows: self.rows,
            obs: &self.obs,
            next_obs: &self.next_obs,
            actions: &self.actions,
            rewards: &self.rewards,
            terminations: &self.terminations,
        }
    }
}

impl TransitionReplay {
    /// An empty buffer; its storage grows with what is added, up to `capacity` transitions.
    pub fn new(obs_dim: usize, act_dim: usize, capacity: usize) -> TransitionReplay {
        TransitionReplay {
            obs_dim,
            act_dim,
            capacity,
            len: 0,
            total: 0,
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

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Transitions ever added (the buffer keeps the last `capacity` of them).
    pub fn total(&self) -> usize {
        self.total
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
        let term = if terminated { 1.0 } else { 0.0 };
        self.push(
            obs.iter().map(|&x| x as f32),
            next_obs.iter().map(|&x| x as f32),
            action,
            reward as f32,
            term,
        );
    }

    /// Writes one transition at its ring place, `total % capacity` (the storage grows up to
    /// the capacity as transitions come).
    fn push(
        &mut self,
        obs: impl Iterator<Item = f32>,
        next_obs: impl Iterator<Item = f32>,
        action: &[f32],
        reward: f32,
        term: f32,
    ) {
        let at = self.total % self.capacity;
        fn put(v: &mut Vec<f32>, at: usize, width: usize, src: impl Iterator<Item = f32>) {
            if v.len() < (at + 1) * width {
                v.resize((at + 1) * width, 0.0);
            }
            v[at * width..(at + 1) * width]
                .iter_mut()
                .zip(src)
                .for_each(|(d, s)| *d = s);
        }
        let (o, a) = (self.obs_dim, self.act_dim);
        put(&mut self.obs, at, o, obs);
        put(&mut self.next_obs, at, o, next_obs);
        put(&mut self.actions, at, a, action.iter().copied());
        put(&mut self.rewards, at, 1, std::iter::once(reward));
        put(&mut self.terminations, at, 1, std::iter::once(term));
        self.total += 1;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// The transitions added from `from` (a global index) on that the buffer still holds.
    pub fn chunk_since(&self, from: usize) -> Chunk {
        let start = from.max(self.total - self.len);
        let (o, a) = (self.obs_dim, self.act_dim);
        let mut c = Chunk {
            start,
            ..Chunk::default()
        };
        for t in start..self.total {
            let i = t % self.capacity;
            c.obs.extend_from_slice(&self.obs[i * o..(i + 1) * o]);
            c.next_obs
                .extend_from_slice(&self.next_obs[i * o..(i + 1) * o]);
            c.actions
                .extend_from_slice(&self.actions[i * a..(i + 1) * a]);
            c.rewards.push(self.rewards[i]);
            c.terminations.push(self.terminations[i]);
        }
        c
    }

    /// Adds a chunk's transitions back at their places. Chunks come in order, each starting
    /// where the last ended (the first anywhere in an empty buffer); otherwise the start the
    /// buffer expected is returned.
    pub fn restore_chunk(&mut self, c: &Chunk) -> Result<(), usize> {
        if self.total == 0 && self.len == 0 {
            self.total = c.start;
        }
        if c.start != self.total {
            return Err(self.total);
        }
        let (o, a) = (self.obs_dim, self.act_dim);
        for k in 0..c.len() {
            self.push(
                c.obs[k * o..(k + 1) * o].iter().copied(),
                c.next_obs[k * o..(k + 1) * o].iter().copied(),
                &c.actions[k * a..(k + 1) * a],
                c.rewards[k],
                c.terminations[k],
            );
        }
        Ok(())
    }

    /// `rows` transitions drawn uniformly (with replacement) into `out`.
    pub fn sample_into(&self, rows: usize, rng: &mut impl Rng, out: &mut Sample) {
        assert!(self.len > 0, "sampling an empty buffer");
        out.clear();
        for _ in 0..rows {
            let i = rng.random_range(0..self.len);
            self.push_to(i, out);
        }
    }

    /// `rows` transitions drawn uniformly (with replacement), appended to `out`.
    pub fn append_sample(&self, rows: usize, rng: &mut impl Rng, out: &mut Sample) {
        assert!(self.len > 0, "sampling an empty buffer");
        for _ in 0..rows {
            let i = rng.random_range(0..self.len);
            self.push_to(i, out);
        }
    }

    /// `rows` distinct transitions (all of them when the buffer holds fewer), appended to
    /// `out`: IQ-Learn's `Memory.sample`, `np.random.choice(..., replace=False)`.
    pub fn append_distinct(&self, rows: usize, rng: &mut impl Rng, out: &mut Sample) {
        assert!(self.len > 0, "sampling an empty buffer");
        for i in rand::seq::index::sample(rng, self.len, rows.min(self.len)) {
            self.push_to(i, out);
        }
    }

    /// Appends the transition at ring place `i` to `out`.
    fn push_to(&self, i: usize, out: &mut Sample) {
        let (o, a) = (self.obs_dim, self.act_dim);
        out.obs.extend_from_slice(&self.obs[i * o..(i + 1) * o]);
        out.next_obs
            .extend_from_slice(&self.next_obs[i * o..(i + 1) * o]);
        out.actions
            .extend_from_slice(&self.actions[i * a..(i + 1) * a]);
        out.rewards.push(self.rewards[i]);
        out.terminations.push(self.terminations[i]);
        out.rows += 1;
    }
}
