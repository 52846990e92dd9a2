//! SAC's settings (`SacConfig`), declared once with CleanRL's `sac_continuous_action.py`
//! names and defaults, and their rules.
use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::run::video::{VideoSettings, check_video_log_freq, video_settings};

/// `offpolicy_settings! { pub struct C { own settings } extra { more } }`: `settings!` with the
/// settings every algorithm on the off-policy loop has (env, discount, widths, seed,
/// evaluations, videos, threads, output), declared here once; the algorithm's own come after
/// the env, its `extra` (mjil's additions) after the discount and widths.
#[macro_export]
macro_rules! offpolicy_settings {
    ($(#[$outer:meta])* pub struct $config:ident { $($own:tt)* } $(extra { $($extra:tt)* })?) => {
        $crate::settings! {
            $(#[$outer])*
            pub struct $config {
                /// Env id, e.g. HalfCheetah-v4.
                env_name: String, { aliases: &["-env"], }
                $($own)*
                /// The discount factor.
                gamma: f64 = 0.99, { sweep: true, report: $crate::exp::Report::Homework(3), }
                /// The target networks' smoothing coefficient (Polyak averaging).
                tau: f64 = 0.005, { sweep: true, report: $crate::exp::Report::Homework(4), }
                /// mjil: units per hidden layer of the actor and the critics (CleanRL's 256).
                hidden_size: usize = 256, { sweep: true, }
                $($($extra)*)?
                /// The run's one seed: every random number derives from it.
                seed: u64 = 1, { report: $crate::exp::Report::Homework(7), }
                /// Evaluate the deterministic policy every N env steps (one metrics.csv row each).
                eval_freq: usize = 5000, {}
                /// Episodes per evaluation.
                eval_episodes: usize = 10, {}
                /// Save the actor as a policy file at every evaluation (policy_step_<N>.safetensors).
                save_params: bool = false, {}
                /// Record MAX_NVIDEO = 2 rollouts of the deterministic policy as videos every N
                /// evaluations (-1: never; run_hw1's flag, which counts iterations).
                video_log_freq: i64 = -1, {}
                /// mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the
                /// cost).
                video_shadowsize: usize = $crate::run::video::VideoSettings::default().shadowsize, {}
                /// mjil: videos through the model's `track` camera (the default; run_hw1's flag).
                video_track: bool = false, {}
                /// mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays
                /// where the first frame was; default: `track`.
                video_free_camera: bool = false, { conflicts: &["video_track"], }
                /// mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
                no_tb_video: bool = false, {}
                /// mjil: threads for the evaluation rollouts (default: all cores). Results do not
                /// depend on it.
                num_threads: usize = $crate::run::default_threads(), { resume_may_change: true, default_words: Some("all cores"), }
                /// Continue the stopped run in this log folder.
                resume: Option<std::path::PathBuf> = None, { resume_may_change: true, }
                /// Where log folders go.
                output_dir: std::path::PathBuf = std::path::PathBuf::from("data"), { resume_may_change: true, }
                /// Write into exactly this new folder instead of a timestamped one in --output_dir.
                logdir: Option<std::path::PathBuf> = None, { resume_may_change: true, conflicts: &["resume"], }
            }
        }
    };
}

/// `sac_settings! { pub struct C { own settings } }`: `offpolicy_settings!` with SAC's
/// learner's settings (CleanRL's names and defaults) first and the algorithm's own after the
/// widths: SAC and the methods that train SAC's learner on another reward (SQIL) declare them
/// here once.
#[macro_export]
macro_rules! sac_settings {
    ($(#[$outer:meta])* pub struct $config:ident { $($own:tt)* }) => {
        $crate::offpolicy_settings! {
            $(#[$outer])*
            pub struct $config {
                /// Env steps of the whole run.
                total_timesteps: usize = 1_000_000, { sweep: true, report: $crate::exp::Report::Homework(0), }
                /// Transitions the replay buffer keeps (the oldest go first).
                buffer_size: usize = 1_000_000, { sweep: true, }
                /// Transitions per gradient step.
                batch_size: usize = 256, { sweep: true, report: $crate::exp::Report::Homework(5), }
                /// Env steps of uniform random actions before learning starts.
                learning_starts: usize = 5000, { sweep: true, report: $crate::exp::Report::Homework(6), }
                /// The actor's Adam learning rate.
                policy_lr: f64 = 3e-4, { sweep: true, report: $crate::exp::Report::Homework(1), }
                /// The critics' (and the entropy coefficient's) Adam learning rate.
                q_lr: f64 = 1e-3, { sweep: true, report: $crate::exp::Report::Homework(2), }
                /// Update the actor every N steps, N times (delayed, as TD3 does).
                policy_frequency: usize = 2, { sweep: true, }
                /// Update the target networks every N steps.
                target_network_frequency: usize = 1, { sweep: true, }
                /// The entropy coefficient when it is not tuned.
                alpha: f64 = 0.2, { sweep: true, }
                /// Tune the entropy coefficient toward the target entropy -|A|.
                autotune: bool = true, {}
            }
            extra { $($own)* }
        }
    };
}

/// `offpolicy_algorithm!(Config);` inside an `impl Algorithm`: the methods every algorithm on
/// the off-policy loop has alike, from the settings `offpolicy_settings!` declared (its
/// settings, env, rows, folder and resume, and `Config::validate`).
#[macro_export]
macro_rules! offpolicy_algorithm {
    ($config:ident) => {
        fn settings() -> &'static [$crate::exp::Setting] {
            $config::SETTINGS
        }

        fn env_name(cfg: &$config) -> &str {
            &cfg.env_name
        }

        fn iterations(cfg: &$config) -> usize {
            $crate::rl::offpolicy::rows_after(cfg.eval_freq, cfg.total_timesteps)
        }

        fn place(cfg: &$config) -> $crate::exp::Place<'_> {
            $crate::exp::Place {
                resume: cfg.resume.as_deref(),
                logdir: cfg.logdir.as_deref(),
                output_dir: &cfg.output_dir,
            }
        }

        fn set_resume(cfg: &mut $config, dir: std::path::PathBuf) {
            cfg.resume = Some(dir);
            cfg.logdir = None;
        }

        fn validate(cfg: &$config) -> $crate::error::Result<()> {
            cfg.validate()
        }

        fn flag_hints() -> &'static [(&'static str, &'static str)] {
            &[(
                "learning_rate",
                "its learning rates are --policy_lr (the actor's and α's) and --q_lr \
                 (the critics'), as CleanRL names them",
            )]
        }
    };
}

crate::sac_settings! {
    /// Soft actor-critic's settings: CleanRL's (names with underscores, its defaults) and
    /// mjil's. The command line, Python, sweeps, params.json and the resume check read this
    /// declaration.
    pub struct SacConfig {
        /// mjil: start the actor from this SAC actor file (mjil sac --save_params) of the
        /// env's widths and this --hidden_size; the critics start fresh. run_hw1's policies
        /// are refused: a tanh MLP is not SAC's squashed-Gaussian ReLU actor.
        init_policy: Option<PathBuf> = None, { unset: Some("none"), }
        /// mjil: before RL, clone the expert into the actor: expert paths (CS285's format or
        /// minari:<dataset_id>, checked against this env's physics) for --bc_steps minibatches of --batch_size (MSE
        /// of the deterministic action, a fresh Adam at --policy_lr).
        bc_data: Option<PathBuf> = None, { unset: Some("none"), }
        /// mjil: the minibatch steps of --bc_data's cloning.
        bc_steps: usize = 10_000, { sweep: true, }
        /// mjil: the first N learning steps (after learning_starts) update only the critics,
        /// the actor and α held: a critic warm-up for a cloned or loaded actor.
        critic_warmup_steps: usize = 0, { sweep: true, }
        /// mjil: the share of every batch drawn from --bc_data's transitions, with their
        /// rewards (RLPD's symmetric sampling: 0.5); 0: the run's own buffer only.
        bc_data_ratio: f64 = 0.0, { sweep: true, }
        /// mjil: λ of a behaviour-cloning term in the actor's loss, λ·E[‖ā − a_demo‖²] of its
        /// deterministic action on the batch's --bc_data rows (TD3+BC's; needs
        /// --bc_data_ratio); 0: SAC's loss alone.
        bc_weight: f64 = 0.0, { sweep: true, }
        /// mjil: with --bc_weight, divide the actor's Q term by the batch's mean |min Q| (held
        /// constant), as TD3+BC's λ = 2.5/mean|Q| does, so the critics' scale cannot outgrow
        /// the cloning term: --bc_weight 0.4 is TD3+BC's α = 2.5.
        bc_normalize: bool = false, {}
        /// mjil: the entropy coefficient's start when it is tuned (default: 1, CleanRL's
        /// log α = 0); a cloned actor keeps its precision under a small one.
        init_alpha: Option<f64> = None, { sweep: true, unset: Some("1"), }
        /// mjil: the steps before learning_starts act with the actor's samples instead of
        /// uniform random actions (a cloned or loaded actor collects from the first step).
        actor_warmup: bool = false, {}
    }
}

impl SacConfig {
    /// The SAC settings inside another algorithm's config declared with `sac_settings!`
    /// (SQIL's, DAC's): every one SAC has, the others left out.
    pub fn from_superset(cfg: &impl serde::Serialize) -> SacConfig {
        let mut v = serde_json::to_value(cfg).expect("a config serializes");
        let m = v.as_object_mut().expect("an object");
        m.retain(|k, _| SacConfig::SETTINGS.iter().any(|s| s.name == k));
        crate::exp::setting::from_given(SacConfig::SETTINGS, m)
            .expect("a sac_settings! config holds SAC's settings")
    }
}

/// The rules the off-policy algorithms' settings share: `positive` counts, `unit` values in
/// [0, 1], `rates` positive and finite, the thread cap, the video frequency and the env id.
pub fn check_rules(
    positive: &[(&str, usize)],
    unit: &[(&str, f64)],
    rates: &[(&str, f64)],
    num_threads: usize,
    video_log_freq: i64,
    env_name: &str,
) -> Result<()> {
    let bad = |name: &str, message: String| {
        Err(Error::Config {
            name: name.into(),
            message,
        })
    };
    for &(name, v) in positive {
        if v == 0 {
            return bad(name, "must be positive (got 0)".into());
        }
    }
    if num_threads > crate::run::MAX_THREADS {
        return bad(
            "num_threads",
            format!(
                "must be at most {} (got {num_threads}); each thread steps its own env",
                crate::run::MAX_THREADS,
            ),
        );
    }
    for &(name, v) in unit {
        if !(0.0..=1.0).contains(&v) {
            return bad(name, format!("must lie in [0, 1] (got {v})"));
        }
    }
    for &(name, v) in rates {
        if !(v > 0.0 && v.is_finite()) {
            return bad(name, format!("must be a positive number (got {v})"));
        }
    }
    check_video_log_freq(video_log_freq)?;
    if !crate::env::ENV_IDS.contains(&env_name) {
        return Err(Error::UnknownEnv {
            id: env_name.to_string(),
            known: crate::env::ENV_IDS.join(", "),
        });
    }
    Ok(())
}

/// `batch_size` no larger than `buffer_size`.
pub fn check_batch(batch_size: usize, buffer_size: usize) -> Result<()> {
    if batch_size > buffer_size {
        return Err(Error::Config {
            name: "batch_size".into(),
            message: format!("must be at most buffer_size {buffer_size} (got {batch_size})"),
        });
    }
    Ok(())
}

impl SacConfig {
    /// The settings' own rules.
    pub fn validate(&self) -> Result<()> {
        check_rules(
            &[
                ("total_timesteps", self.total_timesteps),
                ("buffer_size", self.buffer_size),
                ("batch_size", self.batch_size),
                ("policy_frequency", self.policy_frequency),
                ("target_network_frequency", self.target_network_frequency),
                ("hidden_size", self.hidden_size),
                ("eval_freq", self.eval_freq),
                ("eval_episodes", self.eval_episodes),
                ("num_threads", self.num_threads),
                ("bc_steps", self.bc_steps),
            ],
            &[("gamma", self.gamma), ("tau", self.tau)],
            &[("policy_lr", self.policy_lr), ("q_lr", self.q_lr)],
            self.num_threads,
            self.video_log_freq,
            &self.env_name,
        )?;
        if !(0.0..1.0).contains(&self.bc_data_ratio) {
            return Err(Error::Config {
                name: "bc_data_ratio".into(),
                message: format!("must lie in [0, 1) (got {})", self.bc_data_ratio),
            });
        }
        if self.bc_data_ratio > 0.0 && self.bc_data.is_none() {
            return Err(Error::Config {
                name: "bc_data_ratio".into(),
                message: "needs --bc_data, the transitions it draws from".into(),
            });
        }
        // The batch's split as the update draws it: both parts at least one row.
        let demo_rows = (self.batch_size as f64 * self.bc_data_ratio).round() as usize;
        if self.bc_data_ratio > 0.0 && (demo_rows == 0 || demo_rows >= self.batch_size) {
            return Err(Error::Config {
                name: "bc_data_ratio".into(),
                message: format!(
                    "{} of --batch_size {} is {demo_rows} demonstration rows and {} of the run's; \
                     each must be at least 1",
                    self.bc_data_ratio,
                    self.batch_size,
                    self.batch_size.saturating_sub(demo_rows)
                ),
            });
        }
        if !(self.bc_weight >= 0.0 && self.bc_weight.is_finite()) {
            return Err(Error::Config {
                name: "bc_weight".into(),
                message: format!("must be a non-negative number (got {})", self.bc_weight),
            });
        }
        if self.bc_weight > 0.0 && self.bc_data_ratio == 0.0 {
            return Err(Error::Config {
                name: "bc_weight".into(),
                message: "needs --bc_data_ratio, the demonstration rows it clones on".into(),
            });
        }
        if self.bc_normalize && self.bc_weight == 0.0 {
            return Err(Error::Config {
                name: "bc_normalize".into(),
                message: "needs --bc_weight, the cloning term it weighs the SAC term against"
                    .into(),
            });
        }
        if let Some(a) = self.init_alpha.filter(|a| !(*a > 0.0 && a.is_finite())) {
            return Err(Error::Config {
                name: "init_alpha".into(),
                message: format!("must be a positive number (got {a})"),
            });
        }
        if !(self.alpha >= 0.0 && self.alpha.is_finite()) {
            return Err(Error::Config {
                name: "alpha".into(),
                message: format!("must be a non-negative number (got {})", self.alpha),
            });
        }
        check_batch(self.batch_size, self.buffer_size)
    }

    /// How the videos are drawn (run_hw1's rule).
    pub fn video_settings(&self) -> VideoSettings {
        video_settings(
            self.video_shadowsize,
            self.video_free_camera,
            self.no_tb_video,
        )
    }
}
