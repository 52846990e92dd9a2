//! Soft actor-critic as an `Algorithm` of the experiment core: CleanRL's
//! `sac_continuous_action.py` as the off-policy loop (`rl::offpolicy`) with SAC's own learner,
//! the twin critics' update on batches of the run's replay buffer.
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::actor::Actor;
use super::bc::{BcData, clone_expert};
use super::config::SacConfig;
use super::inputs::SacInputs;
use super::learner::{Batches, Learner, Optimized, param_sizes};
use super::offpolicy::{LoopInputs, LoopSettings, STREAM_BC, STREAM_INIT};
use super::replay::Sample;
use super::update::{Agent, Losses, RngNoise};
use crate::error::Result;
use crate::exp::{Algorithm, Observer, RunDir, RunSummary};
use crate::nn::{Adam, Linear};
use crate::run::derive_seed;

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

    crate::offpolicy_algorithm!(SacConfig);

    fn command() -> &'static str {
        "mjil sac"
    }

    fn columns() -> &'static [&'static str] {
        &COLUMNS
    }

    fn method(_cfg: &SacConfig) -> &'static str {
        "SAC"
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
            crate::run::paths::absolute_input(p)?;
        }
        Ok(())
    }

    fn load(cfg: &SacConfig) -> Result<(SacInputs, Vec<String>)> {
        SacInputs::load(cfg)
    }

    fn train(
        cfg: &SacConfig,
        inputs: SacInputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary> {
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
        let learner = SacLearner::new(agent, cfg.clone(), inputs.bc_data);
        let loop_inputs = LoopInputs {
            env: inputs.env,
            eval: inputs.eval,
            expert: inputs.demos,
        };
        let settings = loop_settings(cfg);
        super::offpolicy::train(
            settings,
            &COLUMNS,
            learner,
            loop_inputs,
            dir,
            stop,
            observer,
        )
    }
}

/// The loop's settings of a SAC run: CleanRL's random actions until `learning_starts`.
pub fn loop_settings(cfg: &SacConfig) -> LoopSettings {
    LoopSettings {
        name: Sac::NAME,
        total_timesteps: cfg.total_timesteps,
        random_steps: if cfg.actor_warmup {
            0
        } else {
            cfg.learning_starts
        },
        learning_starts: cfg.learning_starts,
        buffer_size: cfg.buffer_size,
        eval_freq: cfg.eval_freq,
        eval_episodes: cfg.eval_episodes,
        seed: cfg.seed,
        save_params: cfg.save_params,
        video_log_freq: cfg.video_log_freq,
        video: cfg.video_settings(),
        absorbing: false,
    }
}

/// SAC's learner: the agent's update on a batch of the run's buffer.
pub struct SacLearner {
    pub agent: Agent,
    cfg: SacConfig,
    /// `--bc_data`: cloned into the actor before a run from scratch.
    bc_data: Option<BcData>,
    sample: Sample,
    losses: Losses,
    /// An update has run (a row before the first has no losses).
    updated: bool,
}

impl SacLearner {
    pub fn new(agent: Agent, cfg: SacConfig, bc_data: Option<BcData>) -> SacLearner {
        SacLearner {
            agent,
            cfg,
            bc_data,
            sample: Sample::default(),
            losses: Losses::default(),
            updated: false,
        }
    }

    /// SAC's update of `global_step` on `batch` (another learner's batch: SQIL's), whose rows
    /// from `demo_from` on are demonstrations.
    pub fn update_on(
        &mut self,
        global_step: usize,
        batch: &super::update::Minibatch<'_>,
        demo_from: usize,
        noise: &mut RngNoise<'_, Pcg64>,
    ) {
        let l = (self.agent).update_with_demos(&self.cfg, global_step, batch, demo_from, noise);
        // The actor and α are updated every policy_frequency steps: a row shows their last
        // losses.
        self.losses = Losses {
            actor_loss: l.actor_loss.or(self.losses.actor_loss),
            alpha_loss: l.alpha_loss.or(self.losses.alpha_loss),
            ..l
        };
        self.updated = true;
    }
}

/// What SAC's checkpoint keeps besides the networks and Adams.
#[derive(serde::Serialize, serde::Deserialize)]
struct SacScalars {
    log_alpha_bits: u32,
    alpha_bits: u32,
    losses: Losses,
    updated: bool,
}

