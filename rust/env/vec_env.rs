//! A vectorized env: N copies of one env stepped in parallel on a rayon pool, with Gymnasium's
//! `VectorEnv` semantics (per-env seeds, NEXT_STEP and SAME_STEP autoreset, infos as columns
//! with presence masks). Each env is stepped by itself, so results do not depend on threads.
use rayon::prelude::*;

use super::core::{Env, EnvSpec};
use super::info::InfoLayout;
use super::options::EnvOptions;
use super::registry::make;
use crate::error::{Error, Result};

/// Gymnasium's `AutoresetMode` (`gymnasium.vector.AutoresetMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AutoresetMode {
    /// An env that ended is reset on the next `step`, which returns its reset observation,
    /// reward 0 and the reset info (Gymnasium's default).
    NextStep,
    /// An env that ends is reset in the same `step`; its last observation and info are in
    /// `final_obs` / `final_info`.
    SameStep,
    /// No env is reset by `step`: an env that ended must be reset (`reset` with a mask)
    /// before it steps again.
    Disabled,
}

impl AutoresetMode {
    /// Gymnasium's names: `NextStep`/`next_step`, `SameStep`/`same_step`, `Disabled`.
    pub fn parse(s: &str) -> Result<AutoresetMode> {
        match s.to_ascii_lowercase().replace('_', "").as_str() {
            "nextstep" => Ok(AutoresetMode::NextStep),
            "samestep" => Ok(AutoresetMode::SameStep),
            "disabled" => Ok(AutoresetMode::Disabled),
            _ => Err(Error::Config {
                name: "autoreset_mode".into(),
                message: format!("expected NextStep, SameStep or Disabled, got '{s}'"),
            }),
        }
    }
}

/// A batch of actions (`[n × act_dim]`), in the dtype the caller has: float32 actions (what
/// Gymnasium's `action_space.sample()` gives) get numpy's float32 control cost.
#[derive(Debug, Clone, Copy)]
pub enum Actions<'a> {
    F64(&'a [f64]),
    F32(&'a [f32]),
}

impl<'a> Actions<'a> {
    /// The values `range` of the batch (e.g. one round of a recorded sequence).
    pub fn rows(&self, range: std::ops::Range<usize>) -> Actions<'a> {
        match *self {
            Actions::F64(a) => Actions::F64(&a[range]),
            Actions::F32(a) => Actions::F32(&a[range]),
        }
    }
    pub fn len(&self) -> usize {
        match self {
            Actions::F64(a) => a.len(),
            Actions::F32(a) => a.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The first non-finite value, as `(index, value)`.
    fn first_non_finite(&self) -> Option<(usize, f64)> {
        match self {
            Actions::F64(a) => a.iter().position(|x| !x.is_finite()).map(|i| (i, a[i])),
            Actions::F32(a) => a
                .iter()
                .position(|x| !x.is_finite())
                .map(|i| (i, a[i] as f64)),
        }
    }
}

/// Where a step or reset writes, one slice per result: rows of `obs` (`[n × obs_dim]`),
/// `reward`, `terminated`, `truncated` (`[n]`), and `info`/`info_mask` (`[n × C]`, C the
/// info's columns: one per number, one per element of an array, see `info_widths`; a mask is
/// false where that env's info lacks the key). SAME_STEP
/// also fills `final_*` for the envs that ended (`final_mask`). The Python package points these
/// at numpy arrays, so results are written in place.
pub struct StepBuffers<'a> {
    pub obs: &'a mut [f64],
    pub reward: &'a mut [f64],
    pub terminated: &'a mut [bool],
    pub truncated: &'a mut [bool],
    pub info: &'a mut [f64],
    pub info_mask: &'a mut [bool],
    pub final_mask: &'a mut [bool],
    pub final_obs: &'a mut [f64],
    pub final_info: &'a mut [f64],
    pub final_info_mask: &'a mut [bool],
}

/// Owned buffers for Rust callers; `buffers()` sizes them and lends them out.
#[derive(Debug, Default, Clone)]
pub struct VecStep {
    pub obs: Vec<f64>,
    pub reward: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
    pub info: Vec<f64>,
    pub info_mask: Vec<bool>,
    pub final_mask: Vec<bool>,
    pub final_obs: Vec<f64>,
    pub final_info: Vec<f64>,
    pub final_info_mask: Vec<bool>,
}

impl VecStep {
    pub fn buffers(&mut self, venv: &VecEnv) -> StepBuffers<'_> {
        let (n, d, k) = (venv.len(), venv.spec.obs_dim, venv.info.columns);
        self.obs.resize(n * d, 0.0);
        self.reward.resize(n, 0.0);
        self.terminated.resize(n, false);
        self.truncated.resize(n, false);
        self.info.resize(n * k, 0.0);
        self.info_mask.resize(n * k, false);
        self.final_mask.resize(n, false);
        self.final_obs.resize(n * d, 0.0);
        self.final_info.resize(n * k, 0.0);
        self.final_info_mask.resize(n * k, false);
        StepBuffers {
            obs: &mut self.obs,
            reward: &mut self.reward,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            info: &mut self.info,
            info_mask: &mut self.info_mask,
            final_mask: &mut self.final_mask,
            final_obs: &mut self.final_obs,
            final_info: &mut self.final_info,
            final_info_mask: &mut self.final_info_mask,
        }
    }
}

