//! mjil's native boundary: the installed libmujoco (`mujoco`), the embedded Python (`python`),
//! Gymnasium's renderer through it (`render`) and Minari's HDF5 files through its h5py
//! (`hdf5`).
pub mod error;
pub mod hdf5;
pub mod mujoco;
pub mod python;
pub mod render;

pub use error::{BridgeError, MujocoError};
