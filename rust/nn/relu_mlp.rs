//! A ReLU MLP as CleanRL's SAC networks are: `nn.Linear` layers with ReLU between them and
//! none after the last; the forward pass keeps its activations, and the backward pass gives
//! the parameter gradients and, when asked, the gradient with respect to the input. Its
//! products run in halves of rows on two cores (`Rows::Halves`, and the forward pass by halves
//! of the batch: the same numbers either way).
use faer::MatRef;
use rand::Rng;

use super::linear::{Linear, Rows, split_point};

#[derive(Debug, Clone, PartialEq)]
pub struct ReluMlp {
    pub layers: Vec<Linear>,
}

/// A forward pass's activations (the input first, then each layer's output), for the
/// backward pass, and its scratch space.
#[derive(Debug, Clone, Default)]
pub struct Tape {
    acts: Vec<Vec<f32>>,
    rows: usize,
    grad: Vec<f32>,
    grad_next: Vec<f32>,
}

impl Tape {
    /// The last forward pass's output, `[rows × out]`, row-major.
    pub fn output(&self) -> &[f32] {
        self.acts.last().map_or(&[], Vec::as_slice)
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
}

impl ReluMlp {
    /// Layers of the widths `dims` (input first), each with `nn.Linear`'s initialization,
    /// drawn in order.
    pub fn new(dims: &[usize], rng: &mut impl Rng) -> ReluMlp {
        assert!(dims.len() >= 2, "an MLP needs an input and an output width");
        let layers = dims
            .windows(2)
            .map(|w| Linear::new(w[0], w[1], rng))
            .collect();
        ReluMlp { layers }
    }

    pub fn in_dim(&self) -> usize {
        self.layers[0].in_dim
    }

    pub fn out_dim(&self) -> usize {
        self.layers.last().expect("at least one layer").out_dim
    }

    /// Runs `x` (`[rows × in]`, row-major) through the network; the output is
    /// `tape.output()`. The two halves of the batch (`split_point`) each run every layer on
    /// their own thread: one join for the pass, and each product the one `Rows::Halves`
    /// would run, so the numbers are the same on any thread count.
    pub fn forward(&self, x: &[f32], rows: usize, tape: &mut Tape) {
        let mut acts = self.prepare(x, rows, tape);
        match split_point(rows) {
            None => self.forward_block(&mut acts, rows),
            Some(mid) => {
                let (mut top, mut bottom) = self.split_block(acts, mid);
                rayon::join(
                    || self.forward_block(&mut top, mid),
                    || self.forward_block(&mut bottom, rows - mid),
                );
            }
        }
    }

