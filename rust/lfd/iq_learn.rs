//! IQ-Learn (Garg et al. 2021, inverse soft-Q learning) as an `Algorithm`: the off-policy
//! loop with IQ-Learn's learner (`iq_update`), its settings as the authors' MuJoCo configs
//! and `scripts/run_mujoco.sh` have them, and the recovered reward's agreement with the env's
//! logged each row.
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::iq_update::{IqAgent, IqLoss, IqLosses, IqSettings};
use super::reward_stats::Correlation;
use crate::error::{Error, Result};
use crate::exp::{Algorithm, Observer, RunDir, RunSummary};
use crate::nn::{Adam, Linear};
use crate::rl::actor::Actor;
use crate::rl::learner::{Batches, Learner, Optimized, param_sizes};
use crate::rl::memory::Sizes;
use crate::rl::offpolicy::{LoopInputs, LoopSettings, STREAM_INIT};
use crate::rl::replay::Sample;
use crate::rl::update::RngNoise;
use crate::run::derive_seed;

crate::offpolicy_settings! {
    /// IQ-Learn's settings: the authors' MuJoCo ones (`conf/agent/sac.yaml`,
    /// `conf/method/iq.yaml`, `conf/env/*.yaml`, `scripts/run_mujoco.sh`) under SAC's names.
    pub struct IqLearnConfig {
        /// Expert paths to imitate (CS285's format, mjil collect's, or a local Minari dataset as
        /// minari:<dataset_id>), checked against the
        /// env's physics.
        expert_data: PathBuf, { aliases: &["-ed"], }
        /// Imitate the first N trajectories of --expert_data (IQ-Learn's expert.demos: 1).
        num_expert_trajs: Option<usize> = Some(1), { sweep: true, unset: Some("all"), }
        /// Env steps of the whole run (IQ-Learn's learn_steps 5e5).
        total_timesteps: usize = 500_000, { sweep: true, report: crate::exp::Report::Homework(0), }
        /// Transitions the policy's replay buffer keeps (IQ-Learn's replay_mem // 2).
        buffer_size: usize = 500_000, { sweep: true, }
        /// Transitions per gradient step from each of the policy's buffer and the expert's,
        /// drawn without replacement (IQ-Learn's train.batch).
        batch_size: usize = 256, { sweep: true, report: crate::exp::Report::Homework(5), }
        /// Updates start once the policy's buffer holds more than N transitions (IQ-Learn's
        /// initial_mem).
        learning_starts: usize = 1280, { sweep: true, report: crate::exp::Report::Homework(6), }
        /// Env steps of uniform random actions first (IQ-Learn's num_seed_steps: none, the
        /// actor acts from the first step).
        num_seed_steps: usize = 0, { sweep: true, }
        /// The actor's Adam learning rate (run_mujoco.sh's agent.actor_lr).
        policy_lr: f64 = 3e-5, { sweep: true, report: crate::exp::Report::Homework(1), }
        /// The critic's Adam learning rate (agent.critic_lr).
        q_lr: f64 = 3e-4, { sweep: true, report: crate::exp::Report::Homework(2), }
        /// The fixed temperature (agent.init_temp; not learned). Default: the env's, as
        /// run_mujoco.sh sets it: 1e-3 for Ant, 1 for Humanoid, 1e-2 for the others.
        alpha: Option<f64> = None, { sweep: true, unset: Some("the env's"), }
        /// The objective's second term (method.loss): v0 (expert states as initial ones) or
        /// value (expert and policy states). Default: the env's, as run_mujoco.sh sets it:
        /// v0 for Hopper, Walker2d and Humanoid, value for the others.
        loss: Option<String> = None, { sweep: true, unset: Some("the env's"), }
        /// The χ² divergence's α (method.alpha): the regularizer is 1/(4α)·E[r²].
        method_alpha: f64 = 0.5, { sweep: true, }
        /// Add the χ² regularizer on expert and policy rows (method.regularize).
        regularize: bool = true, {}
    }
}

impl IqLearnConfig {
    /// The temperature: `--alpha`, else run_mujoco.sh's for the env.
    pub fn temperature(&self) -> f64 {
        self.alpha.unwrap_or_else(|| {
            let task = self.env_name.split('-').next().unwrap_or_default();
            match task {
                "Ant" => 1e-3,
                "Humanoid" => 1.0,
                _ => 1e-2,
            }
        })
    }

