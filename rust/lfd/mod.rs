//! Imitation from demonstrations alone, on the SAC learner and the off-policy loop: IQ-Learn
//! (inverse soft-Q learning), SQIL (SAC with reward 1 on the expert's transitions) and DAC
//! (a discriminator's reward with absorbing states).
pub mod dac;
pub mod discriminator;
pub mod inputs;
pub mod iq_learn;
pub mod iq_update;
pub mod reward_stats;
pub mod sqil;

pub use dac::{Dac, DacConfig};
pub use iq_learn::{IqLearn, IqLearnConfig};
pub use sqil::{Sqil, SqilConfig};
