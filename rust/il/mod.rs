//! Imitation learning: experts, expert data, buffers, rollouts, the BC/DAgger loop, its
//! metrics, checkpoints and videos.
pub mod bc_dagger;
pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod data_check;
pub mod expert;
pub mod inputs;
pub mod metrics;
pub mod paths;
pub mod policy;
pub mod rollout;
pub mod trainer;
pub mod validation;
pub mod video;

pub use bc_dagger::BcDagger;
pub use buffer::ReplayBuffer;
pub use checkpoint::Checkpoint;
pub use config::{BcDaggerConfig, BetaSchedule, MAX_HISTORY_LEN, check_exp_name};
pub use expert::{ExpertPolicy, Nonlin};
pub use inputs::{Inputs, MAX_THREADS, available_memory, check_memory, default_threads};
pub use metrics::{COLUMNS, IterationMetrics, TIMING_COLUMNS};
pub use paths::{Trajectory, check_widths, load_paths, save_paths};
pub use policy::{Learner, Policy, window_into};
pub use rollout::{
    ReturnStats, Roller, RolloutActor, StateLog, derive_seed, return_stats, sample_trajectory,
    sample_trajectory_states,
};
pub use trainer::{Trainer, logdir_name, progress_bar};
pub use validation::held_out;
pub use video::{
    MAX_NVIDEO, StateEpisode, VIDEO_TAG, VideoRecorder, VideoSettings, log_eval_videos,
    record_episode,
};
