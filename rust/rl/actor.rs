//! SAC's tanh-squashed Gaussian actor as CleanRL's `sac_continuous_action.py` defines it:
//! obs → 256 → 256, ReLU, then a mean head and a log-std head bounded to [-5, 2], with its
//! sample, log-probability and backward pass, in float32.
use faer::{MatMut, MatRef};
use rand::Rng;

use crate::nn::actor_file::ActorFile;
use crate::nn::linear::{Rows, split_point};
use crate::nn::relu_mlp::{ReluMlp, Tape, relu_backward_in_place, relu_in_place};
use crate::nn::{Linear, tanh};

pub const LOG_STD_MAX: f32 = 2.0;
pub const LOG_STD_MIN: f32 = -5.0;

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
    /// The log-std head's output.
    raw: Vec<f32>,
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
    dh_mean: Vec<f32>,
    dh_std: Vec<f32>,
    dmean: Vec<f32>,
    draw: Vec<f32>,
}

/// One block of rows of a sample: the input and every buffer cut to those rows.
struct SampleBlock<'a> {
    rows: usize,
    /// The trunk's activations, the observations first.
    acts: Vec<&'a mut [f32]>,
    eps: &'a [f32],
    h: &'a mut [f32],
    mean: &'a mut [f32],
    raw: &'a mut [f32],
    t: &'a mut [f32],
    std: &'a mut [f32],
    x: &'a mut [f32],
    y: &'a mut [f32],
    action: &'a mut [f32],
    log_pi: &'a mut [f32],
}

impl<'a> SampleBlock<'a> {
    /// The first `mid` rows and the rest.
    fn split(self, actor: &Actor, mid: usize) -> (SampleBlock<'a>, SampleBlock<'a>) {
        let (a, hidden) = (mid * actor.act_dim(), mid * actor.mean.in_dim);
        let (acts0, acts1) = actor.trunk.split_block(self.acts, mid);
        let (eps0, eps1) = self.eps.split_at(a);
        let (h0, h1) = self.h.split_at_mut(hidden);
        let (mean0, mean1) = self.mean.split_at_mut(a);
        let (raw0, raw1) = self.raw.split_at_mut(a);
        let (t0, t1) = self.t.split_at_mut(a);
        let (std0, std1) = self.std.split_at_mut(a);
        let (x0, x1) = self.x.split_at_mut(a);
        let (y0, y1) = self.y.split_at_mut(a);
        let (action0, action1) = self.action.split_at_mut(a);
        let (lp0, lp1) = self.log_pi.split_at_mut(mid);
        let top = SampleBlock {
            rows: mid,
            acts: acts0,
            eps: eps0,
            h: h0,
            mean: mean0,
            raw: raw0,
            t: t0,
            std: std0,
            x: x0,
            y: y0,
            action: action0,
            log_pi: lp0,
        };
        let bottom = SampleBlock {
            rows: self.rows - mid,
            acts: acts1,
            eps: eps1,
            h: h1,
            mean: mean1,
            raw: raw1,
            t: t1,
            std: std1,
            x: x1,
            y: y1,
            action: action1,
            log_pi: lp1,
        };
        (top, bottom)
    }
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

    /// The deterministic action, `tanh(mean) · scale + bias` (CleanRL's evaluation).
    pub fn mean_action(&self, obs: &[f32], rows: usize, p: &mut ActorPass) -> Vec<f32> {
        let act = self.act_dim();
        self.trunk.forward(obs, rows, &mut p.tape);
        p.h.resize(rows * self.mean.in_dim, 0.0);
        p.mean.resize(rows * act, 0.0);
        self.hidden_and_mean(p.tape.output(), &mut p.h, &mut p.mean, rows, Rows::Halves);
        p.mean
            .iter()
            .enumerate()
            .map(|(i, &m)| tanh(m) * self.action_scale[i % act] + self.action_bias[i % act])
            .collect()
    }

