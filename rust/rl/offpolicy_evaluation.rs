//! The off-policy loop's evaluations: the deterministic policy's rollouts, each metrics.csv
//! row with its TensorBoard scalars, checkpoint and saved actor, the videos, and the progress
//! bar.
use std::sync::atomic::AtomicBool;

use super::{Run, STREAM_EVAL, STREAM_VIDEO, rows_after};
use crate::error::Result;
use crate::nn::actor_file::save_actor_to;
use crate::rl::actor::{Actor, ActorPass};
use crate::rl::learner::Learner;
use crate::run::video::{MAX_NVIDEO, video_iteration};
use crate::run::{Policy, return_stats};

/// The deterministic policy (`tanh(mean)`), for evaluation rollouts.
struct Deterministic<'a>(&'a Actor);

impl Policy for Deterministic<'_> {
    fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>) {
        let rows = obs.len() / obs_width;
        let x: Vec<f32> = obs.iter().map(|&v| v as f32).collect();
        let mut pass = ActorPass::default();
        actions.clear();
        actions.extend(
            self.0
                .mean_action(&x, rows, &mut pass)
                .into_iter()
                .map(f64::from),
        );
    }
}

impl Deterministic<'_> {
    /// Rollouts by this policy alone, stopped by `stop`.
    fn actor<'b>(&'b self, stop: &'b AtomicBool) -> crate::run::RolloutActor<'b> {
        crate::run::RolloutActor {
            learner: self,
            expert: None,
            beta: 0.0,
            action_noise: 0.0,
            stop: Some(stop),
        }
    }
}

impl<L: Learner> Run<'_, L> {
    /// Evaluates the deterministic policy and writes row `itr`.
    pub(super) fn log(&mut self, itr: usize, steps: usize) -> Result<Vec<(&'static str, f64)>> {
        let learner = Deterministic(self.learner.actor());
        let actor = learner.actor(self.stop);
        let paths = self.eval.sample_n_trajectories(
            &actor,
            self.cfg.eval_episodes,
            self.spec.max_episode_steps,
            self.cfg.seed,
            // Row itr's evaluation episodes (the stream numbers start at 1).
            STREAM_EVAL + itr as u64 + 1,
        )?;
        let eval = return_stats(&paths);
        let train_mean = if self.episode_returns.is_empty() {
            f64::NAN
        } else {
            self.episode_returns.iter().sum::<f64>() / self.episode_returns.len() as f64
        };
        let mut row = vec![
            ("Train_EnvstepsSoFar", steps as f64),
            ("Eval_AverageReturn", eval.mean),
            ("Eval_StdReturn", eval.std),
            ("Eval_MaxReturn", eval.max),
            ("Eval_MinReturn", eval.min),
            ("Eval_NumRollouts", eval.episodes as f64),
            ("Train_AverageReturn", train_mean),
            ("Train_NumEpisodes", self.episode_returns.len() as f64),
        ];
        row.extend(self.learner.row());
        row.push(("alpha", self.learner.alpha()));
        if let Some((_, expert_return)) = &self.expert {
            row.push(("Expert_AverageReturn", *expert_return));
        }
        row.push(("TimeSinceStart", self.start.elapsed().as_secs_f64()));
        // Before the row and its checkpoint: a run stopped while drawing redoes both.
        self.videos(itr, steps)?;
        self.episode_returns.clear();
        for &(k, v) in &row {
            self.events.scalar(k, v, steps as i64)?;
        }
        self.csv.row(itr, &row)?;
        self.events.flush()?;
        // What the evaluation made lands before the checkpoint that says it is done: a stop
        // in between redoes the evaluation on resume, writing the same files again.
        if self.cfg.save_params {
            let name = format!("policy_step_{steps}.safetensors");
            let actor = self.learner.actor().to_file(&self.spec.id);
            save_actor_to(crate::folder::Dest::In(&self.folder, &name), &actor)?;
        }
        // The last row needs no checkpoint: the run then finishes, which removes it.
        if steps < self.cfg.total_timesteps {
            let state = self.loop_state();
            self.chunks
                .save(&self.folder, &self.learner, &self.replay, &state)?;
        }
        self.progress
            .set_message(format!("Eval_AverageReturn {:.1}", eval.mean));
        self.progress.suspend(|| {
            crate::log::console::line(&format!(
                "step {steps}: Eval_AverageReturn {:.1} ± {:.1} over {} episodes; \
                 Train_AverageReturn {train_mean:.1}; alpha {:.4}",
                eval.mean,
                eval.std,
                eval.episodes,
                self.learner.alpha()
            ))
        });
        if let Some(observe) = self.observer.as_mut() {
            observe(itr, &row)?;
        }
        Ok(row)
    }

    /// Videos of the deterministic policy at evaluation `itr` (every `video_log_freq`), in
    /// TensorBoard at env step `steps` as the scalars.
    fn videos(&mut self, itr: usize, steps: usize) -> Result<()> {
        let freq = self.cfg.video_log_freq;
        let Some(recorder) = self.recorder.as_mut().filter(|_| itr as i64 % freq == 0) else {
            return Ok(());
        };
        let learner = Deterministic(self.learner.actor());
        let actor = learner.actor(self.stop);
        let rows = rows_after(self.cfg.eval_freq, self.cfg.total_timesteps);
        let left = (itr..rows).filter(|i| *i as i64 % freq == 0).count();
        let max_steps = self.spec.max_episode_steps;
        self.progress.suspend(|| -> Result<()> {
            video_iteration(
                recorder,
                self.eval.env_mut(),
                &actor,
                max_steps,
                (self.cfg.seed, STREAM_VIDEO + itr as u64),
                (&self.folder, itr, steps),
                &mut self.events,
                (self.verbose, left * MAX_NVIDEO * max_steps),
            )
            .map(|_| ())
        })
    }
}

/// The run's bar: env steps, steps/s, the last evaluation; hidden unless `verbose`.
pub(super) fn progress_bar(name: &str, verbose: bool, total: u64) -> indicatif::ProgressBar {
    if !verbose {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(total);
    pb.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{name} [{{bar:30}}] {{pos}}/{{len}} steps {{per_sec}} {{elapsed}} {{msg}}"
        ))
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb
}
