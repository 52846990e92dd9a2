//! `run_hw1`: CS285 hw1's behaviour cloning / DAgger entry point.
use clap::Parser;

fn main() {
    let args = mjil::cli::hw1::expand_aliases(std::env::args());
    let code = match mjil::cli::hw1::Hw1Args::try_parse_from(args) {
        Ok(args) => mjil::cli::hw1::run(args).unwrap_or_else(|e| mjil::cli::app::report(&e)),
        Err(e) => {
            let _ = e.print();
            if e.use_stderr() { 2 } else { 0 }
        }
    };
    std::process::exit(code);
}
