//! Imitation from demonstrations alone, on the SAC learner and the off-policy loop: IQ-Learn
//! (inverse soft-Q learning) and SQIL (SAC with reward 1 on the expert's transitions).
pub mod inputs;
pub mod iq_learn;
pub mod iq_update;
pub mod reward_stats;
pub mod sqil;

pub use iq_learn::{IqLearn, IqLearnConfig};
pub use sqil::{Sqil, SqilConfig};
