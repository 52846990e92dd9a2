//! `run_hw1`: CS285 hw1's behaviour cloning / DAgger entry point.
fn main() {
    std::process::exit(mjil::cli::hw1::main(std::env::args()));
}