    /// CleanRL's `get_action` with the standard normal draws `eps` (`[rows × act]`): the
    /// squashed sample and its log-probability, as torch's `Normal.rsample` and `log_prob`
    /// compute them. The two halves of the batch run side by side, each on its rows alone
    /// (the products `Rows::Halves` would run): one join, the same numbers on any thread count.
    pub fn sample(&self, obs: &[f32], rows: usize, eps: &[f32], p: &mut ActorPass) {
        let (act, hidden) = (self.act_dim(), self.mean.in_dim);
        assert_eq!(eps.len(), rows * act, "one draw per action value");
        p.rows = rows;
        p.eps.clear();
        p.eps.extend_from_slice(eps);
        p.h.resize(rows * hidden, 0.0);
        for v in [
            &mut p.mean,
            &mut p.raw,
            &mut p.t,
            &mut p.std,
            &mut p.x,
            &mut p.y,
            &mut p.action,
        ] {
            v.resize(rows * act, 0.0);
        }
        p.log_pi.resize(rows, 0.0);
        let block = SampleBlock {
            rows,
            acts: self.trunk.prepare(obs, rows, &mut p.tape),
            eps: &p.eps,
            h: &mut p.h,
            mean: &mut p.mean,
            raw: &mut p.raw,
            t: &mut p.t,
            std: &mut p.std,
            x: &mut p.x,
            y: &mut p.y,
            action: &mut p.action,
            log_pi: &mut p.log_pi,
        };
        match split_point(rows) {
            None => self.sample_block(block),
            Some(mid) => {
                let (top, bottom) = block.split(self, mid);
                rayon::join(|| self.sample_block(top), || self.sample_block(bottom));
            }
        }
    }

    /// The trunk's ReLU into `h`, then the mean head of `h` into `mean` (both `rows` rows).
    fn hidden_and_mean(
        &self,
        trunk_out: &[f32],
        h: &mut [f32],
        mean: &mut [f32],
        rows: usize,
        as_: Rows,
    ) {
        h.copy_from_slice(trunk_out);
        relu_in_place(h);
        let hm = MatRef::from_row_major_slice(h, rows, self.mean.in_dim);
        let out = MatMut::from_row_major_slice_mut(mean, rows, self.act_dim());
        self.mean.forward_rows(hm, out, as_);
    }

