//! The BC/DAgger loop of CS285 hw1, shaped as its `RL_Trainer`: a `Trainer` holds the run's
//! state, one method per phase (collect, relabel, train, evaluate and prefetch, log, videos,
//! save), and `run` reads top to bottom. Inputs come checked (`inputs.rs`); every number is
//! reproducible from the run seed, and a checkpoint after each iteration lets `--resume`
//! continue a stopped run.
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::ProgressBar;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::buffer::ReplayBuffer;
use super::checkpoint::{self, Checkpoint};
use super::config::BcDaggerConfig;
use super::expert::ExpertPolicy;
use super::inputs::Inputs;
use super::metrics::{COLUMNS, IterationMetrics, LOSS_WINDOW};
use super::validation::{held_out, record_split};
use crate::env::{EnvOptions, EnvSpec};
use crate::error::{Error, Result};
use crate::exp::{Observer, RunDir, RunSummary};
use crate::folder::{Dest, Folder};
use crate::log::console::progress_bar;
use crate::log::{EventWriter, MetricsCsv};
use crate::nn::{Adam, Dropout, Mlp, Workspace, save_policy_to};
use crate::run::paths::{Trajectory, save_paths_to};
use crate::run::policy::Learner;
use crate::run::rollout::{Roller, RolloutActor, RolloutBatch, derive_seed};
use crate::run::video::{MAX_NVIDEO, VideoRecorder, video_iteration};

/// Seed streams derived from the one run seed.
const STREAM_INIT: u64 = 1;
const STREAM_MINIBATCH: u64 = 2;
const STREAM_DROPOUT: u64 = 3;
const STREAM_COLLECT: u64 = 100;
const STREAM_EVAL: u64 = 1000;
const STREAM_VIDEO: u64 = 10_000;
pub(crate) const STREAM_EXPERT_CHECK: u64 = 20_000;

/// Rows per forward pass when the validation loss runs over the whole held-out set.
const VALIDATION_CHUNK: usize = 4096;

/// A stop was asked for: a signal, or stdout closed under a verbose run (`| head`).
fn interrupted(stop: &AtomicBool) -> Result<()> {
    if stop.load(Ordering::Relaxed) || crate::log::console::closed() {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}

/// The training losses of one iteration.
struct Losses {
    last: f64,
    avg100: f64,
}

/// One run's state, from the first iteration to the last.
pub struct Trainer<'a> {
    cfg: &'a BcDaggerConfig,
    dir: &'a RunDir,
    stop: &'a AtomicBool,
    spec: EnvSpec,
    roller: Roller,
    expert: ExpertPolicy,
    expert_paths: Option<Vec<Trajectory>>,
    recorder: Option<VideoRecorder>,
    policy: Mlp,
    adam: Adam,
    ws: Workspace,
    rng_batch: Pcg64,
    rng_dropout: Pcg64,
    buffer: ReplayBuffer,
    /// The held-out trajectories' transitions (`--validation_fraction`).
    validation: ReplayBuffer,
    csv: MetricsCsv,
    events: EventWriter,
    /// Every iteration's paths, for `dagger_data.pkl`.
    all_paths: Vec<Trajectory>,
    /// The crc32c of each `paths_itr_<N>.npz` this run wrote (the checkpoint keeps them).
    paths_crc: Vec<String>,
    total_envsteps: usize,
    initial_return: f64,
    /// The first iteration this process runs (after a resume, the first not done).
    first_itr: usize,
    start: Instant,
    /// The next iteration's DAgger paths, when they were collected alongside this one's eval.
    prefetched: Option<Vec<Trajectory>>,
    video_time: Duration,
    video_frames: usize,
    batch_obs: Vec<f32>,
    batch_acs: Vec<f32>,
    noise: Vec<Vec<f32>>,
    observer: Option<Observer<'a>>,
}

