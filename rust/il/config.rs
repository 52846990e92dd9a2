//! BC and DAgger's settings (`BcDaggerConfig`: CS285's names and mjil's extensions, declared
//! once) and their rules, and DAgger's β schedules.
use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::exp::{Report, SettingValue, SweepKind};
use crate::nn::Loss;
use crate::run::resources::{MAX_THREADS, default_threads};
use crate::run::video::VideoSettings;

/// The longest observation history a policy may read: far beyond what helps, and far below
/// what would make its input layer balloon.
pub const MAX_HISTORY_LEN: usize = 64;

/// DAgger's β, the chance per step that the expert acts while data is collected, as a
/// function of `i = itr − 1` (i = 0 is the first iteration that collects, iteration 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BetaSchedule {
    /// `constant:B`: β = B.
    Constant(f64),
    /// `exponential:B,D`: β = B·Dⁱ (`--dagger_beta B --dagger_beta_decay D`).
    Exponential(f64, f64),
    /// `linear:N`: β = min(1, max(0, (N − i)/N)), imitation's `LinearBetaSchedule`.
    Linear(usize),
}

impl Default for BetaSchedule {
    /// CS285's pure DAgger: the learner always acts.
    fn default() -> BetaSchedule {
        BetaSchedule::Constant(0.0)
    }
}

impl BetaSchedule {
    pub fn beta(&self, i: usize) -> f64 {
        match *self {
            BetaSchedule::Constant(b) => b,
            BetaSchedule::Exponential(b, d) => b * d.powi(i as i32),
            BetaSchedule::Linear(n) => ((n as f64 - i as f64) / n as f64).clamp(0.0, 1.0),
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |message: String| {
            Err(Error::Config {
                name: "dagger_beta_schedule".into(),
                message,
            })
        };
        match *self {
            BetaSchedule::Constant(b) if !(0.0..=1.0).contains(&b) => {
                bad(format!("constant:{b}: β must lie in [0, 1]"))
            }
            BetaSchedule::Exponential(b, d)
                if !(0.0..=1.0).contains(&b) || !(0.0..=1.0).contains(&d) =>
            {
                bad(format!(
                    "exponential:{b},{d}: β and the decay must lie in [0, 1]"
                ))
            }
            BetaSchedule::Linear(0) => bad("linear:0: N must be positive".into()),
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for BetaSchedule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BetaSchedule::Constant(b) => write!(f, "constant:{b}"),
            BetaSchedule::Exponential(b, d) => write!(f, "exponential:{b},{d}"),
            BetaSchedule::Linear(n) => write!(f, "linear:{n}"),
        }
    }
}

impl std::str::FromStr for BetaSchedule {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<BetaSchedule, String> {
        let expected = "expected constant:B, exponential:B,D or linear:N";
        let (kind, rest) = s
            .trim()
            .split_once(':')
            .ok_or_else(|| format!("'{s}' is not a schedule; {expected}"))?;
        let nums: Vec<&str> = rest.split(',').map(str::trim).collect();
        let num = |v: &str| -> std::result::Result<f64, String> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("'{v}' in '{s}' is not a number; {expected}"))
        };
        match (kind.trim(), nums.as_slice()) {
            ("constant", [b]) => Ok(BetaSchedule::Constant(num(b)?)),
            ("exponential", [b, d]) => Ok(BetaSchedule::Exponential(num(b)?, num(d)?)),
            ("linear", [n]) => n
                .parse::<usize>()
                .map(BetaSchedule::Linear)
                .map_err(|_| format!("'{n}' in '{s}' is not a whole number; {expected}")),
            _ => Err(format!("'{s}' is not a schedule; {expected}")),
        }
    }
}

