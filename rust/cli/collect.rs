//! `mjil collect`: expert data in CS285's paths format, or as a Minari dataset, from any expert
//! on any env it fits, optionally with DART-style supervisor noise (the noisy action is
//! executed and kept as `executed_action`, the clean one is the label). Episode k is the one
//! `mjil expert` rolls out for the same seed.
use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use crate::env::{EnvOptions, EnvSpec};
use crate::il::ExpertPolicy;
use crate::run::data_check::ends_in_termination;
use crate::run::minari_write::{DatasetInfo, Episode, reference_scores, save};
use crate::run::rollout::{falls_at_once_warning, uniform_episodes};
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
    /// The paths file to write (.pkl, or .npz by its name); never overwritten. Not with
    /// `--format minari`, which writes to Minari's datasets folder.
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// What to write: `pkl` or `npz` (CS285's paths; by default as --output's name says), or
    /// `minari` (a Minari dataset, named by --dataset_id).
    #[arg(long, value_enum)]
    pub format: Option<Format>,
    #[command(flatten)]
    pub minari: MinariArgs,
    /// Uniformly random actions in the action bounds instead of the expert's (a `random`
    /// dataset); the expert then gives only the reference score.
    #[arg(long = "uniform_actions")]
    pub uniform_actions: bool,
    /// Rollout threads (default: all cores); the data does not depend on it.
    #[arg(long = "num_threads", value_parser = super::hw1::count)]
    pub num_threads: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Pkl,
    Npz,
    Minari,
}

/// A Minari dataset's name and metadata (Minari's `create_dataset` arguments).
#[derive(Debug, clap::Args)]
pub struct MinariArgs {
    /// The dataset's id, `(namespace/)name-v<version>` (e.g. mjil/hopper/expert-v0), written
    /// under MINARI_DATASETS_PATH, else ~/.minari/datasets; never overwritten.
    #[arg(long = "dataset_id")]
    pub dataset_id: Option<String>,
    /// The metadata's `algorithm_name` (default: the expert file's name).
    #[arg(long = "algorithm_name")]
    pub algorithm_name: Option<String>,
    /// The metadata's `author` (left out when not given).
    #[arg(long)]
    pub author: Option<String>,
    /// The metadata's `author_email` (left out when not given).
    #[arg(long = "author_email")]
    pub author_email: Option<String>,
    /// The metadata's `code_permalink` (left out when not given).
    #[arg(long = "code_permalink")]
    pub code_permalink: Option<String>,
    /// The metadata's `description` (left out when not given).
    #[arg(long)]
    pub description: Option<String>,
    /// The policy whose average return is `ref_max_score` (default: --expert_policy_file; a
    /// `medium` dataset names the expert here).
    #[arg(long = "ref_expert_policy_file")]
    pub ref_expert_policy_file: Option<PathBuf>,
    /// Episodes of random actions and of the expert whose average returns are the dataset's
    /// `ref_min_score` and `ref_max_score` (Minari's default 100; 0: no reference scores).
    #[arg(long = "num_episodes_average_score", default_value_t = 100, value_parser = clap::value_parser!(usize))]
    pub num_episodes_average_score: usize,
}

/// Where the data goes, checked before anything is rolled out.
enum Target {
    Paths(PathBuf),
    Minari(String),
}