/// One env's rows of the buffers.
struct Row<'a> {
    env: &'a mut Box<dyn Env>,
    autoreset: &'a mut bool,
    obs: &'a mut [f64],
    reward: &'a mut f64,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    info: &'a mut [f64],
    info_mask: &'a mut [bool],
    final_mask: &'a mut bool,
    final_obs: &'a mut [f64],
    final_info: &'a mut [f64],
    final_info_mask: &'a mut [bool],
}

pub struct VecEnv {
    envs: Vec<Box<dyn Env>>,
    /// Gymnasium's `_autoreset_envs`: which envs ended at the last step (NEXT_STEP and
    /// DISABLED).
    autoreset: Vec<bool>,
    mode: AutoresetMode,
    pool: rayon::ThreadPool,
    spec: EnvSpec,
    info: InfoLayout,
}

impl VecEnv {
    pub fn new(id: &str, options: &EnvOptions, n: usize, num_threads: usize) -> Result<VecEnv> {
        VecEnv::with_mode(id, options, n, num_threads, AutoresetMode::NextStep)
    }

    pub fn with_mode(
        id: &str,
        options: &EnvOptions,
        n: usize,
        num_threads: usize,
        mode: AutoresetMode,
    ) -> Result<VecEnv> {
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
        // The info keys of a reset and of a step: a spare env takes one of each (the envs
        // themselves stay untouched; each config always fills the same keys).
        let mut probe = make(id, options)?;
        let mut info = InfoLayout::default();
        probe.reset(Some(0));
        info.add(probe.reset_info());
        let zeros = vec![0.0; spec.act_dim];
        info.add(probe.step(&zeros)?.info);
        Ok(VecEnv {
            autoreset: vec![false; envs.len()],
            envs,
            mode,
            pool,
            spec,
            info,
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
    pub fn mode(&self) -> AutoresetMode {
        self.mode
    }
    /// The threads the envs step on.
    pub fn num_threads(&self) -> usize {
        self.pool.current_num_threads()
    }
    /// The info keys, in the column order of `info`: reset's first, then step's.
    pub fn info_keys(&self) -> &[&'static str] {
        &self.info.keys
    }
    /// The columns each info key takes in `info`, in `info_keys` order (1 for a number, the
    /// length of an array).
    pub fn info_widths(&self) -> &[usize] {
        &self.info.widths
    }
    /// The columns of `info` and `info_mask` (the sum of `info_widths`).
    pub fn info_columns(&self) -> usize {
        self.info.columns
    }
    /// The Python type of each info key's values, in `info_keys` order (every env of a
    /// `VecEnv` has one config).
    pub fn info_kinds(&self) -> Vec<super::InfoKind> {
        self.info
            .keys
            .iter()
            .map(|k| self.envs[0].info_kind(k))
            .collect()
    }
    /// Each env's whole state and whether it ended at the last step: what a pickle of the
    /// vector env carries.
    pub fn states(&self) -> (Vec<super::state::EnvState>, Vec<bool>) {
        (
            self.envs.iter().map(|e| e.state()).collect(),
            self.autoreset.clone(),
        )
    }

    /// Continues from `states` (taken from a vector env of the same id, options and size).
    pub fn restore(&mut self, states: &[super::state::EnvState], ended: &[bool]) -> Result<()> {
        let n = self.len();
        if states.len() != n || ended.len() != n {
            return Err(Error::Config {
                name: "num_envs".into(),
                message: format!(
                    "a saved vector env of {} envs cannot restore into one of {n}",
                    states.len()
                ),
            });
        }
        for (env, state) in self.envs.iter_mut().zip(states) {
            env.restore(state)?;
        }
        self.autoreset.copy_from_slice(ended);
        Ok(())
    }

    pub fn envs_mut(&mut self) -> &mut [Box<dyn Env>] {
        &mut self.envs
    }

    fn check_buffers(&self, out: &StepBuffers<'_>) -> Result<()> {
        let (n, d, k) = (self.len(), self.spec.obs_dim, self.info.columns);
        let sizes = [
            ("obs", out.obs.len(), n * d),
            ("reward", out.reward.len(), n),
            ("terminated", out.terminated.len(), n),
            ("truncated", out.truncated.len(), n),
            ("info", out.info.len(), n * k),
            ("info_mask", out.info_mask.len(), n * k),
            ("final_mask", out.final_mask.len(), n),
            ("final_obs", out.final_obs.len(), n * d),
            ("final_info", out.final_info.len(), n * k),
            ("final_info_mask", out.final_info_mask.len(), n * k),
        ];
        for (name, got, want) in sizes {
            if got != want {
                return Err(Error::Config {
                    name: name.into(),
                    message: format!("buffer of {got} values, expected {want}"),
                });
            }
        }
        Ok(())
    }
}

/// Splits the buffers into one `Row` per env.
fn rows<'a>(
    envs: &'a mut [Box<dyn Env>],
    autoreset: &'a mut [bool],
    obs_dim: usize,
    columns: usize,
    out: StepBuffers<'a>,
) -> Vec<Row<'a>> {
    {
        let n = envs.len();
        let (d, k) = (obs_dim, columns.max(1));
        // chunks_mut(0) panics: with no info keys the info slices are empty and unused.
        let empty = columns == 0;
        let info_rows = |s: &'a mut [f64]| -> Vec<&'a mut [f64]> {
            if empty {
                (0..n).map(|_| Default::default()).collect()
            } else {
                s.chunks_mut(k).collect()
            }
        };
        let mask_rows = |s: &'a mut [bool]| -> Vec<&'a mut [bool]> {
            if empty {
                (0..n).map(|_| Default::default()).collect()
            } else {
                s.chunks_mut(k).collect()
            }
        };
        let mut info = info_rows(out.info).into_iter();
        let mut info_mask = mask_rows(out.info_mask).into_iter();
        let mut final_info = info_rows(out.final_info).into_iter();
        let mut final_info_mask = mask_rows(out.final_info_mask).into_iter();
        let mut obs = out.obs.chunks_mut(d);
        let mut final_obs = out.final_obs.chunks_mut(d);
        let mut reward = out.reward.iter_mut();
        let mut terminated = out.terminated.iter_mut();
        let mut truncated = out.truncated.iter_mut();
        let mut final_mask = out.final_mask.iter_mut();
        envs.iter_mut()
            .zip(autoreset.iter_mut())
            .map(|(env, autoreset)| Row {
                env,
                autoreset,
                obs: obs.next().expect("sized"),
                reward: reward.next().expect("sized"),
                terminated: terminated.next().expect("sized"),
                truncated: truncated.next().expect("sized"),
                info: info.next().expect("sized"),
                info_mask: info_mask.next().expect("sized"),
                final_mask: final_mask.next().expect("sized"),
                final_obs: final_obs.next().expect("sized"),
                final_info: final_info.next().expect("sized"),
                final_info_mask: final_info_mask.next().expect("sized"),
            })
            .collect()
    }
}

impl VecEnv {
    /// The info layout, one `Row` per env over `out`, and the pool, borrowed apart.
    fn lend<'a>(
        &'a mut self,
        out: StepBuffers<'a>,
    ) -> (&'a InfoLayout, Vec<Row<'a>>, &'a rayon::ThreadPool) {
        let keys = &self.info;
        let rows = rows(
            &mut self.envs,
            &mut self.autoreset,
            self.spec.obs_dim,
            keys.columns,
            out,
        );
        (keys, rows, &self.pool)
    }

