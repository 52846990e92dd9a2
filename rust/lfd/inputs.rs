//! What an imitation run reads before its folder exists: its env, the evaluation's envs and
//! the demonstrations, checked against the env, with the lines the console prints.
use std::path::Path;

use crate::env::{EnvOptions, make};
use crate::error::Result;
use crate::rl::memory::{Sizes, check_memory};
use crate::rl::offpolicy::LoopInputs;
use crate::run::Roller;

/// `--num_expert_trajs`: none (all) or a positive count.
pub fn check_num_expert_trajs(n: Option<usize>) -> Result<()> {
    if n == Some(0) {
        return Err(crate::error::Error::Config {
            name: "num_expert_trajs".into(),
            message: "must be positive (got 0)".into(),
        });
    }
    Ok(())
}

/// The env, the evaluation envs and `expert_data`'s first `num_expert_trajs` paths, after the
/// memory check of `sizes`.
pub fn load(
    env_name: &str,
    expert_data: &Path,
    num_expert_trajs: Option<usize>,
    num_threads: usize,
    sizes: Sizes,
) -> Result<(LoopInputs, Vec<String>)> {
    let env = make(env_name, &EnvOptions::default())?;
    check_memory(&sizes, env.spec().obs_dim, env.spec().act_dim)?;
    let eval = Roller::new(env_name, &EnvOptions::default(), num_threads)?;
    let demos = crate::rl::demos::load(expert_data, num_expert_trajs, env.spec())?;
    let notes = vec![format!(
        "expert_data: {} trajectories of {} ({} transitions, {} ending in a termination), \
         average return {:.1}",
        demos.paths,
        expert_data.display(),
        demos.replay.len(),
        demos.terminated,
        demos.average_return
    )];
    let inputs = LoopInputs {
        env,
        eval,
        expert: Some((demos.replay, demos.average_return)),
    };
    Ok((inputs, notes))
}
