//! A vectorized env: N copies of one env stepped in parallel on a rayon pool. Env i is seeded
//! with `seed + i` (Gymnasium's vector-env convention), so results do not depend on threads.
use rayon::prelude::*;

use super::core::{Env, EnvSpec};
use super::registry::{EnvOptions, make};
use crate::error::{Error, Result};

pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    /// Which envs ended at the last step (reset before their next one); kept to not allocate.
    done: Vec<bool>,
    pool: rayon::ThreadPool,
    spec: EnvSpec,
}

/// Per-env results of one `VecEnv::step`, written into caller-owned buffers.
#[derive(Debug, Default, Clone)]
pub struct VecStep {
    /// `[n × obs_dim]`, row i the observation of env i.
    pub obs: Vec<f64>,
    pub reward: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
}

impl VecEnv {
    pub fn new(id: &str, options: &EnvOptions, n: usize, num_threads: usize) -> Result<VecEnv> {
        if n == 0 {
            return Err(Error::Config {
                name: "num_envs".into(),
                message: "must be at least 1".into(),
            });
        }
        let envs = (0..n)
            .map(|_| make(id, options))
            .collect::<Result<Vec<_>>>()?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(num_threads.max(1))
            .build()
            .map_err(|e| Error::Config {
                name: "num_threads".into(),
                message: e.to_string(),
            })?;
        let spec = envs[0].spec().clone();
        Ok(VecEnv {
            done: vec![false; envs.len()],
            envs,
            pool,
            spec,
        })
    }

    pub fn spec(&self) -> &EnvSpec {
        &self.spec
    }
    pub fn len(&self) -> usize {
        self.envs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
    pub fn envs_mut(&mut self) -> &mut [Box<dyn Env>] {
        &mut self.envs
    }

    /// Resets env i with `seed + i`; returns the stacked observations.
    pub fn reset(&mut self, seed: u64, out: &mut VecStep) {
        let d = self.spec.obs_dim;
        out.obs.resize(self.envs.len() * d, 0.0);
        self.done.iter_mut().for_each(|d| *d = false);
        for (i, (env, row)) in self.envs.iter_mut().zip(out.obs.chunks_mut(d)).enumerate() {
            row.copy_from_slice(env.reset(Some(seed.wrapping_add(i as u64))));
        }
    }

    /// Steps env i with row i of `actions` (`[n × act_dim]`), in parallel. An env that ended
    /// is reset (unseeded, continuing its stream) before its next step, as Gymnasium's
    /// next-step autoreset does.
    pub fn step(&mut self, actions: &[f64], out: &mut VecStep) -> Result<()> {
        let (n, d, a) = (self.envs.len(), self.spec.obs_dim, self.spec.act_dim);
        if actions.len() != n * a {
            return Err(Error::ActionLength {
                env: format!("{} ×{n}", self.spec.id),
                expected: n * a,
                actual: actions.len(),
            });
        }
        out.obs.resize(n * d, 0.0);
        out.reward.resize(n, 0.0);
        out.terminated.resize(n, false);
        out.truncated.resize(n, false);
        let envs = &mut self.envs;
        let VecStep {
            obs,
            reward,
            terminated,
            truncated,
        } = out;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(d))
                .zip(actions.par_chunks(a))
                .zip(reward.par_iter_mut())
                .zip(terminated.par_iter_mut().zip(truncated.par_iter_mut()))
                .zip(self.done.par_iter_mut())
                .try_for_each(|(((((env, o), act), r), (te, tr)), done)| {
                    if *done {
                        *done = false;
                        o.copy_from_slice(env.reset(None));
                        *r = 0.0;
                        *te = false;
                        *tr = false;
                        return Ok(());
                    }
                    let step = env.step(act)?;
                    o.copy_from_slice(step.obs);
                    *r = step.reward;
                    *te = step.terminated;
                    *tr = step.truncated;
                    *done = step.terminated || step.truncated;
                    Ok(())
                })
        })
    }
}
