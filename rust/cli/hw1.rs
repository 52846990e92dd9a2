//! `run_hw1`: CS285 hw1's `run_hw1.py` command line (same flags, short aliases and defaults),
//! plus mjil's documented extensions; sets up the log folder, params.json and Ctrl-C.
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use clap::Parser;

use super::signals::Signals;
use crate::il::{BetaSchedule, Inputs, Observer, TrainConfig, Trainer, VideoSettings, logdir_name};
use crate::log::console;
use crate::nn::Loss;

#[derive(Debug, Clone, Parser, serde::Serialize)]
#[command(
    name = "run_hw1",
    about = "Behaviour cloning and DAgger, with CS285 hw1's flags"
)]
pub struct Hw1Args {
    /// The expert policy pickle (alias -epf).
    #[arg(long = "expert_policy_file")]
    pub expert_policy_file: PathBuf,
    /// The expert data pickle (alias -ed).
    #[arg(long = "expert_data")]
    pub expert_data: PathBuf,
    /// Env id, e.g. Ant-v4 (alias -env).
    #[arg(long = "env_name")]
    pub env_name: String,
    /// Experiment name, used in the log folder's name (alias -exp).
    #[arg(long = "exp_name")]
    pub exp_name: String,
    #[arg(long = "do_dagger")]
    pub do_dagger: bool,
    /// Episode length limit (default: the env's max_episode_steps, 1000).
    #[arg(long = "ep_len", value_parser = count, allow_hyphen_values = true)]
    pub ep_len: Option<usize>,
    #[arg(long = "num_agent_train_steps_per_iter", default_value_t = 1000, value_parser = count, allow_hyphen_values = true)]
    pub num_agent_train_steps_per_iter: usize,
    #[arg(long = "n_iter", short = 'n', default_value_t = 1, value_parser = count, allow_hyphen_values = true)]
    pub n_iter: usize,
    /// Env steps collected per DAgger iteration.
    #[arg(long = "batch_size", default_value_t = 1000, value_parser = count, allow_hyphen_values = true)]
    pub batch_size: usize,
    /// Env steps of evaluation per logged iteration.
    #[arg(long = "eval_batch_size", default_value_t = 1000, value_parser = count, allow_hyphen_values = true)]
    pub eval_batch_size: usize,
    #[arg(long = "train_batch_size", default_value_t = 100, value_parser = count, allow_hyphen_values = true)]
    pub train_batch_size: usize,
    #[arg(long = "n_layers", default_value_t = 2, value_parser = count, allow_hyphen_values = true)]
    pub n_layers: usize,
    #[arg(long = "size", default_value_t = 64, value_parser = count, allow_hyphen_values = true)]
    pub size: usize,
    /// Adam's learning rate (alias -lr).
    #[arg(
        long = "learning_rate",
        default_value_t = 5e-3,
        allow_hyphen_values = true
    )]
    pub learning_rate: f64,
    /// Record MAX_NVIDEO = 2 eval rollouts as videos every N iterations (-1: never).
    #[arg(
        long = "video_log_freq",
        default_value_t = 5,
        allow_hyphen_values = true
    )]
    pub video_log_freq: i64,
    #[arg(
        long = "scalar_log_freq",
        default_value_t = 1,
        allow_hyphen_values = true
    )]
    pub scalar_log_freq: i64,
    /// Accepted for CS285 compatibility; mjil runs on the CPU (alias -ngpu).
    #[arg(long = "no_gpu")]
    pub no_gpu: bool,
    /// Accepted for CS285 compatibility; unused.
    #[arg(long = "which_gpu", default_value_t = 0)]
    pub which_gpu: i64,
    #[arg(long = "max_replay_buffer_size", default_value_t = 1_000_000, value_parser = count, allow_hyphen_values = true)]
    pub max_replay_buffer_size: usize,
    /// Save the policy after every iteration (policy_itr_<N>.safetensors).
    #[arg(long = "save_params")]
    pub save_params: bool,
    #[arg(long = "seed", default_value_t = 1, value_parser = super::replay::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// mjil: training loss, l1 (CS285's default), mse or nll.
    #[arg(long = "loss", default_value = "l1")]
    pub loss: Loss,
    /// mjil: DAgger's β, the chance per step that the expert acts while data is collected
    /// (the expert's action is always the label), by the iteration i = itr − 1 (i = 0 is
    /// iteration 1, the first that collects): constant:B, exponential:B,D (β = B·Dⁱ) or
    /// linear:N (β = min(1, max(0, (N − i)/N))). Default constant:0, CS285's pure DAgger.
    #[arg(long = "dagger_beta_schedule", conflicts_with_all = ["dagger_beta", "dagger_beta_decay"])]
    pub dagger_beta_schedule: Option<BetaSchedule>,
    /// mjil: --dagger_beta B --dagger_beta_decay D is --dagger_beta_schedule exponential:B,D
    /// (B defaults to 0, D to 1).
    #[arg(long = "dagger_beta", allow_hyphen_values = true)]
    pub dagger_beta: Option<f64>,
    #[arg(long = "dagger_beta_decay", allow_hyphen_values = true)]
    pub dagger_beta_decay: Option<f64>,
    /// mjil: hold out this share of the trajectories (whole ones) of the expert data and of
    /// each DAgger batch, and log Validation_Loss; round(F·n), at least 1, at most n − 1.
    #[arg(
        long = "validation_fraction",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub validation_fraction: f64,
    /// mjil: the policy reads the last K observations, concatenated (an episode's first
    /// observation repeats before its start); the expert labels from the current one.
    #[arg(long = "history_len", default_value_t = 1, value_parser = count, allow_hyphen_values = true)]
    pub history_len: usize,
    /// mjil: train on the first N trajectories of the expert data (default: all).
    #[arg(long = "num_expert_trajs", value_parser = count, allow_hyphen_values = true)]
    pub num_expert_trajs: Option<usize>,
    /// mjil: dropout probability after each hidden layer, in training only (PyTorch's
    /// inverted dropout).
    #[arg(long = "dropout", default_value_t = 0.0, allow_hyphen_values = true)]
    pub dropout: f64,
    /// mjil: Adam's weight decay (PyTorch's: added to the gradient).
    #[arg(
        long = "weight_decay",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub weight_decay: f64,
    /// mjil: start from this saved policy (policy_itr_<N>.safetensors of the same
    /// architecture) instead of a fresh one.
    #[arg(long = "init_policy")]
    pub init_policy: Option<PathBuf>,
    /// mjil: continue the stopped run in this log folder from its last completed iteration;
    /// give the run's own flags with it (a flag that differs is an error).
    #[arg(long = "resume")]
    pub resume: Option<PathBuf>,
    /// mjil: use the expert data even when its transitions do not follow the env's physics
    /// (checked by replaying them; another env's data of the same widths is refused).
    #[arg(long = "allow_env_mismatch")]
    pub allow_env_mismatch: bool,
    /// mjil: threads for rollouts (default: all cores). Results do not depend on it.
    #[arg(long = "num_threads", default_value_t = super::expert::default_threads(), value_parser = count, allow_hyphen_values = true)]
    pub num_threads: usize,
    /// mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the cost).
    #[arg(long = "video_shadowsize", default_value_t = VideoSettings::default().shadowsize)]
    pub video_shadowsize: usize,
    /// mjil: videos through the model's `track` camera, which follows the body: the default
    /// now; the flag stays for earlier command lines.
    #[arg(long = "video_track")]
    pub video_track: bool,
    /// mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays
    /// where the first frame was (the robot walks out of the picture); default: `track`.
    #[arg(long = "video_free_camera", conflicts_with = "video_track")]
    pub video_free_camera: bool,
    /// mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
    #[arg(long = "no_tb_video")]
    pub no_tb_video: bool,
    /// mjil: write the aggregated DAgger dataset (dagger_data.pkl) every iteration; off by
    /// default, as it is most of a submission's size.
    #[arg(long = "save_dagger_data")]
    pub save_dagger_data: bool,
    /// mjil: where log folders go.
    #[arg(long = "output_dir", default_value = "data")]
    pub output_dir: PathBuf,
    /// mjil: write into exactly this new folder instead of a timestamped one in --output_dir
    /// (for scripts and schedulers that name their runs); it must not exist.
    #[arg(long = "logdir", conflicts_with = "resume")]
    pub logdir: Option<PathBuf>,
}

