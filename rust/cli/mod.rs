//! Command-line front ends: `mjil` subcommands and `run_hw1`.
pub mod app;
pub mod bench;
pub mod collect;
pub mod doctor;
pub mod experiment;
pub mod expert;
pub mod hw1;
pub mod plot;
pub mod ray;
pub mod render;
pub mod replay;
pub mod report;
pub mod runs;
pub mod sac;
pub mod sweep;
pub mod sweep_figure;
pub mod tune;
