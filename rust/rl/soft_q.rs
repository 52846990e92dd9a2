//! SAC's soft Q-network as CleanRL's `sac_continuous_action.py` defines it:
//! `cat(obs, action)` → 256 → 256 → 1, ReLU, with its backward pass and its gradient with
//! respect to the action, in float32.
use rand::Rng;

use crate::nn::linear::Rows;
use crate::nn::relu_mlp::{ReluMlp, Tape};

/// Q(obs, action): one value per row.
#[derive(Debug, Clone, PartialEq)]
pub struct SoftQ {
    pub net: ReluMlp,
    pub obs_dim: usize,
}

/// A Q pass's input (the concatenation) and activations.
#[derive(Debug, Clone, Default)]
pub struct QPass {
    input: Vec<f32>,
    tape: Tape,
    dx: Vec<f32>,
}

impl QPass {
    pub fn values(&self) -> &[f32] {
        self.tape.output()
    }
}

impl SoftQ {
    pub fn new(obs_dim: usize, act_dim: usize, hidden: usize, rng: &mut impl Rng) -> SoftQ {
        SoftQ {
            net: ReluMlp::new(&[obs_dim + act_dim, hidden, hidden, 1], rng),
            obs_dim,
        }
    }

    /// Q of each row of `obs` and `actions` into `pass`.
    pub fn forward(&self, obs: &[f32], actions: &[f32], rows: usize, pass: &mut QPass) {
        let act_dim = self.net.in_dim() - self.obs_dim;
        pass.input.clear();
        for r in 0..rows {
            pass.input
                .extend_from_slice(&obs[r * self.obs_dim..(r + 1) * self.obs_dim]);
            pass.input
                .extend_from_slice(&actions[r * act_dim..(r + 1) * act_dim]);
        }
        self.net.forward(&pass.input, rows, &mut pass.tape);
    }

    /// The parameter gradients from `dq` (d loss / d Q per row), on this thread: the twin
    /// critic's runs beside it.
    pub fn backward(&mut self, pass: &mut QPass, dq: &[f32]) {
        self.net.backward(&mut pass.tape, dq, None, Rows::Whole);
    }

    /// `backward` with its products cut as `rows` says (`Halves` for a critic with no twin
    /// beside it).
    pub fn backward_rows(&mut self, pass: &mut QPass, dq: &[f32], rows: Rows) {
        self.net.backward(&mut pass.tape, dq, None, rows);
    }

    /// d loss / d action alone from `dq`, into `d_action`: the parameter gradients are not
    /// made (the actor's step does not step the critics; CleanRL's torch makes and discards
    /// them). On this thread, as `backward`.
    pub fn action_gradient(&mut self, pass: &mut QPass, dq: &[f32], d_action: &mut Vec<f32>) {
        self.action_gradient_rows(pass, dq, d_action, Rows::Whole);
    }

    /// `action_gradient` with its products cut as `rows` says.
    pub fn action_gradient_rows(
        &mut self,
        pass: &mut QPass,
        dq: &[f32],
        d_action: &mut Vec<f32>,
        rows: Rows,
    ) {
        let mut dx = std::mem::take(&mut pass.dx);
        self.net.input_gradient(&mut pass.tape, dq, &mut dx, rows);
        let width = self.net.in_dim();
        d_action.clear();
        for row in dx.chunks(width) {
            d_action.extend_from_slice(&row[self.obs_dim..]);
        }
        pass.dx = dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// dQ/d action against central differences.
    #[test]
    fn q_action_gradient_matches_finite_differences() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let (obs_dim, act, rows) = (3, 2, 4);
        let q = SoftQ::new(obs_dim, act, 8, &mut rng);
        let obs: Vec<f32> = (0..rows * obs_dim)
            .map(|i| ((i * 7 % 5) as f32 - 2.0) / 2.0)
            .collect();
        let actions: Vec<f32> = (0..rows * act)
            .map(|i| ((i * 3 % 7) as f32 - 3.0) / 4.0)
            .collect();
        let dq = [1.0f32, -0.5, 0.25, 2.0];
        let value = |a: &[f32]| -> f64 {
            let mut p = QPass::default();
            q.forward(&obs, a, rows, &mut p);
            p.values()
                .iter()
                .zip(&dq)
                .map(|(&v, &w)| (v * w) as f64)
                .sum()
        };
        let mut p = QPass::default();
        q.forward(&obs, &actions, rows, &mut p);
        let mut da = Vec::new();
        let mut q2 = q.clone();
        q2.action_gradient(&mut p, &dq, &mut da);
        assert_eq!(q2, q, "no parameter gradient is made");
        assert_eq!(da.len(), rows * act);
        let h = 1e-3f32;
        for k in 0..rows * act {
            let (mut up, mut down) = (actions.clone(), actions.clone());
            up[k] += h;
            down[k] -= h;
            let fd = (value(&up) - value(&down)) / (2.0 * h as f64);
            assert!(
                (fd - da[k] as f64).abs() < 1e-2 * (1.0 + fd.abs()),
                "da[{k}]: {fd} vs {}",
                da[k]
            );
        }
    }
}
