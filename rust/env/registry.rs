//! The env registry: `make("Hopper-v4", options)` with Gymnasium's ids, constructor-argument
//! names and `max_episode_steps`.
use std::path::PathBuf;

use super::ant::Ant;
use super::core::Env;
use super::half_cheetah::HalfCheetah;
use super::mujoco_env::MujocoEnv;
use super::walker::Walker;
use crate::error::{Error, Result};

/// Which of Gymnasium's env versions to reproduce.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    V4,
    V5,
}

/// Every id `make` knows, in Gymnasium's naming.
pub const ENV_IDS: [&str; 8] = [
    "Ant-v4",
    "Ant-v5",
    "HalfCheetah-v4",
    "HalfCheetah-v5",
    "Hopper-v4",
    "Hopper-v5",
    "Walker2d-v4",
    "Walker2d-v5",
];

/// Gymnasium's registered `max_episode_steps` for all four envs.
pub const MAX_EPISODE_STEPS: usize = 1000;

/// Constructor arguments for `make`, by Gymnasium's names (`ctrl_cost_weight=0.1`,
/// `healthy_z_range=0.8,2.0`, `terminate_when_unhealthy=false`), plus `max_episode_steps`.
#[derive(Debug, Clone, Default)]
pub struct EnvOptions {
    pub args: Vec<(String, String)>,
    pub max_episode_steps: Option<usize>,
}

impl EnvOptions {
    pub fn with_max_episode_steps(steps: Option<usize>) -> EnvOptions {
        EnvOptions {
            args: Vec::new(),
            max_episode_steps: steps,
        }
    }
    /// Parses `name=value` pairs.
    pub fn parse_args(pairs: &[String]) -> Result<Vec<(String, String)>> {
        pairs
            .iter()
            .map(|p| {
                p.split_once('=')
                    .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                    .ok_or_else(|| Error::Config {
                        name: "env option".into(),
                        message: format!("'{p}' is not name=value"),
                    })
            })
            .collect()
    }
}

/// gymnasium/envs/mujoco/assets: of `.venv`, or of the host's gymnasium inside Python.
pub fn assets_dir() -> Result<PathBuf> {
    let dir = mjil_bindings::python::gymnasium_assets().map_err(|_| Error::MissingAssets {
        path: mjil_bindings::python::venv_dir().join("lib"),
    })?;
    if !dir.is_dir() {
        return Err(Error::MissingAssets { path: dir });
    }
    Ok(dir)
}

