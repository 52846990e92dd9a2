//! What acts in an env: the `Policy` trait, the learner's and a saved policy's inference, and
//! the observation-history windows (`--history_len`) that rollouts and the buffer both build.
use std::cell::RefCell;

use crate::nn::{Mlp, PolicyFile, Workspace};

/// Anything that maps a batch of observations to actions.
pub trait Policy: Sync {
    /// Actions for each row of `obs` (`[n × obs_width]`), into `actions` (`[n × act_dim]`).
    /// A policy with `history_len() == K` reads rows of K observations (`window_into`).
    fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>);

    /// How many observations (the current one and the K − 1 before it) the policy reads.
    fn history_len(&self) -> usize {
        1
    }
}

/// The observation window of step `t` of an episode whose observations so far are `rows`
/// (`width` values each, row `t` the current one): the last `k` observations, oldest first,
/// where those before the episode's start repeat its first. Row `t − min(lag, t)` for lags
/// `k − 1` down to 0.
pub fn window_into<T: Copy>(rows: &[T], width: usize, t: usize, k: usize, out: &mut Vec<T>) {
    for lag in (0..k).rev() {
        let r = t - lag.min(t);
        out.extend_from_slice(&rows[r * width..(r + 1) * width]);
    }
}

thread_local! {
    static INFER: RefCell<(Workspace, Vec<f32>)> = RefCell::new(Default::default());
}

/// Mean actions of `mlp` (deterministic at evaluation, as CS285's `get_action` of
/// `MLPPolicySL` returns the mean), through a per-thread workspace.
fn mlp_act(mlp: &Mlp, obs: &[f64], actions: &mut Vec<f64>) {
    INFER.with(|cell| {
        let (ws, buf) = &mut *cell.borrow_mut();
        buf.clear();
        buf.extend(obs.iter().map(|&x| x as f32));
        let out = mlp.forward(buf, ws);
        actions.clear();
        actions.extend(out.iter().map(|&a| a as f64));
    })
}

impl Policy for Mlp {
    fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>) {
        debug_assert_eq!(obs_width, self.ob_dim);
        mlp_act(self, obs, actions)
    }
}

/// A saved policy acts on the windows it was trained on.
impl Policy for PolicyFile {
    fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>) {
        debug_assert_eq!(obs_width, self.mlp.ob_dim);
        mlp_act(&self.mlp, obs, actions)
    }
    fn history_len(&self) -> usize {
        self.history_len
    }
}

/// The learner during training: its network and the history length it reads.
pub struct Learner<'a> {
    pub mlp: &'a Mlp,
    pub history_len: usize,
}

impl Policy for Learner<'_> {
    fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>) {
        debug_assert_eq!(obs_width, self.mlp.ob_dim);
        mlp_act(self.mlp, obs, actions)
    }
    fn history_len(&self) -> usize {
        self.history_len
    }
}