    /// Gymnasium's `reset(seed=..., options={"reset_mask": ...})`: env i is reset with
    /// `seeds[i]` (None continues its stream) where `mask` is None or true; the others keep
    /// their observation and have no info. Rewards and `final_*` are not written.
    pub fn reset_into(
        &mut self,
        seeds: &[Option<u64>],
        mask: Option<&[bool]>,
        out: StepBuffers<'_>,
    ) -> Result<()> {
        self.check_buffers(&out)?;
        let n = self.len();
        for (name, len) in [
            ("seed", seeds.len()),
            ("reset_mask", mask.map_or(n, |m| m.len())),
        ] {
            if len != n {
                return Err(Error::Config {
                    name: name.into(),
                    message: format!("{len} values for num_envs={n}"),
                });
            }
        }
        let (keys, mut rows, _) = self.lend(out);
        for (i, row) in rows.iter_mut().enumerate() {
            if mask.is_some_and(|m| !m[i]) {
                row.info_mask.fill(false);
                row.info.fill(0.0);
                continue;
            }
            row.obs.copy_from_slice(row.env.reset(seeds[i]));
            keys.write(row.env.reset_info(), row.info, row.info_mask);
            *row.terminated = false;
            *row.truncated = false;
            *row.autoreset = false;
        }
        Ok(())
    }

