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
        Loss::L1 => {
            for ((g, &p), &t) in grad.iter_mut().zip(pred).zip(target) {
                let d = p - t;
                total += d.abs() as f64;
                // torch's sign: 0 at 0.
                let sign = if d > 0.0 {
                    1.0
                } else if d < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                *g = sign / n as f32;
            }
        }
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
