//! DAC (Kostrikov et al. 2019, Discriminator-Actor-Critic: off-policy GAIL) as an `Algorithm`:
//! each env step, one discriminator step (`discriminator`) on a batch of the policy's
//! transitions against one of the expert's, then SAC's update on another batch of the
//! policy's with the discriminator's reward; terminations lead to DAC's absorbing state
//! (`rl::absorbing`). google-research `dac/` trains TD3 on this reward; here it is SAC's
//! learner and settings (CleanRL's).
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::discriminator::{Discriminator, DiscriminatorLosses};
use super::sqil::resolve_expert_data;
use crate::error::{Error, Result};
use crate::exp::{Algorithm, Observer, RunDir, RunSummary};
use crate::nn::{Adam, Linear};
use crate::rl::actor::Actor;
use crate::rl::learner::{Batches, Learner, Optimized, param_sizes};
use crate::rl::memory::Sizes;
use crate::rl::offpolicy::{LoopInputs, STREAM_INIT};
use crate::rl::replay::Sample;
use crate::rl::sac::SacLearner;
use crate::rl::update::{Agent, Minibatch, RngNoise};
use crate::rl::{SacConfig, absorbing};
use crate::run::derive_seed;

crate::sac_settings! {
    /// DAC's settings: SAC's (CleanRL's names and defaults), the demonstrations' and the
    /// discriminator's (google-research dac's names and defaults).
    pub struct DacConfig {
        /// Expert paths to imitate (CS285's format, mjil collect's, or a local Minari dataset as
        /// minari:<dataset_id>), checked against the
        /// env's physics; all their transitions (DAC's 1-in-20 subsampling is not applied).
        expert_data: PathBuf, { aliases: &["-ed"], }
        /// Imitate the first N trajectories of --expert_data.
        num_expert_trajs: Option<usize> = Some(1), { sweep: true, unset: Some("all"), }
        /// The reward from the discriminator's logit D: airl is D itself, gail is
        /// −log(1 − σ(D) + 1e-8) (DAC's gail_loss).
        gail_loss: String = "airl".to_string(), { sweep: true, }
        /// The gradient penalty's weight (gail.py's lambd).
        lambd: f64 = 10.0, { sweep: true, }
        /// The discriminator's Adam learning rate (TF's AdamOptimizer default).
        disc_lr: f64 = 1e-3, { sweep: true, }
        /// Units per hidden layer of the discriminator (two, tanh).
        disc_hidden_size: usize = 256, { sweep: true, }
        /// Terminations lead to an absorbing state the discriminator rewards too (DAC's
        /// learn_absorbing); false: they cut the bootstrap, as SAC's.
        learn_absorbing: bool = true, {}
    }
}

/// The discriminator's reward (DAC's `gail_loss`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GailLoss {
    Airl,
    Gail,
}

impl GailLoss {
    /// The reward of logit `d`.
    pub fn reward(self, d: f32) -> f32 {
        match self {
            GailLoss::Airl => d,
            GailLoss::Gail => -(1.0 - 1.0 / (1.0 + (-d).exp()) + 1e-8).ln(),
        }
    }
}

impl DacConfig {
    /// The SAC settings its learner runs with (the demonstrations' and discriminator's left
    /// out).
    pub fn sac(&self) -> SacConfig {
        SacConfig::from_superset(self)
    }

    pub fn gail_loss(&self) -> Result<GailLoss> {
        match self.gail_loss.as_str() {
            "airl" => Ok(GailLoss::Airl),
            "gail" => Ok(GailLoss::Gail),
            other => Err(Error::Config {
                name: "gail_loss".into(),
                message: format!("expected airl or gail, got {other:?}"),
            }),
        }
    }

    pub fn validate(&self) -> Result<()> {
        super::inputs::check_num_expert_trajs(self.num_expert_trajs)?;
        self.gail_loss()?;
        let bad = |name: &str, message: String| {
            Err(Error::Config {
                name: name.into(),
                message,
            })
        };
        if !(self.lambd.is_finite() && self.lambd >= 0.0) {
            return bad(
                "lambd",
                format!("must be finite and >= 0 (got {})", self.lambd),
            );
        }
        if !(self.disc_lr.is_finite() && self.disc_lr > 0.0) {
            return bad(
                "disc_lr",
                format!("must be finite and > 0 (got {})", self.disc_lr),
            );
        }
        if self.disc_hidden_size == 0 {
            return bad("disc_hidden_size", "must be positive (got 0)".into());
        }
        self.sac().validate()
    }
}

/// metrics.csv's columns after `itr`: SAC's, the discriminator's and the demonstrations'
/// return.
pub const COLUMNS: [&str; 22] = [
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
    "discriminator_loss",
    "grad_penalty",
    "expert_output",
    "policy_output",
    "absorbing_reward",
    "Expert_AverageReturn",
    "TimeSinceStart",
];