enum Opt<'a> {
    F64(&'a mut f64),
    Bool(&'a mut bool),
    Range(&'a mut (f64, f64)),
    Str(&'a mut String),
    Usize(&'a mut usize),
}

fn apply(
    id: &str,
    args: &[(String, String)],
    mut fields: Vec<(&'static str, Opt<'_>)>,
) -> Result<()> {
    for (name, value) in args {
        let Some((_, field)) = fields.iter_mut().find(|(n, _)| n == name) else {
            return Err(Error::UnknownOption {
                env: id.into(),
                name: name.clone(),
                known: fields
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        let bad = |expected| Error::BadOption {
            env: id.into(),
            name: name.clone(),
            expected,
            value: value.clone(),
        };
        match field {
            Opt::F64(x) => **x = parse_f64(value).ok_or_else(|| bad("a number"))?,
            Opt::Usize(x) => **x = value.parse().map_err(|_| bad("a whole number"))?,
            Opt::Str(x) => **x = value.clone(),
            Opt::Bool(x) => {
                **x = match value.to_ascii_lowercase().as_str() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    _ => return Err(bad("true or false")),
                }
            }
            Opt::Range(x) => {
                let v = value.trim_matches(|c| c == '(' || c == ')');
                let (lo, hi) = v
                    .split_once(',')
                    .ok_or_else(|| bad("two numbers 'low,high'"))?;
                **x = (
                    parse_f64(lo).ok_or_else(|| bad("two numbers 'low,high'"))?,
                    parse_f64(hi).ok_or_else(|| bad("two numbers 'low,high'"))?,
                );
            }
        }
    }
    Ok(())
}

fn parse_f64(s: &str) -> Option<f64> {
    match s.trim() {
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        t => t.parse().ok(),
    }
}

/// Builds the env `id` with `options`; an unknown id or option is an error listing the known ones.
pub fn make(id: &str, options: &EnvOptions) -> Result<Box<dyn Env>> {
    let (name, version) = match id.rsplit_once("-v") {
        Some((n, "4")) => (n, Version::V4),
        Some((n, "5")) => (n, Version::V5),
        _ => ("", Version::V4),
    };
    let assets = assets_dir()?;
    let steps = options.max_episode_steps.unwrap_or(MAX_EPISODE_STEPS);
    let v5 = version == Version::V5;
    let args = &options.args;
    match name {
        "Hopper" | "Walker2d" => {
            let mut t = if name == "Hopper" {
                Walker::hopper(version)
            } else {
                Walker::walker2d(version)
            };
            let mut state_range = t.healthy_state_range.unwrap_or_default();
            let mut f = vec![
                (
                    "forward_reward_weight",
                    Opt::F64(&mut t.forward_reward_weight),
                ),
                ("ctrl_cost_weight", Opt::F64(&mut t.ctrl_cost_weight)),
                ("healthy_reward", Opt::F64(&mut t.healthy_reward)),
                (
                    "terminate_when_unhealthy",
                    Opt::Bool(&mut t.terminate_when_unhealthy),
                ),
                ("healthy_z_range", Opt::Range(&mut t.healthy_z_range)),
                (
                    "healthy_angle_range",
                    Opt::Range(&mut t.healthy_angle_range),
                ),
                ("reset_noise_scale", Opt::F64(&mut t.reset_noise_scale)),
                (
                    "exclude_current_positions_from_observation",
                    Opt::Bool(&mut t.exclude_current_positions_from_observation),
                ),
            ];
            if name == "Hopper" {
                f.push(("healthy_state_range", Opt::Range(&mut state_range)));
            }
            if v5 {
                f.push(("xml_file", Opt::Str(&mut t.xml_file)));
                f.push(("frame_skip", Opt::Usize(&mut t.frame_skip)));
            }
            apply(id, args, f)?;
            if t.healthy_state_range.is_some() {
                t.healthy_state_range = Some(state_range);
            }
            Ok(Box::new(MujocoEnv::new(id, t, &assets, steps)?))
        }
        "HalfCheetah" => {
            let mut t = HalfCheetah::new(version);
            let mut f = vec![
                (
                    "forward_reward_weight",
                    Opt::F64(&mut t.forward_reward_weight),
                ),
                ("ctrl_cost_weight", Opt::F64(&mut t.ctrl_cost_weight)),
                ("reset_noise_scale", Opt::F64(&mut t.reset_noise_scale)),
                (
                    "exclude_current_positions_from_observation",
                    Opt::Bool(&mut t.exclude_current_positions_from_observation),
                ),
            ];
            if v5 {
                f.push(("xml_file", Opt::Str(&mut t.xml_file)));
                f.push(("frame_skip", Opt::Usize(&mut t.frame_skip)));
            }
            apply(id, args, f)?;
            Ok(Box::new(MujocoEnv::new(id, t, &assets, steps)?))
        }
        "Ant" => {
            let mut t = Ant::new(version);
            let mut f = vec![
                ("xml_file", Opt::Str(&mut t.xml_file)),
                ("ctrl_cost_weight", Opt::F64(&mut t.ctrl_cost_weight)),
                ("contact_cost_weight", Opt::F64(&mut t.contact_cost_weight)),
                ("healthy_reward", Opt::F64(&mut t.healthy_reward)),
                (
                    "terminate_when_unhealthy",
                    Opt::Bool(&mut t.terminate_when_unhealthy),
                ),
                ("healthy_z_range", Opt::Range(&mut t.healthy_z_range)),
                (
                    "contact_force_range",
                    Opt::Range(&mut t.contact_force_range),
                ),
                ("reset_noise_scale", Opt::F64(&mut t.reset_noise_scale)),
                (
                    "exclude_current_positions_from_observation",
                    Opt::Bool(&mut t.exclude_current_positions_from_observation),
                ),
            ];
            if v5 {
                f.push(("frame_skip", Opt::Usize(&mut t.frame_skip)));
                f.push((
                    "forward_reward_weight",
                    Opt::F64(&mut t.forward_reward_weight),
                ));
                f.push(("main_body", Opt::Str(&mut t.main_body)));
                f.push((
                    "include_cfrc_ext_in_observation",
                    Opt::Bool(&mut t.include_cfrc_ext_in_observation),
                ));
            } else {
                f.push(("use_contact_forces", Opt::Bool(&mut t.use_contact_forces)));
            }
            apply(id, args, f)?;
            Ok(Box::new(MujocoEnv::new(id, t, &assets, steps)?))
        }
        _ => Err(Error::UnknownEnv {
            id: id.into(),
            known: ENV_IDS.join(", "),
        }),
    }
}
