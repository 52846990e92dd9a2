//! The matrix products one SAC update runs (`update.rs` at given sizes): each one's shape, the
//! layout `nn/linear.rs` gives it and how many an env step takes on average, so that a
//! benchmark can time them alone and count the update's arithmetic from one list.
use serde::Serialize;

/// How a `Linear` layer's product lays out its operands (`nn/linear.rs`), all row-major:
/// the forward pass `y = x Wᵀ`, the weight gradient `dW = dyᵀ x` and the input gradient
/// `dx = dy W`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Layout {
    Forward,
    GradWeight,
    GradInput,
}

/// One product `dst[m × n] (+)= lhs[m × k] · rhs[k × n]`, `count` times per env step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Product {
    pub layout: Layout,
    pub m: usize,
    pub n: usize,
    pub k: usize,
    pub count: usize,
}

impl Product {
    pub fn macs(&self) -> usize {
        self.m * self.n * self.k * self.count
    }
}

/// A layer's passes: `(in, out)` widths and how many forward passes, weight gradients and
/// input gradients an env step takes.
struct LayerPasses {
    width: (usize, usize),
    forward: usize,
    grad_weight: usize,
    grad_input: usize,
}

/// Every product of one env step's update at CleanRL's schedule: one critic step (next
/// actions, both targets and both critics forward, both critics backward without the input
/// gradient), and on average one actor step (the actor forward, both critics forward and
/// back to the action without their parameter gradients, the actor backward) and one α step
/// (the actor forward): every `policy_frequency` steps, that many actor steps, each with its
/// α step. `batch` rows each.
pub fn update_products(obs: usize, act: usize, hidden: usize, batch: usize) -> Vec<Product> {
    // Q: cat(obs, action) → hidden → hidden → 1. Forward: 2 targets + 2 critics in the critic
    // step, 2 critics in the actor step; backward: 2 in each step, the critic step's for the
    // parameters, the actor step's to the action (layer 0's input gradient too).
    let q = [
        ((obs + act, hidden), 6, 2, 2),
        ((hidden, hidden), 6, 2, 4),
        ((hidden, 1), 6, 2, 4),
    ];
    // The actor: obs → hidden → hidden, then the mean and log-std heads. Forward: the next
    // actions, the actor step's and the α step's; backward: the actor step's (no input
    // gradient at the observations).
    let actor = [
        ((obs, hidden), 3, 1, 0),
        ((hidden, hidden), 3, 1, 1),
        ((hidden, act), 3, 1, 1),
        ((hidden, act), 3, 1, 1),
    ];
    q.into_iter()
        .chain(actor)
        .map(|(width, forward, grad_weight, grad_input)| LayerPasses {
            width,
            forward,
            grad_weight,
            grad_input,
        })
        .flat_map(|p| layer_products(&p, batch))
        .collect()
}

fn layer_products(p: &LayerPasses, batch: usize) -> Vec<Product> {
    let (input, out) = p.width;
    let shapes = [
        (Layout::Forward, batch, out, input, p.forward),
        (Layout::GradWeight, out, input, batch, p.grad_weight),
        (Layout::GradInput, batch, input, out, p.grad_input),
    ];
    shapes
        .into_iter()
        .filter(|s| s.4 > 0)
        .map(|(layout, m, n, k, count)| Product {
            layout,
            m,
            n,
            k,
            count,
        })
        .collect()
}

/// Multiply-adds of one env step's update (the list's sum).
pub fn update_macs(obs: usize, act: usize, hidden: usize, batch: usize) -> usize {
    update_products(obs, act, hidden, batch)
        .iter()
        .map(Product::macs)
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The list against a count by whole networks: 5 actor forwards' worth (3 forward, one
    /// backward at twice a forward) and 12 of a critic's (6 forward, 2 backward, 2 backward
    /// to the action at one forward each), less the input gradients no pass takes (the
    /// observations', and the critics' in the critic step).
    #[test]
    fn the_update_counts_each_networks_passes() {
        let (o, a, h, b) = (17, 6, 256, 256);
        let actor = b * (o * h + h * h + 2 * h * a);
        let q = b * ((o + a) * h + h * h + h);
        let unused = b * o * h + 2 * b * (o + a) * h;
        assert_eq!(update_macs(o, a, h, b), 5 * actor + 12 * q - unused);
        // CleanRL's sizes on HalfCheetah: 0.619 GFLOP a step.
        assert_eq!(2 * update_macs(o, a, h, b), 618_921_984);
    }
}
