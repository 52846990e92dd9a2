//! `mjil collect`: expert data in CS285's paths format from any expert on any env it fits,
//! optionally with DART-style supervisor noise (the noisy action is executed and kept as
//! `executed_action`, the clean one is the label). Episode k is the one `mjil expert` rolls
//! out for the same seed.
use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use crate::env::EnvOptions;
use crate::il::ExpertPolicy;
use crate::run::{Roller, RolloutActor, return_stats, save_paths};

#[derive(Debug, clap::Args)]
pub struct CollectArgs {
    /// The expert pickle (CS285 GaussianPolicy format).
    #[arg(long = "expert_policy_file")]
    pub expert_policy_file: PathBuf,
    /// Env id, e.g. Hopper-v4.
    #[arg(long = "env_name")]
    pub env_name: String,
    /// Whole episodes to collect.
    #[arg(long = "num_trajs", value_parser = super::hw1::count, allow_hyphen_values = true)]
    pub num_trajs: usize,
    /// The seed each episode's reset seed derives from: the same seed gives the episodes
    /// `mjil expert` rolls out.
    #[arg(long, default_value_t = 0, value_parser = super::replay::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Episode length limit (Gymnasium's 1000).
    #[arg(long = "ep_len", value_parser = super::hw1::count, allow_hyphen_values = true)]
    pub ep_len: Option<usize>,
    /// σ of the Gaussian noise added to each executed action (0: none).
    #[arg(
        long = "action_noise",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub action_noise: f64,
    /// The paths file to write (.pkl, or .npz by its name); never overwritten.
    #[arg(long)]
    pub output: PathBuf,
    /// Rollout threads (default: all cores); the data does not depend on it.
    #[arg(long = "num_threads", value_parser = super::hw1::count)]
    pub num_threads: Option<usize>,
}

pub fn run(args: &CollectArgs) -> Result<()> {
    if args.num_trajs == 0 {
        bail!("invalid setting num_trajs: must be positive (got 0)");
    }
    if args.ep_len == Some(0) {
        bail!("invalid setting ep_len: must be positive (got 0)");
    }
    if !(args.action_noise >= 0.0 && args.action_noise.is_finite()) {
        bail!(
            "invalid setting action_noise: must be a non-negative number (got {})",
            args.action_noise
        );
    }
    if args.output.exists() {
        bail!(
            "{} exists; mjil collect never overwrites a file",
            args.output.display()
        );
    }
    let file = crate::resolve_expert_path(&args.expert_policy_file).map_err(anyhow::Error::msg)?;
    let expert = ExpertPolicy::load(&file)?;
    if let Some(note) = expert.check_env(&args.env_name)? {
        eprintln!("{note}");
    }
    let threads = args
        .num_threads
        .unwrap_or_else(super::expert::default_threads)
        .clamp(1, crate::run::MAX_THREADS);
    let options = EnvOptions::with_max_episode_steps(args.ep_len);
    let mut roller = Roller::new(&args.env_name, &options, threads)?;
    let spec = roller.env().spec().clone();
    if expert.act_dim() != spec.act_dim {
        bail!(
            "{}: the expert gives {} actions, but {} takes {}",
            file.display(),
            expert.act_dim(),
            spec.id,
            spec.act_dim
        );
    }
    let actor = RolloutActor {
        learner: &expert,
        expert: None,
        beta: 0.0,
        action_noise: args.action_noise,
        stop: None,
    };
    // Stream 0, as `mjil expert`: the same seed gives the same episodes.
    let paths = roller
        .sample_n_trajectories(&actor, args.num_trajs, spec.max_episode_steps, args.seed, 0)
        .with_context(|| format!("rolling out {}", file.display()))?;
    save_paths(&args.output, &paths)?;
    let s = return_stats(&paths);
    println!(
        "wrote {}: {} trajectories, {} steps of {} on {} (action_noise {}); return mean {:.2} \
         std {:.2} min {:.2} max {:.2}",
        args.output.display(),
        paths.len(),
        paths.iter().map(|p| p.len()).sum::<usize>(),
        file.display(),
        spec.id,
        args.action_noise,
        s.mean,
        s.std,
        s.min,
        s.max
    );
    Ok(())
}
