//! The learners' networks: the faer-based tanh MLP policy, its losses, dropout, Adam and
//! safetensors files, and the ReLU MLPs of SAC.
pub mod actor_file;
pub mod dropout;
pub mod io;
pub mod linear;
pub mod loss;
pub mod mlp;
pub mod optim;
pub mod relu_mlp;

pub use dropout::Dropout;
pub use io::{PolicyFile, load_policy, save_policy, save_policy_to};
pub use linear::Linear;
pub use loss::{Loss, loss_and_grad};
pub use mlp::{Mlp, Workspace, tanh};
pub use optim::Adam;