/// DAC on SAC's learner.
pub struct Dac;

impl Algorithm for Dac {
    type Config = DacConfig;
    type Inputs = LoopInputs;

    const NAME: &'static str = "dac";
    const ABOUT: &'static str = "DAC (off-policy GAIL: a discriminator's reward with absorbing states, on SAC) from demonstrations";

    crate::offpolicy_algorithm!(DacConfig);

    fn command() -> &'static str {
        "mjil dac"
    }

    fn columns() -> &'static [&'static str] {
        &COLUMNS
    }

    fn method(_cfg: &DacConfig) -> &'static str {
        "DAC"
    }

    fn input_files(cfg: &DacConfig) -> Vec<PathBuf> {
        vec![cfg.expert_data.clone()]
    }

    fn resolve_paths(cfg: &mut DacConfig) -> Result<()> {
        resolve_expert_data(&mut cfg.expert_data)
    }

    fn load(cfg: &DacConfig) -> Result<(LoopInputs, Vec<String>)> {
        // The discriminator is a critic's size at its own width; a too-wide one is named.
        if cfg.disc_hidden_size > cfg.hidden_size {
            let disc = Sizes {
                hidden_size: cfg.disc_hidden_size,
                batch_rows: cfg.batch_size.saturating_mul(2),
                buffer_size: 0,
                total_timesteps: 0,
                eval_episodes: 0,
            };
            crate::rl::memory::check_memory_named(&disc, 1, 1, "disc_hidden_size")?;
        }
        let sizes = Sizes {
            batch_rows: cfg.batch_size.saturating_mul(2),
            ..Sizes::of(&cfg.sac())
        };
        let (mut inputs, notes) = super::inputs::load(
            &cfg.env_name,
            &cfg.expert_data,
            cfg.num_expert_trajs,
            cfg.num_threads,
            sizes,
        )?;
        if cfg.learn_absorbing
            && let Some((demos, _)) = &mut inputs.expert
        {
            *demos = absorbing::demonstrations(demos);
        }
        Ok((inputs, notes))
    }

    fn train(
        cfg: &DacConfig,
        inputs: LoopInputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary> {
        let sac = cfg.sac();
        let spec = inputs.env.spec().clone();
        let mut rng = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_INIT, 0));
        let (obs, low, high) = (spec.obs_dim, &spec.action_low, &spec.action_high);
        let agent = if cfg.learn_absorbing {
            Agent::new_absorbing(&sac, obs, low, high, &mut rng)
        } else {
            Agent::new(&sac, obs, low, high, &mut rng)
        };
        // After the agent's draws, so its networks are those of a SAC run of the same seed.
        let width = obs + cfg.learn_absorbing as usize + spec.act_dim;
        let disc = Discriminator::new(width, cfg.disc_hidden_size, cfg.disc_lr, &mut rng);
        let learner = DacLearner {
            sac: SacLearner::new(agent, sac.clone(), None),
            disc,
            gail_loss: cfg.gail_loss()?,
            lambd: cfg.lambd as f32,
            batch_size: cfg.batch_size,
            scratch: DacScratch::default(),
            last: None,
        };
        let mut settings = crate::rl::sac::loop_settings(&sac);
        settings.name = Self::NAME;
        settings.absorbing = cfg.learn_absorbing;
        crate::rl::offpolicy::train(settings, &COLUMNS, learner, inputs, dir, stop, observer)
    }
}

/// SAC's learner on the discriminator's reward, and the discriminator.
pub struct DacLearner {
    sac: SacLearner,
    disc: Discriminator,
    gail_loss: GailLoss,
    lambd: f32,
    batch_size: usize,
    scratch: DacScratch,
    /// None before the first update.
    last: Option<Last>,
}

#[derive(Default)]
struct DacScratch {
    policy: Sample,
    expert: Sample,
    x_policy: Vec<f32>,
    x_expert: Vec<f32>,
    mix: Vec<f32>,
    logits: Vec<f32>,
}

/// Each row's state then its action: the discriminator's input.
fn inputs(b: &Minibatch<'_>, out: &mut Vec<f32>) {
    out.clear();
    let (o, a) = (b.obs.len() / b.rows, b.actions.len() / b.rows);
    for i in 0..b.rows {
        out.extend_from_slice(&b.obs[i * o..(i + 1) * o]);
        out.extend_from_slice(&b.actions[i * a..(i + 1) * a]);
    }
}

