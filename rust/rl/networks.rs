//! SAC's networks as CleanRL's `sac_continuous_action.py` defines them: the soft Q-network
//! (`cat(obs, action)` → 256 → 256 → 1, ReLU) and the tanh-squashed Gaussian actor
//! (obs → 256 → 256, ReLU, then a mean head and a log-std head bounded to [-5, 2]), each with
//! its backward pass, in float32.
use faer::{MatMut, MatRef};
use rand::Rng;

use crate::nn::actor_file::ActorFile;
use crate::nn::linear::Rows;
use crate::nn::relu_mlp::{ReluMlp, Tape, relu_backward_in_place, relu_in_place};
use crate::nn::{Linear, tanh};

pub const LOG_STD_MAX: f32 = 2.0;
pub const LOG_STD_MIN: f32 = -5.0;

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

    /// The parameter gradients from `dq` (d loss / d Q per row).
    pub fn backward(&mut self, pass: &mut QPass, dq: &[f32]) {
        self.net.backward(&mut pass.tape, dq, None);
    }

    /// d loss / d action alone from `dq`, into `d_action`: the parameter gradients are not
    /// made (the actor's step does not step the critics; CleanRL's torch makes and discards
    /// them).
    pub fn action_gradient(&mut self, pass: &mut QPass, dq: &[f32], d_action: &mut Vec<f32>) {
        let mut dx = std::mem::take(&mut pass.dx);
        self.net.input_gradient(&mut pass.tape, dq, &mut dx);
        let width = self.net.in_dim();
        d_action.clear();
        for row in dx.chunks(width) {
            d_action.extend_from_slice(&row[self.obs_dim..]);
        }
        pass.dx = dx;
    }
}

/// The actor: a trunk and two heads.
#[derive(Debug, Clone, PartialEq)]
pub struct Actor {
    /// obs → hidden → hidden; a ReLU follows its last layer too (applied here).
    pub trunk: ReluMlp,
    pub mean: Linear,
    pub log_std: Linear,
    pub action_scale: Vec<f32>,
    pub action_bias: Vec<f32>,
}

/// An actor pass: every intermediate `get_action` makes, for the backward pass.
#[derive(Debug, Clone, Default)]
pub struct ActorPass {
    pub rows: usize,
    tape: Tape,
    h: Vec<f32>,
    mean: Vec<f32>,
    /// tanh of the log-std head's output.
    t: Vec<f32>,
    std: Vec<f32>,
    eps: Vec<f32>,
    x: Vec<f32>,
    y: Vec<f32>,
    /// `tanh(x) · scale + bias`: the action the env gets.
    pub action: Vec<f32>,
    /// log π(action | obs), one per row.
    pub log_pi: Vec<f32>,
    dh: Vec<f32>,
    dmean: Vec<f32>,
    draw: Vec<f32>,
}

impl Actor {
    pub fn new(
        obs_dim: usize,
        act_dim: usize,
        hidden: usize,
        low: &[f64],
        high: &[f64],
        rng: &mut impl Rng,
    ) -> Actor {
        let trunk = ReluMlp::new(&[obs_dim, hidden, hidden], rng);
        let mean = Linear::new(hidden, act_dim, rng);
        let log_std = Linear::new(hidden, act_dim, rng);
        let (action_scale, action_bias) = scale_and_bias(low, high);
        Actor {
            trunk,
            mean,
            log_std,
            action_scale,
            action_bias,
        }
    }

    pub fn act_dim(&self) -> usize {
        self.mean.out_dim
    }

    fn heads(&self, obs: &[f32], rows: usize, p: &mut ActorPass) -> Vec<f32> {
        let (hidden, act) = (self.mean.in_dim, self.act_dim());
        self.trunk.forward(obs, rows, &mut p.tape);
        p.h.clear();
        p.h.extend_from_slice(p.tape.output());
        relu_in_place(&mut p.h);
        let h = MatRef::from_row_major_slice(&p.h, rows, hidden);
        p.mean.resize(rows * act, 0.0);
        let halves = Rows::Halves;
        let mean = MatMut::from_row_major_slice_mut(&mut p.mean, rows, act);
        self.mean.forward_rows(h, mean, halves);
        let mut raw = vec![0.0; rows * act];
        let log_std = MatMut::from_row_major_slice_mut(&mut raw, rows, act);
        self.log_std.forward_rows(h, log_std, halves);
        raw
    }

    /// The deterministic action, `tanh(mean) · scale + bias` (CleanRL's evaluation).
    pub fn mean_action(&self, obs: &[f32], rows: usize, p: &mut ActorPass) -> Vec<f32> {
        self.heads(obs, rows, p);
        let act = self.act_dim();
        p.mean
            .iter()
            .enumerate()
            .map(|(i, &m)| tanh(m) * self.action_scale[i % act] + self.action_bias[i % act])
            .collect()
    }

