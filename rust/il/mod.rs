//! Imitation learning: experts, expert data, buffers, rollouts, and the BC/DAgger loop.
pub mod buffer;
pub mod expert;
pub mod paths;
pub mod rollout;
pub mod trainer;

pub use buffer::ReplayBuffer;
pub use expert::{ExpertPolicy, Nonlin};
pub use paths::{Trajectory, check_widths, load_paths, save_paths};
pub use rollout::{
    Actor, Policy, ReturnStats, Roller, derive_seed, return_stats, sample_trajectory,
};
pub use trainer::{RunSummary, TrainConfig, logdir_in, logdir_name, run_training_loop};