/// A count flag: a whole number; a negative one gets the same "must be positive" message as 0
/// (clap alone would call "-5" an unknown flag).
pub fn count(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i128>() {
        Ok(v) if v < 0 => Err(format!("must be positive (got {v})")),
        Ok(v) => usize::try_from(v).map_err(|_| format!("{v} is too large")),
        Err(_) => Err(format!("'{s}' is not a whole number")),
    }
}

/// CS285's single-dash multi-letter aliases, rewritten for clap.
const ALIASES: [(&str, &str); 6] = [
    ("-epf", "--expert_policy_file"),
    ("-ed", "--expert_data"),
    ("-env", "--env_name"),
    ("-exp", "--exp_name"),
    ("-lr", "--learning_rate"),
    ("-ngpu", "--no_gpu"),
];

pub fn expand_aliases(args: impl IntoIterator<Item = String>) -> Vec<String> {
    args.into_iter()
        .map(|a| {
            for (short, long) in ALIASES {
                if a == short {
                    return long.to_string();
                }
                if let Some(v) = a.strip_prefix(&format!("{short}=")) {
                    return format!("{long}={v}");
                }
            }
            a
        })
        .collect()
}

fn versions() -> serde_json::Value {
    let py = mjil_bindings::python::python_info().ok();
    serde_json::json!({
        "mjil": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("MJIL_GIT_COMMIT"),
        "mujoco": mjil_bindings::mujoco::library_version_string(),
        "gymnasium": py.as_ref().map(|p| p.gymnasium.clone()),
        "numpy": py.as_ref().map(|p| p.numpy.clone()),
        "python": py.as_ref().map(|p| p.python.clone()),
    })
}