    /// The second term: `--loss`, else run_mujoco.sh's for the env.
    pub fn iq_loss(&self) -> IqLoss {
        let task = self.env_name.split('-').next().unwrap_or_default();
        match self.loss.as_deref() {
            Some("v0") => IqLoss::V0,
            Some(_) => IqLoss::Value,
            None if matches!(task, "Hopper" | "Walker2d" | "Humanoid") => IqLoss::V0,
            None => IqLoss::Value,
        }
    }

    pub fn validate(&self) -> Result<()> {
        crate::rl::config::check_rules(
            &[
                ("total_timesteps", self.total_timesteps),
                ("buffer_size", self.buffer_size),
                ("batch_size", self.batch_size),
                ("hidden_size", self.hidden_size),
                ("eval_freq", self.eval_freq),
                ("eval_episodes", self.eval_episodes),
                ("num_threads", self.num_threads),
                ("num_expert_trajs", self.num_expert_trajs.unwrap_or(1)),
            ],
            &[("gamma", self.gamma), ("tau", self.tau)],
            &[
                ("policy_lr", self.policy_lr),
                ("q_lr", self.q_lr),
                ("alpha", self.temperature()),
                ("method_alpha", self.method_alpha),
            ],
            self.num_threads,
            self.video_log_freq,
            &self.env_name,
        )?;
        if let Some(loss) = self
            .loss
            .as_deref()
            .filter(|l| !matches!(*l, "v0" | "value"))
        {
            return Err(Error::Config {
                name: "loss".into(),
                message: format!("must be v0 or value (got {loss})"),
            });
        }
        crate::rl::config::check_batch(self.batch_size, self.buffer_size)
    }

    fn settings(&self) -> IqSettings {
        IqSettings {
            gamma: self.gamma,
            tau: self.tau,
            loss: self.iq_loss(),
            method_alpha: self.method_alpha as f32,
            regularize: self.regularize,
        }
    }
}

/// metrics.csv's columns after `itr`.
pub const COLUMNS: [&str; 23] = [
    "Train_EnvstepsSoFar",
    "Eval_AverageReturn",
    "Eval_StdReturn",
    "Eval_MaxReturn",
    "Eval_MinReturn",
    "Eval_NumRollouts",
    "Train_AverageReturn",
    "Train_NumEpisodes",
    "softq_loss",
    "value_loss",
    "v0_loss",
    "v0",
    "regularize_loss",
    "total_loss",
    "actor_loss",
    "actor_entropy",
    "reward_expert",
    "reward_policy",
    "reward_corr_expert",
    "reward_corr_policy",
    "alpha",
    "Expert_AverageReturn",
    "TimeSinceStart",
];

/// IQ-Learn on the SAC learner.
pub struct IqLearn;

impl Algorithm for IqLearn {
    type Config = IqLearnConfig;
    type Inputs = LoopInputs;

    const NAME: &'static str = "iqlearn";
    const ABOUT: &'static str =
        "IQ-Learn (inverse soft-Q learning) from expert demonstrations, on SAC's learner";

    crate::offpolicy_algorithm!(IqLearnConfig);

