//! Reinforcement learning: the off-policy loop and its learner hooks, soft actor-critic
//! (CleanRL's `sac_continuous_action.py`), its networks, update, replay buffer and the
//! actor's behaviour-cloning warm start.
pub mod absorbing;
pub mod actor;
pub mod bc;
pub mod checkpoint;
pub mod config;
pub mod demos;
pub mod inputs;
pub mod learner;
pub mod memory;
pub mod offpolicy;
pub mod products;
pub mod replay;
pub mod sac;
pub mod soft_q;
pub mod update;

pub use config::SacConfig;
pub use inputs::SacInputs;
pub use sac::Sac;