/// The loop's configuration for these flags, writing into `logdir`.
pub fn train_config(args: &Hw1Args, logdir: PathBuf, verbose: bool) -> TrainConfig {
    TrainConfig {
        expert_policy_file: args.expert_policy_file.clone(),
        expert_data: args.expert_data.clone(),
        env_name: args.env_name.clone(),
        do_dagger: args.do_dagger,
        ep_len: args.ep_len,
        num_agent_train_steps_per_iter: args.num_agent_train_steps_per_iter,
        n_iter: args.n_iter,
        batch_size: args.batch_size,
        eval_batch_size: args.eval_batch_size,
        train_batch_size: args.train_batch_size,
        n_layers: args.n_layers,
        size: args.size,
        learning_rate: args.learning_rate,
        scalar_log_freq: args.scalar_log_freq,
        video_log_freq: args.video_log_freq,
        video: VideoSettings {
            shadowsize: args.video_shadowsize,
            // The robot in view by default; Gymnasium's free camera one flag away.
            track: !args.video_free_camera,
            tb_gif: !args.no_tb_video,
            ..VideoSettings::default()
        },
        max_replay_buffer_size: args.max_replay_buffer_size,
        save_params: args.save_params,
        save_dagger_data: args.save_dagger_data,
        seed: args.seed,
        loss: args.loss,
        dagger_beta_schedule: args.beta_schedule(),
        validation_fraction: args.validation_fraction,
        history_len: args.history_len,
        num_expert_trajs: args.num_expert_trajs,
        dropout: args.dropout,
        weight_decay: args.weight_decay,
        init_policy: args.init_policy.clone(),
        resume: args.resume.is_some(),
        allow_env_mismatch: args.allow_env_mismatch,
        num_threads: args.num_threads,
        logdir,
        verbose,
    }
}

