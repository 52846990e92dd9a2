//! CS285's `build_mlp` policy: `n_layers` tanh hidden layers of `size` units and a linear
//! output, plus the state-independent `logstd` of `MLPPolicySL`; batched forward and backward
//! over preallocated workspaces, so a steady-state train step allocates nothing.
use faer::{MatMut, MatRef};
use rand::Rng;

use super::linear::Linear;
use super::loss::{Loss, loss_and_grad};
use super::optim::Adam;

#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    pub ob_dim: usize,
    pub ac_dim: usize,
    pub n_layers: usize,
    pub size: usize,
    /// Hidden layers then the output layer (`mean_net.0`, `.2`, ... in torch's Sequential).
    pub layers: Vec<Linear>,
    /// `logstd`, initialized to zeros as CS285's `MLPPolicySL`.
    pub logstd: Vec<f32>,
    pub grad_logstd: Vec<f32>,
}

/// Activations and gradients for one batch size, kept between steps.
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    batch: usize,
    /// acts[0] is the input copy; acts[l+1] the output of layer l (tanh applied for hidden).
    acts: Vec<Vec<f32>>,
    grads: Vec<Vec<f32>>,
    /// Under dropout, hidden layer l's tanh output before the noise (its backward needs it).
    tanh_out: Vec<Vec<f32>>,
}

impl Mlp {
    /// A freshly initialized policy; layers are drawn in order from `rng` (torch's order).
    pub fn new(
        ob_dim: usize,
        ac_dim: usize,
        n_layers: usize,
        size: usize,
        rng: &mut impl Rng,
    ) -> Mlp {
        let mut layers = Vec::with_capacity(n_layers + 1);
        let mut width = ob_dim;
        for _ in 0..n_layers {
            layers.push(Linear::new(width, size, rng));
            width = size;
        }
        layers.push(Linear::new(width, ac_dim, rng));
        Mlp {
            ob_dim,
            ac_dim,
            n_layers,
            size,
            layers,
            logstd: vec![0.0; ac_dim],
            grad_logstd: vec![0.0; ac_dim],
        }
    }

    pub fn num_params(&self) -> usize {
        self.layers
            .iter()
            .map(|l| l.weight.len() + l.bias.len())
            .sum::<usize>()
            + self.logstd.len()
    }

    fn prepare(&self, ws: &mut Workspace, batch: usize) {
        let fits = ws.batch == batch
            && ws.acts.len() == self.layers.len() + 1
            && ws.acts[0].len() == batch * self.ob_dim
            && self
                .layers
                .iter()
                .zip(&ws.acts[1..])
                .all(|(l, a)| a.len() == batch * l.out_dim);
        if fits {
            return;
        }
        ws.batch = batch;
        ws.acts = std::iter::once(self.ob_dim)
            .chain(self.layers.iter().map(|l| l.out_dim))
            .map(|w| vec![0.0; batch * w])
            .collect();
        ws.grads = ws.acts.iter().map(|a| vec![0.0; a.len()]).collect();
    }

