//! The off-policy loop every algorithm on the SAC learner runs, reading top to bottom as
//! CleanRL's `sac_continuous_action.py`: uniform random actions for `random_steps`, then the
//! actor's samples; every transition into the replay buffer (terminations cut the bootstrap,
//! truncations do not); one learner update per step after `learning_starts`; an evaluation of
//! the deterministic policy every `eval_freq` steps, one metrics.csv row and one checkpoint
//! each. What differs between SAC, SQIL and IQ-Learn is the learner (`rl::learner`).
#[path = "offpolicy_evaluation.rs"]
mod evaluation;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::actor::ActorPass;
use super::checkpoint::{self, Chunks, LoopState};
use super::learner::{Batches, Learner};
use super::replay::TransitionReplay;
use super::update::{RngNoise, normals};
use crate::env::{Env, EnvOptions, EnvSpec};
use crate::error::{Error, Result};
use crate::exp::{Observer, RunDir, RunSummary};
use crate::log::{EventWriter, MetricsCsv};
use crate::run::video::{MAX_NVIDEO, VideoRecorder, VideoSettings};
use crate::run::{Roller, derive_seed};

use evaluation::progress_bar;

/// Seed streams derived from the one run seed.
pub const STREAM_INIT: u64 = 1;
const STREAM_EXPLORE: u64 = 2;
const STREAM_BATCH: u64 = 3;
const STREAM_UPDATE: u64 = 4;
const STREAM_RESET: u64 = 5;
pub const STREAM_BC: u64 = 6;
const STREAM_VIDEO: u64 = 10_000;
const STREAM_EVAL: u64 = 1000;

/// The loop's own settings, taken from an algorithm's config.
#[derive(Debug, Clone)]
pub struct LoopSettings {
    /// The algorithm's name (the progress bar's).
    pub name: &'static str,
    pub total_timesteps: usize,
    /// Steps of uniform random actions before the actor's samples.
    pub random_steps: usize,
    /// Updates start after this step.
    pub learning_starts: usize,
    pub buffer_size: usize,
    pub eval_freq: usize,
    pub eval_episodes: usize,
    pub seed: u64,
    pub save_params: bool,
    /// Videos every N evaluations (-1: never).
    pub video_log_freq: i64,
    pub video: VideoSettings,
    /// Store transitions with DAC's absorbing states (`rl::absorbing`): the buffer's
    /// observations one column wider.
    pub absorbing: bool,
}

/// What the loop reads before the run's folder exists.
pub struct LoopInputs {
    pub env: Box<dyn Env>,
    pub eval: Roller,
    /// The expert's transitions and their paths' average return, for imitation.
    pub expert: Option<(TransitionReplay, f64)>,
}

/// metrics.csv's rows after `steps` env steps: one per `eval_freq` steps, and one more at the
/// end after a `total_timesteps` that is no multiple of it. Row `itr` (0-based, as run_hw1's
/// iterations) is the evaluation after `(itr + 1) · eval_freq` steps.
pub fn rows_after(eval_freq: usize, steps: usize) -> usize {
    steps.div_ceil(eval_freq)
}

/// Trains `learner` into `dir` with the loop's settings.
pub fn train<L: Learner>(
    settings: LoopSettings,
    columns: &'static [&'static str],
    learner: L,
    inputs: LoopInputs,
    dir: &RunDir,
    stop: &AtomicBool,
    observer: Option<Observer<'_>>,
) -> Result<RunSummary> {
    Run::new(settings, columns, learner, inputs, dir, stop, observer)?.run()
}

/// One run's state.
struct Run<'a, L: Learner> {
    cfg: LoopSettings,
    stop: &'a AtomicBool,
    observer: Option<Observer<'a>>,
    spec: EnvSpec,
    env: Box<dyn Env>,
    eval: Roller,
    learner: L,
    replay: TransitionReplay,
    expert: Option<(TransitionReplay, f64)>,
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
    logdir: PathBuf,
    /// The run's folder, held open: every file goes through it.
    folder: std::sync::Arc<crate::folder::Folder>,
    /// Steps, steps/s and the last evaluation (drawn only on a terminal).
    progress: indicatif::ProgressBar,
    /// Draws the videos (`--video_log_freq`).
    recorder: Option<VideoRecorder>,
    verbose: bool,
}