fn target(args: &CollectArgs) -> Result<Target> {
    let format = args.format.unwrap_or(match &args.output {
        Some(p) if p.extension().is_some_and(|e| e == "npz") => Format::Npz,
        _ => Format::Pkl,
    });
    match (format, &args.output, &args.minari.dataset_id) {
        (Format::Minari, None, Some(id)) => {
            // Before any rollout, as a file output is checked.
            crate::run::minari_write::check_new(id)?;
            Ok(Target::Minari(id.clone()))
        }
        (Format::Minari, Some(_), _) => {
            bail!(
                "--format minari writes to Minari's datasets folder: give --dataset_id, not --output"
            )
        }
        (Format::Minari, None, None) => {
            bail!("--format minari needs --dataset_id (e.g. mjil/hopper/expert-v0)")
        }
        (_, _, Some(_)) => bail!("--dataset_id names a Minari dataset: add --format minari"),
        (_, None, None) => bail!("give --output (a .pkl or .npz file) or --format minari"),
        (f, Some(out), None) => {
            let npz = out.extension().is_some_and(|e| e == "npz");
            if npz != (f == Format::Npz) {
                bail!(
                    "--format {} does not match --output {}: its name ends the format",
                    if f == Format::Npz { "npz" } else { "pkl" },
                    out.display()
                );
            }
            if out.exists() {
                bail!(
                    "{} exists; mjil collect never overwrites a file",
                    out.display()
                );
            }
            Ok(Target::Paths(out.clone()))
        }
    }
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
    if args.uniform_actions && args.action_noise > 0.0 {
        bail!("--uniform_actions takes no --action_noise: its actions are random already");
    }
    let target = target(args)?;
    let threads = args
        .num_threads
        .unwrap_or_else(super::expert::default_threads)
        .clamp(1, crate::run::MAX_THREADS);
    let options = EnvOptions::with_max_episode_steps(args.ep_len);
    let mut roller = Roller::new(&args.env_name, &options, threads)?;
    let spec = roller.env().spec().clone();
    crate::run::resources::check_rollouts(
        ("num_trajs", args.num_trajs),
        ("ep_len", spec.max_episode_steps),
        spec.obs_dim,
        spec.act_dim,
    )?;
    let (file, expert) = load_expert(&args.expert_policy_file, &spec)?;
    // Stream 0, as `mjil expert`: the same seed gives the same episodes.
    let (paths, source) = if args.uniform_actions {
        let max = spec.max_episode_steps;
        let paths = uniform_episodes(roller.env_mut(), args.num_trajs, max, args.seed, 0)?;
        (paths, "uniform random actions".to_string())
    } else {
        let actor = RolloutActor {
            action_noise: args.action_noise,
            ..RolloutActor::of(&expert)
        };
        let max = spec.max_episode_steps;
        let paths = roller
            .sample_n_trajectories(&actor, args.num_trajs, max, args.seed, 0)
            .with_context(|| format!("rolling out {}", file.display()))?;
        if let Some(w) = falls_at_once_warning(&paths, max, &file, &spec.id) {
            eprintln!("{w}");
        }
        let name = file.file_name().unwrap_or_default().to_string_lossy();
        (paths, name.into_owned())
    };
    let written = match target {
        Target::Paths(out) => {
            save_paths(&out, &paths)?;
            out
        }
        Target::Minari(id) => save_minari(args, id, &source, &expert, &mut roller, &paths)?,
    };
    let s = return_stats(&paths);
    println!(
        "wrote {}: {} trajectories, {} steps of {} on {} (action_noise {}); return mean {:.2} \
         std {:.2} min {:.2} max {:.2}",
        written.display(),
        paths.len(),
        paths.iter().map(|p| p.len()).sum::<usize>(),
        source,
        spec.id,
        args.action_noise,
        s.mean,
        s.std,
        s.min,
        s.max
    );
    Ok(())
}

/// The paths as Minari dataset `id`, each episode's end a termination where the env says it
/// fell, with the reference scores of random actions and the expert.
fn save_minari(
    args: &CollectArgs,
    id: String,
    name: &str,
    expert: &ExpertPolicy,
    roller: &mut Roller,
    paths: &[crate::run::Trajectory],
) -> Result<PathBuf> {
    let spec = roller.env().spec().clone();
    let m = &args.minari;
    let n = m.num_episodes_average_score;
    let reference = match &m.ref_expert_policy_file {
        Some(p) => Some(load_expert(p, &spec)?.1),
        None => None,
    };
    let ref_scores = if n == 0 {
        None
    } else {
        let (min, max) =
            reference_scores(roller, reference.as_ref().unwrap_or(expert), n, args.seed)?;
        Some((min, max, n))
    };
    let name = name.to_string();
    let info = DatasetInfo {
        dataset_id: id,
        algorithm_name: Some(m.algorithm_name.clone().unwrap_or(name)),
        author: m.author.clone(),
        author_email: m.author_email.clone(),
        code_permalink: m.code_permalink.clone(),
        description: m.description.clone(),
        ref_scores,
    };
    let episodes = paths
        .iter()
        .map(|path| {
            Ok(Episode {
                path,
                terminated: ends_in_termination(&spec, path)?,
            })
        })
        .collect::<crate::error::Result<Vec<_>>>()?;
    Ok(save(&info, &episodes, &spec)?)
}

/// An expert file (resolved as everywhere) checked against the env: its recorded task and its
/// action width.
fn load_expert(given: &std::path::Path, spec: &EnvSpec) -> Result<(PathBuf, ExpertPolicy)> {
    let file = crate::resolve_expert_path(given).map_err(anyhow::Error::msg)?;
    let expert = ExpertPolicy::load(&file)?;
    if let Some(note) = expert.check_env(&spec.id)? {
        eprintln!("{note}");
    }
    if expert.act_dim() != spec.act_dim {
        bail!(
            "{}: the expert gives {} actions, but {} takes {}",
            file.display(),
            expert.act_dim(),
            spec.id,
            spec.act_dim
        );
    }
    Ok((file, expert))
}
