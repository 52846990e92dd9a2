//! `mjil expert`: rolls a CS285 expert out and reports its returns.
use std::path::PathBuf;

use anyhow::{Context, Result};

use crate::env::EnvOptions;
use crate::il::ExpertPolicy;
use crate::run::{Roller, RolloutActor, return_stats};

#[derive(Debug, clap::Args)]
pub struct ExpertArgs {
    /// Env id, e.g. Ant-v4.
    #[arg(long)]
    pub env: String,
    /// The expert pickle (CS285 GaussianPolicy format).
    #[arg(long = "expert_policy_file")]
    pub expert_policy_file: PathBuf,
    /// Episodes to roll out.
    #[arg(long, default_value_t = 5)]
    pub episodes: usize,
    /// The seed each episode's reset seed derives from: the same seed gives the episodes
    /// `mjil collect` writes.
    #[arg(long, default_value_t = 0, value_parser = super::replay::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Episode length limit (Gymnasium's 1000).
    #[arg(long = "ep_len")]
    pub ep_len: Option<usize>,
    /// Rollout threads (default: all cores); the returns do not depend on it.
    #[arg(long = "num_threads")]
    pub num_threads: Option<usize>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub use crate::run::default_threads;

pub fn run(args: &ExpertArgs) -> Result<()> {
    let file = crate::resolve_expert_path(&args.expert_policy_file).map_err(anyhow::Error::msg)?;
    let expert = ExpertPolicy::load(&file)?;
    if let Some(note) = expert.check_env(&args.env)? {
        eprintln!("{note}");
    }
    let mut roller = Roller::new(
        &args.env,
        &EnvOptions::with_max_episode_steps(args.ep_len),
        args.num_threads.unwrap_or_else(default_threads),
    )?;
    let ep_len = roller.env().spec().max_episode_steps;
    let spec = roller.env().spec();
    crate::run::resources::check_rollouts(
        ("episodes", args.episodes),
        ("ep_len", ep_len),
        spec.obs_dim,
        spec.act_dim,
    )?;
    let actor = RolloutActor::of(&expert);
    let paths = roller
        .sample_n_trajectories(&actor, args.episodes, ep_len, args.seed, 0)
        .with_context(|| format!("rolling out {}", args.expert_policy_file.display()))?;
    if let Some(w) = crate::run::rollout::falls_at_once_warning(&paths, ep_len, &file, &args.env) {
        eprintln!("{w}");
    }
    let s = return_stats(&paths);
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "env": args.env, "expert_policy_file": args.expert_policy_file, "seed": args.seed,
                "episodes": s.episodes, "mean_return": s.mean, "std_return": s.std,
                "max_return": s.max, "min_return": s.min, "mean_ep_len": s.mean_len,
                "returns": paths.iter().map(|p| p.total_reward()).collect::<Vec<f64>>(),
            })
        );
    } else {
        println!(
            "{} expert on {}: {} episodes",
            args.expert_policy_file.display(),
            args.env,
            s.episodes
        );
        println!(
            "return mean {:.2} std {:.2} min {:.2} max {:.2}; mean episode length {:.1}",
            s.mean, s.std, s.min, s.max, s.mean_len
        );
    }
    Ok(())
}
