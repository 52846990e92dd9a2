//! The replay buffer of CS285's BC/DAgger loop: observations and (expert) actions as f32,
//! keeping only the newest `max_size` transitions.
use rand::Rng;

use super::paths::Trajectory;

#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    pub ob_dim: usize,
    pub ac_dim: usize,
    pub max_size: usize,
    obs: Vec<f32>,
    acs: Vec<f32>,
}

impl ReplayBuffer {
    pub fn new(ob_dim: usize, ac_dim: usize, max_size: usize) -> ReplayBuffer {
        ReplayBuffer {
            ob_dim,
            ac_dim,
            max_size,
            obs: Vec::new(),
            acs: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.obs.len() / self.ob_dim
    }
    pub fn is_empty(&self) -> bool {
        self.obs.is_empty()
    }

    /// Appends every transition of `paths`, then drops the oldest beyond `max_size`.
    pub fn add_rollouts(&mut self, paths: &[Trajectory]) {
        for p in paths {
            self.obs.extend(p.observation.iter().map(|&x| x as f32));
            self.acs.extend(p.action.iter().map(|&x| x as f32));
        }
        let excess = self.len().saturating_sub(self.max_size);
        if excess > 0 {
            self.obs.drain(..excess * self.ob_dim);
            self.acs.drain(..excess * self.ac_dim);
        }
    }

    /// A minibatch of `n` distinct transitions drawn uniformly (as CS285's
    /// `np.random.permutation(len)[:n]`), copied into `obs` and `acs`.
    pub fn sample_into(
        &self,
        n: usize,
        rng: &mut impl Rng,
        obs: &mut Vec<f32>,
        acs: &mut Vec<f32>,
    ) {
        let len = self.len();
        let n = n.min(len);
        obs.clear();
        acs.clear();
        for i in rand::seq::index::sample(rng, len, n) {
            obs.extend_from_slice(&self.obs[i * self.ob_dim..(i + 1) * self.ob_dim]);
            acs.extend_from_slice(&self.acs[i * self.ac_dim..(i + 1) * self.ac_dim]);
        }
    }
}
