//! Training losses of the policy, each with its gradient: L1 (`nn.L1Loss`, the default),
//! MSE (`nn.MSELoss`) and the Gaussian negative log-likelihood with a learned `logstd`.
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Loss {
    L1,
    Mse,
    Nll,
}

impl Loss {
    pub fn name(self) -> &'static str {
        match self {
            Loss::L1 => "l1",
            Loss::Mse => "mse",
            Loss::Nll => "nll",
        }
    }
}

impl FromStr for Loss {
    type Err = String;
    fn from_str(s: &str) -> Result<Loss, String> {
        match s {
            "l1" => Ok(Loss::L1),
            "mse" => Ok(Loss::Mse),
            "nll" => Ok(Loss::Nll),
            other => Err(format!("unknown loss '{other}'; expected l1, mse or nll")),
        }
    }
}

const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_7;

/// The mean loss over batch and action dims of `pred` against `target` (both `[batch × ac]`,
/// row-major); writes `d loss / d pred` into `grad` and, for NLL, `d loss / d logstd` into
/// `grad_logstd`. Sums run in f64 so the value does not drift with the batch size.
pub fn loss_and_grad(
    loss: Loss,
    pred: &[f32],
    target: &[f32],
    logstd: &[f32],
    grad: &mut [f32],
    grad_logstd: &mut [f32],
) -> f32 {
    let n = pred.len() as f64;
    let ac = logstd.len();
    let mut total = 0.0f64;
    match loss {
        Loss::L1 => total = l1_and_grad(pred, target, grad, n),
        Loss::Mse => {
            for ((g, &p), &t) in grad.iter_mut().zip(pred).zip(target) {
                let d = p - t;
                total += (d as f64) * (d as f64);
                *g = 2.0 * d / n as f32;
            }
        }
        Loss::Nll => {
            // −log N(t; μ, σ) = (t−μ)²/(2σ²) + log σ + ½ log 2π, σ = exp(logstd).
            grad_logstd.iter_mut().for_each(|g| *g = 0.0);
            for (k, ((g, &p), &t)) in grad.iter_mut().zip(pred).zip(target).enumerate() {
                let j = k % ac;
                let d = p - t;
                let inv_var = (-2.0 * logstd[j]).exp();
                let z2 = d * d * inv_var;
                total += 0.5 * z2 as f64 + logstd[j] as f64 + HALF_LOG_2PI;
                *g = d * inv_var / n as f32;
                grad_logstd[j] += (1.0 - z2) / n as f32;
            }
        }
    }
    (total / n) as f32
}

/// L1's sum of |pred − target| and its gradient sign/n (torch's sign: 0 at 0). Eight f64
/// partial sums in a fixed order, so it vectorizes and stays deterministic.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx2"))]
fn l1_and_grad(pred: &[f32], target: &[f32], grad: &mut [f32], n: f64) -> f64 {
    const K: usize = 8;
    let inv_n = 1.0 / n as f32;
    let mut partial = [0.0f64; K];
    let chunks = pred.len() / K * K;
    for ((g, p), t) in grad[..chunks]
        .chunks_exact_mut(K)
        .zip(pred[..chunks].chunks_exact(K))
        .zip(target[..chunks].chunks_exact(K))
    {
        for k in 0..K {
            let d = p[k] - t[k];
            partial[k] += d.abs() as f64;
            g[k] = ((d > 0.0) as i32 - (d < 0.0) as i32) as f32 * inv_n;
        }
    }
    let mut total = partial.iter().sum::<f64>();
    for ((g, &p), &t) in grad[chunks..]
        .iter_mut()
        .zip(&pred[chunks..])
        .zip(&target[chunks..])
    {
        let d = p - t;
        total += d.abs() as f64;
        *g = ((d > 0.0) as i32 - (d < 0.0) as i32) as f32 * inv_n;
    }
    total
}
