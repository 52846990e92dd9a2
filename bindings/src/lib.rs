//! mjil's native boundary: the installed libmujoco (`mujoco`) and the embedded Python (`python`).
pub mod error;
pub mod mujoco;
pub mod python;

pub use error::{BridgeError, MujocoError};
