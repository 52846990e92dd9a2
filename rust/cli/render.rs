//! `mjil render`: one episode of a policy (an mjil safetensors file or a CS285 expert) as an
//! MP4, drawn by Gymnasium's renderer from the states the Rust env visited.
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};

use crate::env::{EnvOptions, make};
use crate::il::ExpertPolicy;
use crate::log::console::progress_bar;
use crate::nn::load_policy;
use crate::run::{Policy, RolloutActor, VideoRecorder, VideoSettings, record_episode};

#[derive(Debug, clap::Args)]
#[command(group = clap::ArgGroup::new("who").required(true).args(["policy", "expert_policy_file"]))]
pub struct RenderArgs {
    /// Env id, e.g. Hopper-v4.
    #[arg(long)]
    pub env: String,
    /// A policy run_hw1 saved (policy_itr_<N>.safetensors).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// A CS285 expert pickle.
    #[arg(long = "expert_policy_file")]
    pub expert_policy_file: Option<PathBuf>,
    /// The MP4 to write.
    #[arg(long)]
    pub out: PathBuf,
    /// The seed the episode's reset derives from.
    #[arg(long, default_value_t = 0, value_parser = super::replay::parse_seed, allow_hyphen_values = true)]
    pub seed: u64,
    /// Most steps (frames) of the episode; it also ends where the env terminates.
    #[arg(long, default_value_t = crate::env::MAX_EPISODE_STEPS)]
    pub steps: usize,
    /// The frame's width in pixels.
    #[arg(long, default_value_t = VideoSettings::default().width)]
    pub width: usize,
    /// The frame's height in pixels.
    #[arg(long, default_value_t = VideoSettings::default().height)]
    pub height: usize,
    /// Shadow-map size; 0 keeps the model's own (4096), at twice the cost per frame.
    #[arg(long, default_value_t = VideoSettings::default().shadowsize)]
    pub shadowsize: usize,
    /// Draw through the model's `track` camera, which follows the body, instead of
    /// Gymnasium's default view.
    #[arg(long)]
    pub track: bool,
}

pub fn run(args: &RenderArgs) -> Result<()> {
    if args.steps == 0 {
        bail!("--steps must be positive (got 0)");
    }
    let options = EnvOptions::with_max_episode_steps(Some(args.steps));
    let mut env = make(&args.env, &options)?;
    let spec = env.spec().clone();
    let (obs_dim, act_dim) = (spec.obs_dim, spec.act_dim);
    let policy: Box<dyn Policy> = match (&args.policy, &args.expert_policy_file) {
        (Some(p), _) => Box::new(load_policy(p, Some((obs_dim, act_dim, &spec.id)))?),
        (None, Some(p)) => {
            let p = crate::resolve_expert_path(p).map_err(anyhow::Error::msg)?;
            let expert = ExpertPolicy::load(&p)?;
            if let Some(note) = expert.check_env(&spec.id)? {
                eprintln!("{note}");
            }
            // As in run_hw1: observations are zero-padded to the expert's input (CS285's Ant
            // expert reads 111 values, Ant-v4 gives 27), but the actions must fit.
            if expert.act_dim() != act_dim {
                bail!(
                    "{}: the expert gives {} actions, but {} takes {act_dim}",
                    p.display(),
                    expert.act_dim(),
                    spec.id
                );
            }
            Box::new(expert)
        }
        (None, None) => bail!("give --policy or --expert_policy_file"),
    };
    let settings = VideoSettings {
        width: args.width,
        height: args.height,
        shadowsize: args.shadowsize,
        track: args.track,
        tb_gif: false,
    };
    let mut recorder = VideoRecorder::new(&spec, &options, settings, 1)?;
    let actor = RolloutActor::of(policy.as_ref());
    let episode = record_episode(env.as_mut(), &actor, args.steps, args.seed)?;
    let pb = progress_bar(true, episode.frames as u64, "render");
    let start = Instant::now();
    let frames = recorder
        .write_mp4(&episode, &args.out, &pb, None)
        .with_context(|| format!("rendering {}", args.out.display()))?;
    pb.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{}: {frames} frames of {}x{} at {} fps, return {:.2}; drawn in {secs:.2} s ({:.1} frames/s)",
        args.out.display(),
        args.width,
        args.height,
        recorder.fps(),
        episode.total_reward,
        frames as f64 / secs
    );
    Ok(())
}
