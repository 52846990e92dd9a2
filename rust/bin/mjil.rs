//! `mjil`: doctor, replay, expert and the other lab commands.
use clap::Parser;

fn main() {
    // SAFETY: the first statement of main: no other thread exists yet.
    unsafe { mjil_bindings::python::one_blas_thread() };
    let args = mjil::cli::plot::expand_aliases(std::env::args().collect());
    let code = mjil::cli::app::run(mjil::cli::app::Cli::parse_from(args));
    std::process::exit(code);
}
