//! Gymnasium's MuJoCo envs (v4 and v5), reproduced on the installed libmujoco.
mod ant;
mod core;
mod facts;
mod half_cheetah;
mod inverted_pendulum;
mod mujoco_env;
pub mod numpy_blas;
mod options;
mod registry;
mod rng;
mod swimmer;
pub mod vec_env;
mod walker;
pub mod ziggurat_tables;

pub use ant::Ant;
pub use core::{Env, EnvSpec, Info, InfoKind, Step};
pub use facts::{Configurable, Ctor, EnvFacts, MAX_EPISODE_STEPS, ObsLayout, TaskFactory, Version};
pub use half_cheetah::{ForwardArgs, HalfCheetah};
pub use inverted_pendulum::Pendulum;
pub use mujoco_env::{MujocoEnv, Sim, Task, np_sum_squares};
pub use numpy_blas::{CpuFeatures, OpenBlasKernel};
pub use options::{EnvOptions, Opt};
pub use registry::{ENV_IDS, assets_dir, facts, make, registered};
pub use rng::{ResetRng, seed_sequence_state};
pub use swimmer::Swimmer;
pub use vec_env::VecEnv;
pub use walker::Walker;
