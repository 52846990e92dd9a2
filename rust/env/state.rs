//! An env's whole state between two steps (`EnvState`): what a copy, a pickle or a
//! checkpoint needs to continue the same trajectory bit for bit.
use serde::{Deserialize, Serialize};

use super::info::{Info, InfoValue};
use super::rng::ResetRng;
use crate::error::{Error, Result};

/// Everything the next `step` or `reset(None)` reads: MuJoCo's integration state (time, qpos,
/// qvel, act, warm start, controls, ...), the body positions the last step left, the
/// reset-noise generator, the step counter, the last observation, reward, flags and infos. The task's options are not in it: it restores
/// into an env made with the same id and options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvState {
    pub id: String,
    /// `mj_getState(m, d, ·, mjSTATE_INTEGRATION)`.
    #[serde(with = "crate::bits::many")]
    pub physics: Vec<f64>,
    /// Body positions (`xpos`) and centres of mass (`xipos`) as the last step left them: the
    /// next step's reward reads them before it steps (Ant's torso, Humanoid's centre of mass,
    /// Reacher-v4's fingertip), and `mj_step` leaves them at its last integrator stage (RK4's
    /// for Ant), not at the state itself.
    #[serde(with = "crate::bits::many")]
    pub xpos: Vec<f64>,
    #[serde(with = "crate::bits::many")]
    pub xipos: Vec<f64>,
    pub rng: ResetRng,
    pub elapsed_steps: usize,
    #[serde(with = "crate::bits::many")]
    pub obs: Vec<f64>,
    #[serde(with = "crate::bits::one")]
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: Vec<(String, InfoBits)>,
    pub reset_info: Vec<(String, InfoBits)>,
}

/// An info value as its bit patterns: a number as one integer (the only form of older
/// states, which therefore still load), an array as a list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InfoBits {
    Number(u64),
    Array(Vec<u64>),
}

/// An info's entries as owned pairs.
pub(crate) fn info_pairs(info: &Info) -> Vec<(String, InfoBits)> {
    info.iter()
        .map(|(k, v)| {
            let bits = match v {
                InfoValue::Number(x) => InfoBits::Number(x.to_bits()),
                InfoValue::Array(a) => InfoBits::Array(a.iter().map(|x| x.to_bits()).collect()),
            };
            (k.to_string(), bits)
        })
        .collect()
}

/// The info of `pairs`, each key one of `keys` (the env's declared info keys).
pub(crate) fn info_from_pairs(
    env: &str,
    pairs: &[(String, InfoBits)],
    keys: &[&'static str],
) -> Result<Info> {
    let mut info = Info::default();
    for (name, value) in pairs {
        let key = keys
            .iter()
            .copied()
            .find(|k| *k == name.as_str())
            .ok_or_else(|| Error::StateMismatch {
                env: env.to_string(),
                field: "info",
                expected: format!("one of {}", keys.join(", ")),
                actual: name.clone(),
            })?;
        match value {
            InfoBits::Number(x) => info.set(key, f64::from_bits(*x)),
            InfoBits::Array(a) => {
                let a: Vec<f64> = a.iter().map(|&x| f64::from_bits(x)).collect();
                info.set_array(key, &a);
            }
        }
    }
    Ok(info)
}
