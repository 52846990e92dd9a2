//! What every algorithm's run shares: rollouts of a policy (what acts: `Policy`) and the
//! paths they make (CS285's format, expert data's too, checked against the env's physics;
//! Minari datasets read and written as them), seeds derived from the one run seed, evaluation
//! videos, the checkpoint markers a resume reads, and the machine's
//! thread and memory limits.
pub mod data_check;
pub mod markers;
pub mod minari;
pub mod minari_write;
pub mod paths;
pub mod policy;
pub mod resources;
pub mod rollout;
pub mod video;

pub use paths::{Trajectory, check_widths, load_paths, save_paths, save_paths_to};
pub use policy::{Learner, Policy, window_into};
pub use resources::{MAX_THREADS, available_memory, default_threads};
pub use rollout::{
    ReturnStats, Roller, RolloutActor, StateLog, derive_seed, return_stats, sample_trajectory,
    sample_trajectory_states,
};
pub use video::{
    MAX_NVIDEO, StateEpisode, VIDEO_TAG, VideoRecorder, VideoSettings, log_eval_videos,
    record_episode,
};