    fn command() -> &'static str {
        "mjil iqlearn"
    }

    fn columns() -> &'static [&'static str] {
        &COLUMNS
    }

    fn method(_cfg: &IqLearnConfig) -> &'static str {
        "IQ-Learn"
    }

    fn input_files(cfg: &IqLearnConfig) -> Vec<PathBuf> {
        vec![cfg.expert_data.clone()]
    }

    fn resolve_paths(cfg: &mut IqLearnConfig) -> Result<()> {
        super::sqil::resolve_expert_data(&mut cfg.expert_data)
    }

    fn load(cfg: &IqLearnConfig) -> Result<(LoopInputs, Vec<String>)> {
        let sizes = Sizes {
            hidden_size: cfg.hidden_size,
            // Policy and expert rows, stacked three deep through the critic.
            batch_rows: cfg.batch_size.saturating_mul(6),
            buffer_size: cfg.buffer_size,
            total_timesteps: cfg.total_timesteps,
            eval_episodes: cfg.eval_episodes,
        };
        let (inputs, mut notes) = super::inputs::load(
            &cfg.env_name,
            &cfg.expert_data,
            cfg.num_expert_trajs,
            cfg.num_threads,
            sizes,
        )?;
        let loss = match cfg.iq_loss() {
            IqLoss::V0 => "v0",
            IqLoss::Value => "value",
        };
        notes.push(format!(
            "iqlearn: loss {loss}, temperature {}, χ² regularizer {}",
            cfg.temperature(),
            if cfg.regularize { "on" } else { "off" }
        ));
        Ok((inputs, notes))
    }

    fn train(
        cfg: &IqLearnConfig,
        inputs: LoopInputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary> {
        let spec = inputs.env.spec().clone();
        let mut rng = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_INIT, 0));
        let agent = IqAgent::new(
            spec.obs_dim,
            &spec.action_low,
            &spec.action_high,
            cfg.hidden_size,
            cfg.temperature(),
            cfg.policy_lr,
            cfg.q_lr,
            &mut rng,
        );
        let learner = IqLearner {
            agent,
            settings: cfg.settings(),
            batch_size: cfg.batch_size,
            sample: Sample::default(),
            last: None,
            expert_stats: Correlation::default(),
            policy_stats: Correlation::default(),
        };
        let settings = LoopSettings {
            name: Self::NAME,
            total_timesteps: cfg.total_timesteps,
            random_steps: cfg.num_seed_steps,
            // IQ-Learn learns once the buffer holds more than initial_mem: from the step
            // that adds transition initial_mem + 1.
            learning_starts: cfg.learning_starts.saturating_sub(1),
            buffer_size: cfg.buffer_size,
            eval_freq: cfg.eval_freq,
            eval_episodes: cfg.eval_episodes,
            seed: cfg.seed,
            save_params: cfg.save_params,
            video_log_freq: cfg.video_log_freq,
            video: crate::run::video::video_settings(
                cfg.video_shadowsize,
                cfg.video_free_camera,
                cfg.no_tb_video,
            ),
            absorbing: false,
        };
        crate::rl::offpolicy::train(settings, &COLUMNS, learner, inputs, dir, stop, observer)
    }
}

/// IQ-Learn's learner: batches of policy then expert rows, its update, and the recovered
/// reward's statistics over a row's updates.
pub struct IqLearner {
    pub agent: IqAgent,
    settings: IqSettings,
    batch_size: usize,
    sample: Sample,
    last: Option<IqLosses>,
    expert_stats: Correlation,
    policy_stats: Correlation,
}

/// The loss columns, in `COLUMNS`' order (the statistics follow them).
const LOSS_COLUMNS: [&str; 8] = [
    "softq_loss",
    "value_loss",
    "v0_loss",
    "v0",
    "regularize_loss",
    "total_loss",
    "actor_loss",
    "actor_entropy",
];

fn loss_values(l: &IqLosses) -> [Option<f64>; 8] {
    [
        Some(l.softq_loss),
        l.value_loss,
        l.v0_loss,
        l.v0,
        l.regularize_loss,
        Some(l.total_loss),
        Some(l.actor_loss),
        Some(l.actor_entropy),
    ]
}

/// What IQ-Learn's checkpoint keeps besides the networks and Adams, floats as bits.
#[derive(serde::Serialize, serde::Deserialize)]
struct IqScalars {
    alpha_bits: u32,
    /// The last update's losses (NaN: none), in `LOSS_COLUMNS`' order; empty before one.
    #[serde(with = "crate::bits::many")]
    last: Vec<f64>,
    #[serde(with = "crate::bits::many")]
    stats: Vec<f64>,
}

impl Learner for IqLearner {
    fn actor(&self) -> &Actor {
        &self.agent.actor
    }

    fn alpha(&self) -> f64 {
        self.agent.alpha as f64
    }

    fn update(&mut self, _global_step: usize, b: Batches<'_>, noise: &mut RngNoise<'_, Pcg64>) {
        let expert = b.expert.expect("IQ-Learn has demonstrations");
        self.sample.clear();
        b.online
            .append_distinct(self.batch_size, b.rng, &mut self.sample);
        let expert_from = self.sample.rows();
        expert.append_distinct(self.batch_size, b.rng, &mut self.sample);
        let batch = self.sample.batch();
        let l = self
            .agent
            .update(&self.settings, &batch, expert_from, noise);
        for (i, (&r, &env)) in l.recovered_reward.iter().zip(batch.rewards).enumerate() {
            let stats = if i < expert_from {
                &mut self.policy_stats
            } else {
                &mut self.expert_stats
            };
            stats.add(r, env);
        }
        self.last = Some(l);
    }