    /// `sample` of one block of rows, on this thread.
    fn sample_block(&self, mut b: SampleBlock<'_>) {
        let (rows, act, hidden) = (b.rows, self.act_dim(), self.mean.in_dim);
        self.trunk.forward_block(&mut b.acts, rows);
        let trunk_out = b.acts.last().expect("the trunk's output");
        self.hidden_and_mean(trunk_out, b.h, b.mean, rows, Rows::Whole);
        let h = MatRef::from_row_major_slice(b.h, rows, hidden);
        let log_std = MatMut::from_row_major_slice_mut(b.raw, rows, act);
        self.log_std.forward_rows(h, log_std, Rows::Whole);
        let half_range = 0.5 * (LOG_STD_MAX - LOG_STD_MIN);
        let ln_sqrt_2pi = (2.0 * std::f64::consts::PI).sqrt().ln() as f32;
        for r in 0..rows {
            let mut lp = 0.0f32;
            for j in 0..act {
                let i = r * act + j;
                let t = tanh(b.raw[i]);
                let log_std = LOG_STD_MIN + half_range * (t + 1.0);
                let std = log_std.exp();
                let x = b.mean[i] + std * b.eps[i];
                let y = tanh(x);
                let (scale, bias) = (self.action_scale[j], self.action_bias[j]);
                let d = x - b.mean[i];
                let normal = -(d * d) / (2.0 * (std * std)) - std.ln() - ln_sqrt_2pi;
                lp += normal - (scale * (1.0 - y * y) + 1e-6).ln();
                (b.t[i], b.std[i], b.x[i], b.y[i]) = (t, std, x, y);
                b.action[i] = y * scale + bias;
            }
            b.log_pi[r] = lp;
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
        // Kept in the pass: fresh buffers of this size are fresh pages, faulted in each step.
        p.dh_mean.resize(rows * hidden, 0.0);
        p.dh_std.resize(rows * hidden, 0.0);
        // The two heads side by side, each whole.
        let (mean, log_std) = (&mut self.mean, &mut self.log_std);
        let (dh_mean, dh_std) = (&mut p.dh_mean, &mut p.dh_std);
        let (dmean, draw) = (&p.dmean, &p.draw);
        rayon::join(
            || {
                mean.backward_rows(
                    h,
                    MatRef::from_row_major_slice(dmean, rows, act),
                    Some(MatMut::from_row_major_slice_mut(dh_mean, rows, hidden)),
                    Rows::Whole,
                )
            },
            || {
                log_std.backward_rows(
                    h,
                    MatRef::from_row_major_slice(draw, rows, act),
                    Some(MatMut::from_row_major_slice_mut(dh_std, rows, hidden)),
                    Rows::Whole,
                )
            },
        );
        p.dh.clear();
        p.dh.extend(p.dh_mean.iter().zip(&p.dh_std).map(|(a, b)| a + b));
        relu_backward_in_place(&mut p.dh, &p.h);
        let dh = std::mem::take(&mut p.dh);
        self.trunk.backward(&mut p.tape, &dh, None, Rows::Halves);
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
    /// Its layers by name (`actor.trunk.<i>`, `actor.mean`, `actor.log_std`), in
    /// `params_mut`'s order, as checkpoints keep them.
    pub fn named_linears(&self) -> Vec<(String, &Linear)> {
        let mut out: Vec<(String, &Linear)> = (self.trunk.layers.iter().enumerate())
            .map(|(i, l)| (format!("actor.trunk.{i}"), l))
            .collect();
        out.push(("actor.mean".to_string(), &self.mean));
        out.push(("actor.log_std".to_string(), &self.log_std));
        out
    }

    /// The same layers, in the same order, to restore.
    pub fn linears_mut(&mut self) -> Vec<&mut Linear> {
        let mut out: Vec<&mut Linear> = self.trunk.layers.iter_mut().collect();
        out.push(&mut self.mean);
        out.push(&mut self.log_std);
        out
    }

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
    use rand::{RngExt, SeedableRng};

    /// `sample` cuts a batch in two halves: each half's actions and log-probabilities are
    /// the ones a sample of that half alone gives, bit for bit (a misplaced cut or draw
    /// would show here; the PyTorch golden's batch is too small to be cut).
    #[test]
    fn a_sample_by_halves_is_each_halfs_own_sample() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let (obs_dim, act) = (17, 6);
        let actor = Actor::new(obs_dim, act, 256, &[-1.0; 6], &[1.0; 6], &mut rng);
        for rows in [256, 131] {
            let obs: Vec<f32> = (0..rows * obs_dim)
                .map(|_| rng.random::<f32>() - 0.5)
                .collect();
            let eps: Vec<f32> = (0..rows * act).map(|_| rng.random::<f32>() - 0.5).collect();
            let run = |lo: usize, hi: usize| {
                let mut p = ActorPass::default();
                let (o, e) = (&obs[lo * obs_dim..hi * obs_dim], &eps[lo * act..hi * act]);
                actor.sample(o, hi - lo, e, &mut p);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                (bits(&p.action), bits(&p.log_pi))
            };
            let mid = split_point(rows).expect("a batch this size is cut");
            let (whole, top, bottom) = (run(0, rows), run(0, mid), run(mid, rows));
            assert_eq!(
                whole.0,
                [top.0, bottom.0].concat(),
                "actions of {rows} rows"
            );
            assert_eq!(
                whole.1,
                [top.1, bottom.1].concat(),
                "log-probabilities of {rows} rows"
            );
        }
    }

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
}
