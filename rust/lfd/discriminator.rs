//! DAC's discriminator (google-research `dac/gail.py`): a 256-256 tanh MLP on (state, action)
//! with orthogonal weights and zero biases, trained by Adam on GAN's modified discriminator
//! loss (expert rows real, the policy's fake) plus λ·E[(‖∇ₓD(x̂)‖ − 1)²] at random mixes x̂
//! of policy and expert rows (WGAN-GP's penalty). Its logit is the policy's reward. The
//! penalty's gradient needs the input gradient's own derivative: written out below.
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::Rng;

use crate::nn::linear::column_sums;
use crate::nn::mlp::{tanh_backward_in_place, tanh_in_place};
use crate::nn::{Adam, Linear};

/// What one discriminator step measured.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct DiscriminatorLosses {
    /// The GAN loss: E_expert[−log σ(D)] + E_policy[−log(1 − σ(D))].
    #[serde(with = "crate::bits::one")]
    pub gan_loss: f64,
    /// E[(‖∇ₓD(x̂)‖ − 1)²], before its weight.
    #[serde(with = "crate::bits::one")]
    pub grad_penalty: f64,
    /// The mean logit on the expert's rows and on the policy's.
    #[serde(with = "crate::bits::one")]
    pub expert_output: f64,
    #[serde(with = "crate::bits::one")]
    pub policy_output: f64,
}

#[derive(Debug, Clone)]
pub struct Discriminator {
    /// in → hidden (tanh), hidden → hidden (tanh), hidden → 1.
    pub layers: [Linear; 3],
    pub optimizer: Adam,
    gan: Tape,
    penalty: Tape,
    inter: Vec<f32>,
}

/// A pass's activations and the gradients it gives (W1, b1, W2, b2, w3, b3), reused between
/// steps.
#[derive(Debug, Clone, Default)]
struct Tape {
    h1: Vec<f32>,
    h2: Vec<f32>,
    out: Vec<f32>,
    grads: Vec<Vec<f32>>,
}

/// Gradient buffers at `layers`' sizes, zeroed.
fn zero_grads(grads: &mut Vec<Vec<f32>>, layers: &[Linear; 3]) {
    grads.resize(6, Vec::new());
    let sizes = layers.iter().flat_map(|l| [l.weight.len(), l.bias.len()]);
    for (v, s) in grads.iter_mut().zip(sizes) {
        v.clear();
        v.resize(s, 0.0);
    }
}

/// `dst (+)= lhs · rhs` of row-major slices (`lhs` `[m × k]`, `rhs` `[k × n]`), either
/// operand optionally transposed (`t`: stored as `[k × m]` or `[n × k]`).
fn gemm(
    dst: &mut [f32],
    accum: Accum,
    lhs: (&[f32], usize, usize, bool),
    rhs: (&[f32], usize, usize, bool),
) {
    let (l, r) = (view(lhs), view(rhs));
    let dst = MatMut::from_row_major_slice_mut(dst, l.nrows(), r.ncols());
    matmul(dst, accum, l, r, 1.0, Par::Seq);
}

/// A row-major operand, transposed if asked.
fn view<'a>((s, r, c, t): (&'a [f32], usize, usize, bool)) -> MatRef<'a, f32> {
    let m = MatRef::from_row_major_slice(s, r, c);
    if t { m.transpose() } else { m }
}

/// Column sums of a row-major `[rows × cols]` slice into `out` (torch's order).
fn col_sums(s: &[f32], cols: usize, out: &mut [f32]) {
    column_sums(MatRef::from_row_major_slice(s, s.len() / cols, cols), out);
}

fn elementwise(a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32) -> Vec<f32> {
    a.iter().zip(b).map(|(&x, &y)| f(x, y)).collect()
}

impl Discriminator {
    /// Keras' `Orthogonal(gain=1.0)` weights and zero biases, layer by layer; TF's Adam
    /// defaults (lr 1e-3) unless `lr` says otherwise.
    pub fn new(in_dim: usize, hidden: usize, lr: f64, rng: &mut impl Rng) -> Discriminator {
        let layer = |i: usize, o: usize, rng: &mut _| {
            Linear::from_parts(i, o, Linear::orthogonal(i, o, rng), vec![0.0; o])
        };
        let l1 = layer(in_dim, hidden, rng);
        let l2 = layer(hidden, hidden, rng);
        let l3 = layer(hidden, 1, rng);
        Discriminator {
            layers: [l1, l2, l3],
            optimizer: Adam::new(lr),
            gan: Tape::default(),
            penalty: Tape::default(),
            inter: Vec::new(),
        }
    }