    fn row(&mut self) -> Vec<(&'static str, f64)> {
        let Some(l) = &self.last else {
            return Vec::new();
        };
        let mut row: Vec<(&'static str, f64)> = LOSS_COLUMNS
            .into_iter()
            .zip(loss_values(l))
            .filter_map(|(k, v)| v.map(|v| (k, v)))
            .collect();
        let (e, p) = (self.expert_stats, self.policy_stats);
        row.extend([
            ("reward_expert", e.mean_x()),
            ("reward_policy", p.mean_x()),
            ("reward_corr_expert", e.r()),
            ("reward_corr_policy", p.r()),
        ]);
        self.expert_stats = Correlation::default();
        self.policy_stats = Correlation::default();
        row
    }

    fn checkpoint_format(&self) -> &'static str {
        "mjil-iqlearn-checkpoint-1"
    }

    fn linears(&self) -> Vec<(String, &Linear)> {
        let a = &self.agent;
        let mut out = a.actor.named_linears();
        for (name, net) in [
            ("critic", &a.critic.net),
            ("critic_target", &a.critic_target.net),
        ] {
            for (i, l) in net.layers.iter().enumerate() {
                out.push((format!("{name}.{i}"), l));
            }
        }
        out
    }

    fn linears_mut(&mut self) -> Vec<&mut Linear> {
        let a = &mut self.agent;
        let mut out = a.actor.linears_mut();
        out.extend(a.critic.net.layers.iter_mut());
        out.extend(a.critic_target.net.layers.iter_mut());
        out
    }

    fn optimizers(&self) -> Vec<Optimized<'_>> {
        let a = &self.agent;
        let actor: Vec<&Linear> = a
            .actor
            .named_linears()
            .into_iter()
            .map(|(_, l)| l)
            .collect();
        vec![
            Optimized {
                name: "actor_optimizer",
                adam: &a.actor_optimizer,
                sizes: param_sizes(actor),
            },
            Optimized {
                name: "critic_optimizer",
                adam: &a.critic_optimizer,
                sizes: param_sizes(&a.critic.net.layers),
            },
        ]
    }

    fn optimizers_mut(&mut self) -> Vec<&mut Adam> {
        vec![
            &mut self.agent.actor_optimizer,
            &mut self.agent.critic_optimizer,
        ]
    }

    fn scalars(&self) -> serde_json::Value {
        let last = self.last.as_ref().map_or(Vec::new(), |l| {
            loss_values(l)
                .into_iter()
                .map(|v| v.unwrap_or(f64::NAN))
                .collect()
        });
        let stats = [self.expert_stats.sums(), self.policy_stats.sums()].concat();
        let s = IqScalars {
            alpha_bits: self.agent.alpha.to_bits(),
            last,
            stats,
        };
        serde_json::to_value(s).expect("scalars serialize")
    }

    fn restore_scalars(&mut self, v: &serde_json::Value) -> std::result::Result<(), String> {
        let s: IqScalars = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        if s.stats.len() != 12 || !matches!(s.last.len(), 0 | 8) {
            return Err("expected 12 statistics and 8 losses".into());
        }
        self.agent.alpha = f32::from_bits(s.alpha_bits);
        let some = |x: f64| (!x.is_nan()).then_some(x);
        let l = &s.last;
        self.last = (!l.is_empty()).then(|| IqLosses {
            softq_loss: l[0],
            value_loss: some(l[1]),
            v0_loss: some(l[2]),
            v0: some(l[3]),
            regularize_loss: some(l[4]),
            total_loss: l[5],
            actor_loss: l[6],
            actor_entropy: l[7],
            recovered_reward: Vec::new(),
        });
        let sums = |k: usize| -> [f64; 6] { s.stats[k..k + 6].try_into().expect("six sums") };
        self.expert_stats = Correlation::from_sums(sums(0));
        self.policy_stats = Correlation::from_sums(sums(6));
        Ok(())
    }
}
