//! Soft actor-critic as an `Algorithm` of the experiment core, reading top to bottom as
//! CleanRL's `sac_continuous_action.py`: uniform random actions until `learning_starts`, then
//! the actor's samples; every transition into the replay buffer (terminations cut the
//! bootstrap, truncations do not); one update per step after `learning_starts`; an evaluation
//! of the deterministic policy every `eval_freq` steps, one metrics.csv row each.
mod evaluation;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::actor::ActorPass;
use super::bc::clone_expert;
use super::checkpoint::{self, Chunks, LoopState};
use super::config::SacConfig;
use super::inputs::SacInputs;
use super::replay::{Sample, TransitionReplay};
use super::update::{Agent, Losses, RngNoise, normals};
use crate::env::{Env, EnvOptions, EnvSpec};
use crate::error::{Error, Result};
use crate::exp::{Algorithm, Observer, Place, RunDir, RunSummary, Setting};
use crate::il::video::{MAX_NVIDEO, VideoRecorder};
use crate::il::{Roller, derive_seed};
use crate::log::{EventWriter, MetricsCsv};

use evaluation::progress_bar;

/// Seed streams derived from the one run seed.
const STREAM_INIT: u64 = 1;
const STREAM_EXPLORE: u64 = 2;
const STREAM_BATCH: u64 = 3;
const STREAM_UPDATE: u64 = 4;
const STREAM_RESET: u64 = 5;
const STREAM_BC: u64 = 6;
const STREAM_VIDEO: u64 = 10_000;
const STREAM_EVAL: u64 = 1000;

/// metrics.csv's columns after `itr` (the evaluation's index).
pub const COLUMNS: [&str; 16] = [
    "Train_EnvstepsSoFar",
    "Eval_AverageReturn",
    "Eval_StdReturn",
    "Eval_MaxReturn",
    "Eval_MinReturn",
    "Eval_NumRollouts",
    "Train_AverageReturn",
    "Train_NumEpisodes",
    "qf1_loss",
    "qf2_loss",
    "qf1_values",
    "qf2_values",
    "actor_loss",
    "alpha_loss",
    "alpha",
    "TimeSinceStart",
];

/// CleanRL's SAC.
pub struct Sac;

impl Algorithm for Sac {
    type Config = SacConfig;
    type Inputs = SacInputs;

    const NAME: &'static str = "sac";
    const ABOUT: &'static str =
        "Soft actor-critic (CleanRL's sac_continuous_action.py) on a MuJoCo env";

    fn settings() -> &'static [Setting] {
        SacConfig::SETTINGS
    }

    fn command() -> &'static str {
        "mjil sac"
    }

    fn columns() -> &'static [&'static str] {
        &COLUMNS
    }

    fn env_name(cfg: &SacConfig) -> &str {
        &cfg.env_name
    }

    fn iterations(cfg: &SacConfig) -> usize {
        rows_after(cfg, cfg.total_timesteps)
    }

    fn method(_cfg: &SacConfig) -> &'static str {
        "SAC"
    }

    fn place(cfg: &SacConfig) -> Place<'_> {
        Place {
            resume: cfg.resume.as_deref(),
            logdir: cfg.logdir.as_deref(),
            output_dir: &cfg.output_dir,
        }
    }

    fn set_resume(cfg: &mut SacConfig, dir: PathBuf) {
        cfg.resume = Some(dir);
        cfg.logdir = None;
    }

    fn validate(cfg: &SacConfig) -> Result<()> {
        cfg.validate()
    }

    fn input_files(cfg: &SacConfig) -> Vec<PathBuf> {
        cfg.init_policy
            .iter()
            .chain(&cfg.bc_data)
            .cloned()
            .collect()
    }

    fn resolve_paths(cfg: &mut SacConfig) -> Result<()> {
        // Absolute: params.json must name the inputs wherever a rerun or resume starts.
        for p in cfg.init_policy.iter_mut().chain(cfg.bc_data.iter_mut()) {
            *p = std::path::absolute(&*p).map_err(|e| Error::io(&*p, e))?;
        }
        Ok(())
    }

    fn record(cfg: &SacConfig) -> serde_json::Value {
        serde_json::to_value(cfg).expect("a config serializes")
    }

    fn load(cfg: &SacConfig) -> Result<(SacInputs, Vec<String>)> {
        SacInputs::load(cfg)
    }

    fn folder_name(cfg: &SacConfig) -> String {
        let stamp = chrono::Local::now().format("%d-%m-%Y_%H-%M-%S");
        format!("sac_{}_{stamp}", cfg.env_name)
    }

    fn train(
        cfg: &SacConfig,
        inputs: SacInputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary> {
        Run::new(cfg, inputs, dir, stop, observer)?.run()
    }
}

