//! A fully connected layer in PyTorch's layout (`weight` `[out × in]`, row-major), with its
//! gradients and `nn.Linear`'s initialization.
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::{Rng, RngExt};

#[derive(Debug, Clone, PartialEq)]
pub struct Linear {
    pub in_dim: usize,
    pub out_dim: usize,
    /// `[out × in]`, row-major, as `torch.nn.Linear.weight`.
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
    pub grad_weight: Vec<f32>,
    pub grad_bias: Vec<f32>,
}

impl Linear {
    /// `nn.Linear`'s default init: weight kaiming-uniform with a = √5, i.e. U(±1/√fan_in),
    /// and bias U(±1/√fan_in); weight drawn first, row by row, then bias.
    pub fn new(in_dim: usize, out_dim: usize, rng: &mut impl Rng) -> Linear {
        let bound = 1.0 / (in_dim as f64).sqrt();
        let mut draw = || (rng.random::<f64>() * 2.0 - 1.0) * bound;
        let weight = (0..in_dim * out_dim).map(|_| draw() as f32).collect();
        let bias = (0..out_dim).map(|_| draw() as f32).collect();
        Linear::from_parts(in_dim, out_dim, weight, bias)
    }

    /// An orthogonal `[out × in]` weight, Keras' `Orthogonal(gain=1.0)` (DAC's
    /// discriminator): the Q of a standard normal matrix's QR, its columns' signs fixed by
    /// R's diagonal, transposed where the wide side is the input's.
    pub fn orthogonal(in_dim: usize, out_dim: usize, rng: &mut impl Rng) -> Vec<f32> {
        let (rows, cols) = (in_dim.max(out_dim), in_dim.min(out_dim));
        let a =
            faer::Mat::<f64>::from_fn(rows, cols, |_, _| rng.sample(rand_distr::StandardNormal));
        let qr = a.qr();
        let (q, r) = (qr.compute_thin_Q(), qr.thin_R());
        let sign = |j: usize| if r[(j, j)] < 0.0 { -1.0 } else { 1.0 };
        // Keras' kernel is `[in × out]`: q itself when in ≥ out, else qᵀ; the weight is its
        // transpose.
        (0..out_dim)
            .flat_map(|o| (0..in_dim).map(move |i| (o, i)))
            .map(|(o, i)| {
                let v = if in_dim >= out_dim {
                    q[(i, o)] * sign(o)
                } else {
                    q[(o, i)] * sign(i)
                };
                v as f32
            })
            .collect()
    }

    pub fn from_parts(in_dim: usize, out_dim: usize, weight: Vec<f32>, bias: Vec<f32>) -> Linear {
        assert_eq!(weight.len(), in_dim * out_dim, "weight size");
        assert_eq!(bias.len(), out_dim, "bias size");
        Linear {
            in_dim,
            out_dim,
            grad_weight: vec![0.0; weight.len()],
            grad_bias: vec![0.0; out_dim],
            weight,
            bias,
        }
    }

    pub fn weight_ref(&self) -> MatRef<'_, f32> {
        MatRef::from_row_major_slice(&self.weight, self.out_dim, self.in_dim)
    }

    /// `y = x Wᵀ + b` for `x` `[batch × in]` into `y` `[batch × out]`.
    pub fn forward(&self, x: MatRef<'_, f32>, y: MatMut<'_, f32>) {
        self.forward_rows(x, y, Rows::Whole);
    }

    /// `forward`, its product run as `rows` says.
    pub fn forward_rows(&self, x: MatRef<'_, f32>, mut y: MatMut<'_, f32>, rows: Rows) {
        for i in 0..y.nrows() {
            match y.as_mut().row_mut(i).try_as_row_major_mut() {
                Some(row) => row.as_slice_mut().copy_from_slice(&self.bias),
                None => (0..self.out_dim).for_each(|j| y[(i, j)] = self.bias[j]),
            }
        }
        product(y, Accum::Add, x, self.weight_ref().transpose(), rows);
    }

    /// Given `dy` `[batch × out]` and the layer input `x`, sets the parameter gradients
    /// (`dW = dyᵀ x`, `db = Σ dy`) and, if asked, writes `dx = dy W`.
    pub fn backward(
        &mut self,
        x: MatRef<'_, f32>,
        dy: MatRef<'_, f32>,
        dx: Option<MatMut<'_, f32>>,
    ) {
        self.backward_rows(x, dy, dx, Rows::Whole);
    }

    /// `backward`, its products run as `rows` says.
    pub fn backward_rows(
        &mut self,
        x: MatRef<'_, f32>,
        dy: MatRef<'_, f32>,
        dx: Option<MatMut<'_, f32>>,
        rows: Rows,
    ) {
        let (in_dim, out_dim, weight) = (self.in_dim, self.out_dim, &self.weight);
        let (grad_weight, grad_bias) = (&mut self.grad_weight, &mut self.grad_bias);
        let mut params = |rows| {
            let gw = MatMut::from_row_major_slice_mut(grad_weight, out_dim, in_dim);
            product(gw, Accum::Replace, dy.transpose(), x, rows);
            column_sums(dy, grad_bias);
        };
        let w = MatRef::from_row_major_slice(weight, out_dim, in_dim);
        match (dx, rows) {
            (None, _) => params(rows),
            (Some(dx), Rows::Whole) => {
                params(rows);
                product(dx, Accum::Replace, dy, w, rows);
            }
            // Two products of about the same size: each whole on its own thread.
            (Some(dx), Rows::Halves) => {
                rayon::join(
                    || params(Rows::Whole),
                    || product(dx, Accum::Replace, dy, w, Rows::Whole),
                );
            }
        }
    }

    /// `dx = dy W` alone, its product run as `rows` says.
    pub fn input_gradient_rows(&self, dy: MatRef<'_, f32>, dx: MatMut<'_, f32>, rows: Rows) {
        product(dx, Accum::Replace, dy, self.weight_ref(), rows);
    }
}

