//! `run_hw1`: CS285 hw1's behaviour cloning / DAgger entry point.
fn main() {
    // SAFETY: the first statement of main: no other thread exists yet.
    unsafe { mjil_bindings::python::one_blas_thread() };
    std::process::exit(mjil::cli::hw1::main(std::env::args()));
}
