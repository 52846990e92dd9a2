//! SQIL (Reddy et al. 2019, soft Q imitation learning) as an `Algorithm`: SAC's learner and
//! settings (CleanRL's) on batches of the policy's transitions with reward 0 and as many of
//! the expert's with reward 1 (IQ-Learn's `get_concat_samples` for `method.type=sqil`); the
//! env's reward is never seen.
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::error::Result;
use crate::exp::{Algorithm, Observer, RunDir, RunSummary};
use crate::nn::{Adam, Linear};
use crate::rl::SacConfig;
use crate::rl::actor::Actor;
use crate::rl::learner::{Batches, Learner, Optimized};
use crate::rl::memory::Sizes;
use crate::rl::offpolicy::{LoopInputs, STREAM_INIT};
use crate::rl::replay::Sample;
use crate::rl::sac::SacLearner;
use crate::rl::update::{Agent, RngNoise};
use crate::run::derive_seed;

crate::sac_settings! {
    /// SQIL's settings: SAC's (CleanRL's names and defaults) and the demonstrations'.
    pub struct SqilConfig {
        /// Expert paths to imitate (CS285's format, mjil collect's, or a local Minari dataset as
        /// minari:<dataset_id>), checked against the
        /// env's physics. Each gradient step takes --batch_size of the run's transitions
        /// (reward 0) and as many of these (reward 1).
        expert_data: PathBuf, { aliases: &["-ed"], }
        /// Imitate the first N trajectories of --expert_data.
        num_expert_trajs: Option<usize> = Some(1), { sweep: true, unset: Some("all"), }
    }
}

impl SqilConfig {
    pub fn validate(&self) -> Result<()> {
        super::inputs::check_num_expert_trajs(self.num_expert_trajs)?;
        self.sac().validate()
    }

    /// The SAC settings its learner runs with (the demonstrations' left out).
    pub fn sac(&self) -> SacConfig {
        SacConfig::from_superset(self)
    }
}

/// Makes `--expert_data` absolute: params.json must name it wherever a rerun or resume starts
/// (a Minari dataset's id stays as given).
pub fn resolve_expert_data(path: &mut PathBuf) -> Result<()> {
    crate::run::paths::absolute_input(path)
}

/// metrics.csv's columns after `itr`: SAC's, and the demonstrations' return.
pub const COLUMNS: [&str; 17] = [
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
    "Expert_AverageReturn",
    "TimeSinceStart",
];

/// SQIL on SAC's learner.
pub struct Sqil;

impl Algorithm for Sqil {
    type Config = SqilConfig;
    type Inputs = LoopInputs;

    const NAME: &'static str = "sqil";
    const ABOUT: &'static str =
        "SQIL (SAC with reward 1 on the expert's transitions, 0 on its own) from demonstrations";

    crate::offpolicy_algorithm!(SqilConfig);

    fn command() -> &'static str {
        "mjil sqil"
    }

    fn columns() -> &'static [&'static str] {
        &COLUMNS
    }

    fn method(_cfg: &SqilConfig) -> &'static str {
        "SQIL"
    }

    fn input_files(cfg: &SqilConfig) -> Vec<PathBuf> {
        vec![cfg.expert_data.clone()]
    }

    fn resolve_paths(cfg: &mut SqilConfig) -> Result<()> {
        resolve_expert_data(&mut cfg.expert_data)
    }

    fn load(cfg: &SqilConfig) -> Result<(LoopInputs, Vec<String>)> {
        let sizes = Sizes {
            batch_rows: cfg.batch_size.saturating_mul(2),
            ..Sizes::of(&cfg.sac())
        };
        super::inputs::load(
            &cfg.env_name,
            &cfg.expert_data,
            cfg.num_expert_trajs,
            cfg.num_threads,
            sizes,
        )
    }

    fn train(
        cfg: &SqilConfig,
        inputs: LoopInputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary> {
        let sac = cfg.sac();
        let spec = inputs.env.spec().clone();
        let mut rng = Pcg64::seed_from_u64(derive_seed(cfg.seed, STREAM_INIT, 0));
        let (low, high) = (&spec.action_low, &spec.action_high);
        let agent = Agent::new(&sac, spec.obs_dim, low, high, &mut rng);
        let learner = SqilLearner {
            sac: SacLearner::new(agent, sac.clone(), None),
            batch_size: cfg.batch_size,
            sample: Sample::default(),
        };
        let mut settings = crate::rl::sac::loop_settings(&sac);
        settings.name = Self::NAME;
        crate::rl::offpolicy::train(settings, &COLUMNS, learner, inputs, dir, stop, observer)
    }
}

/// SAC's learner on SQIL's batches.
pub struct SqilLearner {
    sac: SacLearner,
    batch_size: usize,
    sample: Sample,
}

impl Learner for SqilLearner {
    fn actor(&self) -> &Actor {
        self.sac.actor()
    }

    fn alpha(&self) -> f64 {
        self.sac.alpha()
    }

    /// `batch_size` distinct policy transitions with reward 0, then as many of the expert's
    /// with reward 1, through SAC's update.
    fn update(&mut self, global_step: usize, b: Batches<'_>, noise: &mut RngNoise<'_, Pcg64>) {
        let expert = b.expert.expect("SQIL has demonstrations");
        let mut sample = std::mem::take(&mut self.sample);
        sample.clear();
        b.online
            .append_distinct(self.batch_size, b.rng, &mut sample);
        let expert_from = sample.rows();
        expert.append_distinct(self.batch_size, b.rng, &mut sample);
        sample.set_rewards(0, 0.0);
        sample.set_rewards(expert_from, 1.0);
        let rows = sample.rows();
        self.sac
            .update_on(global_step, &sample.batch(), rows, noise);
        self.sample = sample;
    }

    fn row(&mut self) -> Vec<(&'static str, f64)> {
        self.sac.row()
    }

    fn checkpoint_format(&self) -> &'static str {
        "mjil-sqil-checkpoint-1"
    }

    fn linears(&self) -> Vec<(String, &Linear)> {
        self.sac.linears()
    }

    fn linears_mut(&mut self) -> Vec<&mut Linear> {
        self.sac.linears_mut()
    }

    fn optimizers(&self) -> Vec<Optimized<'_>> {
        self.sac.optimizers()
    }

    fn optimizers_mut(&mut self) -> Vec<&mut Adam> {
        self.sac.optimizers_mut()
    }

    fn scalars(&self) -> serde_json::Value {
        self.sac.scalars()
    }

    fn restore_scalars(&mut self, v: &serde_json::Value) -> std::result::Result<(), String> {
        self.sac.restore_scalars(v)
    }
}