    pub fn in_dim(&self) -> usize {
        self.layers[0].in_dim
    }

    /// The logits of `rows` inputs `x` (each a state then its action) into `out`.
    pub fn logits(&mut self, x: &[f32], rows: usize, out: &mut Vec<f32>) {
        let t = &mut self.gan;
        forward(&self.layers, x, rows, &mut t.h1, &mut t.h2, &mut t.out);
        out.clear();
        out.extend_from_slice(&t.out);
    }

    /// One step on `rows` expert and `rows` policy inputs; `mix[i]` is the policy row's share
    /// of penalty point i (DAC's `alpha`), `gp_weight` the penalty's λ. The GAN loss's
    /// gradients and the penalty's are independent: each is computed on a core of its own.
    pub fn update(
        &mut self,
        expert: &[f32],
        policy: &[f32],
        rows: usize,
        mix: &[f32],
        gp_weight: f32,
    ) -> DiscriminatorLosses {
        let d = self.layers[0].in_dim;
        self.inter.clear();
        for i in 0..rows {
            let (p, e) = (&policy[i * d..(i + 1) * d], &expert[i * d..(i + 1) * d]);
            let m = mix[i];
            (self.inter).extend(p.iter().zip(e).map(|(&p, &e)| m * p + (1.0 - m) * e));
        }
        let (layers, gan, penalty, inter) =
            (&self.layers, &mut self.gan, &mut self.penalty, &self.inter);
        let (mut losses, grad_penalty) = rayon::join(
            || gan_gradients(layers, gan, expert, policy, rows),
            || penalty_gradients(layers, penalty, inter, rows, gp_weight),
        );
        losses.grad_penalty = grad_penalty;
        self.optimizer.begin_step();
        let (g, p) = (&self.gan.grads, &self.penalty.grads);
        for (k, l) in self.layers.iter_mut().enumerate() {
            // The GAN loss's gradient plus the penalty's, as autograd sums them.
            let sum = |i: usize| elementwise(&g[i], &p[i], |a, b| a + b);
            self.optimizer.update(2 * k, &mut l.weight, &sum(2 * k));
            self.optimizer
                .update(2 * k + 1, &mut l.bias, &sum(2 * k + 1));
        }
        losses
    }
}

/// The GAN loss on expert rows then policy rows, and its gradients into `t.grads`.
fn gan_gradients(
    layers: &[Linear; 3],
    t: &mut Tape,
    expert: &[f32],
    policy: &[f32],
    rows: usize,
) -> DiscriminatorLosses {
    let x = [expert, policy].concat();
    let n = 2 * rows;
    forward(layers, &x, n, &mut t.h1, &mut t.h2, &mut t.out);
    let (mut gan, mut e_out, mut p_out) = (0.0f64, 0.0f64, 0.0f64);
    let b = rows as f32;
    let mut dout = Vec::with_capacity(n);
    for (i, &z) in t.out.iter().enumerate() {
        let expert_row = i < rows;
        // Sigmoid cross-entropy with label 1 (expert) or 0: max(z, 0) − z·y + log(1 + e^−|z|).
        let y = if expert_row { 1.0 } else { 0.0 };
        gan += (z.max(0.0) - z * y + (-z.abs()).exp().ln_1p()) as f64 / rows as f64;
        dout.push((1.0 / (1.0 + (-z).exp()) - y) / b);
        let mean = if expert_row { &mut e_out } else { &mut p_out };
        *mean += z as f64 / rows as f64;
    }
    let [l1, l2, l3] = layers;
    let (d, h) = (l1.in_dim, l1.out_dim);
    zero_grads(&mut t.grads, layers);
    let g = &mut t.grads;
    // out = h2·w3ᵀ + b3.
    gemm(
        &mut g[4],
        Accum::Replace,
        (&dout, n, 1, true),
        (&t.h2, n, h, false),
    );
    col_sums(&dout, 1, &mut g[5]);
    let mut dz2 = vec![0.0; n * h];
    gemm(
        &mut dz2,
        Accum::Replace,
        (&dout, n, 1, false),
        (&l3.weight, 1, h, false),
    );
    tanh_backward_in_place(&mut dz2, &t.h2);
    // z2 = h1·W2ᵀ + b2.
    gemm(
        &mut g[2],
        Accum::Replace,
        (&dz2, n, h, true),
        (&t.h1, n, h, false),
    );
    col_sums(&dz2, h, &mut g[3]);
    let mut dz1 = vec![0.0; n * h];
    gemm(
        &mut dz1,
        Accum::Replace,
        (&dz2, n, h, false),
        (&l2.weight, h, h, false),
    );
    tanh_backward_in_place(&mut dz1, &t.h1);
    // z1 = x·W1ᵀ + b1.
    gemm(
        &mut g[0],
        Accum::Replace,
        (&dz1, n, h, true),
        (&x, n, d, false),
    );
    col_sums(&dz1, h, &mut g[1]);
    DiscriminatorLosses {
        gan_loss: gan,
        expert_output: e_out,
        policy_output: p_out,
        ..DiscriminatorLosses::default()
    }
}

