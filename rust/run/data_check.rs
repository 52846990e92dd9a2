//! Whether expert data is physically this env's: its observations are restored as states and
//! its actions stepped, and the env must arrive where the data says. Widths alone cannot tell
//! HalfCheetah's 17/6 data from Walker2d's.
use std::path::Path;

use super::paths::Trajectory;
use crate::env::{EnvOptions, EnvSpec, ObsLayout, facts, make, registered};
use crate::error::{Error, Result};

/// Transitions replayed from the first path (or fewer, when it is shorter).
const TRANSITIONS: usize = 50;

/// Median of `|predicted − recorded next observation| / |recorded change|` at or above which
/// the data is taken for another env's. Measured on CS285's v4 files: 0.0000 (HalfCheetah,
/// Walker2d), 0.024 (Ant), 0.043 (Hopper) on their own envs; HalfCheetah's on Walker2d-v4
/// 1.08, Walker2d's on HalfCheetah-v4 13.5 (tests/integration/experts.rs prints them).
pub const MISMATCH: f64 = 0.2;

/// How far the data's transitions are from this env's physics (see `MISMATCH`); `None` when
/// the env declares its observation is not `qpos[k:]` then `qvel` (nothing to restore a state
/// from).
pub fn physics_mismatch(env_id: &str, paths: &[Trajectory]) -> Result<Option<f64>> {
    let facts = facts(env_id)?;
    if facts.obs_layout != ObsLayout::State {
        return Ok(None);
    }
    let mut env = make(env_id, &EnvOptions::default())?;
    let spec = env.spec().clone();
    // The positions the observation leaves out (x, and y for Ant), which the dynamics on flat
    // ground do not depend on: restored as any value, they change nothing.
    let skipped = facts.excluded_positions;
    let Some(npos) = spec.nq.checked_sub(skipped) else {
        return Ok(None);
    };
    let width = npos + spec.nv;
    let Some(path) = paths.first() else {
        return Ok(None);
    };
    if path.ob_dim < width || path.ac_dim != spec.act_dim || spec.obs_dim < width {
        return Ok(None);
    }
    let (ob, ac) = (path.ob_dim, path.ac_dim);
    let mut ratios = Vec::new();
    let mut qpos = vec![0.0; spec.nq];
    for t in 0..path.len().min(TRANSITIONS) {
        if path.terminal[t] != 0.0 {
            break;
        }
        let obs = &path.observation[t * ob..t * ob + width];
        let next = &path.next_observation[t * ob..t * ob + width];
        qpos[skipped..].copy_from_slice(&obs[..npos]);
        env.set_state(&qpos, &obs[npos..])?;
        let step = env.step(&path.stepped_actions()[t * ac..(t + 1) * ac])?;
        let predicted = &step.obs[..width];
        let miss = distance(predicted, next);
        let moved = distance(obs, next);
        ratios.push(miss / moved.max(1e-9));
    }
    if ratios.is_empty() {
        return Ok(None);
    }
    ratios.sort_by(f64::total_cmp);
    Ok(Some(ratios[ratios.len() / 2]))
}

/// Whether `path`'s last transition ends in the env's termination (a fall), not a time
/// limit: its observation restored as the state (as `physics_mismatch` does) and its action
/// stepped, the env says. `None` where the env's observation holds no state to restore.
pub fn last_step_terminates(env_id: &str, path: &Trajectory) -> Result<Option<bool>> {
    let facts = facts(env_id)?;
    let Some(t) = path.len().checked_sub(1) else {
        return Ok(Some(false));
    };
    if facts.obs_layout != ObsLayout::State {
        return Ok(None);
    }
    let mut env = make(env_id, &EnvOptions::default())?;
    let spec = env.spec().clone();
    let skipped = facts.excluded_positions;
    let Some(npos) = spec.nq.checked_sub(skipped) else {
        return Ok(None);
    };
    let (ob, ac) = (path.ob_dim, path.ac_dim);
    if ob < npos + spec.nv || ac != spec.act_dim {
        return Ok(None);
    }
    let obs = &path.observation[t * ob..t * ob + npos + spec.nv];
    let mut qpos = vec![0.0; spec.nq];
    qpos[skipped..].copy_from_slice(&obs[..npos]);
    env.set_state(&qpos, &obs[npos..])?;
    let step = env.step(&path.stepped_actions()[t * ac..(t + 1) * ac])?;
    Ok(Some(step.terminated))
}

/// Whether `path` ends in the env's termination rather than a time limit: the env's own word
/// where its state can be restored (`last_step_terminates`), else a path shorter than the
/// time limit.
pub fn ends_in_termination(spec: &EnvSpec, path: &Trajectory) -> Result<bool> {
    let fell = last_step_terminates(&spec.id, path)?;
    Ok(fell.unwrap_or(path.len() < spec.max_episode_steps))
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Refuses expert data whose transitions do not follow `env_id`'s physics, naming the env the
/// data does follow when one of the same widths fits.
pub fn check_physics(file: &Path, paths: &[Trajectory], env_id: &str) -> Result<()> {
    let Some(mismatch) = physics_mismatch(env_id, paths)? else {
        return Ok(());
    };
    if mismatch < MISMATCH {
        return Ok(());
    }
    let version = facts(env_id)?.version;
    let fits = registered()
        .filter(|f| f.id != env_id && f.version == version)
        .map(|f| f.id)
        .find(|id| {
            make(id, &EnvOptions::default()).is_ok_and(|e| {
                let s = e.spec();
                s.obs_dim == paths[0].ob_dim && s.act_dim == paths[0].ac_dim
            }) && physics_mismatch(id, paths).is_ok_and(|m| m.is_some_and(|m| m < MISMATCH))
        });
    let hint = fits.map_or_else(String::new, |id| format!("; it does follow {id}'s"));
    Err(Error::BadFile {
        path: file.to_path_buf(),
        field: "[0].next_observation".into(),
        message: format!(
            "the data does not follow {env_id}'s physics: restored from its observations and \
             stepped with its actions, {env_id} lands {mismatch:.2} of a step's change away from \
             the recorded next observations (a file of {env_id} stays under {MISMATCH}){hint}; \
             --allow_env_mismatch uses it anyway"
        ),
    })
}
