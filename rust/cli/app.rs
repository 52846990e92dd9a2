//! The `mjil` command line: subcommands and the exit-code rule (2 for any error).
use clap::{Parser, Subcommand};

use super::{bench, collect, doctor, expert, manual, plot, render, replay, report, sweep, tune};

#[derive(Debug, Parser)]
#[command(
    name = "mjil",
    version,
    about = "MuJoCo imitation learning: BC and DAgger in Rust"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Report MuJoCo, gymnasium, Python, assets and experts; say how to fix what is missing.
    Doctor,
    /// Replay an action sequence and write the trajectory (.npz).
    Replay(replay::ReplayArgs),
    /// Roll an expert (a CS285 pickle or a lab SAC actor) out and print its returns.
    Expert(expert::ExpertArgs),
    /// Expert data (CS285's paths format, or a Minari dataset) from an expert on an env, with optional action noise.
    Collect(collect::CollectArgs),
    /// The Rust side of ./scripts/bench, which runs each beside its anchor (envs, train, SAC).
    Bench(bench::BenchArgs),
    /// Sweep one setting of run_hw1, SAC, SQIL, IQ-Learn or DAC over values and seeds, in parallel;
    /// sweep.csv/png/svg.
    Sweep(sweep::SweepArgs),
    /// Soft actor-critic (CleanRL's settings): trains a policy with RL; metrics.csv per
    /// evaluation. `mjil sac --help` lists its settings.
    #[command(disable_help_flag = true)]
    Sac(ExperimentArgs),
    /// SQIL from expert demonstrations: SAC with reward 1 on the expert's transitions and 0
    /// on its own; metrics.csv per evaluation. `mjil sqil --help` lists its settings.
    #[command(disable_help_flag = true)]
    Sqil(ExperimentArgs),
    /// IQ-Learn (inverse soft-Q learning) from expert demonstrations, on SAC's learner;
    /// metrics.csv per evaluation. `mjil iqlearn --help` lists its settings.
    #[command(disable_help_flag = true)]
    Iqlearn(ExperimentArgs),
    /// DAC (off-policy GAIL: a discriminator's reward, absorbing states at terminations) from
    /// expert demonstrations, on SAC's learner; metrics.csv per evaluation. `mjil dac --help`
    /// lists its settings.
    #[command(disable_help_flag = true)]
    Dac(ExperimentArgs),
    /// Tune settings of run_hw1, SAC, SQIL, IQ-Learn or DAC on Ray Tune (random or Optuna search,
    /// ASHA); tune.csv, tune.png.
    Tune(tune::TuneArgs),
    /// One episode of a policy or expert as an MP4, with Gymnasium's camera.
    Render(render::RenderArgs),
    /// Learning curves of run folders (CS285's parse_tensorboard.py), PNG, SVG or PDF.
    Plot(plot::PlotArgs),
    /// The homework's table from run or sweep folders (Markdown, LaTeX, CSV); --submission.
    Report(report::ReportArgs),
    /// The manual's generated tables written anew (--write) or the manual checked against
    /// the parsers (for contributors: scripts/docs).
    #[command(hide = true)]
    Docs(manual::DocsArgs),
}

/// An off-policy algorithm's own words, parsed by its settings' command line (`super::sac`).
#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// Runs a parsed command line; returns the process exit code.
pub fn run(cli: Cli) -> i32 {
    let result = match cli.command {
        Command::Doctor => doctor::run().map(|ok| if ok { 0 } else { 1 }),
        Command::Replay(args) => replay::run(&args).map(|_| 0),
        Command::Expert(args) => expert::run(&args).map(|_| 0),
        Command::Collect(args) => collect::run(&args).map(|_| 0),
        Command::Bench(args) => bench::run(&args).map(|_| 0),
        Command::Sweep(args) => sweep::run(&args),
        Command::Tune(args) => tune::run(&args),
        Command::Sac(args) => return off_policy("sac", args),
        Command::Sqil(args) => return off_policy("sqil", args),
        Command::Iqlearn(args) => return off_policy("iqlearn", args),
        Command::Dac(args) => return off_policy("dac", args),
        Command::Plot(args) => plot::run(&args).map(|_| 0),
        Command::Report(args) => report::run(&args),
        Command::Render(args) => render::run(&args).map(|_| 0),
        Command::Docs(args) => manual::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(e) => report(&e),
    }
}

/// `mjil <name> ARGS...` of an off-policy algorithm; its exit code.
fn off_policy(name: &str, args: ExperimentArgs) -> i32 {
    let argv = std::iter::once(format!("mjil {name}")).chain(args.args);
    super::sac::main(name, argv)
}

/// Prints the error chain (`{:#}`). Every failure here comes from input the user can fix (a
/// file, a flag, an env id), so it exits 2, as CS285's argparse does for bad flags.
pub fn report(e: &anyhow::Error) -> i32 {
    // Messages can quote text from input files (keys, names): control characters are shown
    // as escapes so a crafted file cannot drive the terminal.
    eprintln!(
        "error: {}",
        mjil_bindings::python::escape_text(&format!("{e:#}"))
    );
    2
}
