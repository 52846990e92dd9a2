//! The hooks of the off-policy loop (`rl::offpolicy`): what an algorithm on the SAC learner
//! gives it — its update (where a batch comes from, what its reward is, what the critic
//! minimises), the loss columns of a row, and its networks, optimizers and scalars for the
//! checkpoint. SAC is the hook-less case; SQIL, IQ-Learn and DAC are others.
use rand_pcg::Pcg64;

use super::actor::Actor;
use super::replay::TransitionReplay;
use super::update::RngNoise;
use crate::nn::{Adam, Linear};

/// Where an update's transitions come from: the run's replay buffer and, for imitation, the
/// expert's transitions, with the generator that draws the minibatches.
pub struct Batches<'a> {
    pub online: &'a TransitionReplay,
    pub expert: Option<&'a TransitionReplay>,
    pub rng: &'a mut Pcg64,
}

/// An optimizer and the sizes of the tensors it steps, in its order (the checkpoint checks
/// the moments it restores against them).
pub struct Optimized<'a> {
    pub name: &'static str,
    pub adam: &'a Adam,
    pub sizes: Vec<usize>,
}

/// What an algorithm on the SAC learner does inside the off-policy loop.
pub trait Learner: Send {
    /// The actor the loop acts, evaluates and saves with.
    fn actor(&self) -> &Actor;
    /// The entropy coefficient now (a row's `alpha`).
    fn alpha(&self) -> f64;
    /// Before the first step of a run from scratch (not a resume): SAC's `--bc_data` cloning.
    /// Returns a line for the log.
    fn fresh_start(&mut self) -> Option<String> {
        None
    }
    /// The update of `global_step`; `noise` gives the actor's draws.
    fn update(&mut self, global_step: usize, batches: Batches<'_>, noise: &mut RngNoise<'_, Pcg64>);
    /// The loss columns of the row after the updates so far (none before the first), in
    /// the algorithm's column order; a learner that averages over a row's updates starts
    /// over here.
    fn row(&mut self) -> Vec<(&'static str, f64)>;
    /// The checkpoint's `format` (a new one when the learner's state changes shape).
    fn checkpoint_format(&self) -> &'static str;
    /// Every linear layer by name (the actor's first), as the checkpoint keeps them.
    fn linears(&self) -> Vec<(String, &Linear)>;
    /// The same layers in the same order, to restore.
    fn linears_mut(&mut self) -> Vec<&mut Linear>;
    fn optimizers(&self) -> Vec<Optimized<'_>>;
    fn optimizers_mut(&mut self) -> Vec<&mut Adam>;
    /// The rest of its state (log α, its last losses), exactly (floats as bits).
    fn scalars(&self) -> serde_json::Value;
    /// Restores what `scalars` gave; an error says what is wrong.
    fn restore_scalars(&mut self, v: &serde_json::Value) -> Result<(), String>;
}

/// The sizes of a list of layers' parameters as `ReluMlp::params_mut` orders them (each
/// layer's weight, then its bias).
pub fn param_sizes<'a>(layers: impl IntoIterator<Item = &'a Linear>) -> Vec<usize> {
    layers
        .into_iter()
        .flat_map(|l| [l.weight.len(), l.bias.len()])
        .collect()
}