    /// Sizes `tape` for `rows` rows with `x` as the input; its activations, each of all rows.
    pub fn prepare<'t>(&self, x: &[f32], rows: usize, tape: &'t mut Tape) -> Vec<&'t mut [f32]> {
        assert_eq!(x.len(), rows * self.in_dim(), "input size");
        tape.rows = rows;
        tape.acts.resize(self.layers.len() + 1, Vec::new());
        tape.acts[0].clear();
        tape.acts[0].extend_from_slice(x);
        for (act, layer) in tape.acts[1..].iter_mut().zip(&self.layers) {
            act.resize(rows * layer.out_dim, 0.0);
        }
        tape.acts.iter_mut().map(Vec::as_mut_slice).collect()
    }

    /// Activations (as `prepare` gives them) cut into their first `mid` rows and the rest.
    pub fn split_block<'t>(
        &self,
        acts: Vec<&'t mut [f32]>,
        mid: usize,
    ) -> (Vec<&'t mut [f32]>, Vec<&'t mut [f32]>) {
        let widths = std::iter::once(self.in_dim()).chain(self.layers.iter().map(|l| l.out_dim));
        acts.into_iter()
            .zip(widths)
            .map(|(a, w)| a.split_at_mut(mid * w))
            .unzip()
    }

    /// The forward pass of a block of `rows` rows whose input is `acts[0]`, on this thread.
    pub fn forward_block(&self, acts: &mut [&mut [f32]], rows: usize) {
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let (done, rest) = acts.split_at_mut(i + 1);
            let x = MatRef::from_row_major_slice(&*done[i], rows, layer.in_dim);
            let y = faer::MatMut::from_row_major_slice_mut(&mut *rest[0], rows, layer.out_dim);
            layer.forward_rows(x, y, Rows::Whole);
            if i < last {
                relu_in_place(rest[0]);
            }
        }
    }

    /// The gradients of the last forward pass (`tape`) from `dout` = d loss / d output: each
    /// layer's `grad_weight` and `grad_bias` are replaced; with `dx`, d loss / d input is
    /// written there. Its products run as `rows` says (`Whole` where another network's
    /// backward pass runs beside it).
    pub fn backward(
        &mut self,
        tape: &mut Tape,
        dout: &[f32],
        dx: Option<&mut Vec<f32>>,
        rows: Rows,
    ) {
        self.backward_pass(tape, dout, dx, true, rows);
    }

    /// d loss / d input of the last forward pass (`tape`) from `dout`, into `dx`, and no
    /// parameter gradient (each layer's are left as they were).
    pub fn input_gradient(&mut self, tape: &mut Tape, dout: &[f32], dx: &mut Vec<f32>, rows: Rows) {
        self.backward_pass(tape, dout, Some(dx), false, rows);
    }

    fn backward_pass(
        &mut self,
        tape: &mut Tape,
        dout: &[f32],
        dx: Option<&mut Vec<f32>>,
        params: bool,
        rows_as: Rows,
    ) {
        let rows = tape.rows;
        assert_eq!(dout.len(), rows * self.out_dim(), "output gradient size");
        let mut grad = std::mem::take(&mut tape.grad);
        let mut next = std::mem::take(&mut tape.grad_next);
        grad.clear();
        grad.extend_from_slice(dout);
        for i in (0..self.layers.len()).rev() {
            let layer = &mut self.layers[i];
            let x = MatRef::from_row_major_slice(&tape.acts[i], rows, layer.in_dim);
            let dy = MatRef::from_row_major_slice(&grad, rows, layer.out_dim);
            let want_dx = i > 0 || dx.is_some();
            next.resize(rows * layer.in_dim, 0.0);
            let dxm = want_dx
                .then(|| faer::MatMut::from_row_major_slice_mut(&mut next, rows, layer.in_dim));
            match dxm {
                _ if params => layer.backward_rows(x, dy, dxm, rows_as),
                Some(dxm) => layer.input_gradient_rows(dy, dxm, rows_as),
                None => {}
            }
            if i > 0 {
                // The layer's input was a ReLU's output: the gradient passes where it is > 0.
                relu_backward_in_place(&mut next, &tape.acts[i]);
            }
            std::mem::swap(&mut grad, &mut next);
        }
        if let Some(dx) = dx {
            dx.clear();
            dx.extend_from_slice(&grad);
        }
        tape.grad = grad;
        tape.grad_next = next;
    }

    /// The parameter tensors and their gradients, in `nn.Module.parameters()`' order
    /// (each layer's weight, then its bias).
    pub fn params_mut(&mut self) -> impl Iterator<Item = (&mut Vec<f32>, &Vec<f32>)> {
        self.layers
            .iter_mut()
            .flat_map(|l| [(&mut l.weight, &l.grad_weight), (&mut l.bias, &l.grad_bias)])
    }

    /// Polyak averaging into `self` (a target network): θ' ← τ θ + (1 − τ) θ', as CleanRL
    /// writes it in float32.
    pub fn soft_update_from(&mut self, online: &ReluMlp, tau: f64) {
        let (t, keep) = (tau as f32, (1.0 - tau) as f32);
        for (dst, src) in self.layers.iter_mut().zip(&online.layers) {
            for (d, s) in dst.weight.iter_mut().zip(&src.weight) {
                *d = t * s + keep * *d;
            }
            for (d, s) in dst.bias.iter_mut().zip(&src.bias) {
                *d = t * s + keep * *d;
            }
        }
    }
}

