//! The replay buffer of CS285's BC/DAgger loop: observations and (expert) actions as f32,
//! keeping only the newest `max_size` transitions. With a history of K observations it stores
//! each observation once and each transition's step in its episode, and builds the windows
//! when it samples (`window_into`'s rule), keeping the K − 1 rows the oldest window needs.
use rand::Rng;

use crate::run::paths::Trajectory;
use crate::run::policy::window_into;

#[derive(Debug, Clone)]
pub struct ReplayBuffer {
    pub ob_dim: usize,
    pub ac_dim: usize,
    pub max_size: usize,
    pub history_len: usize,
    /// `ctx` rows before the first kept transition (what its window reads), then one row per
    /// transition.
    obs: Vec<f32>,
    acs: Vec<f32>,
    /// Each transition's step within its episode (0 at the episode's first observation).
    pos: Vec<u32>,
    ctx: usize,
}

impl ReplayBuffer {
    pub fn new(ob_dim: usize, ac_dim: usize, max_size: usize, history_len: usize) -> ReplayBuffer {
        ReplayBuffer {
            ob_dim,
            ac_dim,
            max_size,
            history_len: history_len.max(1),
            obs: Vec::new(),
            acs: Vec::new(),
            pos: Vec::new(),
            ctx: 0,
        }
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends every transition of `paths`, then drops the oldest beyond `max_size`.
    pub fn add_rollouts(&mut self, paths: &[Trajectory]) {
        for p in paths {
            self.obs.extend(p.observation.iter().map(|&x| x as f32));
            self.acs.extend(p.action.iter().map(|&x| x as f32));
            self.pos.extend(0..p.len() as u32);
        }
        let excess = self.len().saturating_sub(self.max_size);
        if excess > 0 {
            let lead = (self.history_len - 1).min(self.pos[excess] as usize);
            self.obs.drain(..(self.ctx + excess - lead) * self.ob_dim);
            self.acs.drain(..excess * self.ac_dim);
            self.pos.drain(..excess);
            self.ctx = lead;
        }
    }

    /// Appends transition `i`'s window (`history_len × ob_dim` values) to `obs`.
    pub fn window(&self, i: usize, obs: &mut Vec<f32>) {
        let (w, k) = (self.ob_dim, self.history_len);
        let row = self.ctx + i;
        let back = (k - 1).min(self.pos[i] as usize);
        let start = row - back;
        window_into(&self.obs[start * w..(row + 1) * w], w, back, k, obs);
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
            self.window(i, obs);
            acs.extend_from_slice(&self.acs[i * self.ac_dim..(i + 1) * self.ac_dim]);
        }
    }

    /// Transitions `range` in order (windows and actions), for a loss over the whole buffer.
    pub fn range_into(
        &self,
        range: std::ops::Range<usize>,
        obs: &mut Vec<f32>,
        acs: &mut Vec<f32>,
    ) {
        obs.clear();
        acs.clear();
        acs.extend_from_slice(&self.acs[range.start * self.ac_dim..range.end * self.ac_dim]);
        for i in range {
            self.window(i, obs);
        }
    }
}