    /// CleanRL's `get_action` with the standard normal draws `eps` (`[rows × act]`): the
    /// squashed sample and its log-probability, as torch's `Normal.rsample` and `log_prob`
    /// compute them.
    pub fn sample(&self, obs: &[f32], rows: usize, eps: &[f32], p: &mut ActorPass) {
        let act = self.act_dim();
        assert_eq!(eps.len(), rows * act, "one draw per action value");
        let raw = self.heads(obs, rows, p);
        p.rows = rows;
        let half_range = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
        let ln_sqrt_2pi = (2.0 * std::f64::consts::PI).sqrt().ln() as f32;
        p.t.clear();
        p.std.clear();
        p.x.clear();
        p.y.clear();
        p.action.clear();
        p.eps.clear();
        p.eps.extend_from_slice(eps);
        p.log_pi.clear();
        for r in 0..rows {
            let mut lp = 0.0f32;
            for j in 0..act {
                let i = r * act + j;
                let t = tanh(raw[i]);
                let log_std = LOG_STD_MIN + half_range * (t + 1.0);
                let std = log_std.exp();
                let x = p.mean[i] + std * eps[i];
                let y = tanh(x);
                let (scale, bias) = (self.action_scale[j], self.action_bias[j]);
                let d = x - p.mean[i];
                let normal = -(d * d) / (2.0 * (std * std)) - std.ln() - ln_sqrt_2pi;
                lp += normal - (scale * (1.0 - y * y) + 1e-6).ln();
                p.t.push(t);
                p.std.push(std);
                p.x.push(x);
                p.y.push(y);
                p.action.push(y * scale + bias);
            }
            p.log_pi.push(lp);
        }
    }

    /// The parameter gradients of a loss from its gradients with respect to the pass's
    /// actions (`d_action`, `[rows × act]`) and log-probabilities (`d_log_pi`, one per row).
    pub fn backward(&mut self, p: &mut ActorPass, d_action: &[f32], d_log_pi: &[f32]) {
        let (rows, act, hidden) = (p.rows, self.act_dim(), self.mean.in_dim);
        let half_range = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
        p.dmean.resize(rows * act, 0.0);
        p.draw.resize(rows * act, 0.0);
        for (r, &g_lp) in d_log_pi.iter().enumerate().take(rows) {
            for j in 0..act {
                let i = r * act + j;
                let (std, x, y, m) = (p.std[i], p.x[i], p.y[i], p.mean[i]);
                let scale = self.action_scale[j];
                // action = y·scale + bias; y = tanh(x); the squash term −ln(scale(1 − y²) + 1e-6).
                let dy =
                    d_action[i] * scale + g_lp * (2.0 * y * scale) / (scale * (1.0 - y * y) + 1e-6);
                let var = std * std;
                let d = x - m;
                // The Normal term through x (value) and through the mean (loc) and std (scale).
                let dx = dy * (1.0 - y * y) - g_lp * d / var;
                let dmean = dx + g_lp * d / var;
                let dstd = dx * p.eps[i] + g_lp * (d * d / (var * std) - 1.0 / std);
                let dlog_std = dstd * std;
                p.dmean[i] = dmean;
                p.draw[i] = half_range * dlog_std * (1.0 - p.t[i] * p.t[i]);
            }
        }
        let h = MatRef::from_row_major_slice(&p.h, rows, hidden);
        let mut dh_mean = vec![0.0; rows * hidden];
        let mut dh_std = vec![0.0; rows * hidden];
        self.mean.backward_rows(
            h,
            MatRef::from_row_major_slice(&p.dmean, rows, act),
            Some(MatMut::from_row_major_slice_mut(&mut dh_mean, rows, hidden)),
            Rows::Halves,
        );
        self.log_std.backward_rows(
            h,
            MatRef::from_row_major_slice(&p.draw, rows, act),
            Some(MatMut::from_row_major_slice_mut(&mut dh_std, rows, hidden)),
            Rows::Halves,
        );
        p.dh.clear();
        p.dh.extend(dh_mean.iter().zip(&dh_std).map(|(a, b)| a + b));
        relu_backward_in_place(&mut p.dh, &p.h);
        let dh = std::mem::take(&mut p.dh);
        self.trunk.backward(&mut p.tape, &dh, None);
        p.dh = dh;
    }

    /// The actor a file holds, if it has these widths and action bounds (`--init_policy`);
    /// else what differs, named.
    pub fn from_file(
        file: ActorFile,
        obs_dim: usize,
        hidden: usize,
        low: &[f64],
        high: &[f64],
    ) -> std::result::Result<Actor, String> {
        let (fc1, mean) = (&file.layers[0], &file.layers[2]);
        let found = (fc1.in_dim, fc1.out_dim, mean.out_dim);
        let want = (obs_dim, hidden, low.len());
        if found != want {
            return Err(format!(
                "its actor has {} inputs, hidden size {} and {} actions, this run {} inputs, \
                 --hidden_size {} and {} actions",
                found.0, found.1, found.2, want.0, want.1, want.2
            ));
        }
        let (scale, bias) = scale_and_bias(low, high);
        if (&file.action_scale, &file.action_bias) != (&scale, &bias) {
            return Err(format!(
                "its action bounds (scale {:?}, bias {:?}) are not this env's (scale {scale:?}, \
                 bias {bias:?})",
                file.action_scale, file.action_bias
            ));
        }
        let mut layers = file.layers.into_iter();
        let trunk = ReluMlp {
            layers: vec![layers.next().expect("fc1"), layers.next().expect("fc2")],
        };
        Ok(Actor {
            trunk,
            mean: layers.next().expect("fc_mean"),
            log_std: layers.next().expect("fc_logstd"),
            action_scale: file.action_scale,
            action_bias: file.action_bias,
        })
    }