/// One run's state.
struct Run<'a> {
    cfg: &'a SacConfig,
    stop: &'a AtomicBool,
    observer: Option<Observer<'a>>,
    spec: EnvSpec,
    env: Box<dyn Env>,
    eval: Roller,
    agent: Agent,
    replay: TransitionReplay,
    sample: Sample,
    rng_explore: Pcg64,
    rng_batch: Pcg64,
    rng_update: Pcg64,
    csv: MetricsCsv,
    events: EventWriter,
    start: Instant,
    /// Returns of the episodes finished since the last row, and of the one under way.
    episode_returns: Vec<f64>,
    episode_return: f64,
    /// Env steps taken (by this process and, resumed, the stopped one).
    steps_done: usize,
    /// The replay chunks the checkpoint has written.
    chunks: Chunks,
    /// The observation a step acts on (a buffer kept between steps).
    obs: Vec<f64>,
    /// The run had finished all its steps before this process (a resume of a done run).
    finished: bool,
    losses: Losses,
    logdir: PathBuf,
    /// Steps, steps/s and the last evaluation (drawn only on a terminal).
    progress: indicatif::ProgressBar,
    /// Draws the videos (`--video_log_freq`).
    recorder: Option<VideoRecorder>,
    verbose: bool,
}

impl<'a> Run<'a> {
    fn new(
        cfg: &'a SacConfig,
        inputs: SacInputs,
        dir: &RunDir,
        stop: &'a AtomicBool,
        observer: Option<Observer<'a>>,
    ) -> Result<Run<'a>> {
        let spec = inputs.env.spec().clone();
        let mut rng_init = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_INIT, 0));
        let mut agent = Agent::new(
            cfg,
            spec.obs_dim,
            &spec.action_low,
            &spec.action_high,
            &mut rng_init,
        );
        // After the fresh draws, so the critics are those of a run from scratch.
        if let Some(actor) = inputs.init_actor {
            agent.actor = actor;
        }

        // Made before any work, so a machine without GL fails at once with what to install.
        let recorder = if cfg.video_log_freq > 0 {
            let settings = cfg.video_settings();
            let options = EnvOptions::default();
            Some(VideoRecorder::new(&spec, &options, settings, MAX_NVIDEO)?)
        } else {
            None
        };
        let stream = |s| Pcg64::seed_from_u64(derive_seed(cfg.seed, s, 0));
        let replay = TransitionReplay::new(spec.obs_dim, spec.act_dim, cfg.buffer_size);
        let finished = dir.resume && crate::il::checkpoint::finished(&dir.logdir)?.is_some();
        let loaded = if dir.resume && !finished {
            checkpoint::load(&dir.logdir, agent.clone(), replay.clone())?
        } else {
            None
        };
        // A fresh start clones the expert first (a resume has the cloned actor, trained on).
        if let Some(data) = inputs
            .bc_data
            .as_ref()
            .filter(|_| loaded.is_none() && !finished)
        {
            let mut rng = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_BC, 0));
            let (steps, batch, lr) = (cfg.bc_steps, cfg.batch_size, cfg.policy_lr);
            let loss = clone_expert(&mut agent.actor, data, steps, batch, lr, &mut rng);
            if dir.verbose {
                let line = format!("bc_data: cloned, the last minibatch's MSE {loss:.6}");
                crate::log::console::line(&line);
            }
        }
        // A finished run keeps every row: its steps were all done.
        let steps_done = match &loaded {
            Some(l) => l.state.steps_done,
            None if finished => cfg.total_timesteps,
            None => 0,
        };
        let csv_path = dir.logdir.join("metrics.csv");
        let csv = if dir.resume {
            MetricsCsv::resume(&csv_path, &COLUMNS, rows_after(cfg, steps_done))?
        } else {
            MetricsCsv::create(&csv_path, &COLUMNS)?
        };
        let mut run = Run {
            cfg,
            stop,
            observer,
            replay,
            spec,
            env: inputs.env,
            eval: inputs.eval,
            agent,
            sample: Sample::default(),
            rng_explore: stream(STREAM_EXPLORE),
            rng_batch: stream(STREAM_BATCH),
            rng_update: stream(STREAM_UPDATE),
            csv,
            events: EventWriter::create(&dir.logdir)?,
            start: Instant::now(),
            episode_returns: Vec::new(),
            episode_return: 0.0,
            steps_done,
            chunks: Chunks::default(),
            obs: Vec::new(),
            finished,
            losses: Losses::default(),
            logdir: dir.logdir.clone(),
            progress: progress_bar(dir.verbose, cfg.total_timesteps as u64),
            recorder,
            verbose: dir.verbose,
        };
        match loaded {
            Some(l) => run.restore(l)?,
            None if !finished => {
                run.env.reset(Some(derive_seed(cfg.seed, STREAM_RESET, 0)));
            }
            None => {}
        }
        Ok(run)
    }

    /// Continues from a checkpoint.
    fn restore(&mut self, l: checkpoint::Loaded) -> Result<()> {
        let s = l.state;
        self.env.restore(&s.env)?;
        self.agent = l.agent;
        self.replay = l.replay;
        self.chunks = l.chunks;
        self.rng_explore = s.rng_explore;
        self.rng_batch = s.rng_batch;
        self.rng_update = s.rng_update;
        self.episode_return = s.episode_return;
        self.episode_returns = s.episode_returns;
        self.losses = s.losses;
        self.steps_done = s.steps_done;
        self.start = Instant::now()
            .checked_sub(std::time::Duration::from_secs_f64(s.seconds.max(0.0)))
            .unwrap_or_else(Instant::now);
        Ok(())
    }

    /// What the checkpoint keeps besides the agent and the buffer.
    fn loop_state(&self) -> LoopState {
        LoopState {
            steps_done: self.steps_done,
            rng_explore: self.rng_explore.clone(),
            rng_batch: self.rng_batch.clone(),
            rng_update: self.rng_update.clone(),
            env: self.env.state(),
            episode_return: self.episode_return,
            episode_returns: self.episode_returns.clone(),
            losses: self.losses,
            seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// CleanRL's loop, one env step per iteration.
    fn run(mut self) -> Result<RunSummary> {
        let cfg = self.cfg;
        let mut summary = RunSummary {
            iterations_done: rows_after(cfg, self.steps_done),
            ..RunSummary::default()
        };
        if self.finished {
            self.say(format!(
                "{} finished all {} steps already",
                self.logdir.display(),
                cfg.total_timesteps
            ));
            return Ok(summary);
        }
        if self.steps_done > 0 {
            self.say(format!(
                "resuming {}: {} of {} steps were done",
                self.logdir.display(),
                self.steps_done,
                cfg.total_timesteps
            ));
        }
        self.progress.set_position(self.steps_done as u64);
        for global_step in self.steps_done..cfg.total_timesteps {
            if self.stop.load(Ordering::Relaxed) || crate::log::console::closed() {
                summary.interrupted = true;
                break;
            }
            self.step(global_step)?;
            let steps = global_step + 1;
            self.steps_done = steps;
            self.progress.set_position(steps as u64);
            if steps.is_multiple_of(cfg.eval_freq) || steps == cfg.total_timesteps {
                match self.log(rows_after(cfg, steps) - 1, steps) {
                    Ok(row) => {
                        summary.iterations_done = rows_after(cfg, steps);
                        summary.last_metrics = Some(row);
                    }
                    Err(Error::Interrupted) => {
                        summary.interrupted = true;
                        break;
                    }
                    Err(e) => return Err(e),
                }
            }
        }
        self.progress.finish_and_clear();
        self.events.flush()?;
        if !summary.interrupted && self.steps_done == cfg.total_timesteps {
            crate::il::checkpoint::finish(&self.logdir, cfg.total_timesteps)?;
        }
        summary.physics_seconds = self.env.physics_seconds() + self.eval.physics_seconds();
        Ok(summary)
    }

    /// Env step `global_step`: act, store the transition, and one update after
    /// `learning_starts`.
    fn step(&mut self, global_step: usize) -> Result<()> {
        let cfg = self.cfg;
        // The observation before the step, in a buffer the run keeps (no copy per step).
        let mut obs = std::mem::take(&mut self.obs);
        obs.clear();
        obs.extend_from_slice(self.env.obs());
        let action = self.act(global_step, &obs);
        let step = self.env.step_f32(&action)?;
        let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
        // The next observation as the env gave it, the final one of a truncated episode
        // included (CleanRL's `real_next_obs`).
        self.replay.add(&obs, step.obs, &action, reward, terminated);
        self.obs = obs;
        self.episode_return += reward;
        if terminated || truncated {
            self.episode_returns.push(self.episode_return);
            self.episode_return = 0.0;
            self.env.reset(None);
        }
        if global_step > cfg.learning_starts {
            self.replay
                .sample_into(cfg.batch_size, &mut self.rng_batch, &mut self.sample);
            let l = self.agent.update(
                cfg,
                global_step,
                &self.sample.batch(),
                &mut RngNoise(&mut self.rng_update),
            );
            // The actor and α are updated every policy_frequency steps: a row shows their
            // last losses.
            self.losses = Losses {
                actor_loss: l.actor_loss.or(self.losses.actor_loss),
                alpha_loss: l.alpha_loss.or(self.losses.alpha_loss),
                ..l
            };
        }
        Ok(())
    }

    /// A line of the run's log (stdout, above the progress bar).
    fn say(&self, line: String) {
        self.progress.suspend(|| crate::log::console::line(&line));
    }

    /// Uniform random actions until `learning_starts`, then the actor's sample.
    fn act(&mut self, global_step: usize, obs: &[f64]) -> Vec<f32> {
        let spec = &self.spec;
        if global_step < self.cfg.learning_starts {
            return (0..spec.act_dim)
                .map(|j| {
                    let (lo, hi) = (spec.action_low[j], spec.action_high[j]);
                    (lo + (hi - lo) * self.rng_explore.random::<f64>()) as f32
                })
                .collect();
        }
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let mut eps = Vec::new();
        normals(&mut self.rng_explore, spec.act_dim, &mut eps);
        let mut pass = ActorPass::default();
        self.agent.actor.sample(&x, 1, &eps, &mut pass);
        pass.action
    }
}

/// metrics.csv's rows after `steps` env steps: one per `eval_freq` steps, and one more at the
/// end after a `total_timesteps` that is no multiple of it. Row `itr` (0-based, as run_hw1's
/// iterations) is the evaluation after `(itr + 1) · eval_freq` steps.
fn rows_after(cfg: &SacConfig, steps: usize) -> usize {
    steps.div_ceil(cfg.eval_freq)
}
