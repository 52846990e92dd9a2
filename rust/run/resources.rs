//! The machine's limits a run is held to before it starts: threads (every core by default,
//! at most `MAX_THREADS`) and memory (an estimate against `MemAvailable`).
use crate::error::{Error, Result};

/// The most rollout threads a run may ask for: more than any machine here has cores, and far
/// below what would exhaust memory (each thread holds an env).
pub const MAX_THREADS: usize = 256;

/// The thread count a run, a sweep or a vector env takes by default: every core (results do
/// not depend on it).
pub fn default_threads() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(MAX_THREADS)
}

/// The memory of `episodes` episodes of at most `steps` steps each, kept whole (observation,
/// next observation, action, reward and flags as f64) until they are counted or written.
pub fn rollout_bytes(
    episodes: usize,
    steps: usize,
    obs_dim: usize,
    act_dim: usize,
) -> Option<u128> {
    let row = (obs_dim as u128)
        .checked_mul(2)?
        .checked_add(act_dim as u128)?
        .checked_add(4)?
        .checked_mul(8)?;
    (episodes as u128)
        .checked_mul(steps as u128)?
        .checked_mul(row)
}

/// Refuses rollouts (`mjil expert --episodes`, `mjil collect --num_trajs`) this machine
/// cannot hold, naming the two settings that size them.
pub fn check_rollouts(
    episodes: (&str, usize),
    steps: (&str, usize),
    obs_dim: usize,
    act_dim: usize,
) -> Result<()> {
    fits(
        rollout_bytes(episodes.1, steps.1, obs_dim, act_dim),
        &format!("{}/{}", episodes.0, steps.0),
        &format!("{} {}, {} {}", episodes.0, episodes.1, steps.0, steps.1),
    )
}

/// A run's estimated need (`None`: beyond u128) against this machine's available memory: an
/// error naming the settings (`name`) and their values (`sizes`) when it does not fit.
pub fn fits(need: Option<u128>, name: &str, sizes: &str) -> Result<()> {
    match (need, available_memory()) {
        (Some(n), Some(a)) if n <= a as u128 => Ok(()),
        (Some(_), None) => Ok(()),
        (n, a) => Err(Error::Config {
            name: name.into(),
            message: format!(
                "the run would need {} of memory ({sizes}); this machine has {} available",
                n.map_or_else(|| "more than 2^128 bytes".into(), human_bytes),
                a.map_or_else(|| "unknown".into(), |a| human_bytes(a as u128)),
            ),
        }),
    }
}

fn human_bytes(n: u128) -> String {
    let gib = n as f64 / (1u64 << 30) as f64;
    if gib >= 1.0 {
        format!("{gib:.1} GiB")
    } else {
        format!("{:.1} MiB", n as f64 / (1u64 << 20) as f64)
    }
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}
