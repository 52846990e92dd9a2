//! An off-policy run's memory before its folder exists: the networks with their Adams, the replay buffer
//! and a minibatch's passes, against what this machine has available, so that a setting too
//! large for it (`--hidden_size 1000000`, `--batch_size 100000000`) is refused, naming it,
//! instead of aborting on the allocation.
use super::config::SacConfig;
use crate::error::Result;
use crate::run::resources::fits;

/// What sizes an off-policy run's memory.
#[derive(Debug, Clone, Copy)]
pub struct Sizes {
    pub hidden_size: usize,
    /// Rows of one minibatch (an imitation batch holds the policy's and the expert's).
    pub batch_rows: usize,
    pub buffer_size: usize,
    pub total_timesteps: usize,
    /// Episodes of one evaluation, each kept whole (its observations and actions) until its
    /// return is counted.
    pub eval_episodes: usize,
}

impl Sizes {
    pub fn of(cfg: &SacConfig) -> Sizes {
        Sizes {
            hidden_size: cfg.hidden_size,
            batch_rows: cfg.batch_size,
            buffer_size: cfg.buffer_size,
            total_timesteps: cfg.total_timesteps,
            eval_episodes: cfg.eval_episodes,
        }
    }
}

/// An upper estimate of a run's memory, in checked arithmetic (`None`: beyond u128).
fn estimate_bytes(cfg: &Sizes, obs_dim: usize, act_dim: usize) -> Option<u128> {
    let u = |x: usize| x as u128;
    let (h, obs, act) = (u(cfg.hidden_size), u(obs_dim), u(act_dim));
    let layer = |i: u128, o: u128| i.checked_mul(o)?.checked_add(o);
    // The actor: two hidden layers, the mean and log-std heads.
    let actor = layer(obs, h)?
        .checked_add(layer(h, h)?)?
        .checked_add(layer(h, act)?.checked_mul(2)?)?;
    // A critic of (observation, action): two hidden layers and one value.
    let critic = layer(obs.checked_add(act)?, h)?
        .checked_add(layer(h, h)?)?
        .checked_add(layer(h, 1)?)?;
    // f32 weights, gradients and Adam's two moments of the actor and both critics; the two
    // targets hold weights only.
    let trained = actor.checked_add(critic.checked_mul(2)?)?.checked_mul(16)?;
    let targets = critic.checked_mul(2)?.checked_mul(4)?;
    // A minibatch through every network: activations and their gradients, forward and back,
    // of the widest layer, for the actor and the four critic passes, as f32.
    let widest = h.max(obs.checked_add(act)?);
    let passes = u(cfg.batch_rows)
        .checked_mul(widest)?
        .checked_mul(16)?
        .checked_mul(6)?;
    // The replay buffer: observation, next observation, action, reward and done flag, f32.
    let row = obs
        .checked_mul(2)?
        .checked_add(act)?
        .checked_add(2)?
        .checked_mul(4)?;
    let replay = u(cfg.buffer_size)
        .min(u(cfg.total_timesteps))
        .checked_mul(row)?;
    // An evaluation's episodes, at most the longest time limit each.
    let eval = crate::run::resources::rollout_bytes(
        cfg.eval_episodes,
        crate::env::MAX_EPISODE_STEPS,
        obs_dim,
        act_dim,
    )?;
    trained
        .checked_add(targets)?
        .checked_add(passes)?
        .checked_add(replay)?
        .checked_add(eval)
}

/// Refuses a run this machine cannot hold, naming the settings that size it.
pub fn check_memory(cfg: &Sizes, obs_dim: usize, act_dim: usize) -> Result<()> {
    check_memory_named(cfg, obs_dim, act_dim, "hidden_size")
}

/// `check_memory` for networks whose width is the setting `width` (DAC's discriminator's is
/// `disc_hidden_size`).
pub fn check_memory_named(cfg: &Sizes, obs_dim: usize, act_dim: usize, width: &str) -> Result<()> {
    let sizes = format!(
        "{width} {}, batch_size {}, buffer_size {}, total_timesteps {}, eval_episodes {}",
        cfg.hidden_size, cfg.batch_rows, cfg.buffer_size, cfg.total_timesteps, cfg.eval_episodes
    );
    fits(
        estimate_bytes(cfg, obs_dim, act_dim),
        &format!("{width}/batch_size/buffer_size/eval_episodes"),
        &sizes,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cleanrls_sizes_fit_and_absurd_ones_are_refused_naming_them() {
        let cfg: SacConfig = crate::exp::setting::from_given(
            SacConfig::SETTINGS,
            &serde_json::from_str(r#"{"env_name": "HalfCheetah-v4"}"#).unwrap(),
        )
        .unwrap();
        // CleanRL's defaults on HalfCheetah: the 1M-row buffer is most of it, about 150 MB.
        let n = estimate_bytes(&Sizes::of(&cfg), 17, 6).unwrap();
        assert!((100 << 20..300 << 20).contains(&n), "{n}");
        let huge = SacConfig {
            hidden_size: 1_000_000,
            ..cfg.clone()
        };
        let e = check_memory(&Sizes::of(&huge), 17, 6)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("hidden_size 1000000") && e.contains("available"),
            "{e}"
        );
        let batch = SacConfig {
            batch_size: 100_000_000,
            buffer_size: 100_000_000,
            ..cfg.clone()
        };
        assert!(check_memory(&Sizes::of(&batch), 17, 6).is_err());
        // An evaluation of a billion episodes (each kept whole until its return is counted).
        let eval = SacConfig {
            eval_episodes: 1_000_000_000,
            ..cfg
        };
        let e = check_memory(&Sizes::of(&eval), 17, 6)
            .unwrap_err()
            .to_string();
        assert!(e.contains("eval_episodes 1000000000"), "{e}");
    }
}