impl serde::Serialize for BetaSchedule {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for BetaSchedule {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

impl SettingValue for BetaSchedule {
    const SWEEP: Option<SweepKind> = Some(SweepKind::Text);
    fn parse_text(s: &str) -> std::result::Result<BetaSchedule, String> {
        s.parse()
    }
}

impl SettingValue for Loss {
    const SWEEP: Option<SweepKind> = Some(SweepKind::Choice(&["l1", "mse", "nll"]));
    fn parse_text(s: &str) -> std::result::Result<Loss, String> {
        s.trim().parse()
    }
}

crate::settings! {
    /// BC and DAgger's settings: CS285 hw1's flags (names, aliases and defaults unchanged)
    /// and mjil's, declared once. The command line, Python, sweeps, tune, the report,
    /// params.json and the resume check all read this declaration.
    pub struct BcDaggerConfig {
        /// The expert policy pickle.
        expert_policy_file: PathBuf, { aliases: &["-epf"], }
        /// The expert data pickle (or a local Minari dataset: minari:<dataset_id>).
        expert_data: PathBuf, { aliases: &["-ed"], }
        /// Env id, e.g. Ant-v4.
        env_name: String, { aliases: &["-env"], }
        /// Experiment name, used in the log folder's name.
        exp_name: String, { aliases: &["-exp"], }
        /// DAgger instead of behaviour cloning (which is n_iter 1; DAgger needs n_iter > 1).
        do_dagger: bool = false, {}
        /// Episode length limit (default: the env's max_episode_steps, 1000).
        ep_len: Option<usize> = None, { sweep: true, report: Report::Homework(6), unset: Some("max_episode_steps"), }
        /// Gradient steps per iteration.
        num_agent_train_steps_per_iter: usize = 1000, { sweep: true, report: Report::Homework(2), }
        /// Iterations: 1 for behaviour cloning, more than 1 for DAgger.
        n_iter: usize = 1, { aliases: &["-n"], sweep: true, report: Report::Homework(9), }
        /// Env steps collected per DAgger iteration.
        batch_size: usize = 1000, { sweep: true, report: Report::Homework(10), }
        /// Env steps of evaluation per logged iteration.
        eval_batch_size: usize = 1000, { sweep: true, report: Report::Homework(5), }
        /// Transitions per gradient step.
        train_batch_size: usize = 100, { sweep: true, report: Report::Homework(4), }
        /// Hidden layers of the policy MLP.
        n_layers: usize = 2, { sweep: true, report: Report::Homework(0), }
        /// Units per hidden layer.
        size: usize = 64, { sweep: true, report: Report::Homework(1), }
        /// Adam's learning rate.
        learning_rate: f64 = 5e-3, { aliases: &["-lr"], sweep: true, report: Report::Homework(3), }
        /// Record MAX_NVIDEO = 2 eval rollouts as videos every N iterations (-1: never).
        video_log_freq: i64 = 5, {}
        /// Log metrics every N iterations.
        scalar_log_freq: i64 = 1, {}
        /// Accepted for CS285 compatibility; mjil runs on the CPU.
        no_gpu: bool = false, { aliases: &["-ngpu"], }
        /// Accepted for CS285 compatibility; unused.
        which_gpu: i64 = 0, {}
        /// Transitions the replay buffer keeps (the oldest go first).
        max_replay_buffer_size: usize = 1_000_000, { sweep: true, }
        /// Save the policy after every iteration (policy_itr_<N>.safetensors).
        save_params: bool = false, {}
        /// The run's one seed: every random number derives from it.
        seed: u64 = 1, { report: Report::Homework(8), }
        /// mjil: training loss, l1 (CS285's default), mse or nll.
        loss: Loss = Loss::L1, { sweep: true, report: Report::Homework(7), }
        /// mjil: DAgger's β, the chance per step that the expert acts while data is
        /// collected (the expert's action is always the label), by the iteration i = itr − 1
        /// (i = 0 is iteration 1, the first that collects): constant:B, exponential:B,D
        /// (β = B·Dⁱ) or linear:N (β = min(1, max(0, (N − i)/N))). Default constant:0,
        /// CS285's pure DAgger.
        dagger_beta_schedule: Option<BetaSchedule> = None, {
            sweep: true, report: Report::Lab(5), conflicts: &["dagger_beta", "dagger_beta_decay"],
            unset: Some("constant:0"),
        }
        /// mjil: --dagger_beta B --dagger_beta_decay D is --dagger_beta_schedule
        /// exponential:B,D (B defaults to 0).
        dagger_beta: Option<f64> = None, { sweep: true, unset: Some("0"), }
        /// mjil: β's decay per iteration (with --dagger_beta; D defaults to 1).
        dagger_beta_decay: Option<f64> = None, { sweep: true, unset: Some("1"), }
        /// mjil: hold out this share of the trajectories (whole ones) of the expert data and
        /// of each DAgger batch, and log Validation_Loss; round(F·n), at least 1, at most
        /// n − 1.
        validation_fraction: f64 = 0.0, { sweep: true, report: Report::Lab(1), }
        /// mjil: the policy reads the last K observations, concatenated (an episode's first
        /// observation repeats before its start); the expert labels from the current one.
        history_len: usize = 1, { sweep: true, report: Report::Lab(0), }
        /// mjil: train on the first N trajectories of the expert data.
        num_expert_trajs: Option<usize> = None, { sweep: true, report: Report::Lab(2), unset: Some("all"), }
        /// mjil: dropout probability after each hidden layer, in training only (PyTorch's
        /// inverted dropout).
        dropout: f64 = 0.0, { sweep: true, report: Report::Lab(3), }
        /// mjil: Adam's weight decay (PyTorch's: added to the gradient).
        weight_decay: f64 = 0.0, { sweep: true, report: Report::Lab(4), }
        /// mjil: start from this saved policy (policy_itr_<N>.safetensors of the same
        /// architecture) instead of a fresh one.
        init_policy: Option<PathBuf> = None, { report: Report::Lab(6), unset: Some("none"), }
        /// mjil: continue the stopped run in this log folder from its last completed
        /// iteration, with the flags its params.json records (a flag given as well must
        /// equal the recorded one).
        resume: Option<PathBuf> = None, { resume_may_change: true, }
        /// mjil: use the expert data even when its transitions do not follow the env's
        /// physics (checked by replaying them; another env's data of the same widths is
        /// refused).
        allow_env_mismatch: bool = false, {}
        /// mjil: threads for rollouts (default: all cores). Results do not depend on it.
        num_threads: usize = default_threads(), { resume_may_change: true, default_words: Some("all cores"), }
        /// mjil: shadow-map size of video frames; 0 keeps the model's own 4096 (twice the
        /// cost).
        video_shadowsize: usize = VideoSettings::default().shadowsize, {}
        /// mjil: videos through the model's `track` camera, which follows the body: the
        /// default now; the flag stays for earlier command lines.
        video_track: bool = false, {}
        /// mjil: videos through Gymnasium 1.x's own default camera, a free camera that stays
        /// where the first frame was (the robot walks out of the picture); default: `track`.
        video_free_camera: bool = false, { conflicts: &["video_track"], }
        /// mjil: no rollout GIF in the TensorBoard event file (the MP4s are still written).
        no_tb_video: bool = false, {}
        /// mjil: write the aggregated DAgger dataset (dagger_data.pkl) every iteration; off
        /// by default, as it is most of a submission's size.
        save_dagger_data: bool = false, {}
        /// mjil: where log folders go.
        output_dir: PathBuf = PathBuf::from("data"), { resume_may_change: true, }
        /// mjil: write into exactly this new folder instead of a timestamped one in
        /// --output_dir (for scripts and schedulers that name their runs); it must not
        /// exist.
        logdir: Option<PathBuf> = None, { resume_may_change: true, conflicts: &["resume"], }
    }
}

impl BcDaggerConfig {
    /// The episode length rollouts run to: `--ep_len`, else the env's registered time limit
    /// (Reacher's 50, Pusher's 100, the others' 1000).
    pub fn episode_limit(&self) -> usize {
        self.ep_len.unwrap_or_else(|| {
            crate::env::facts(&self.env_name)
                .map_or(crate::env::MAX_EPISODE_STEPS, |f| f.max_episode_steps)
        })
    }
    /// `--dagger_beta_schedule`, or its `--dagger_beta`/`--dagger_beta_decay` spelling.
    pub fn beta_schedule(&self) -> BetaSchedule {
        match (
            self.dagger_beta_schedule,
            self.dagger_beta,
            self.dagger_beta_decay,
        ) {
            (Some(s), _, _) => s,
            (None, None, None) => BetaSchedule::default(),
            (None, b, d) => BetaSchedule::Exponential(b.unwrap_or(0.0), d.unwrap_or(1.0)),
        }
    }