impl<'a, L: Learner> Run<'a, L> {
    fn new(
        cfg: LoopSettings,
        columns: &'static [&'static str],
        mut learner: L,
        inputs: LoopInputs,
        dir: &RunDir,
        stop: &'a AtomicBool,
        observer: Option<Observer<'a>>,
    ) -> Result<Run<'a, L>> {
        let spec = inputs.env.spec().clone();
        // Made before any work, so a machine without GL fails at once with what to install.
        let recorder = if cfg.video_log_freq > 0 {
            let options = EnvOptions::default();
            Some(VideoRecorder::new(&spec, &options, cfg.video, MAX_NVIDEO)?)
        } else {
            None
        };
        let stream = |s| Pcg64::seed_from_u64(derive_seed(cfg.seed, s, 0));
        let width = spec.obs_dim + cfg.absorbing as usize;
        let replay = TransitionReplay::new(width, spec.act_dim, cfg.buffer_size);
        let rows = rows_after(cfg.eval_freq, cfg.total_timesteps);
        let finished = dir.resume
            && crate::run::markers::finished_run(&dir.folder, cfg.total_timesteps, rows)?;
        let loaded = if dir.resume && !finished {
            checkpoint::load(&dir.folder, &mut learner, replay.clone())?
        } else {
            None
        };
        // A fresh start clones the expert first (a resume has the cloned actor, trained on).
        let line = (loaded.is_none() && !finished).then(|| learner.fresh_start());
        if let Some(line) = line.flatten().filter(|_| dir.verbose) {
            crate::log::console::line(&line);
        }
        // A finished run keeps every row: its steps were all done.
        let steps_done = match &loaded {
            Some(l) => l.state.steps_done,
            None if finished => cfg.total_timesteps,
            None => 0,
        };
        let csv = if dir.resume {
            MetricsCsv::resume(&dir.folder, columns, rows_after(cfg.eval_freq, steps_done))?
        } else {
            MetricsCsv::create(&dir.folder, columns)?
        };
        let mut run = Run {
            stop,
            observer,
            replay,
            expert: inputs.expert,
            spec,
            env: inputs.env,
            eval: inputs.eval,
            learner,
            rng_explore: stream(STREAM_EXPLORE),
            rng_batch: stream(STREAM_BATCH),
            rng_update: stream(STREAM_UPDATE),
            csv,
            events: EventWriter::create(dir.folder.clone())?,
            start: Instant::now(),
            episode_returns: Vec::new(),
            episode_return: 0.0,
            steps_done,
            chunks: Chunks::default(),
            obs: Vec::new(),
            finished,
            logdir: dir.logdir.clone(),
            folder: dir.folder.clone(),
            progress: progress_bar(cfg.name, dir.verbose, cfg.total_timesteps as u64),
            recorder,
            verbose: dir.verbose,
            cfg,
        };
        match loaded {
            Some(l) => run.restore(l)?,
            None if !finished => {
                run.env
                    .reset(Some(derive_seed(run.cfg.seed, STREAM_RESET, 0)));
            }
            None => {}
        }
        Ok(run)
    }

    /// Continues from a checkpoint.
    fn restore(&mut self, l: checkpoint::Loaded) -> Result<()> {
        let s = l.state;
        self.env.restore(&s.env)?;
        self.replay = l.replay;
        self.chunks = l.chunks;
        self.rng_explore = s.rng_explore;
        self.rng_batch = s.rng_batch;
        self.rng_update = s.rng_update;
        self.episode_return = s.episode_return;
        self.episode_returns = s.episode_returns;
        self.steps_done = s.steps_done;
        self.start = Instant::now()
            .checked_sub(std::time::Duration::from_secs_f64(s.seconds.max(0.0)))
            .unwrap_or_else(Instant::now);
        Ok(())
    }

    /// What the checkpoint keeps besides the learner and the buffer.
    fn loop_state(&self) -> LoopState {
        LoopState {
            steps_done: self.steps_done,
            transitions: Some(self.replay.total()),
            rng_explore: self.rng_explore.clone(),
            rng_batch: self.rng_batch.clone(),
            rng_update: self.rng_update.clone(),
            env: self.env.state(),
            episode_return: self.episode_return,
            episode_returns: self.episode_returns.clone(),
            seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// CleanRL's loop, one env step per iteration.
    fn run(mut self) -> Result<RunSummary> {
        let total = self.cfg.total_timesteps;
        let rows = |steps| rows_after(self.cfg.eval_freq, steps);
        let mut summary = RunSummary {
            iterations_done: rows(self.steps_done),
            ..RunSummary::default()
        };
        if self.finished {
            self.say(format!(
                "{} finished all {total} steps already",
                self.logdir.display()
            ));
            return Ok(summary);
        }
        if self.steps_done > 0 {
            self.say(format!(
                "resuming {}: {} of {total} steps were done",
                self.logdir.display(),
                self.steps_done,
            ));
        }
        self.progress.set_position(self.steps_done as u64);
        for global_step in self.steps_done..total {
            if self.stop.load(Ordering::Relaxed) || crate::log::console::closed() {
                summary.interrupted = true;
                break;
            }
            self.step(global_step)?;
            let steps = global_step + 1;
            self.steps_done = steps;
            self.progress.set_position(steps as u64);
            if steps.is_multiple_of(self.cfg.eval_freq) || steps == total {
                match self.log(rows_after(self.cfg.eval_freq, steps) - 1, steps) {
                    Ok(row) => {
                        summary.iterations_done = rows_after(self.cfg.eval_freq, steps);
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
        if !summary.interrupted && self.steps_done == total {
            crate::run::markers::finish(&self.folder, total)?;
        }
        summary.physics_seconds = self.env.physics_seconds() + self.eval.physics_seconds();
        Ok(summary)
    }

    /// Env step `global_step`: act, store the transition, and one update after
    /// `learning_starts`.
    fn step(&mut self, global_step: usize) -> Result<()> {
        // The observation before the step, in a buffer the run keeps (no copy per step).
        let mut obs = std::mem::take(&mut self.obs);
        obs.clear();
        obs.extend_from_slice(self.env.obs());
        let action = self.act(global_step, &obs);
        let step = self.env.step_f32(&action)?;
        let (reward, terminated, truncated) = (step.reward, step.terminated, step.truncated);
        // The next observation as the env gave it, the final one of a truncated episode
        // included (CleanRL's `real_next_obs`).
        if self.cfg.absorbing {
            super::absorbing::add(
                &mut self.replay,
                &obs,
                step.obs,
                &action,
                reward,
                terminated,
            );
        } else {
            self.replay.add(&obs, step.obs, &action, reward, terminated);
        }
        self.obs = obs;
        self.episode_return += reward;
        if terminated || truncated {
            self.episode_returns.push(self.episode_return);
            self.episode_return = 0.0;
            self.env.reset(None);
        }
        if global_step > self.cfg.learning_starts {
            let batches = Batches {
                online: &self.replay,
                expert: self.expert.as_ref().map(|(r, _)| r),
                rng: &mut self.rng_batch,
            };
            self.learner
                .update(global_step, batches, &mut RngNoise(&mut self.rng_update));
        }
        Ok(())
    }

    /// A line of the run's log (stdout, above the progress bar).
    fn say(&self, line: String) {
        self.progress.suspend(|| crate::log::console::line(&line));
    }

    /// Uniform random actions for `random_steps`, then the actor's sample.
    fn act(&mut self, global_step: usize, obs: &[f64]) -> Vec<f32> {
        let spec = &self.spec;
        if global_step < self.cfg.random_steps {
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
        self.learner.actor().sample(&x, 1, &eps, &mut pass);
        pass.action
    }
}
