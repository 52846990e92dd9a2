//! BC and DAgger as an `Algorithm` of the experiment core: CS285 hw1's run, from its config
//! (`BcDaggerConfig`) to the `Trainer`.
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use super::config::BcDaggerConfig;
use super::inputs::Inputs;
use super::trainer::{Trainer, logdir_name};
use crate::error::{Error, Result};
use crate::exp::{Algorithm, Observer, Place, RunDir, RunSummary, Setting};
use crate::run::video::MAX_NVIDEO;

/// CS285 hw1: behaviour cloning (`n_iter` 1) and DAgger (`--do_dagger`).
pub struct BcDagger;

impl Algorithm for BcDagger {
    type Config = BcDaggerConfig;
    type Inputs = Inputs;

    const NAME: &'static str = "hw1";
    const ABOUT: &'static str = "Behaviour cloning and DAgger, with CS285 hw1's flags";

    fn settings() -> &'static [Setting] {
        BcDaggerConfig::SETTINGS
    }

    fn command() -> &'static str {
        "run_hw1"
    }

    fn columns() -> &'static [&'static str] {
        &super::COLUMNS
    }

    fn env_name(cfg: &BcDaggerConfig) -> &str {
        &cfg.env_name
    }

    fn iterations(cfg: &BcDaggerConfig) -> usize {
        cfg.n_iter
    }

    fn method(cfg: &BcDaggerConfig) -> &'static str {
        if cfg.do_dagger { "DAgger" } else { "BC" }
    }

    fn input_files(cfg: &BcDaggerConfig) -> Vec<PathBuf> {
        let mut files = vec![cfg.expert_policy_file.clone(), cfg.expert_data.clone()];
        files.extend(cfg.init_policy.clone());
        files
    }

    /// The homework's names: `q1_` for BC, `q2_` for DAgger, then the experiment and env.
    fn sweep_run_name(cfg: &BcDaggerConfig, param: &str, value: &str, seed: u64) -> String {
        let prefix = if cfg.do_dagger { "q2_" } else { "q1_" };
        format!(
            "{prefix}{}_{}_{param}{value}_seed{seed}",
            cfg.exp_name, cfg.env_name
        )
    }

    fn sweep_notes(cfg: &BcDaggerConfig) -> Vec<String> {
        if cfg.video_log_freq == -1 {
            return Vec::new();
        }
        vec![format!(
            "note: video logging is on (--video_log_freq {}): every run renders two rollouts per \
             video iteration (about 20 s each on a CPU); add --video_log_freq -1 to skip it",
            cfg.video_log_freq
        )]
    }

    fn place(cfg: &BcDaggerConfig) -> Place<'_> {
        Place {
            resume: cfg.resume.as_deref(),
            logdir: cfg.logdir.as_deref(),
            output_dir: &cfg.output_dir,
        }
    }

    fn set_resume(cfg: &mut BcDaggerConfig, dir: PathBuf) {
        cfg.resume = Some(dir);
        cfg.logdir = None;
    }

    fn validate(cfg: &BcDaggerConfig) -> Result<()> {
        Inputs::check_config(cfg).map(|_| ())
    }

    /// The homework's expert paths (`cs285/policies/experts/Ant.pkl`) resolved through the
    /// expert folders when they do not exist as given.
    fn resolve_paths(cfg: &mut BcDaggerConfig) -> Result<()> {
        for (name, path) in [
            ("expert_policy_file", &mut cfg.expert_policy_file),
            ("expert_data", &mut cfg.expert_data),
        ] {
            *path = crate::resolve_expert_path(path).map_err(|message| Error::Config {
                name: name.into(),
                message,
            })?;
        }
        // Absolute: params.json must name the inputs wherever a rerun or resume starts.
        for p in [&mut cfg.expert_policy_file, &mut cfg.expert_data]
            .into_iter()
            .chain(cfg.init_policy.as_mut())
        {
            crate::run::paths::absolute_input(p)?;
        }
        Ok(())
    }

    fn record(cfg: &BcDaggerConfig) -> serde_json::Value {
        cfg.recorded()
    }

    fn load(cfg: &BcDaggerConfig) -> Result<(Inputs, Vec<String>)> {
        let mut notes = Vec::new();
        if cfg.no_gpu || cfg.which_gpu != 0 {
            notes.push(
                "note: --no_gpu/--which_gpu are accepted for CS285 compatibility; mjil runs on \
                 the CPU"
                    .to_string(),
            );
        }
        let inputs = Inputs::load(cfg)?;
        notes.extend(inputs.warnings.iter().cloned());
        notes.extend(inputs.notes.iter().cloned());
        notes.extend(costs(cfg));
        Ok((inputs, notes))
    }

    fn folder_name(cfg: &BcDaggerConfig) -> String {
        logdir_name(cfg.do_dagger, &cfg.exp_name, &cfg.env_name)
    }

    fn train(
        cfg: &BcDaggerConfig,
        inputs: Inputs,
        dir: &RunDir,
        stop: &AtomicBool,
        observer: Option<Observer<'_>>,
    ) -> Result<RunSummary> {
        Trainer::new(cfg, dir, inputs, stop)?
            .observed(observer)
            .run()
    }
}

/// What the video settings will cost, and an evaluation too short for a spread.
fn costs(cfg: &BcDaggerConfig) -> Vec<String> {
    let mut out = Vec::new();
    let ep_len = cfg.episode_limit();
    if cfg.video_log_freq > 0 {
        let iterations = (0..cfg.n_iter as i64)
            .filter(|i| i % cfg.video_log_freq == 0)
            .count();
        // Up to two rollouts of ep_len frames each; their time is estimated from the first
        // frame drawn (`VideoRecorder::estimate`), since it depends on the machine's CPU or GPU.
        let frames = iterations * MAX_NVIDEO * ep_len;
        out.push(format!(
            "videos: {iterations} video iteration(s), up to {frames} frames (timed at the first \
             frame drawn); --video_log_freq -1 turns them off"
        ));
    }
    if cfg.eval_batch_size <= ep_len {
        out.push(format!(
            "warning: --eval_batch_size {} <= ep_len {ep_len}: each evaluation may be a single \
             rollout (Eval_StdReturn 0.0; Eval_NumRollouts says how many); use --eval_batch_size \
             {} for at least 5",
            cfg.eval_batch_size,
            5 * ep_len
        ));
    }
    out
}