impl Learner for SacLearner {
    fn actor(&self) -> &Actor {
        &self.agent.actor
    }

    fn alpha(&self) -> f64 {
        self.agent.alpha as f64
    }

    fn fresh_start(&mut self) -> Option<String> {
        let data = self.bc_data.as_ref()?;
        let cfg = &self.cfg;
        let mut rng = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_BC, 0));
        let (steps, batch, lr) = (cfg.bc_steps, cfg.batch_size, cfg.policy_lr);
        let loss = clone_expert(&mut self.agent.actor, data, steps, batch, lr, &mut rng);
        Some(format!(
            "bc_data: cloned, the last minibatch's MSE {loss:.6}"
        ))
    }

    /// A batch of the run's buffer; with `--bc_data_ratio`, that share of it drawn from the
    /// demonstrations (RLPD's symmetric sampling), both with replacement.
    fn update(&mut self, global_step: usize, b: Batches<'_>, noise: &mut RngNoise<'_, Pcg64>) {
        let mut sample = std::mem::take(&mut self.sample);
        let batch = self.cfg.batch_size;
        let demo_from = match b.expert.filter(|_| self.cfg.bc_data_ratio > 0.0) {
            None => {
                b.online.sample_into(batch, b.rng, &mut sample);
                batch
            }
            Some(demos) => {
                let from_demos = (batch as f64 * self.cfg.bc_data_ratio).round() as usize;
                b.online.sample_into(batch - from_demos, b.rng, &mut sample);
                demos.append_sample(from_demos, b.rng, &mut sample);
                batch - from_demos
            }
        };
        self.update_on(global_step, &sample.batch(), demo_from, noise);
        self.sample = sample;
    }

    fn row(&mut self) -> Vec<(&'static str, f64)> {
        if !self.updated {
            return Vec::new();
        }
        let l = self.losses;
        let mut row = vec![
            ("qf1_loss", l.qf1_loss),
            ("qf2_loss", l.qf2_loss),
            ("qf1_values", l.qf1_values),
            ("qf2_values", l.qf2_values),
        ];
        row.extend(l.actor_loss.map(|v| ("actor_loss", v)));
        row.extend(l.alpha_loss.map(|v| ("alpha_loss", v)));
        row
    }

    fn checkpoint_format(&self) -> &'static str {
        "mjil-sac-checkpoint-2"
    }

    fn linears(&self) -> Vec<(String, &Linear)> {
        let a = &self.agent;
        let mut out = a.actor.named_linears();
        for (name, net) in [
            ("qf1", &a.qf1.net),
            ("qf2", &a.qf2.net),
            ("qf1_target", &a.qf1_target.net),
            ("qf2_target", &a.qf2_target.net),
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
        for net in [
            &mut a.qf1.net,
            &mut a.qf2.net,
            &mut a.qf1_target.net,
            &mut a.qf2_target.net,
        ] {
            out.extend(net.layers.iter_mut());
        }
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
        let critics = a.qf1.net.layers.iter().chain(&a.qf2.net.layers);
        vec![
            Optimized {
                name: "actor_optimizer",
                adam: &a.actor_optimizer,
                sizes: param_sizes(actor),
            },
            Optimized {
                name: "q_optimizer",
                adam: &a.q_optimizer,
                sizes: param_sizes(critics),
            },
            Optimized {
                name: "a_optimizer",
                adam: &a.a_optimizer,
                sizes: vec![1],
            },
        ]
    }

    fn optimizers_mut(&mut self) -> Vec<&mut Adam> {
        let a = &mut self.agent;
        vec![
            &mut a.actor_optimizer,
            &mut a.q_optimizer,
            &mut a.a_optimizer,
        ]
    }

    fn scalars(&self) -> serde_json::Value {
        let s = SacScalars {
            log_alpha_bits: self.agent.log_alpha.to_bits(),
            alpha_bits: self.agent.alpha.to_bits(),
            losses: self.losses,
            updated: self.updated,
        };
        serde_json::to_value(s).expect("scalars serialize")
    }

    fn restore_scalars(&mut self, v: &serde_json::Value) -> std::result::Result<(), String> {
        let s: SacScalars = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        self.agent.log_alpha = f32::from_bits(s.log_alpha_bits);
        self.agent.alpha = f32::from_bits(s.alpha_bits);
        self.losses = s.losses;
        self.updated = s.updated;
        Ok(())
    }
}