/// How a layer's matrix products run: whole, or with the rows of the result cut in two
/// halves that `rayon::join` runs side by side (SAC's update on two cores; a backward pass
/// with an input gradient runs its two products side by side instead). The cut is fixed,
/// so the numbers do not depend on the thread count; and each element is the same dot product
/// either way, so at SAC's sizes the halves equal the whole bit for bit (test
/// `halves_equal_whole_products`; below faer's 16³ threshold a product takes another kernel).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rows {
    Whole,
    Halves,
}

/// Fewest rows a half gets: below this the product is too small to share.
const MIN_HALF_ROWS: usize = 32;

/// Where `Rows::Halves` cuts `rows` rows (none below two halves' worth): the first half's
/// length. A pass cut there runs each of its products on the rows `Rows::Halves` would.
pub fn split_point(rows: usize) -> Option<usize> {
    (rows >= 2 * MIN_HALF_ROWS).then_some(rows / 2)
}

/// `dst = lhs · rhs` (or `+=` with `Accum::Add`), as `rows` says.
fn product(
    dst: MatMut<'_, f32>,
    accum: Accum,
    lhs: MatRef<'_, f32>,
    rhs: MatRef<'_, f32>,
    rows: Rows,
) {
    let mid = match (rows, split_point(dst.nrows())) {
        (Rows::Halves, Some(mid)) => mid,
        _ => return matmul(dst, accum, lhs, rhs, 1.0, Par::Seq),
    };
    let (top, bottom) = dst.split_at_row_mut(mid);
    let (lhs_top, lhs_bottom) = lhs.split_at_row(mid);
    rayon::join(
        || matmul(top, accum, lhs_top, rhs, 1.0, Par::Seq),
        || matmul(bottom, accum, lhs_bottom, rhs, 1.0, Par::Seq),
    );
}

/// Column sums of `m` in the order PyTorch's CPU `sum(dim=0)` adds them (ATen's SumKernel
/// with 8-wide float vectors, as torch 2.15 runs it here; probed against torch for 2 to 80
/// columns). The order matters: L1's output gradient
/// holds only ±1/n, so a bias gradient is often exactly zero in one order and ±1e-10 in
/// another, which Adam turns into a full-size step.
///
/// Several columns are summed at once: each lane runs ATen's per-column cascade, with its
/// additions in ATen's order, so every sum is exactly the one-column sum and the adds
/// vectorize. The rows of `m` must be contiguous (a row-major matrix).
pub fn column_sums(m: MatRef<'_, f32>, out: &mut [f32]) {
    const VEC: usize = 8;
    let (rows, cols) = (m.nrows(), m.ncols());
    let row = |i: usize| {
        m.row(i)
            .try_as_row_major()
            .expect("column_sums needs contiguous rows")
            .as_slice()
    };
    // vectorized_outer_sum (8 or more columns): blocks of 4 vectors by multi_row_sum, then
    // the rest by row_sum; scalar_outer_sum (fewer): groups of 4 columns, then row_sum.
    let block = if cols >= VEC { 4 * VEC } else { 4 };
    let mut j = 0;
    while j + block <= cols {
        multi_row_sum(&row, rows, 1, 0, j, &mut out[j..j + block]);
        j += block;
    }
    while j < cols {
        let w = (cols - j).min(LANES);
        row_sum(&row, rows, j, &mut out[j..j + w]);
        j += w;
    }
}