impl Hw1Args {
    /// `--dagger_beta_schedule`, or its `--dagger_beta`/`--dagger_beta_decay` spelling.
    pub fn beta_schedule(&self) -> BetaSchedule {
        match (
            self.dagger_beta_schedule,
            self.dagger_beta,
            self.dagger_beta_decay,
        ) {
            (Some(s), _, _) => s,
            (None, None, None) => BetaSchedule::default(),
            (None, b, d) => BetaSchedule::Exponential(b.unwrap_or(0.0), d.unwrap_or(1.0)),
        }
    }

    /// A command line that parses back to these same flags: how a run is handed to another
    /// process, as a Ray worker is.
    pub fn to_argv(&self) -> Vec<String> {
        let mut argv = Vec::new();
        // β as it was given: the schedule, or its --dagger_beta/--dagger_beta_decay spelling.
        let skip: &[&str] = if self.dagger_beta_schedule.is_some()
            || (self.dagger_beta.is_none() && self.dagger_beta_decay.is_none())
        {
            &["dagger_beta", "dagger_beta_decay"]
        } else {
            &["dagger_beta_schedule"]
        };
        for (k, v) in serde_json::to_value(self)
            .expect("flags serialize")
            .as_object()
            .expect("an object")
        {
            if skip.contains(&k.as_str()) {
                continue;
            }
            match v {
                serde_json::Value::Bool(true) => argv.push(format!("--{k}")),
                serde_json::Value::Bool(false) | serde_json::Value::Null => {}
                serde_json::Value::String(s) => argv.extend([format!("--{k}"), s.clone()]),
                other => argv.extend([format!("--{k}"), other.to_string()]),
            }
        }
        argv
    }

    /// The flags as params.json records them, with the β schedule resolved.
    pub fn recorded(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("flags serialize");
        v["dagger_beta_schedule"] = self.beta_schedule().to_string().into();
        v
    }
}

/// Flags a resumed run may change: they do not change its numbers or where it writes.
const RESUME_MAY_DIFFER: [&str; 4] = ["resume", "num_threads", "output_dir", "logdir"];

/// `--resume LOGDIR`: the folder's params.json must record these same flags; any that differ
/// is an error naming each with both values.
pub fn check_resume(args: &Hw1Args, logdir: &Path) -> Result<()> {
    let path = logdir.join("params.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("--resume {}: reading {}", logdir.display(), path.display()))?;
    let params: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("--resume: {} is not JSON", path.display()))?;
    let recorded = params
        .get("args")
        .and_then(|a| a.as_object())
        .with_context(|| format!("--resume: {} has no \"args\" object", path.display()))?;
    let now = args.recorded();
    let now = now.as_object().expect("an object");
    let mut differ = Vec::new();
    for (k, v) in now {
        if RESUME_MAY_DIFFER.contains(&k.as_str()) {
            continue;
        }
        let before = recorded.get(k).cloned().unwrap_or(serde_json::Value::Null);
        if &before != v {
            differ.push(format!("--{k} (the run had {before}, now {v})"));
        }
    }
    if !differ.is_empty() {
        anyhow::bail!(
            "invalid setting resume: {} was run with other flags: {}; resume with the run's own flags",
            logdir.display(),
            differ.join(", ")
        );
    }
    Ok(())
}

/// Writes `params.json` into the run's folder (atomically): every flag, the versions, the
/// git commit.
pub fn write_params(args: &Hw1Args, logdir: &Path) -> Result<()> {
    let params =
        serde_json::json!({ "args": args.recorded(), "logdir": logdir, "versions": versions() });
    let params_path = logdir.join("params.json");
    crate::outputs::write_atomic(
        &params_path,
        (serde_json::to_string_pretty(&params)? + "\n").as_bytes(),
    )
    .with_context(|| format!("writing {}", params_path.display()))
}

