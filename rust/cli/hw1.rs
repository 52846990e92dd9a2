//! `run_hw1`: CS285 hw1's `run_hw1.py` command line (same flags, short aliases and defaults),
//! made from `BcDaggerConfig`'s declaration, onto the experiment runner.
use clap::Command;
use serde_json::{Map, Value};

pub use super::experiment::expand_aliases;
pub use crate::exp::setting::count;
use crate::il::{BcDagger, BcDaggerConfig};

/// run_hw1's command line.
pub fn hw1_command() -> Command {
    super::experiment::command_of::<BcDagger>()
}

/// The run_hw1 settings in `argv` (the program name first, CS285's aliases included).
pub fn parse(argv: impl IntoIterator<Item = String>) -> Result<Map<String, Value>, clap::Error> {
    super::experiment::parse(hw1_command(), BcDaggerConfig::SETTINGS, argv)
}

/// The command line's run: Ctrl-C and SIGTERM stop it; returns the exit code.
pub fn main(argv: impl IntoIterator<Item = String>) -> i32 {
    super::experiment::main::<BcDagger>(hw1_command(), argv)
}