/// The penalty at `x` and, times `weight`, its gradients into `t.grads`. With
/// D(x) = w3·tanh(W2 tanh(W1 x + b1) + b2) + b3, ∇ₓD = W1ᵀ(d1 ⊙ W2ᵀ(d2 ⊙ w3)), dₖ = 1 − hₖ².
fn penalty_gradients(
    layers: &[Linear; 3],
    t: &mut Tape,
    x: &[f32],
    rows: usize,
    weight: f32,
) -> f64 {
    let [l1, l2, l3] = layers;
    let (n, d, h) = (rows, l1.in_dim, l1.out_dim);
    forward(layers, x, n, &mut t.h1, &mut t.h2, &mut t.out);
    let (h1, h2) = (&t.h1, &t.h2);
    let der = |a: &[f32]| -> Vec<f32> { a.iter().map(|&v| 1.0 - v * v).collect() };
    let (d1, d2) = (der(h1), der(h2));
    let w3 = &l3.weight;
    let u2: Vec<f32> = (0..n * h).map(|k| d2[k] * w3[k % h]).collect();
    let mut v1 = vec![0.0; n * h];
    gemm(
        &mut v1,
        Accum::Replace,
        (&u2, n, h, false),
        (&l2.weight, h, h, false),
    );
    let u1 = elementwise(&d1, &v1, |a, b| a * b);
    let mut g = vec![0.0; n * d];
    gemm(
        &mut g,
        Accum::Replace,
        (&u1, n, h, false),
        (&l1.weight, h, d, false),
    );
    // P = mean (‖g‖ − 1)²; ∂P/∂g = 2(‖g‖ − 1)/n · g/‖g‖, times the weight.
    let mut penalty = 0.0f64;
    for row in g.chunks_exact_mut(d) {
        let norm = row.iter().map(|v| v * v).sum::<f32>().sqrt();
        penalty += ((norm - 1.0) * (norm - 1.0)) as f64 / n as f64;
        // At a zero gradient the norm's derivative is taken as 0, as torch's.
        let c = if norm > 0.0 {
            weight * 2.0 * (norm - 1.0) / (n as f32 * norm)
        } else {
            0.0
        };
        row.iter_mut().for_each(|v| *v *= c);
    }
    let gbar = g;
    zero_grads(&mut t.grads, layers);
    let (h1, h2, grads) = (&t.h1, &t.h2, &mut t.grads);
    // g = u1·W1: ∂W1 = u1ᵀ ḡ, ū1 = ḡ W1ᵀ.
    gemm(
        &mut grads[0],
        Accum::Replace,
        (&u1, n, h, true),
        (&gbar, n, d, false),
    );
    let mut ubar1 = vec![0.0; n * h];
    gemm(
        &mut ubar1,
        Accum::Replace,
        (&gbar, n, d, false),
        (&l1.weight, h, d, true),
    );
    // u1 = d1 ⊙ v1.
    let vbar1 = elementwise(&d1, &ubar1, |a, b| a * b);
    let dbar1 = elementwise(&v1, &ubar1, |a, b| a * b);
    // v1 = u2·W2: ∂W2 = u2ᵀ v̄1, ū2 = v̄1 W2ᵀ.
    gemm(
        &mut grads[2],
        Accum::Replace,
        (&u2, n, h, true),
        (&vbar1, n, h, false),
    );
    let mut ubar2 = vec![0.0; n * h];
    gemm(
        &mut ubar2,
        Accum::Replace,
        (&vbar1, n, h, false),
        (&l2.weight, h, h, true),
    );
    // u2 = d2 ⊙ w3: ∂w3 = Σ d2 ⊙ ū2; d2 = 1 − h2² with h2 = tanh(z2).
    col_sums(&elementwise(&d2, &ubar2, |a, b| a * b), h, &mut grads[4]);
    let zbar2: Vec<f32> = (0..n * h)
        .map(|k| -2.0 * h2[k] * (w3[k % h] * ubar2[k]) * d2[k])
        .collect();
    // z2 = h1·W2ᵀ + b2.
    gemm(
        &mut grads[2],
        Accum::Add,
        (&zbar2, n, h, true),
        (h1, n, h, false),
    );
    col_sums(&zbar2, h, &mut grads[3]);
    let mut hbar1 = vec![0.0; n * h];
    gemm(
        &mut hbar1,
        Accum::Replace,
        (&zbar2, n, h, false),
        (&l2.weight, h, h, false),
    );
    // d1 = 1 − h1², h1 = tanh(z1), z1 = x·W1ᵀ + b1.
    let zbar1: Vec<f32> = (0..n * h)
        .map(|k| (hbar1[k] - 2.0 * h1[k] * dbar1[k]) * d1[k])
        .collect();
    gemm(
        &mut grads[0],
        Accum::Add,
        (&zbar1, n, h, true),
        (x, n, d, false),
    );
    col_sums(&zbar1, h, &mut grads[1]);
    penalty
}