pub fn relu_in_place(v: &mut [f32]) {
    for x in v {
        *x = x.max(0.0);
    }
}

/// `grad *= (act > 0)`: PyTorch's `threshold_backward` for a ReLU whose output is `act`.
pub fn relu_backward_in_place(grad: &mut [f32], act: &[f32]) {
    // A select on every element (not a conditional store), so the loop vectorizes.
    for (g, &a) in grad.iter_mut().zip(act) {
        *g = if a <= 0.0 { 0.0 } else { *g };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The forward pass by halves of the batch gives every layer's output bit for bit as the
    /// whole batch's products, layer after layer, do.
    #[test]
    fn a_forward_by_halves_of_the_batch_is_the_whole_batchs() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
        let net = ReluMlp::new(&[23, 256, 256, 1], &mut rng);
        for rows in [256, 67, 63] {
            let x: Vec<f32> = (0..rows * 23).map(|_| rng.random::<f32>() - 0.5).collect();
            let mut tape = Tape::default();
            net.forward(&x, rows, &mut tape);
            let mut want = x.clone();
            for (i, layer) in net.layers.iter().enumerate() {
                let mut y = vec![0.0f32; rows * layer.out_dim];
                layer.forward(
                    MatRef::from_row_major_slice(&want, rows, layer.in_dim),
                    faer::MatMut::from_row_major_slice_mut(&mut y, rows, layer.out_dim),
                );
                if i + 1 < net.layers.len() {
                    relu_in_place(&mut y);
                }
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&tape.acts[i + 1]),
                    bits(&y),
                    "layer {i} of {rows} rows"
                );
                want = y;
            }
        }
    }

    /// The gradients against central differences of a scalar loss (sum of outputs times
    /// fixed weights), in f64 arithmetic on the f32 network's values.
    #[test]
    fn gradients_match_finite_differences() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut net = ReluMlp::new(&[5, 16, 16, 3], &mut rng);
        let rows = 4;
        let x: Vec<f32> = (0..rows * 5)
            .map(|i| ((i * 37 % 11) as f32 - 5.0) / 4.0)
            .collect();
        let w: Vec<f32> = (0..rows * 3)
            .map(|i| ((i * 13 % 7) as f32 - 3.0) / 3.0)
            .collect();
        let loss = |net: &ReluMlp, x: &[f32]| -> f64 {
            let mut tape = Tape::default();
            net.forward(x, rows, &mut tape);
            tape.output()
                .iter()
                .zip(&w)
                .map(|(&o, &w)| o as f64 * w as f64)
                .sum()
        };
        let mut tape = Tape::default();
        net.forward(&x, rows, &mut tape);
        let mut dx = Vec::new();
        net.backward(&mut tape, &w, Some(&mut dx), Rows::Halves);
        let h = 1e-2f32;
        for j in [0, 3, 7, 19] {
            let (mut up, mut down) = (x.clone(), x.clone());
            up[j] += h;
            down[j] -= h;
            let fd = (loss(&net, &up) - loss(&net, &down)) / (2.0 * h as f64);
            assert!(
                (fd - dx[j] as f64).abs() < 1e-3,
                "dx[{j}]: {fd} vs {}",
                dx[j]
            );
        }
        for (l, k) in [(0, 3), (1, 40), (2, 10)] {
            let g = net.layers[l].grad_weight[k] as f64;
            let mut up = net.clone();
            up.layers[l].weight[k] += h;
            let mut down = net.clone();
            down.layers[l].weight[k] -= h;
            let fd = (loss(&up, &x) - loss(&down, &x)) / (2.0 * h as f64);
            assert!((fd - g).abs() < 1e-3, "layer {l} weight {k}: {fd} vs {g}");
        }
    }
}
