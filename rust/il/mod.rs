//! Imitation learning: experts, expert data, buffers, rollouts, the BC/DAgger loop and its
//! videos.
pub mod buffer;
pub mod data_check;
pub mod expert;
pub mod inputs;
pub mod paths;
pub mod rollout;
pub mod trainer;
pub mod video;

pub use buffer::ReplayBuffer;
pub use expert::{ExpertPolicy, Nonlin};
pub use inputs::{Inputs, MAX_THREADS, available_memory, check_memory};
pub use paths::{Trajectory, check_widths, load_paths, save_paths};
pub use rollout::{
    Actor, Policy, ReturnStats, Roller, StateLog, derive_seed, return_stats, sample_trajectory,
    sample_trajectory_states,
};
pub use trainer::{RunSummary, TrainConfig, logdir_name, progress_bar, run_training_loop};
pub use video::{
    MAX_NVIDEO, StateEpisode, VIDEO_TAG, VideoRecorder, VideoSettings, log_eval_videos,
    record_episode,
};
