//! What an algorithm gives the experiment core: its config (declared with `settings!`), its
//! inputs read and checked before any folder exists, and its training run into a folder the
//! runner made. BC/DAgger (`il::BcDagger`) is one; the runner, the command line, sweeps, tune,
//! Ray and Python reach any algorithm through this trait.
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use serde::Serialize;
use serde::de::DeserializeOwned;

use super::setting::Setting;
use crate::error::Result;

/// Told each logged iteration's metrics (column, value) as soon as they are written (a
/// tuner's report); an error ends the run there, as a stop does, with every file valid.
pub type Observer<'a> = Box<dyn FnMut(usize, &[(&'static str, f64)]) -> Result<()> + Send + 'a>;

/// Where a config says its run goes.
#[derive(Debug, Clone, Copy)]
pub struct Place<'a> {
    /// Continue the stopped run in this folder.
    pub resume: Option<&'a Path>,
    /// Write into exactly this new folder.
    pub logdir: Option<&'a Path>,
    /// Else a new folder named `Algorithm::folder_name` in here.
    pub output_dir: &'a Path,
}

/// The folder a run writes into, and how.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// The folder as messages name it.
    pub logdir: PathBuf,
    /// The folder held open: every file the run writes, reads or removes goes through it.
    pub folder: std::sync::Arc<crate::folder::Folder>,
    /// The folder holds a stopped run to continue.
    pub resume: bool,
    /// Print the algorithm's log to stdout and show progress bars.
    pub verbose: bool,
}

/// What a finished (or interrupted) run leaves.
#[derive(Debug, Clone, Default)]
pub struct RunSummary {
    /// Iterations completed, counting those a resumed run found done.
    pub iterations_done: usize,
    pub interrupted: bool,
    /// The last logged row, (column, value).
    pub last_metrics: Option<Vec<(&'static str, f64)>>,
    /// CPU seconds inside MuJoCo's stepping, summed over the rollout threads.
    pub physics_seconds: f64,
    /// Wall seconds spent recording, drawing and encoding videos (with the GL probe).
    pub video_seconds: f64,
    pub video_frames: usize,
}

/// An algorithm the experiment core can run.
pub trait Algorithm {
    /// Its settings, declared with `settings!` (which gives `SETTINGS`).
    type Config: Clone + Serialize + DeserializeOwned + Send + Sync;
    /// What its run needs, read and checked before the run's folder is made.
    type Inputs: Send;

    /// Its name where a sweep, Ray or Python choose an algorithm (`hw1`, `sac`; see
    /// `with_algorithm!`).
    const NAME: &'static str;
    /// One line on what it does (its command line's about).
    const ABOUT: &'static str;

    /// The config's settings.
    fn settings() -> &'static [Setting];
    /// The command that runs it (for messages: how to continue a stopped run).
    fn command() -> &'static str;
    /// metrics.csv's columns after `itr`, in order.
    fn columns() -> &'static [&'static str];
    /// The env a run is on.
    fn env_name(cfg: &Self::Config) -> &str;
    /// The rows a whole run writes to metrics.csv (a tuner's longest trial).
    fn iterations(cfg: &Self::Config) -> usize;
    /// What a figure calls the method (`BC`, `DAgger`, `SAC`).
    fn method(cfg: &Self::Config) -> &'static str;
    /// Flags users bring from other tools that this algorithm names otherwise: (the flag
    /// without `--`, what to give instead), said when the flag is refused.
    fn flag_hints() -> &'static [(&'static str, &'static str)] {
        &[]
    }
    /// The inputs a run reads, files and Minari datasets (`minari:<id>`).
    fn input_files(_cfg: &Self::Config) -> Vec<PathBuf> {
        Vec::new()
    }
    /// The input files Ray ships to a worker: a Minari dataset is read from the worker's own
    /// Minari root, as Minari reads it anywhere.
    fn shipped_files(cfg: &Self::Config) -> Vec<PathBuf> {
        let mut files = Self::input_files(cfg);
        files.retain(|p| crate::run::minari::dataset_id(p).is_none());
        files
    }
    /// The folder name of a sweep's run of `param` = `value` with `seed`.
    fn sweep_run_name(cfg: &Self::Config, param: &str, value: &str, seed: u64) -> String {
        format!(
            "{}_{}_{param}{value}_seed{seed}",
            Self::NAME,
            Self::env_name(cfg)
        )
    }
    /// What a sweep says before it starts runs of `cfg` (their cost), one line each.
    fn sweep_notes(_cfg: &Self::Config) -> Vec<String> {
        Vec::new()
    }
    /// Where the config says the run goes.
    fn place(cfg: &Self::Config) -> Place<'_>;
    /// Points the config at a stopped run's folder.
    fn set_resume(cfg: &mut Self::Config, dir: PathBuf);
    /// The settings' own rules (cheap: no file is read).
    fn validate(cfg: &Self::Config) -> Result<()>;
    /// Input paths as found (the homework's `cs285/policies/experts/Ant.pkl`).
    fn resolve_paths(cfg: &mut Self::Config) -> Result<()>;
    /// The config as params.json's `args` records it (its serialization).
    fn record(cfg: &Self::Config) -> serde_json::Value {
        serde_json::to_value(cfg).expect("a config serializes")
    }
    /// Reads and checks every input; returns them with what the user should know before the
    /// run starts (warnings about the data, what videos will cost), one line each.
    fn load(cfg: &Self::Config) -> Result<(Self::Inputs, Vec<String>)>;
    /// The name of a new run's folder in `output_dir`: `<NAME>_<env>_<dd-mm-YYYY_HH-MM-SS>`.
    fn folder_name(cfg: &Self::Config) -> String {
        let stamp = chrono::Local::now().format("%d-%m-%Y_%H-%M-%S");
        format!("{}_{}_{stamp}", Self::NAME, Self::env_name(cfg))
    }
    /// Trains into `dir`; `stop` ends the run after the current step.
    fn train(
        cfg: &Self::Config,
        inputs: Self::Inputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary>;
}
