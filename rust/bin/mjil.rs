//! `mjil`: doctor, replay, expert and the other lab commands.
use clap::Parser;

fn main() {
    let args = mjil::cli::plot::expand_aliases(std::env::args().collect());
    let code = mjil::cli::app::run(mjil::cli::app::Cli::parse_from(args));
    std::process::exit(code);
}
