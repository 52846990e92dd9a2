//! The BC/DAgger loop of CS285 hw1 (`run_training_loop`), top to bottom: from the checked
//! inputs (`inputs.rs`), per iteration collect (DAgger), relabel with the expert, train on
//! minibatches from the replay buffer, evaluate, log.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::buffer::ReplayBuffer;
use super::inputs::{Inputs, MAX_THREADS};
use super::paths::{Trajectory, save_paths};
use super::rollout::{Actor, Batch, derive_seed};
use super::video::{MAX_NVIDEO, VideoRecorder, VideoSettings, log_eval_videos};
use crate::env::EnvOptions;
use crate::error::{Error, Result};
use crate::log::{EventWriter, MetricsCsv, compute_metrics};
use crate::nn::{Adam, Loss, Mlp, Workspace, save_policy};

/// Seed streams derived from the one run seed.
const STREAM_INIT: u64 = 1;
const STREAM_MINIBATCH: u64 = 2;
const STREAM_COLLECT: u64 = 100;
const STREAM_EVAL: u64 = 1000;
const STREAM_VIDEO: u64 = 10_000;
pub(crate) const STREAM_EXPERT_CHECK: u64 = 20_000;

/// Everything a run needs, with CS285's names.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrainConfig {
    pub expert_policy_file: PathBuf,
    pub expert_data: PathBuf,
    pub env_name: String,
    pub do_dagger: bool,
    pub ep_len: Option<usize>,
    pub num_agent_train_steps_per_iter: usize,
    pub n_iter: usize,
    pub batch_size: usize,
    pub eval_batch_size: usize,
    pub train_batch_size: usize,
    pub n_layers: usize,
    pub size: usize,
    pub learning_rate: f64,
    pub scalar_log_freq: i64,
    /// Videos at iterations where `itr % video_log_freq == 0`; -1 never.
    pub video_log_freq: i64,
    pub video: VideoSettings,
    pub max_replay_buffer_size: usize,
    pub save_params: bool,
    /// Write dagger_data.pkl (the aggregated DAgger dataset) after every iteration.
    pub save_dagger_data: bool,
    pub seed: u64,
    pub loss: Loss,
    pub dagger_beta: f64,
    pub dagger_beta_decay: f64,
    /// Use expert data even when its transitions do not follow this env's physics.
    pub allow_env_mismatch: bool,
    pub num_threads: usize,
    pub logdir: PathBuf,
    /// Print CS285's per-iteration log to stdout and show progress bars.
    #[serde(skip)]
    pub verbose: bool,
}

/// What a finished (or interrupted) run leaves.
#[derive(Debug, Clone)]
pub struct RunSummary {
    pub iterations_done: usize,
    pub interrupted: bool,
    pub last_metrics: Vec<(&'static str, f64)>,
    /// CPU seconds inside MuJoCo's stepping, summed over the rollout threads.
    pub physics_seconds: f64,
    /// Wall seconds spent recording, drawing and encoding videos (with the GL probe).
    pub video_seconds: f64,
    pub video_frames: usize,
}

impl TrainConfig {
    /// CS285's argument rules: BC is one iteration, DAgger more than one; sizes positive.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(Error::Config {
                name: name.into(),
                message,
            })
        };
        if self.do_dagger && self.n_iter <= 1 {
            return bad(
                "n_iter",
                format!("DAgger needs n_iter > 1 (got {})", self.n_iter),
            );
        }
        if !self.do_dagger && self.n_iter != 1 {
            return bad(
                "n_iter",
                format!(
                    "behaviour cloning needs n_iter == 1 (got {}); add --do_dagger for more",
                    self.n_iter
                ),
            );
        }
        for (name, v) in [
            (
                "num_agent_train_steps_per_iter",
                self.num_agent_train_steps_per_iter,
            ),
            ("batch_size", self.batch_size),
            ("eval_batch_size", self.eval_batch_size),
            ("train_batch_size", self.train_batch_size),
            ("size", self.size),
            ("max_replay_buffer_size", self.max_replay_buffer_size),
            ("num_threads", self.num_threads),
        ] {
            if v == 0 {
                return bad(name, "must be positive (got 0)".into());
            }
        }
        if !crate::env::ENV_IDS.contains(&self.env_name.as_str()) {
            return Err(Error::UnknownEnv {
                id: self.env_name.clone(),
                known: crate::env::ENV_IDS.join(", "),
            });
        }
        if self.num_threads > MAX_THREADS {
            return bad(
                "num_threads",
                format!(
                    "must be at most {MAX_THREADS} (got {}); each thread steps its own env",
                    self.num_threads
                ),
            );
        }
        if self.scalar_log_freq <= 0 {
            return bad(
                "scalar_log_freq",
                format!("must be positive (got {})", self.scalar_log_freq),
            );
        }
        if self.video_log_freq == 0 || self.video_log_freq < -1 {
            return bad(
                "video_log_freq",
                format!(
                    "must be positive, or -1 for no videos (got {})",
                    self.video_log_freq
                ),
            );
        }
        if self.ep_len == Some(0) {
            return bad("ep_len", "must be positive (got 0)".into());
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return bad(
                "learning_rate",
                format!("must be a positive number (got {})", self.learning_rate),
            );
        }
        if !(0.0..=1.0).contains(&self.dagger_beta)
            || !(0.0..=1.0).contains(&self.dagger_beta_decay)
        {
            return bad(
                "dagger_beta",
                format!(
                    "beta {} and decay {} must lie in [0, 1]",
                    self.dagger_beta, self.dagger_beta_decay
                ),
            );
        }
        Ok(())
    }
}

