//! Adam with `torch.optim.Adam`'s semantics: betas (0.9, 0.999), eps 1e-8, bias correction,
//! and `weight_decay` added to the gradient (L2, not AdamW).

/// Fewest elements half a tensor's update gets on a core of its own.
const MIN_HALF: usize = 16 * 1024;

#[derive(Debug, Clone)]
pub struct Adam {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
    step: u64,
    exp_avg: Vec<Vec<f32>>,
    exp_avg_sq: Vec<Vec<f32>>,
}

impl Adam {
    pub fn new(lr: f64) -> Adam {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            step: 0,
            exp_avg: Vec::new(),
            exp_avg_sq: Vec::new(),
        }
    }

    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The first and second moments of each parameter tensor, by index (for a checkpoint).
    pub fn moments(&self) -> (&[Vec<f32>], &[Vec<f32>]) {
        (&self.exp_avg, &self.exp_avg_sq)
    }

    /// Continues from a checkpoint: the step count and the moments `moments` returned.
    pub fn restore(&mut self, step: u64, exp_avg: Vec<Vec<f32>>, exp_avg_sq: Vec<Vec<f32>>) {
        self.step = step;
        self.exp_avg = exp_avg;
        self.exp_avg_sq = exp_avg_sq;
    }

    /// Starts a step; then call `update` once per parameter tensor, in a fixed order.
    pub fn begin_step(&mut self) {
        self.step += 1;
    }

    /// Updates parameter tensor `index` from its gradient (torch's `_single_tensor_adam`).
    pub fn update(&mut self, index: usize, param: &mut [f32], grad: &[f32]) {
        while self.exp_avg.len() <= index {
            self.exp_avg.push(Vec::new());
            self.exp_avg_sq.push(Vec::new());
        }
        let (m, v) = (&mut self.exp_avg[index], &mut self.exp_avg_sq[index]);
        if m.len() != param.len() {
            m.resize(param.len(), 0.0);
            v.resize(param.len(), 0.0);
        }
        let t = self.step as i32;
        let bias_correction1 = 1.0 - self.beta1.powi(t);
        let bias_correction2 = 1.0 - self.beta2.powi(t);
        let step_size = (self.lr / bias_correction1) as f32;
        let bc2_sqrt = bias_correction2.sqrt() as f32;
        let (b1, b2) = ((1.0 - self.beta1) as f32, self.beta2 as f32);
        let (one_minus_b2, eps, wd) = (
            (1.0 - self.beta2) as f32,
            self.eps as f32,
            self.weight_decay as f32,
        );
        let c = [b1, b2, one_minus_b2, eps, wd, step_size, bc2_sqrt];
        // Element by element, so halves on two cores give the same bits; small tensors
        // (all of run_hw1's) stay on this thread.
        if param.len() < 2 * MIN_HALF {
            adam_kernel(param, grad, m, v, c);
            return;
        }
        let mid = param.len() / 2;
        let (p0, p1) = param.split_at_mut(mid);
        let (g0, g1) = grad.split_at(mid);
        let (m0, m1) = m.split_at_mut(mid);
        let (v0, v1) = v.split_at_mut(mid);
        rayon::join(
            || adam_kernel(p0, g0, m0, v0, c),
            || adam_kernel(p1, g1, m1, v1, c),
        );
    }
}

/// The elementwise update, compiled for AVX-512 and AVX2 too; IEEE add, mul, div and sqrt
/// only, so every target gives the same bits.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2"))]
fn adam_kernel(param: &mut [f32], grad: &[f32], m: &mut [f32], v: &mut [f32], c: [f32; 7]) {
    let [b1, b2, one_minus_b2, eps, wd, step_size, bc2_sqrt] = c;
    for (((p, &g), m), v) in param
        .iter_mut()
        .zip(grad)
        .zip(m.iter_mut())
        .zip(v.iter_mut())
    {
        let g = if wd != 0.0 { g + wd * *p } else { g };
        *m += (g - *m) * b1;
        *v = *v * b2 + one_minus_b2 * g * g;
        let denom = v.sqrt() / bc2_sqrt + eps;
        *p -= step_size * (*m / denom);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tensor large enough to be updated in halves on two cores gives the bits of one
    /// pass over it, step after step, on a pool of one thread and of two.
    #[test]
    fn halves_of_a_large_tensor_update_as_the_whole() {
        let n = 2 * MIN_HALF + 3;
        let grad: Vec<f32> = (0..n)
            .map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0)
            .collect();
        let whole = |steps: usize| {
            let (mut p, mut m, mut v) = (vec![0.5f32; n], vec![0.0; n], vec![0.0; n]);
            let mut adam = Adam::new(1e-3);
            for t in 1..=steps {
                adam.step = t as u64;
                let bc1 = 1.0 - adam.beta1.powi(t as i32);
                let bc2 = (1.0 - adam.beta2.powi(t as i32)).sqrt() as f32;
                let (b1, b2) = ((1.0 - adam.beta1) as f32, adam.beta2 as f32);
                let c = [
                    b1,
                    b2,
                    (1.0 - adam.beta2) as f32,
                    adam.eps as f32,
                    0.0,
                    (adam.lr / bc1) as f32,
                    bc2,
                ];
                adam_kernel(&mut p, &grad, &mut m, &mut v, c);
            }
            p
        };
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let halves = pool.install(|| {
                let mut adam = Adam::new(1e-3);
                let mut p = vec![0.5f32; n];
                for _ in 0..3 {
                    adam.begin_step();
                    adam.update(0, &mut p, &grad);
                }
                p
            });
            assert!(halves != vec![0.5f32; n], "the update moved the parameters");
            assert_eq!(halves, whole(3), "{threads} threads");
        }
    }
}