    /// The actor as its file holds it (`mjil sac --save_params`).
    pub fn to_file(&self, env: &str) -> ActorFile {
        let mut layers = self.trunk.layers.clone();
        layers.push(self.mean.clone());
        layers.push(self.log_std.clone());
        ActorFile {
            layers,
            action_scale: self.action_scale.clone(),
            action_bias: self.action_bias.clone(),
            env: env.to_string(),
        }
    }

    /// The parameter tensors and their gradients in `nn.Module.parameters()`' order (fc1,
    /// fc2, fc_mean, fc_logstd; each weight, then bias).
    pub fn params_mut(&mut self) -> Vec<(&mut Vec<f32>, &Vec<f32>)> {
        let mut out: Vec<(&mut Vec<f32>, &Vec<f32>)> = self.trunk.params_mut().collect();
        for l in [&mut self.mean, &mut self.log_std] {
            out.push((&mut l.weight, &l.grad_weight));
            out.push((&mut l.bias, &l.grad_bias));
        }
        out
    }
}

/// CleanRL's `action_scale` and `action_bias`: half the action range and its middle.
fn scale_and_bias(low: &[f64], high: &[f64]) -> (Vec<f32>, Vec<f32>) {
    let pairs = low.iter().zip(high);
    (
        pairs.clone().map(|(l, h)| ((h - l) / 2.0) as f32).collect(),
        pairs.map(|(l, h)| ((h + l) / 2.0) as f32).collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The actor's backward pass (through the squash, the reparameterized sample and the
    /// Gaussian log-density) against central differences of a loss that weighs the actions
    /// and the log-probabilities, as SAC's actor loss does.
    #[test]
    fn actor_gradients_match_finite_differences() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let (obs_dim, act, rows) = (4, 2, 3);
        let mut actor = Actor::new(obs_dim, act, 8, &[-1.0, -0.4], &[1.0, 0.4], &mut rng);
        let obs: Vec<f32> = (0..rows * obs_dim)
            .map(|i| ((i * 7 % 5) as f32 - 2.0) / 2.0)
            .collect();
        let eps: Vec<f32> = (0..rows * act)
            .map(|i| ((i * 3 % 7) as f32 - 3.0) / 3.0)
            .collect();
        let wa: Vec<f32> = (0..rows * act)
            .map(|i| ((i * 5 % 3) as f32 - 1.0) * 0.7)
            .collect();
        let wl = [0.3f32, -0.2, 0.5];
        let loss = |a: &Actor| -> f64 {
            let mut p = ActorPass::default();
            a.sample(&obs, rows, &eps, &mut p);
            let la: f64 = p
                .action
                .iter()
                .zip(&wa)
                .map(|(&x, &w)| (x * w) as f64)
                .sum();
            let ll: f64 = p
                .log_pi
                .iter()
                .zip(&wl)
                .map(|(&x, &w)| (x * w) as f64)
                .sum();
            la + ll
        };
        let mut p = ActorPass::default();
        actor.sample(&obs, rows, &eps, &mut p);
        actor.backward(&mut p, &wa, &wl);
        let h = 1e-3f32;
        let check = |name: &str, g: f32, up: &Actor, down: &Actor| {
            let fd = (loss(up) - loss(down)) / (2.0 * h as f64);
            assert!(
                (fd - g as f64).abs() < 2e-2 * (1.0 + fd.abs()),
                "{name}: finite difference {fd}, backward {g}"
            );
        };
        for k in [0, 5, 9, 15] {
            let (mut up, mut down) = (actor.clone(), actor.clone());
            up.mean.weight[k] += h;
            down.mean.weight[k] -= h;
            check(
                &format!("mean.weight[{k}]"),
                actor.mean.grad_weight[k],
                &up,
                &down,
            );
            let (mut up, mut down) = (actor.clone(), actor.clone());
            up.log_std.weight[k] += h;
            down.log_std.weight[k] -= h;
            check(
                &format!("log_std.weight[{k}]"),
                actor.log_std.grad_weight[k],
                &up,
                &down,
            );
        }
        for k in [0, 1] {
            let (mut up, mut down) = (actor.clone(), actor.clone());
            up.log_std.bias[k] += h;
            down.log_std.bias[k] -= h;
            check(
                &format!("log_std.bias[{k}]"),
                actor.log_std.grad_bias[k],
                &up,
                &down,
            );
        }
        for k in [0, 7, 20, 31] {
            let (mut up, mut down) = (actor.clone(), actor.clone());
            up.trunk.layers[0].weight[k] += h;
            down.trunk.layers[0].weight[k] -= h;
            check(
                &format!("fc1.weight[{k}]"),
                actor.trunk.layers[0].grad_weight[k],
                &up,
                &down,
            );
        }
    }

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