fn mm(s: &mut [f32], rows: usize, cols: usize) -> MatMut<'_, f32> {
    MatMut::from_row_major_slice_mut(s, rows, cols)
}

/// The forward pass of `rows` inputs, keeping both hidden activations.
fn forward(
    layers: &[Linear; 3],
    x: &[f32],
    rows: usize,
    h1: &mut Vec<f32>,
    h2: &mut Vec<f32>,
    out: &mut Vec<f32>,
) {
    let [l1, l2, l3] = layers;
    let h = l1.out_dim;
    for (v, w) in [(&mut *h1, h), (&mut *h2, h), (&mut *out, 1)] {
        v.clear();
        v.resize(rows * w, 0.0);
    }
    l1.forward(
        MatRef::from_row_major_slice(x, rows, l1.in_dim),
        mm(h1, rows, h),
    );
    tanh_in_place(h1);
    l2.forward(MatRef::from_row_major_slice(h1, rows, h), mm(h2, rows, h));
    tanh_in_place(h2);
    l3.forward(MatRef::from_row_major_slice(h2, rows, h), mm(out, rows, 1));
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Keras' Orthogonal(gain=1): each weight's rows (or columns, when it widens) orthonormal;
    /// the biases zero.
    #[test]
    fn the_weights_start_orthogonal_and_the_biases_zero() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let d = Discriminator::new(12, 16, 1e-3, &mut rng);
        for l in &d.layers {
            let (o, i) = (l.out_dim, l.in_dim);
            let w = |r: usize, c: usize| l.weight[r * i + c] as f64;
            // The smaller side's vectors are orthonormal.
            let (n, len, at): (usize, usize, &dyn Fn(usize, usize) -> f64) = if o <= i {
                (o, i, &|a, k| w(a, k))
            } else {
                (i, o, &|a, k| w(k, a))
            };
            for a in 0..n {
                for b in 0..n {
                    let dot: f64 = (0..len).map(|k| at(a, k) * at(b, k)).sum();
                    let want = if a == b { 1.0 } else { 0.0 };
                    assert!((dot - want).abs() < 1e-5, "{o}x{i}: <{a},{b}> = {dot}");
                }
            }
            assert!(l.bias.iter().all(|&b| b == 0.0));
        }
    }
}