/// `--exp_name` becomes part of a folder name: one plain component, nothing that escapes
/// `--output_dir`.
pub fn check_exp_name(name: &str) -> Result<()> {
    if name.is_empty()
        || name.contains('/')
        || name.contains('\\')
        || name.contains("..")
        || name.contains('\0')
    {
        anyhow::bail!(
            "invalid setting exp_name: {name:?} must be a plain name (no '/', '\\' or '..'), \
             as it becomes part of the log folder's name"
        );
    }
    Ok(())
}

/// The homework's expert paths (`cs285/policies/experts/Ant.pkl`) resolved through the
/// expert folders when they do not exist as given.
pub fn resolve_expert_files(args: &mut Hw1Args) -> Result<()> {
    for path in [&mut args.expert_policy_file, &mut args.expert_data] {
        *path = crate::resolve_expert_path(path).map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

/// Where a run's stop request comes from.
pub enum Interrupts {
    /// The process's Ctrl-C and SIGTERM (the command line).
    Signals,
    /// A flag the caller sets (the Python package, which keeps Python's own signal handling).
    Flag(Arc<AtomicBool>),
}

/// How a run ended: the exit code the command line gives, and the log folder once made.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub code: i32,
    pub logdir: Option<PathBuf>,
    pub interrupted: bool,
}

/// The command line's run: Ctrl-C and SIGTERM stop it; returns the exit code.
pub fn run(args: Hw1Args) -> Result<i32> {
    run_with(args, Interrupts::Signals).map(|o| o.code)
}

pub fn run_with(args: Hw1Args, interrupts: Interrupts) -> Result<Outcome> {
    run_observed(args, interrupts, None)
}

/// `run_with`, telling `observer` each logged iteration's metrics (`mjil tune`'s reports).
/// Removes a new log folder whose run failed before logging an iteration (a missing video
/// dependency at iteration 0, say): it holds nothing but the run's own set-up, and a folder
/// per failed attempt would only mislead. A folder with a logged row is kept.
fn discard_if_no_iteration(logdir: &Path) {
    let rows = std::fs::read_to_string(logdir.join("metrics.csv")).map_or(0, |t| t.lines().count());
    if rows <= 1 {
        let _ = std::fs::remove_dir_all(logdir);
    }
}

pub fn run_observed(
    mut args: Hw1Args,
    interrupts: Interrupts,
    observer: Option<Observer<'_>>,
) -> Result<Outcome> {
    if args.no_gpu || args.which_gpu != 0 {
        eprintln!(
            "note: --no_gpu/--which_gpu are accepted for CS285 compatibility; mjil runs on the CPU"
        );
    }
    check_exp_name(&args.exp_name)?;
    // Flags first (cheap, and what a typo most often is), then the files.
    Inputs::check_config(&train_config(&args, PathBuf::new(), false))?;
    resolve_expert_files(&mut args)?;
    if let Some(dir) = &args.resume {
        check_resume(&args, dir)?;
    }
    let (signals, stop) = match interrupts {
        Interrupts::Signals => {
            let s = Signals::install()?;
            let stop = s.stop.clone();
            (Some(s), stop)
        }
        Interrupts::Flag(stop) => (None, stop),
    };
    // Everything is read and checked before the log folder exists: bad input leaves nothing
    // behind, and a signal meanwhile ends the process at once.
    let mut cfg = train_config(&args, PathBuf::new(), true);
    let inputs = Inputs::load(&cfg)?;
    for w in &inputs.warnings {
        eprintln!("{w}");
    }
    let ep_len = args.ep_len.unwrap_or(crate::env::MAX_EPISODE_STEPS);
    if args.video_log_freq > 0 {
        let iterations = (0..args.n_iter as i64)
            .filter(|i| i % args.video_log_freq == 0)
            .count();
        // Up to two rollouts of ep_len frames each, at about 85 frames/s on one core
        // (docs/benchmarks.md, `./scripts/bench render`).
        let frames = iterations * crate::il::MAX_NVIDEO * ep_len;
        eprintln!(
            "videos: {iterations} video iteration(s), up to {frames} frames, about {:.0} s on \
             a CPU; --video_log_freq -1 turns them off",
            frames as f64 / 85.0
        );
    }
    if args.eval_batch_size <= ep_len {
        eprintln!(
            "warning: --eval_batch_size {} <= ep_len {ep_len}: each evaluation may be a single \
             rollout (Eval_StdReturn 0.0; Eval_NumRollouts says how many); use --eval_batch_size \
             {} for at least 5",
            args.eval_batch_size,
            5 * ep_len
        );
    }
    let logdir = match &args.resume {
        Some(dir) => dir.clone(),
        None => match &args.logdir {
            Some(dir) => {
                if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
                    std::fs::create_dir_all(parent)
                        .with_context(|| format!("--logdir: creating {}", parent.display()))?;
                }
                std::fs::create_dir(dir).with_context(|| {
                    format!(
                        "--logdir {}: must be a folder that does not exist yet",
                        dir.display()
                    )
                })?;
                dir.clone()
            }
            None => {
                let name = logdir_name(args.do_dagger, &args.exp_name, &args.env_name);
                crate::outputs::create_dir_exclusive(&args.output_dir, &name)?
            }
        },
    };
    if let Some(s) = &signals {
        s.outputs_started();
    }
    cfg.logdir = logdir.clone();
    if args.resume.is_none() {
        write_params(&args, &logdir)?;
    }
    console::line(&format!(
        "########################\nlogging outputs to  {}\n########################",
        logdir.display()
    ));
    let run = Trainer::new(&cfg, inputs, &stop).and_then(|trainer| match observer {
        Some(o) => trainer.observed(o).run(),
        None => trainer.run(),
    });
    let summary = match run {
        Ok(summary) => summary,
        Err(e) => {
            if args.resume.is_none() {
                discard_if_no_iteration(&logdir);
            }
            return Err(e.into());
        }
    };
    let outcome = |code: i32| Outcome {
        code,
        logdir: Some(logdir.clone()),
        interrupted: summary.interrupted,
    };
    {
        // Both are CPU time (the stepping threads' and the process's), so the share is <= 100%.
        let cpu = cpu_time::ProcessTime::now().as_duration().as_secs_f64();
        let share = summary.physics_seconds / cpu;
        console::line(&format!(
            "MuJoCo stepping: {:.2} s of {:.2} s process CPU time ({:.1}%); outside it: {:.1}%",
            summary.physics_seconds,
            cpu,
            100.0 * share,
            100.0 * (1.0 - share)
        ));
    }
    if console::closed() {
        // `run_hw1 ... | head`: the reader is gone; stop as a closed pipe stops a Unix tool
        // (128 + SIGPIPE), quietly, with every file valid.
        return Ok(outcome(141));
    }
    if summary.video_frames > 0 {
        console::line(&format!(
            "video logging: {} frames in {:.1} s wall ({:.1} frames/s, GL probe included; the \
             render workers' CPU time is not in the process time above)",
            summary.video_frames,
            summary.video_seconds,
            summary.video_frames as f64 / summary.video_seconds
        ));
    }
    if summary.interrupted {
        eprintln!(
            "stopped by {} after {} complete iteration(s); every file in {} is valid",
            signals.as_ref().map_or("a stop request", |s| s.name()),
            summary.iterations_done,
            logdir.display()
        );
        return Ok(outcome(signals.as_ref().map_or(130, |s| s.exit_code())));
    }
    Ok(outcome(0))
}
