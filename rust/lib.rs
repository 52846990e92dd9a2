//! mjil: behaviour cloning and DAgger on Gymnasium's MuJoCo locomotion envs.
pub mod algorithms;
pub mod bits;
#[cfg(feature = "cli")]
pub mod cli;
pub mod env;
pub mod error;
pub mod exp;
pub mod folder;
pub mod il;
pub mod input_file;
pub mod lfd;
mod locate;
pub mod log;
pub mod nn;
pub mod outputs;
pub mod rl;
pub mod run;
pub mod safetensors_input;

pub use error::{Error, Result};
pub use locate::{expert_file, experts_dir, resolve_expert_path};
