//! Behaviour cloning in SAC's own actor (`mjil sac --bc_data`): the warm start a fine-tuning
//! run begins from, since run_hw1's tanh MLP is another architecture than SAC's actor.
use rand::RngExt;
use rand_pcg::Pcg64;

use super::actor::{Actor, ActorPass};
use crate::nn::Adam;
use crate::run::Trajectory;

/// The expert's observations and actions as float32 rows.
#[derive(Debug, Clone)]
pub struct BcData {
    obs: Vec<f32>,
    actions: Vec<f32>,
    rows: usize,
}

impl BcData {
    /// The paths' rows, actions clipped to `low`..`high` as MuJoCo clips control (the course's
    /// Gaussian experts act beyond the bounds, where a squashed actor cannot follow).
    pub fn new(paths: &[Trajectory], low: &[f64], high: &[f64]) -> BcData {
        let obs = paths
            .iter()
            .flat_map(|p| p.observation.iter().map(|&v| v as f32))
            .collect();
        let actions = paths
            .iter()
            .flat_map(|p| p.action.chunks(low.len()))
            .flat_map(|row| (row.iter().enumerate()).map(|(j, &v)| v.clamp(low[j], high[j]) as f32))
            .collect();
        let rows = paths.iter().map(|p| p.len()).sum();
        BcData { obs, actions, rows }
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
}

/// `steps` Adam steps (a fresh Adam at `lr`, so the RL that follows starts its own) of the
/// mean squared error between the actor's deterministic action `tanh(mean) · scale + bias`
/// and the expert's, each on `batch` rows drawn uniformly (with replacement) by `rng`. The
/// log-std head gets no gradient. Returns the loss of the last minibatch.
pub fn clone_expert(
    actor: &mut Actor,
    data: &BcData,
    steps: usize,
    batch: usize,
    lr: f64,
    rng: &mut Pcg64,
) -> f64 {
    let (ob, ac) = (data.obs.len() / data.rows, actor.act_dim());
    let mut adam = Adam::new(lr);
    let mut pass = ActorPass::default();
    let (mut obs, mut target) = (Vec::new(), Vec::new());
    // With no noise, the reparameterized sample is the deterministic action.
    let (zeros, no_log_pi) = (vec![0.0f32; batch * ac], vec![0.0f32; batch]);
    let mut d_action = vec![0.0f32; batch * ac];
    let mut loss = f64::NAN;
    for _ in 0..steps {
        obs.clear();
        target.clear();
        for _ in 0..batch {
            let i = rng.random_range(0..data.rows);
            obs.extend_from_slice(&data.obs[i * ob..(i + 1) * ob]);
            target.extend_from_slice(&data.actions[i * ac..(i + 1) * ac]);
        }
        actor.sample(&obs, batch, &zeros, &mut pass);
        let n = (batch * ac) as f32;
        let mut sum = 0.0f64;
        for ((d, &a), &y) in d_action.iter_mut().zip(&pass.action).zip(&target) {
            let e = a - y;
            sum += (e * e) as f64;
            *d = e * (2.0 / n);
        }
        loss = sum / n as f64;
        actor.backward(&mut pass, &d_action, &no_log_pi);
        adam.begin_step();
        for (i, (p, g)) in actor.params_mut().into_iter().enumerate() {
            adam.update(i, p, g);
        }
    }
    loss
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Cloning a known policy of the observation drives the minibatch MSE down by far, and
    /// the same seed gives the same actor.
    #[test]
    fn cloning_fits_the_experts_actions() {
        let mut rng = Pcg64::seed_from_u64(4);
        let mut path = Trajectory::new(3, 2);
        for _ in 0..400 {
            let o: [f64; 3] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            path.observation.extend_from_slice(&o);
            path.action
                .extend_from_slice(&[0.5 * (o[0] - o[1]).tanh(), (0.8 * o[2]).clamp(-1.0, 1.0)]);
            path.reward.push(0.0);
        }
        let data = BcData::new(&[path], &[-1.0, -1.0], &[1.0, 1.0]);
        let fresh = Actor::new(3, 2, 32, &[-1.0, -1.0], &[1.0, 1.0], &mut rng);
        let run = |steps: usize| {
            let mut actor = fresh.clone();
            let mut r = Pcg64::seed_from_u64(9);
            let loss = clone_expert(&mut actor, &data, steps, 64, 1e-3, &mut r);
            (actor.to_file("t"), loss)
        };
        let (_, before) = run(1);
        let (actor, after) = run(1500);
        assert!(after < before / 20.0, "MSE {before} -> {after}");
        assert_eq!(run(1500).0, actor, "the same seed, the same actor");
    }
}