/// The progress bar of a run's phases (`what`: train, collect, eval, render); hidden unless
/// `verbose`, and indicatif draws nothing when stderr is not a terminal.
pub fn progress_bar(verbose: bool, len: u64, what: &str) -> ProgressBar {
    if !verbose {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{msg:>10} [{bar:30}] {pos}/{len} {per_sec}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// A stop was asked for: a signal, or stdout closed under a verbose run (`| head`).
fn interrupted(stop: &AtomicBool) -> Result<()> {
    if stop.load(Ordering::Relaxed) || crate::log::console::closed() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}

/// Runs BC (n_iter = 1) or DAgger on loaded `inputs`; writes metrics.csv, TensorBoard events,
/// policies and the DAgger dataset into `cfg.logdir`, a folder the caller made for this run.
/// `stop` (set by Ctrl-C or SIGTERM) ends the run after the current step.
pub fn run_training_loop(
    cfg: &TrainConfig,
    inputs: Inputs,
    stop: &AtomicBool,
) -> Result<RunSummary> {
    cfg.validate()?;
    let say = |s: String| {
        if cfg.verbose {
            crate::log::console::line(&s);
        }
    };
    let options = EnvOptions::with_max_episode_steps(cfg.ep_len);
    let Inputs {
        mut roller,
        expert,
        expert_paths,
        ..
    } = inputs;
    let mut expert_paths = Some(expert_paths);
    let spec = roller.env().spec().clone();
    let ep_len = spec.max_episode_steps;

    // Made before any work, so a machine without GL fails at once with what to install.
    let video_start = Instant::now();
    let mut recorder = if cfg.video_log_freq > 0 {
        Some(VideoRecorder::new(&spec, &options, cfg.video, MAX_NVIDEO)?)
    } else {
        None
    };
    let mut video_time = video_start.elapsed();
    let mut video_frames = 0;
    let mut rng_init = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_INIT, 0));
    let mut rng_batch = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_MINIBATCH, 0));
    let mut policy = Mlp::new(
        spec.obs_dim,
        spec.act_dim,
        cfg.n_layers,
        cfg.size,
        &mut rng_init,
    );
    let mut adam = Adam::new(cfg.learning_rate);
    let mut ws = Workspace::default();
    let mut buffer = ReplayBuffer::new(spec.obs_dim, spec.act_dim, cfg.max_replay_buffer_size);

    let mut csv = MetricsCsv::create(&cfg.logdir.join("metrics.csv"))?;
    let mut events = EventWriter::create(&cfg.logdir)?;
    let mut all_paths: Vec<Trajectory> = Vec::new();
    let mut total_envsteps = 0usize;
    let mut initial_return = f64::NAN;
    let mut summary = RunSummary {
        iterations_done: 0,
        interrupted: false,
        last_metrics: vec![],
        physics_seconds: 0.0,
        video_seconds: 0.0,
        video_frames: 0,
    };
    let start = Instant::now();
    let (mut ob_batch, mut ac_batch) = (Vec::new(), Vec::new());
    // The next iteration's DAgger paths, when they were collected alongside this one's eval.
    let mut collected_early: Option<Vec<Trajectory>> = None;
    let beta_at = |itr: usize| cfg.dagger_beta * cfg.dagger_beta_decay.powi(itr as i32 - 1);

    for itr in 0..cfg.n_iter {
        say(format!("\n\n********** Iteration {itr} ************"));
        let step = (|| -> Result<Vec<(&'static str, f64)>> {
            // 1. Data: the expert's paths at iteration 0, then the current policy's (DAgger).
            let (mut paths, envsteps) = if itr == 0 {
                say("\nLoading expert data...".into());
                (expert_paths.take().unwrap_or_default(), 0)
            } else {
                say("\nCollecting data to be used for training...".into());
                let paths = match collected_early.take() {
                    Some(paths) => paths,
                    None => {
                        let actor = Actor {
                            learner: &policy,
                            expert: Some(&expert),
                            beta: beta_at(itr),
                            stop: Some(stop),
                        };
                        let stream = STREAM_COLLECT + itr as u64;
                        roller.set_progress(progress_bar(
                            cfg.verbose,
                            cfg.batch_size as u64,
                            "collect",
                        ));
                        let paths = roller.sample_trajectories(
                            &actor,
                            cfg.batch_size,
                            ep_len,
                            cfg.seed,
                            stream,
                        );
                        roller
                            .set_progress(ProgressBar::hidden())
                            .finish_and_clear();
                        paths?
                    }
                };
                let steps = paths.iter().map(|p| p.len()).sum();
                (paths, steps)
            };
            // 2. DAgger: every visited observation is labelled by the expert, in one batch.
            if cfg.do_dagger && itr >= 1 {
                say(
                    "\nRelabelling collected observations with labels from an expert policy..."
                        .into(),
                );
                let obs: Vec<f64> = paths
                    .iter()
                    .flat_map(|p| p.observation.iter().copied())
                    .collect();
                let mut labels = Vec::new();
                expert.act_batch(&obs, spec.obs_dim, &mut labels);
                let mut rows = labels.chunks(spec.act_dim);
                for p in &mut paths {
                    p.action.clear();
                    for _ in 0..p.len() {
                        p.action.extend(
                            rows.next()
                                .expect("one label per observation")
                                .iter()
                                .map(|&a| a as f32 as f64),
                        );
                    }
                }
            }
            total_envsteps += envsteps;
            buffer.add_rollouts(&paths);

            // 3. Train on minibatches of the replay buffer.
            say("\nTraining agent using sampled data from replay buffer...".into());
            let pb = progress_bar(
                cfg.verbose,
                cfg.num_agent_train_steps_per_iter as u64,
                "train",
            );
            let mut last_loss = f64::NAN;
            for _ in 0..cfg.num_agent_train_steps_per_iter {
                interrupted(stop)?;
                buffer.sample_into(
                    cfg.train_batch_size,
                    &mut rng_batch,
                    &mut ob_batch,
                    &mut ac_batch,
                );
                last_loss =
                    policy.train_step(cfg.loss, &ob_batch, &ac_batch, &mut ws, &mut adam) as f64;
                pb.inc(1);
            }
            pb.finish_and_clear();

            // 4. Evaluate and log.
            let mut logs = Vec::new();
            let log_metrics = cfg.scalar_log_freq > 0 && itr as i64 % cfg.scalar_log_freq == 0;
            if log_metrics {
                say("\nBeginning logging procedure...".into());
                say("\nCollecting data for eval...".into());
                // The next iteration collects with this same policy: run its episodes alongside
                // the eval's (each episode keeps its own seed, so the paths are the same).
                let eval_actor = Actor {
                    learner: &policy,
                    expert: None,
                    beta: 0.0,
                    stop: Some(stop),
                };
                let collect_actor = Actor {
                    learner: &policy,
                    expert: Some(&expert),
                    beta: beta_at(itr + 1),
                    stop: Some(stop),
                };
                let mut batches = vec![Batch {
                    actor: &eval_actor,
                    min_timesteps: cfg.eval_batch_size,
                    stream: STREAM_EVAL + itr as u64,
                }];
                if cfg.do_dagger && itr + 1 < cfg.n_iter {
                    batches.push(Batch {
                        actor: &collect_actor,
                        min_timesteps: cfg.batch_size,
                        stream: STREAM_COLLECT + itr as u64 + 1,
                    });
                }
                let steps: usize = batches.iter().map(|b| b.min_timesteps).sum();
                roller.set_progress(progress_bar(cfg.verbose, steps as u64, "eval"));
                let sampled = roller.sample_batches(&batches, ep_len, cfg.seed);
                roller
                    .set_progress(ProgressBar::hidden())
                    .finish_and_clear();
                let mut sampled = sampled?.into_iter();
                let eval_paths = sampled.next().expect("the eval batch");
                collected_early = sampled.next();
                logs = compute_metrics(&paths, &eval_paths);
                if itr == 0 {
                    initial_return = logs
                        .iter()
                        .find(|(k, _)| *k == "Train_AverageReturn")
                        .map_or(f64::NAN, |x| x.1);
                }
                logs.push(("Training Loss", last_loss));
                logs.push(("Train_EnvstepsSoFar", total_envsteps as f64));
                logs.push(("TimeSinceStart", start.elapsed().as_secs_f64()));
                logs.push(("Initial_DataCollection_AverageReturn", initial_return));
                logs.push(("Eval_NumRollouts", eval_paths.len() as f64));
                for (k, v) in &logs {
                    say(format!("{k} : {v:?}"));
                    events.scalar(k, *v, itr as i64)?;
                }
                csv.row(itr, &logs)?;
                events.flush()?;
                say("Done logging...\n\n".into());
            }
            if let Some(recorder) = recorder
                .as_mut()
                .filter(|_| itr as i64 % cfg.video_log_freq == 0)
            {
                say("\nCollecting video rollouts eval".into());
                let video_start = Instant::now();
                let actor = Actor {
                    learner: &policy,
                    expert: None,
                    beta: 0.0,
                    stop: Some(stop),
                };
                let files = log_eval_videos(
                    recorder,
                    roller.env_mut(),
                    &actor,
                    ep_len,
                    cfg.seed,
                    STREAM_VIDEO + itr as u64,
                    &cfg.logdir,
                    itr,
                    &mut events,
                    |n| progress_bar(cfg.verbose, n, "render"),
                )?;
                video_time += video_start.elapsed();
                video_frames += files.iter().map(|f| f.1).sum::<usize>();
                say(format!(
                    "Saved {} eval rollouts as videos ({} ...) and into TensorBoard",
                    files.len(),
                    files[0].0.display()
                ));
            }
            if cfg.save_params {
                save_policy(
                    &cfg.logdir.join(format!("policy_itr_{itr}.safetensors")),
                    &policy,
                    cfg.loss,
                )?;
            }
            if cfg.do_dagger && cfg.save_dagger_data {
                all_paths.extend(paths);
                save_paths(&cfg.logdir.join("dagger_data.pkl"), &all_paths)?;
            }
            Ok(logs)
        })();
        match step {
            Ok(logs) => {
                summary.iterations_done = itr + 1;
                if !logs.is_empty() {
                    summary.last_metrics = logs;
                }
            }
            Err(Error::Interrupted) => {
                summary.interrupted = true;
                break;
            }
            Err(e) => return Err(e),
        }
    }
    events.flush()?;
    write_mujoco_warnings(&cfg.logdir)?;
    summary.physics_seconds = roller.physics_seconds();
    summary.video_seconds = video_time.as_secs_f64();
    summary.video_frames = video_frames;
    Ok(summary)
}

/// `mujoco_warnings.txt` in the log folder: each distinct warning MuJoCo gave and how often.
fn write_mujoco_warnings(logdir: &std::path::Path) -> Result<()> {
    let warnings = mjil_bindings::mujoco::warnings();
    if warnings.is_empty() {
        return Ok(());
    }
    let text: String = warnings
        .iter()
        .map(|w| format!("{} (x{})\n", w.message, w.count))
        .collect();
    crate::outputs::write_atomic(&logdir.join("mujoco_warnings.txt"), text.as_bytes())
}

/// CS285's log folder name: `q1_` (BC) or `q2_` (DAgger), exp name, env, timestamp.
pub fn logdir_name(do_dagger: bool, exp_name: &str, env_name: &str) -> String {
    let prefix = if do_dagger { "q2_" } else { "q1_" };
    let stamp = chrono::Local::now().format("%d-%m-%Y_%H-%M-%S");
    format!("{prefix}{exp_name}_{env_name}_{stamp}")
}
