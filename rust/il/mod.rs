//! Imitation learning with an expert at hand: CS285's BC and DAgger — experts, their buffer,
//! the policy and its trainer, the loop, its metrics and checkpoints.
pub mod bc_dagger;
pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod expert;
pub mod inputs;
pub mod metrics;
pub mod trainer;
pub mod validation;

pub use bc_dagger::BcDagger;
pub use buffer::ReplayBuffer;
pub use checkpoint::Checkpoint;
pub use config::{BcDaggerConfig, BetaSchedule, MAX_HISTORY_LEN, check_exp_name};
pub use expert::{ExpertPolicy, Nonlin};
pub use inputs::{Inputs, check_memory};
pub use metrics::{COLUMNS, IterationMetrics, TIMING_COLUMNS};
pub use trainer::{Trainer, logdir_name};
pub use validation::held_out;
