//! The experiment core: settings declared once, the algorithm trait, and the runner that
//! owns a run's folder, params.json, resume and stop requests.
pub mod algorithm;
pub mod binding;
pub mod runner;
pub mod setting;
pub mod signals;

pub use algorithm::{Algorithm, Observer, Place, RunDir, RunSummary};
pub use runner::{Outcome, Stop, configure, run};
pub use setting::{Meta, Report, Setting, SettingValue, SweepKind};
pub use signals::Signals;