impl<'a> Trainer<'a> {
    /// BC (n_iter = 1) or DAgger on loaded `inputs`, writing metrics.csv, TensorBoard events,
    /// policies, checkpoints and the DAgger dataset into `dir.logdir`, a folder the caller
    /// made for this run (or, with `dir.resume`, the stopped run's). `stop` (Ctrl-C, SIGTERM)
    /// ends the run after the current step.
    pub fn new(
        cfg: &'a BcDaggerConfig,
        dir: &'a RunDir,
        inputs: Inputs,
        stop: &'a AtomicBool,
    ) -> Result<Trainer<'a>> {
        cfg.validate()?;
        let Inputs {
            roller,
            expert,
            expert_paths,
            init_policy,
            ..
        } = inputs;
        let spec = roller.env().spec().clone();
        // Made before any work, so a machine without GL fails at once with what to install.
        let video_start = Instant::now();
        let recorder = if cfg.video_log_freq > 0 {
            let options = EnvOptions::with_max_episode_steps(cfg.ep_len);
            Some(VideoRecorder::new(
                &spec,
                &options,
                cfg.video_settings(),
                MAX_NVIDEO,
            )?)
        } else {
            None
        };
        let mut rng_init = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_INIT, 0));
        let k = cfg.history_len;
        let fresh = Mlp::new(
            spec.obs_dim * k,
            spec.act_dim,
            cfg.n_layers,
            cfg.size,
            &mut rng_init,
        );
        let mut adam = Adam::new(cfg.learning_rate);
        adam.weight_decay = cfg.weight_decay;
        let done = (dir.resume
            && crate::run::markers::finished_run(&dir.folder, cfg.n_iter, cfg.n_iter)?)
        .then_some(cfg.n_iter);
        let ck = if dir.resume && done.is_none() {
            Checkpoint::load(&dir.folder, &fresh)?
        } else {
            None
        };
        let first_itr = done
            .or(ck.as_ref().map(|c| c.itr_done))
            .map_or(0, |n| n.min(cfg.n_iter));
        let csv = if dir.resume {
            MetricsCsv::resume(&dir.folder, &COLUMNS, first_itr)?
        } else {
            MetricsCsv::create(&dir.folder, &COLUMNS)?
        };
        let mut t = Trainer {
            cfg,
            dir,
            stop,
            roller,
            expert,
            expert_paths: Some(expert_paths),
            recorder,
            policy: init_policy.unwrap_or(fresh),
            adam,
            ws: Workspace::default(),
            rng_batch: Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_MINIBATCH, 0)),
            rng_dropout: Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_DROPOUT, 0)),
            buffer: ReplayBuffer::new(spec.obs_dim, spec.act_dim, cfg.max_replay_buffer_size, k),
            validation: ReplayBuffer::new(spec.obs_dim, spec.act_dim, usize::MAX, k),
            csv,
            events: EventWriter::create(dir.folder.clone())?,
            spec,
            all_paths: Vec::new(),
            paths_crc: Vec::new(),
            total_envsteps: 0,
            initial_return: f64::NAN,
            first_itr,
            start: Instant::now(),
            prefetched: None,
            video_time: video_start.elapsed(),
            video_frames: 0,
            batch_obs: Vec::new(),
            batch_acs: Vec::new(),
            noise: Vec::new(),
            observer: None,
        };
        if let Some(ck) = ck {
            t.restore(ck)?;
        }
        Ok(t)
    }

    /// Reports every logged iteration to `observer`.
    pub fn observed(mut self, observer: Option<Observer<'a>>) -> Trainer<'a> {
        self.observer = observer;
        self
    }

    /// CS285's `run_training_loop`.
    pub fn run(mut self) -> Result<RunSummary> {
        let mut summary = RunSummary {
            iterations_done: self.first_itr,
            ..RunSummary::default()
        };
        if self.dir.resume {
            self.say(format!(
                "resuming {}: {} of {} iterations were done",
                self.dir.logdir.display(),
                self.first_itr,
                self.cfg.n_iter
            ));
        }
        for itr in self.first_itr..self.cfg.n_iter {
            self.say(format!("\n\n********** Iteration {itr} ************"));
            let step = self.iteration(itr).and_then(|metrics| {
                if let (Some(m), Some(observe)) = (&metrics, self.observer.as_mut()) {
                    observe(itr, &m.values())?;
                }
                Ok(metrics)
            });
            match step {
                Ok(metrics) => {
                    summary.iterations_done = itr + 1;
                    summary.last_metrics = metrics.map(|m| m.values()).or(summary.last_metrics);
                }
                Err(Error::Interrupted) => {
                    summary.interrupted = true;
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        self.finish(summary)
    }

    /// One iteration, phase by phase.
    fn iteration(&mut self, itr: usize) -> Result<Option<IterationMetrics>> {
        let (mut paths, envsteps) = self.collect(itr)?;
        if self.cfg.do_dagger && itr >= 1 {
            self.relabel(&mut paths);
        }
        self.total_envsteps += envsteps;
        self.add_to_buffers(itr, &paths)?;
        let losses = self.train()?;
        let metrics = if itr as i64 % self.cfg.scalar_log_freq == 0 {
            let eval_paths = self.evaluate_and_prefetch(itr)?;
            Some(self.log(itr, &paths, &eval_paths, losses)?)
        } else {
            None
        };
        self.videos(itr)?;
        self.save(itr, paths)?;
        Ok(metrics)
    }

    fn say(&self, s: String) {
        if self.dir.verbose {
            crate::log::console::line(&s);
        }
    }

    /// DAgger's β for the data collected at iteration `itr` >= 1.
    fn beta_at(&self, itr: usize) -> f64 {
        self.cfg.beta_schedule().beta(itr.saturating_sub(1))
    }

    /// 1. Data: the expert's paths at iteration 0, then the current policy's (DAgger), with
    ///    the env steps they took.
    fn collect(&mut self, itr: usize) -> Result<(Vec<Trajectory>, usize)> {
        if itr == 0 {
            self.say("\nLoading expert data...".into());
            return Ok((self.expert_paths.take().unwrap_or_default(), 0));
        }
        self.say("\nCollecting data to be used for training...".into());
        let paths = match self.prefetched.take() {
            Some(paths) => paths,
            None => {
                let (cfg, dir) = (self.cfg, self.dir);
                let learner = Learner {
                    mlp: &self.policy,
                    history_len: cfg.history_len,
                };
                let actor = RolloutActor {
                    learner: &learner,
                    expert: Some(&self.expert),
                    beta: self.beta_at(itr),
                    action_noise: 0.0,
                    stop: Some(self.stop),
                };
                let bar = progress_bar(dir.verbose, cfg.batch_size as u64, "collect");
                // The roller is borrowed apart from the policy the actor reads.
                let roller = &mut self.roller;
                roller.set_progress(bar);
                let paths = roller.sample_trajectories(
                    &actor,
                    cfg.batch_size,
                    self.spec.max_episode_steps,
                    cfg.seed,
                    STREAM_COLLECT + itr as u64,
                );
                roller
                    .set_progress(ProgressBar::hidden())
                    .finish_and_clear();
                paths?
            }
        };
        let steps = paths.iter().map(|p| p.len()).sum();
        Ok((paths, steps))
    }

    /// 2. DAgger: every visited observation is labelled by the expert, in one batch.
    fn relabel(&self, paths: &mut [Trajectory]) {
        self.say(
            "\nRelabelling collected observations with labels from an expert policy...".into(),
        );
        let obs: Vec<f64> = paths
            .iter()
            .flat_map(|p| p.observation.iter().copied())
            .collect();
        let mut labels = Vec::new();
        self.expert.act_batch(&obs, self.spec.obs_dim, &mut labels);
        let mut rows = labels.chunks(self.spec.act_dim);
        for p in paths {
            p.action.clear();
            for _ in 0..p.len() {
                let row = rows.next().expect("one label per observation");
                p.action.extend(row.iter().map(|&a| a as f32 as f64));
            }
        }
    }

    /// The iteration's paths into the replay buffer, less the held-out trajectories.
    fn add_to_buffers(&mut self, itr: usize, paths: &[Trajectory]) -> Result<()> {
        let held_out = held_out(
            paths.len(),
            self.cfg.validation_fraction,
            self.cfg.seed,
            itr,
        );
        // A resume rebuilds the done iterations' buffers; their rows are written already.
        if self.cfg.validation_fraction > 0.0 && itr >= self.first_itr {
            record_split(&self.dir.folder, itr, paths.len(), &held_out)?;
        }
        if held_out.is_empty() {
            self.buffer.add_rollouts(paths);
            return Ok(());
        }
        let (val, train): (Vec<_>, Vec<_>) = paths
            .iter()
            .enumerate()
            .partition(|(i, _)| held_out.contains(i));
        let strip = |v: Vec<(usize, &Trajectory)>| -> Vec<Trajectory> {
            v.into_iter().map(|(_, p)| p.clone()).collect()
        };
        self.buffer.add_rollouts(&strip(train));
        self.validation.add_rollouts(&strip(val));
        Ok(())
    }

    /// 3. Train on minibatches of the replay buffer.
    fn train(&mut self) -> Result<Losses> {
        self.say("\nTraining agent using sampled data from replay buffer...".into());
        let (cfg, dir) = (self.cfg, self.dir);
        let steps = cfg.num_agent_train_steps_per_iter;
        let pb = progress_bar(dir.verbose, steps as u64, "train");
        let mut recent: VecDeque<f64> = VecDeque::with_capacity(LOSS_WINDOW);
        let dropout = (cfg.dropout > 0.0).then_some(Dropout {
            p: cfg.dropout as f32,
        });
        for _ in 0..steps {
            interrupted(self.stop)?;
            self.buffer.sample_into(
                cfg.train_batch_size,
                &mut self.rng_batch,
                &mut self.batch_obs,
                &mut self.batch_acs,
            );
            let noise = match dropout {
                Some(d) => {
                    let rows = self.batch_acs.len() / self.spec.act_dim;
                    d.draw_noise(
                        &mut self.rng_dropout,
                        cfg.n_layers,
                        rows * cfg.size,
                        &mut self.noise,
                    );
                    Some(self.noise.as_slice())
                }
                None => None,
            };
            let loss = self.policy.train_step_with(
                cfg.loss,
                &self.batch_obs,
                &self.batch_acs,
                noise,
                &mut self.ws,
                &mut self.adam,
            ) as f64;
            if recent.len() == LOSS_WINDOW {
                recent.pop_front();
            }
            recent.push_back(loss);
            pb.inc(1);
        }
        pb.finish_and_clear();
        Ok(Losses {
            last: recent.back().copied().unwrap_or(f64::NAN),
            avg100: recent.iter().sum::<f64>() / recent.len() as f64,
        })
    }

    /// The training loss function over every held-out transition (no dropout).
    fn validation_loss(&mut self) -> Option<f64> {
        let n = self.validation.len();
        if n == 0 {
            return None;
        }
        let (mut obs, mut acs) = (Vec::new(), Vec::new());
        let mut total = 0.0;
        for start in (0..n).step_by(VALIDATION_CHUNK) {
            let end = (start + VALIDATION_CHUNK).min(n);
            self.validation.range_into(start..end, &mut obs, &mut acs);
            let loss = self.policy.loss(self.cfg.loss, &obs, &acs, &mut self.ws);
            total += loss * (end - start) as f64;
        }
        Some(total / n as f64)
    }

    /// 4. Evaluate the current policy; DAgger's next batch, which the same policy collects,
    ///    is prefetched alongside (each episode keeps its own seed, so its paths are those
    ///    the next iteration would collect) and taken by its `collect`.
    fn evaluate_and_prefetch(&mut self, itr: usize) -> Result<Vec<Trajectory>> {
        self.say("\nBeginning logging procedure...".into());
        self.say("\nCollecting data for eval...".into());
        let (cfg, dir) = (self.cfg, self.dir);
        // The next iteration collects with this same policy: run its episodes alongside the
        // eval's (each episode keeps its own seed, so the paths are the same).
        let learner = Learner {
            mlp: &self.policy,
            history_len: cfg.history_len,
        };
        let eval_actor = RolloutActor {
            learner: &learner,
            expert: None,
            beta: 0.0,
            action_noise: 0.0,
            stop: Some(self.stop),
        };
        let collect_actor = RolloutActor {
            learner: &learner,
            expert: Some(&self.expert),
            beta: self.beta_at(itr + 1),
            action_noise: 0.0,
            stop: Some(self.stop),
        };
        let mut batches = vec![RolloutBatch {
            actor: &eval_actor,
            min_timesteps: cfg.eval_batch_size,
            stream: STREAM_EVAL + itr as u64,
        }];
        if cfg.do_dagger && itr + 1 < cfg.n_iter {
            batches.push(RolloutBatch {
                actor: &collect_actor,
                min_timesteps: cfg.batch_size,
                stream: STREAM_COLLECT + itr as u64 + 1,
            });
        }
        let steps: usize = batches.iter().map(|b| b.min_timesteps).sum();
        let roller = &mut self.roller;
        roller.set_progress(progress_bar(dir.verbose, steps as u64, "eval"));
        let sampled = roller.sample_batches(&batches, self.spec.max_episode_steps, cfg.seed);
        roller
            .set_progress(ProgressBar::hidden())
            .finish_and_clear();
        let mut sampled = sampled?.into_iter();
        let eval_paths = sampled.next().expect("the eval batch");
        self.prefetched = sampled.next();
        Ok(eval_paths)
    }

    /// 5. Log: CS285's metrics to stdout, metrics.csv and TensorBoard.
    fn log(
        &mut self,
        itr: usize,
        paths: &[Trajectory],
        eval_paths: &[Trajectory],
        losses: Losses,
    ) -> Result<IterationMetrics> {
        let cfg = self.cfg;
        let (eval, train) = IterationMetrics::returns(paths, eval_paths);
        if itr == 0 {
            self.initial_return = train.mean;
        }
        let metrics = IterationMetrics {
            eval,
            train,
            training_loss: losses.last,
            training_loss_avg100: losses.avg100,
            train_envsteps_so_far: self.total_envsteps,
            time_since_start: self.start.elapsed().as_secs_f64(),
            initial_data_collection_average_return: self.initial_return,
            validation_loss: self.validation_loss(),
            dagger_beta: (cfg.do_dagger && itr >= 1).then(|| self.beta_at(itr)),
        };
        for (k, v) in metrics.values() {
            self.say(format!("{k} : {v:?}"));
            self.events.scalar(k, v, itr as i64)?;
        }
        self.csv.row(itr, &metrics.values())?;
        self.events.flush()?;
        self.say("Done logging...\n\n".into());
        Ok(metrics)
    }

    /// 6. Videos of the current policy every `video_log_freq` iterations.
    fn videos(&mut self, itr: usize) -> Result<()> {
        let (cfg, dir) = (self.cfg, self.dir);
        let Some(recorder) = self
            .recorder
            .as_mut()
            .filter(|_| itr as i64 % cfg.video_log_freq == 0)
        else {
            return Ok(());
        };
        let video_start = Instant::now();
        let learner = Learner {
            mlp: &self.policy,
            history_len: cfg.history_len,
        };
        let actor = RolloutActor {
            learner: &learner,
            expert: None,
            beta: 0.0,
            action_noise: 0.0,
            stop: Some(self.stop),
        };
        let max_steps = self.spec.max_episode_steps;
        let left = (itr..cfg.n_iter)
            .filter(|i| *i as i64 % cfg.video_log_freq == 0)
            .count();
        let files = video_iteration(
            recorder,
            self.roller.env_mut(),
            &actor,
            max_steps,
            (cfg.seed, STREAM_VIDEO + itr as u64),
            (&dir.folder, itr, itr),
            &mut self.events,
            (dir.verbose, left * MAX_NVIDEO * max_steps),
        )?;
        self.video_time += video_start.elapsed();
        self.video_frames += files.iter().map(|f| f.1).sum::<usize>();
        Ok(())
    }

    /// 7. The policy (`--save_params`), the DAgger dataset (`--save_dagger_data`), and the
    ///    checkpoint that makes this iteration the last one a resume need not redo.
    fn save(&mut self, itr: usize, paths: Vec<Trajectory>) -> Result<()> {
        let (cfg, dir) = (self.cfg, self.dir);
        let run = &*dir.folder;
        if cfg.save_params {
            let name = format!("policy_itr_{itr}.safetensors");
            save_policy_to(
                Dest::In(run, &name),
                &self.policy,
                cfg.loss,
                cfg.history_len,
            )?;
        }
        if itr >= 1 {
            let ck = crate::run::markers::made_dir(run)?;
            let name = checkpoint::paths_name(itr);
            save_paths_to(Dest::In(&ck, &name), &paths)?;
            // What is on disk, read back: the checksum the checkpoint binds the file with.
            let raw = ck
                .read(&name, crate::input_file::MAX_INPUT_BYTES)?
                .unwrap_or_default();
            self.paths_crc.truncate(itr - 1);
            self.paths_crc
                .push(format!("{}:{:08x}", raw.len(), crc32c::crc32c(&raw)));
        }
        if cfg.do_dagger && cfg.save_dagger_data {
            self.all_paths.extend(paths);
            save_paths_to(Dest::In(run, "dagger_data.pkl"), &self.all_paths)?;
        }
        self.checkpoint(itr + 1).save(run)?;
        if itr + 1 == cfg.n_iter {
            crate::run::markers::finish(run, cfg.n_iter)?;
        }
        Ok(())
    }

    fn checkpoint(&self, itr_done: usize) -> Checkpoint {
        let (m, v) = self.adam.moments();
        Checkpoint {
            itr_done,
            policy: self.policy.clone(),
            adam_step: self.adam.steps(),
            exp_avg: m.to_vec(),
            exp_avg_sq: v.to_vec(),
            rng_batch: self.rng_batch.clone(),
            rng_dropout: self.rng_dropout.clone(),
            total_envsteps: self.total_envsteps,
            initial_return: Some(self.initial_return),
            paths_crc: self.paths_crc.clone(),
        }
    }

    /// `--resume`: the checkpoint's state, and the buffers rebuilt from the expert data and
    /// each done iteration's paths, in order (so eviction and the split come out the same).
    fn restore(&mut self, ck: Checkpoint) -> Result<()> {
        let (cfg, dir) = (self.cfg, self.dir);
        self.policy = ck.policy;
        self.adam.restore(ck.adam_step, ck.exp_avg, ck.exp_avg_sq);
        self.rng_batch = ck.rng_batch;
        self.rng_dropout = ck.rng_dropout;
        self.total_envsteps = ck.total_envsteps;
        self.initial_return = ck.initial_return.unwrap_or(f64::NAN);
        self.paths_crc = ck.paths_crc;
        for itr in 0..self.first_itr {
            let paths = if itr == 0 {
                self.expert_paths.take().unwrap_or_default()
            } else {
                let want = self.paths_crc.get(itr - 1).map(String::as_str);
                load_checkpointed_paths(&dir.folder, itr, want)?
            };
            self.add_to_buffers(itr, &paths)?;
            if cfg.do_dagger && cfg.save_dagger_data {
                self.all_paths.extend(paths);
            }
        }
        Ok(())
    }

    fn finish(mut self, mut summary: RunSummary) -> Result<RunSummary> {
        self.events.flush()?;
        write_mujoco_warnings(&self.dir.folder)?;
        summary.physics_seconds = self.roller.physics_seconds();
        summary.video_seconds = self.video_time.as_secs_f64();
        summary.video_frames = self.video_frames;
        Ok(summary)
    }
}

/// DAgger iteration `itr`'s relabelled paths from the run's checkpoint folder (its own
/// file, never through a link), whose size and crc32c must be `want` (`<bytes>:<crc>`, the
/// checkpoint's record of the file this run wrote; an earlier mjil's checkpoint has none).
fn load_checkpointed_paths(
    run: &Folder,
    itr: usize,
    want: Option<&str>,
) -> Result<Vec<Trajectory>> {
    let name = checkpoint::paths_name(itr);
    let ck = crate::run::markers::own_dir(run, false)?;
    let shown = run.join(crate::run::markers::DIR).join(&name);
    // A file larger than the one the run wrote is refused by its size, before it is read.
    let limit = want
        .and_then(|w| w.split_once(':')?.0.parse::<u64>().ok())
        .unwrap_or(crate::input_file::MAX_INPUT_BYTES);
    let raw = match &ck {
        Some(ck) => ck.read(&name, limit)?,
        None => None,
    };
    let raw = raw.ok_or_else(|| {
        Error::bad_file(
            &shown,
            "(file)",
            "no such file: the checkpoint says this iteration was done",
        )
    })?;
    let got = format!("{}:{:08x}", raw.len(), crc32c::crc32c(&raw));
    if let Some(want) = want.filter(|w| *w != got) {
        return Err(Error::bad_file(
            &shown,
            "(contents)",
            format!(
                "its checksum is {got}, but the checkpoint recorded {want} for the file this run \
                 wrote: it was edited or comes from another run; a resume continues only the \
                 run that wrote its checkpoint"
            ),
        ));
    }
    let arrays = mjil_bindings::python::npz_arrays(&raw, &shown)?;
    crate::run::paths::npz_paths(&shown, arrays)
}

/// `mujoco_warnings.txt` in the log folder: each distinct warning MuJoCo gave and how often.
fn write_mujoco_warnings(run: &Folder) -> Result<()> {
    let warnings = mjil_bindings::mujoco::warnings();
    if warnings.is_empty() {
        return Ok(());
    }
    let text: String = warnings
        .iter()
        .map(|w| format!("{} (x{})\n", w.message, w.count))
        .collect();
    run.write("mujoco_warnings.txt", text.as_bytes())
}

/// CS285's log folder name: `q1_` (BC) or `q2_` (DAgger), exp name, env, timestamp.
pub fn logdir_name(do_dagger: bool, exp_name: &str, env_name: &str) -> String {
    let prefix = if do_dagger { "q2_" } else { "q1_" };
    let stamp = chrono::Local::now().format("%d-%m-%Y_%H-%M-%S");
    format!("{prefix}{exp_name}_{env_name}_{stamp}")
}