/// Most columns summed at once (a block of ATen's 4 vectors).
const LANES: usize = 32;

/// ATen's `multi_row_sum` over rows `offset + stride·i` for columns `c0..c0 + out.len()`
/// (at most `LANES`): a 4-level cascade per lane.
fn multi_row_sum<'a>(
    row: &impl Fn(usize) -> &'a [f32],
    size: usize,
    stride: usize,
    offset: usize,
    c0: usize,
    out: &mut [f32],
) {
    const LEVELS: usize = 4;
    let w = out.len();
    let ceil_log2 = if size <= 1 {
        0
    } else {
        (usize::BITS - (size - 1).leading_zeros()) as usize
    };
    let level_power = (ceil_log2 / LEVELS).max(4);
    let level_step = 1usize << level_power;
    let level_mask = level_step - 1;
    let mut acc = [[0.0f32; LANES]; LEVELS];
    let add = |acc: &mut [f32; LANES], r: usize| {
        let x = &row(offset + r * stride)[c0..c0 + w];
        for (a, v) in acc.iter_mut().zip(x) {
            *a += v;
        }
    };
    let mut i = 0;
    while i + level_step <= size {
        for _ in 0..level_step {
            add(&mut acc[0], i);
            i += 1;
        }
        for j in 1..LEVELS {
            let (lo, hi) = acc.split_at_mut(j);
            for (h, l) in hi[0].iter_mut().zip(lo[j - 1].iter_mut()).take(w) {
                *h += *l;
                *l = 0.0;
            }
            if i & (level_mask << (j * level_power)) != 0 {
                break;
            }
        }
    }
    while i < size {
        add(&mut acc[0], i);
        i += 1;
    }
    for (l, o) in out.iter_mut().enumerate() {
        let mut s = acc[0][l];
        for a in &acc[1..] {
            s += a[l];
        }
        *o = s;
    }
}

/// ATen's `row_sum` for columns `c0..c0 + out.len()` (at most `LANES`): four interleaved
/// cascades (rows 4i+k), the remainder into the first.
fn row_sum<'a>(row: &impl Fn(usize) -> &'a [f32], size: usize, c0: usize, out: &mut [f32]) {
    const ILP: usize = 4;
    let w = out.len();
    let size_ilp = size / ILP;
    let mut partial = [[0.0f32; LANES]; ILP];
    for (k, p) in partial.iter_mut().enumerate() {
        multi_row_sum(row, size_ilp, ILP, k, c0, &mut p[..w]);
    }
    for i in size_ilp * ILP..size {
        for (p, v) in partial[0].iter_mut().zip(&row(i)[c0..c0 + w]) {
            *p += v;
        }
    }
    for (l, o) in out.iter_mut().enumerate() {
        let mut s = partial[0][l];
        for p in &partial[1..] {
            s += p[l];
        }
        *o = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The halves give every product bit for bit as the whole does, at SAC's shapes (batch
    /// 256, hidden 256, Hopper's and Ant's input widths, the heads' few outputs) and odd ones.
    #[test]
    fn halves_equal_whole_products() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for (batch, inp, out) in [
            (256, 256, 256),
            (256, 14, 256),
            (256, 256, 3),
            (256, 113, 256),
            (100, 64, 8),
            (67, 29, 31),
        ] {
            let layer = Linear::new(inp, out, &mut rng);
            let x: Vec<f32> = (0..batch * inp)
                .map(|_| rng.random::<f32>() - 0.5)
                .collect();
            let dy: Vec<f32> = (0..batch * out)
                .map(|_| rng.random::<f32>() - 0.5)
                .collect();
            let run = |rows: Rows| {
                let mut l = layer.clone();
                let mut y = vec![0.0f32; batch * out];
                let mut dx = vec![0.0f32; batch * inp];
                let xm = MatRef::from_row_major_slice(&x, batch, inp);
                l.forward_rows(
                    xm,
                    MatMut::from_row_major_slice_mut(&mut y, batch, out),
                    rows,
                );
                let dym = MatRef::from_row_major_slice(&dy, batch, out);
                let dxm = MatMut::from_row_major_slice_mut(&mut dx, batch, inp);
                l.backward_rows(xm, dym, Some(dxm), rows);
                (y, dx, l.grad_weight, l.grad_bias)
            };
            let (whole, halves) = (run(Rows::Whole), run(Rows::Halves));
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            for (name, a, b) in [
                ("y", &whole.0, &halves.0),
                ("dx", &whole.1, &halves.1),
                ("dW", &whole.2, &halves.2),
                ("db", &whole.3, &halves.3),
            ] {
                assert_eq!(bits(a), bits(b), "{name} of a {batch}x{inp} -> {out} layer");
            }
        }
    }
}