    /// How the videos are drawn.
    pub fn video_settings(&self) -> VideoSettings {
        crate::run::video::video_settings(
            self.video_shadowsize,
            self.video_free_camera,
            self.no_tb_video,
        )
    }

    /// The config as params.json records it (`args`), with the β schedule resolved.
    pub fn recorded(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).expect("a config serializes");
        v["dagger_beta_schedule"] = self.beta_schedule().to_string().into();
        v
    }

    /// CS285's argument rules: BC is one iteration, DAgger more than one; sizes positive.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(Error::Config {
                name: name.into(),
                message,
            })
        };
        check_exp_name(&self.exp_name)?;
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
        crate::run::video::check_video_log_freq(self.video_log_freq)?;
        if self.ep_len == Some(0) {
            return bad("ep_len", "must be positive (got 0)".into());
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return bad(
                "learning_rate",
                format!("must be a positive number (got {})", self.learning_rate),
            );
        }
        self.validate_lab()
    }

    /// β mixes the expert into DAgger's data collection; behaviour cloning collects none, so
    /// a β setting on it would be ignored: it is refused instead. (params.json records the
    /// resolved schedule, constant:0 for BC, which a resume passes back.)
    fn refuse_beta_on_bc(&self) -> Result<()> {
        let given = [
            (
                "dagger_beta_schedule",
                self.dagger_beta_schedule
                    .is_some_and(|s| s != BetaSchedule::default()),
            ),
            ("dagger_beta", self.dagger_beta.is_some()),
            ("dagger_beta_decay", self.dagger_beta_decay.is_some()),
        ];
        match given.iter().find(|(_, on)| *on) {
            Some((name, _)) if !self.do_dagger => Err(Error::Config {
                name: name.to_string(),
                message: "only DAgger reads it (β sets who acts while DAgger collects \
                          data); behaviour cloning collects none: add --do_dagger, or drop it"
                    .into(),
            }),
            _ => Ok(()),
        }
    }

    /// mjil's settings' rules.
    fn validate_lab(&self) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(Error::Config {
                name: name.into(),
                message,
            })
        };
        self.beta_schedule().validate()?;
        self.refuse_beta_on_bc()?;
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return bad(
                "validation_fraction",
                format!("must lie in [0, 1) (got {})", self.validation_fraction),
            );
        }
        if self.history_len == 0 {
            return bad("history_len", "must be positive (got 0)".into());
        }
        if self.history_len > MAX_HISTORY_LEN {
            return bad(
                "history_len",
                format!(
                    "must be at most {MAX_HISTORY_LEN} (got {})",
                    self.history_len
                ),
            );
        }
        if self.num_expert_trajs == Some(0) {
            return bad("num_expert_trajs", "must be positive (got 0)".into());
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return bad(
                "dropout",
                format!("must lie in [0, 1) (got {})", self.dropout),
            );
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return bad(
                "weight_decay",
                format!("must be a non-negative number (got {})", self.weight_decay),
            );
        }
        Ok(())
    }
}

/// `--exp_name` becomes part of a folder name: one plain component, nothing that escapes
/// `--output_dir`.
pub fn check_exp_name(name: &str) -> Result<()> {
    if name.is_empty()
        || name.contains('/')
        || name.contains('\\')
        || name.contains("..")
        || name.contains('\0')
    {
        return Err(Error::Config {
            name: "exp_name".into(),
            message: format!(
                "{name:?} must be a plain name (no '/', '\\' or '..'), as it becomes part of \
                 the log folder's name"
            ),
        });
    }
    Ok(())
}