    /// Forward pass of `obs` (`[batch × ob_dim]`, row-major); returns the mean actions
    /// (`[batch × ac_dim]`), a view into the workspace.
    pub fn forward<'w>(&self, obs: &[f32], ws: &'w mut Workspace) -> &'w [f32] {
        self.forward_with(obs, None, ws)
    }

    /// `forward` with each hidden layer's output multiplied by `noise[l]` (`[batch × size]`,
    /// from `Dropout::draw_noise`): dropout in training.
    pub fn forward_with<'w>(
        &self,
        obs: &[f32],
        noise: Option<&[Vec<f32>]>,
        ws: &'w mut Workspace,
    ) -> &'w [f32] {
        let batch = obs.len() / self.ob_dim;
        self.prepare(ws, batch);
        ws.acts[0].copy_from_slice(obs);
        let last = self.layers.len() - 1;
        if noise.is_some() {
            ws.tanh_out.resize(last, Vec::new());
        }
        for (l, layer) in self.layers.iter().enumerate() {
            let (done, rest) = ws.acts.split_at_mut(l + 1);
            let x = MatRef::from_row_major_slice(&done[l], batch, layer.in_dim);
            let y = MatMut::from_row_major_slice_mut(&mut rest[0], batch, layer.out_dim);
            layer.forward(x, y);
            if l < last {
                tanh_in_place(&mut rest[0]);
                if let Some(noise) = noise {
                    ws.tanh_out[l].clear();
                    ws.tanh_out[l].extend_from_slice(&rest[0]);
                    mul_in_place(&mut rest[0], &noise[l]);
                }
            }
        }
        &ws.acts[last + 1]
    }

    /// Forward, loss and backward on one batch; leaves the gradients in the layers and
    /// returns the loss.
    pub fn loss_and_backward(
        &mut self,
        loss: Loss,
        obs: &[f32],
        target: &[f32],
        ws: &mut Workspace,
    ) -> f32 {
        self.loss_and_backward_with(loss, obs, target, None, ws)
    }

    /// `loss_and_backward` under dropout `noise` (see `forward_with`); the gradient flows
    /// through the noise as torch's `input * noise` passes it (`grad * noise`).
    pub fn loss_and_backward_with(
        &mut self,
        loss: Loss,
        obs: &[f32],
        target: &[f32],
        noise: Option<&[Vec<f32>]>,
        ws: &mut Workspace,
    ) -> f32 {
        self.forward_with(obs, noise, ws);
        let batch = ws.batch;
        let last = self.layers.len() - 1;
        let value = loss_and_grad(
            loss,
            &ws.acts[last + 1],
            target,
            &self.logstd,
            &mut ws.grads[last + 1],
            &mut self.grad_logstd,
        );
        for l in (0..self.layers.len()).rev() {
            let (lower, upper) = ws.grads.split_at_mut(l + 1);
            let layer = &mut self.layers[l];
            let x = MatRef::from_row_major_slice(&ws.acts[l], batch, layer.in_dim);
            let dy = MatRef::from_row_major_slice(&upper[0], batch, layer.out_dim);
            if l == 0 {
                layer.backward(x, dy, None);
            } else {
                let dx = MatMut::from_row_major_slice_mut(&mut lower[l], batch, layer.in_dim);
                layer.backward(x, dy, Some(dx));
                match noise {
                    Some(noise) => {
                        mul_in_place(&mut lower[l], &noise[l - 1]);
                        tanh_backward_in_place(&mut lower[l], &ws.tanh_out[l - 1]);
                    }
                    None => tanh_backward_in_place(&mut lower[l], &ws.acts[l]),
                }
            }
        }
        value
    }

    /// The loss of the mean actions for `obs` against `target`, without touching the
    /// gradients (a validation loss).
    pub fn loss(&self, loss: Loss, obs: &[f32], target: &[f32], ws: &mut Workspace) -> f64 {
        let pred = self.forward(obs, ws);
        let mut grad = vec![0.0; pred.len()];
        let mut grad_logstd = vec![0.0; self.ac_dim];
        loss_and_grad(
            loss,
            pred,
            target,
            &self.logstd,
            &mut grad,
            &mut grad_logstd,
        ) as f64
    }

    /// One optimizer step on one batch; `logstd` is a parameter only for NLL (with L1 or MSE
    /// it gets no gradient, as in torch where its `.grad` stays `None`).
    pub fn train_step(
        &mut self,
        loss: Loss,
        obs: &[f32],
        target: &[f32],
        ws: &mut Workspace,
        adam: &mut Adam,
    ) -> f32 {
        self.train_step_with(loss, obs, target, None, ws, adam)
    }

    /// `train_step` under dropout `noise` (see `forward_with`).
    pub fn train_step_with(
        &mut self,
        loss: Loss,
        obs: &[f32],
        target: &[f32],
        noise: Option<&[Vec<f32>]>,
        ws: &mut Workspace,
        adam: &mut Adam,
    ) -> f32 {
        let value = self.loss_and_backward_with(loss, obs, target, noise, ws);
        self.adam_step(loss, adam);
        value
    }

    /// One Adam step on the gradients `loss_and_backward` left (`logstd` only under NLL).
    pub fn adam_step(&mut self, loss: Loss, adam: &mut Adam) {
        adam.begin_step();
        // torch's parameter order in CS285: logstd first, then mean_net's.
        if loss == Loss::Nll {
            adam.update(0, &mut self.logstd, &self.grad_logstd);
        }
        for (l, layer) in self.layers.iter_mut().enumerate() {
            adam.update(1 + 2 * l, &mut layer.weight, &layer.grad_weight);
            adam.update(2 + 2 * l, &mut layer.bias, &layer.grad_bias);
        }
    }
}

/// `tanh` over a slice, compiled for AVX-512 and AVX2 as well (picked at run time). Plain
/// multiplies and adds (no FMA contraction), so every target gives the same bits.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2"))]
pub fn tanh_in_place(v: &mut [f32]) {
    for x in v {
        *x = tanh(*x);
    }
}

/// `v *= noise`, elementwise (dropout's mask, already scaled by 1/(1 − p)).
fn mul_in_place(v: &mut [f32], noise: &[f32]) {
    for (x, n) in v.iter_mut().zip(noise) {
        *x *= n;
    }
}

/// Through the tanh whose outputs are `a`: `g *= 1 − a²` (no FMA contraction, as above).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2"))]
pub fn tanh_backward_in_place(g: &mut [f32], a: &[f32]) {
    for (g, a) in g.iter_mut().zip(a) {
        *g *= 1.0 - a * a;
    }
}

/// tanh as Eigen's and XLA's float kernel computes it: a [13/6] rational approximation on
/// [-7.9, 7.9] (a few ulp from the exact value, like torch's own vectorized tanh) that the
/// compiler vectorizes, where libm's `tanhf` costs as much as the matrix products here.
#[inline]
pub fn tanh(x: f32) -> f32 {
    const CLAMP: f32 = 7.905_311;
    let small = x.abs() < 0.0004;
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let mut p = -2.760_768_5e-16f32;
    p = p * x2 + 2.000_188e-13;
    p = p * x2 + -8.604_672e-11;
    p = p * x2 + 5.122_297e-8;
    p = p * x2 + 1.485_722_4e-5;
    p = p * x2 + 6.372_619_3e-4;
    p = p * x2 + 4.893_524_6e-3;
    p *= x;
    let mut q = 1.198_258_4e-6f32;
    q = q * x2 + 1.185_347_1e-4;
    q = q * x2 + 2.268_434_6e-3;
    q = q * x2 + 4.893_525e-3;
    if small { x } else { p / q }
}