    /// Resets env i with `seed + i`, into owned buffers; a sum past 2^64 is an error (seeds
    /// are below 2^64), never a wrapped seed.
    pub fn reset(&mut self, seed: u64, out: &mut VecStep) -> Result<()> {
        let seeds = (0..self.len() as u64)
            .map(|i| seed.checked_add(i).map(Some))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| Error::Config {
                name: "seed".into(),
                message: format!(
                    "must be in [0, 2**64) for each of the {} envs (seed + i), got {seed}",
                    self.len()
                ),
            })?;
        let bufs = out.buffers(self);
        self.reset_into(&seeds, None, bufs)
    }

    /// Steps env i with row i of `actions` (`[n × act_dim]`), in parallel, autoresetting as
    /// the mode says. Actions are checked (length, finite) before any env moves.
    pub fn step_into(&mut self, actions: Actions<'_>, out: StepBuffers<'_>) -> Result<()> {
        self.check_buffers(&out)?;
        let (n, a) = (self.len(), self.spec.act_dim);
        if actions.len() != n * a {
            return Err(Error::ActionLength {
                env: format!("{} ×{n}", self.spec.id),
                expected: n * a,
                actual: actions.len(),
            });
        }
        if let Some((index, value)) = actions.first_non_finite() {
            return Err(Error::NonFiniteAction {
                env: format!(
                    "{} ×{n} (env {}, action {})",
                    self.spec.id,
                    index / a,
                    index % a
                ),
                index,
                value,
            });
        }
        let mode = self.mode;
        if mode == AutoresetMode::Disabled
            && let Some(i) = self.autoreset.iter().position(|&ended| ended)
        {
            return Err(Error::Config {
                name: "autoreset_mode".into(),
                message: format!(
                    "is Disabled and env {i} ended at the last step: reset it first \
                     (reset with options={{\"reset_mask\": ...}}); no env was stepped"
                ),
            });
        }
        let (keys, mut rows, pool) = self.lend(out);
        let step_one = |i: usize, row: &mut Row<'_>| -> Result<()> {
            *row.final_mask = false;
            if mode == AutoresetMode::SameStep {
                row.final_info.fill(0.0);
                row.final_info_mask.fill(false);
            }
            if mode == AutoresetMode::NextStep && *row.autoreset {
                row.obs.copy_from_slice(row.env.reset(None));
                *row.reward = 0.0;
                *row.terminated = false;
                *row.truncated = false;
                *row.autoreset = false;
                keys.write(row.env.reset_info(), row.info, row.info_mask);
                return Ok(());
            }
            let step = match actions {
                Actions::F64(x) => row.env.step(&x[i * a..(i + 1) * a])?,
                Actions::F32(x) => row.env.step_f32(&x[i * a..(i + 1) * a])?,
            };
            row.obs.copy_from_slice(step.obs);
            *row.reward = step.reward;
            *row.terminated = step.terminated;
            *row.truncated = step.truncated;
            keys.write(step.info, row.info, row.info_mask);
            let done = step.terminated || step.truncated;
            match mode {
                AutoresetMode::NextStep | AutoresetMode::Disabled => *row.autoreset = done,
                AutoresetMode::SameStep if done => {
                    *row.final_mask = true;
                    row.final_obs.copy_from_slice(row.obs);
                    row.final_info.copy_from_slice(row.info);
                    row.final_info_mask.copy_from_slice(row.info_mask);
                    row.obs.copy_from_slice(row.env.reset(None));
                    keys.write(row.env.reset_info(), row.info, row.info_mask);
                }
                AutoresetMode::SameStep => {}
            }
            Ok(())
        };
        pool.install(|| {
            rows.par_iter_mut()
                .enumerate()
                .try_for_each(|(i, row)| step_one(i, row))
        })
    }

    /// `step_into` with float64 actions and owned buffers.
    pub fn step(&mut self, actions: &[f64], out: &mut VecStep) -> Result<()> {
        let bufs = out.buffers(self);
        self.step_into(Actions::F64(actions), bufs)
    }
}
