//! `mjil`: doctor, replay, expert and the other lab commands.
use clap::Parser;

fn main() {
    let code = mjil::cli::app::run(mjil::cli::app::Cli::parse());
    std::process::exit(code);
}
