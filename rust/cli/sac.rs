//! `mjil sac`: soft actor-critic with CleanRL's settings, made from `SacConfig`'s
//! declaration, onto the experiment runner.
use clap::Command;

use crate::rl::Sac;

/// `mjil sac`'s command line.
pub fn sac_command() -> Command {
    super::experiment::command_of::<Sac>()
}

/// `mjil sac ARGS...` (`argv` starts with the program name); returns the exit code.
pub fn main(argv: impl IntoIterator<Item = String>) -> i32 {
    super::experiment::main::<Sac>(sac_command(), argv)
}
