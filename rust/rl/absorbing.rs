//! DAC's absorbing states (Kostrikov et al. 2019, google-research `dac/`'s `AbsorbingWrapper`,
//! `do_rollout` and `ReplayBuffer.add_absorbing_states`): every stored observation gains an
//! indicator column (0: a state of the env), a transition that ends in a termination (not a
//! time limit) leads to the absorbing state (zeros, indicator 1) instead of its last
//! observation, and each such episode adds one absorbing → absorbing transition with a zero
//! action. Nothing is masked as done: the critic bootstraps through the absorbing state, whose
//! reward is learned like any other, so a reward's sign cannot buy survival or an early end.
use super::replay::TransitionReplay;

/// Whether a stored row (indicator last) is the absorbing state.
pub fn is_absorbing(row: &[f32]) -> bool {
    row.last() == Some(&1.0)
}

/// Stores an env transition the absorbing way in `replay` (one column wider than the env's
/// observations): `obs → next_obs`, or `obs → absorbing` and `absorbing → absorbing` when
/// the episode `terminated`. Stored terminations are all 0.
pub fn add(
    replay: &mut TransitionReplay,
    obs: &[f64],
    next_obs: &[f64],
    action: &[f32],
    reward: f64,
    terminated: bool,
) {
    let state = |o: &[f64]| -> Vec<f64> { o.iter().copied().chain([0.0]).collect() };
    if !terminated {
        replay.add(&state(obs), &state(next_obs), action, reward, false);
        return;
    }
    let absorbing = absorbing_state(obs.len());
    replay.add(&state(obs), &absorbing, action, reward, false);
    let zero = vec![0.0f32; action.len()];
    // The reward stored is never read: the discriminator gives every row's.
    replay.add(&absorbing, &absorbing, &zero, 0.0, false);
}

/// The absorbing state of an env with `obs_dim` observations: zeros, indicator 1.
fn absorbing_state(obs_dim: usize) -> Vec<f64> {
    let mut s = vec![0.0; obs_dim + 1];
    s[obs_dim] = 1.0;
    s
}

/// Demonstrations (whose `terminations` mark where a path fell) stored the absorbing way, as
/// `add_absorbing_states` rewrites the expert's buffer.
pub fn demonstrations(demos: &TransitionReplay) -> TransitionReplay {
    let c = demos.chunk_since(0);
    let (o, a) = (demos.obs_dim(), demos.act_dim());
    let fell = c.terminations.iter().filter(|&&d| d == 1.0).count();
    let mut out = TransitionReplay::new(o + 1, a, c.len() + fell);
    let f64s = |v: &[f32]| -> Vec<f64> { v.iter().map(|&x| x as f64).collect() };
    for k in 0..c.len() {
        add(
            &mut out,
            &f64s(&c.obs[k * o..(k + 1) * o]),
            &f64s(&c.next_obs[k * o..(k + 1) * o]),
            &c.actions[k * a..(k + 1) * a],
            c.rewards[k] as f64,
            c.terminations[k] == 1.0,
        );
    }
    out
}

/// The actor's view of stored observations: each row without its indicator column.
pub fn strip(obs: &[f32], rows: usize, out: &mut Vec<f32>) {
    out.clear();
    if rows == 0 {
        return;
    }
    let width = obs.len() / rows;
    for row in obs.chunks_exact(width) {
        out.extend_from_slice(&row[..width - 1]);
    }
}

/// A batch's rows the actor learns on: those that are no absorbing state (DAC's actor skips
/// them), as the critics see them and as the actor does.
#[derive(Debug, Clone, Default)]
pub struct PolicyRows {
    pub rows: usize,
    pub critic_obs: Vec<f32>,
    pub actor_obs: Vec<f32>,
}

impl PolicyRows {
    /// Gathers the rows of `obs` (`rows` stored observations) that are no absorbing state.
    pub fn gather(&mut self, obs: &[f32], rows: usize) {
        self.rows = 0;
        self.critic_obs.clear();
        self.actor_obs.clear();
        if rows == 0 {
            return;
        }
        let width = obs.len() / rows;
        for row in obs.chunks_exact(width).filter(|r| !is_absorbing(r)) {
            self.critic_obs.extend_from_slice(row);
            self.actor_obs.extend_from_slice(&row[..width - 1]);
            self.rows += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A termination leads to the absorbing state and adds absorbing → absorbing with a zero
    /// action; a time limit's end (or any other step) keeps its next observation.
    #[test]
    fn a_termination_leads_to_the_absorbing_state_and_stays_there() {
        let mut r = TransitionReplay::new(3, 1, 10);
        add(&mut r, &[1.0, 2.0], &[3.0, 4.0], &[0.5], 1.0, false);
        add(&mut r, &[3.0, 4.0], &[5.0, 6.0], &[0.25], 1.0, true);
        let c = r.chunk_since(0);
        assert_eq!(c.len(), 3);
        assert_eq!(c.obs, [1.0, 2.0, 0.0, 3.0, 4.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(c.next_obs, [3.0, 4.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
        assert_eq!(c.actions, [0.5, 0.25, 0.0]);
        assert_eq!(c.terminations, [0.0; 3]);
        let mut p = PolicyRows::default();
        p.gather(&c.obs, 3);
        assert_eq!((p.rows, &p.actor_obs[..]), (2, &[1.0, 2.0, 3.0, 4.0][..]));
        let mut s = Vec::new();
        strip(&c.next_obs, 3, &mut s);
        assert_eq!(s, [3.0, 4.0, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn demonstrations_gain_one_absorbing_transition_per_path_that_fell() {
        let mut d = TransitionReplay::new(1, 1, 4);
        for (o, done) in [(1.0, false), (2.0, true), (3.0, false), (4.0, false)] {
            d.add(&[o], &[o + 1.0], &[0.1], 1.0, done);
        }
        let c = demonstrations(&d).chunk_since(0);
        assert_eq!(c.len(), 5);
        let absorbing = c.obs.chunks(2).filter(|r| is_absorbing(r)).count();
        assert_eq!(absorbing, 1);
        assert_eq!(&c.next_obs[2..4], [0.0, 1.0]);
        assert_eq!(&c.next_obs[8..10], [5.0, 0.0]);
    }
}