impl DacLearner {
    /// The discriminator's step on `batch_size` distinct policy and expert transitions.
    fn discriminator_step(&mut self, b: &mut Batches<'_>) -> DiscriminatorLosses {
        let s = &mut self.scratch;
        let expert = b.expert.expect("DAC has demonstrations");
        s.policy.clear();
        b.online
            .append_distinct(self.batch_size, b.rng, &mut s.policy);
        s.expert.clear();
        expert.append_distinct(s.policy.rows(), b.rng, &mut s.expert);
        // A buffer smaller than the batch gives fewer rows: pair as many as both have.
        let rows = s.policy.rows().min(s.expert.rows());
        inputs(&s.policy.batch(), &mut s.x_policy);
        inputs(&s.expert.batch(), &mut s.x_expert);
        let width = self.disc.in_dim();
        s.mix.clear();
        s.mix.extend((0..rows).map(|_| b.rng.random::<f32>()));
        self.disc.update(
            &s.x_expert[..rows * width],
            &s.x_policy[..rows * width],
            rows,
            &s.mix,
            self.lambd,
        )
    }
}

impl Learner for DacLearner {
    fn actor(&self) -> &Actor {
        self.sac.actor()
    }

    fn alpha(&self) -> f64 {
        self.sac.alpha()
    }

    /// The discriminator's step, then SAC's update on a fresh batch of the policy's
    /// transitions rewarded by the updated discriminator.
    fn update(&mut self, global_step: usize, mut b: Batches<'_>, noise: &mut RngNoise<'_, Pcg64>) {
        let disc = self.discriminator_step(&mut b);
        let s = &mut self.scratch;
        s.policy.clear();
        b.online
            .append_distinct(self.batch_size, b.rng, &mut s.policy);
        inputs(&s.policy.batch(), &mut s.x_policy);
        let rows = s.policy.rows();
        self.disc.logits(&s.x_policy, rows, &mut s.logits);
        let rewards: Vec<f32> = s.logits.iter().map(|&d| self.gail_loss.reward(d)).collect();
        s.policy.set_reward_rows(&rewards);
        let batch = s.policy.batch();
        let width = batch.obs.len() / rows;
        let at_absorbing: Vec<f64> = (0..rows)
            .filter(|&i| absorbing::is_absorbing(&batch.obs[i * width..(i + 1) * width]))
            .map(|i| rewards[i] as f64)
            .collect();
        let absorbing_reward = (self.sac.agent.absorbing && !at_absorbing.is_empty())
            .then(|| at_absorbing.iter().sum::<f64>() / at_absorbing.len() as f64);
        self.sac.update_on(global_step, &batch, rows, noise);
        self.last = Some(Last {
            disc,
            absorbing_reward,
        });
    }

    fn row(&mut self) -> Vec<(&'static str, f64)> {
        let mut row = self.sac.row();
        if let Some(Last {
            disc: d,
            absorbing_reward,
        }) = self.last
        {
            row.extend([
                ("discriminator_loss", d.gan_loss),
                ("grad_penalty", d.grad_penalty),
                ("expert_output", d.expert_output),
                ("policy_output", d.policy_output),
            ]);
            row.extend(absorbing_reward.map(|r| ("absorbing_reward", r)));
        }
        row
    }

    fn checkpoint_format(&self) -> &'static str {
        "mjil-dac-checkpoint-1"
    }

    fn linears(&self) -> Vec<(String, &Linear)> {
        let mut out = self.sac.linears();
        for (i, l) in self.disc.layers.iter().enumerate() {
            out.push((format!("discriminator.{i}"), l));
        }
        out
    }

    fn linears_mut(&mut self) -> Vec<&mut Linear> {
        let mut out = self.sac.linears_mut();
        out.extend(self.disc.layers.iter_mut());
        out
    }

    fn optimizers(&self) -> Vec<Optimized<'_>> {
        let mut out = self.sac.optimizers();
        out.push(Optimized {
            name: "discriminator_optimizer",
            adam: &self.disc.optimizer,
            sizes: param_sizes(&self.disc.layers),
        });
        out
    }

    fn optimizers_mut(&mut self) -> Vec<&mut Adam> {
        let mut out = self.sac.optimizers_mut();
        out.push(&mut self.disc.optimizer);
        out
    }

    fn scalars(&self) -> serde_json::Value {
        let s = DacScalars {
            sac: self.sac.scalars(),
            last: self.last,
        };
        serde_json::to_value(s).expect("scalars serialize")
    }

    fn restore_scalars(&mut self, v: &serde_json::Value) -> std::result::Result<(), String> {
        let s: DacScalars = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        self.sac.restore_scalars(&s.sac)?;
        self.last = s.last;
        Ok(())
    }
}

/// What DAC's checkpoint keeps besides the networks and Adams.
#[derive(serde::Serialize, serde::Deserialize)]
struct DacScalars {
    sac: serde_json::Value,
    last: Option<Last>,
}

/// The last discriminator step's losses and the mean reward of the SAC batch's absorbing rows.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
struct Last {
    disc: DiscriminatorLosses,
    #[serde(with = "crate::bits::optional")]
    absorbing_reward: Option<f64>,
}
