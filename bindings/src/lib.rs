//! mjil's native boundary: the installed libmujoco (`mujoco`), the embedded Python (`python`)
//! and Gymnasium's renderer through it (`render`).
pub mod error;
pub mod mujoco;
pub mod python;
pub mod render;

pub use error::{BridgeError, MujocoError};
