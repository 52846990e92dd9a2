//! `mjil sac`, `mjil sqil` and `mjil iqlearn`: the off-policy algorithms, each a command made
//! from its settings' declaration, onto the experiment runner.
use clap::Command;

use crate::exp::{Algorithm, Setting};
use crate::rl::Sac;

/// `mjil sac`'s command line.
pub fn sac_command() -> Command {
    super::experiment::command_of::<Sac>()
}

/// The off-policy algorithms run as `mjil <name>` (their `Algorithm::NAME`).
pub const OFF_POLICY: [&str; 4] = [
    <Sac as Algorithm>::NAME,
    <crate::lfd::Sqil as Algorithm>::NAME,
    <crate::lfd::IqLearn as Algorithm>::NAME,
    <crate::lfd::Dac as Algorithm>::NAME,
];

/// `mjil <name>`'s command line and settings, for an off-policy algorithm's name.
pub fn off_policy(name: &str) -> Option<(Command, &'static [Setting])> {
    if !OFF_POLICY.contains(&name) {
        return None;
    }
    crate::with_algorithm!(name, A => Some((super::experiment::command_of::<A>(), A::settings())), _other => None)
}

/// `mjil <name> ARGS...` for an off-policy algorithm (`argv` starts with the program name);
/// returns the exit code.
pub fn main(name: &str, argv: impl IntoIterator<Item = String>) -> i32 {
    crate::with_algorithm!(name, A => super::experiment::main::<A>(super::experiment::command_of::<A>(), argv), other => {
        eprintln!("error: {other} is not an off-policy algorithm");
        2
    })
}
