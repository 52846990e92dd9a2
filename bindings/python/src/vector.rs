//! `_mjil.VecEnv`: mjil's threaded vector env writing its results straight into numpy arrays
//! it owns (no Python object per env and step), stepped with the GIL released. The Gymnasium
//! `VectorEnv` around it is `mjil._vector.MjilVectorEnv`.
use std::sync::Mutex;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use mjil::env::vec_env::{Actions, AutoresetMode, StepBuffers, VecEnv as RustVecEnv};

use crate::env::{options, spec_dict};
use crate::errors::to_py;

/// The arrays results are written into; Python reads them after each call.
struct Arrays {
    obs: Py<PyArray2<f64>>,
    reward: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    info: Py<PyArray2<f64>>,
    info_mask: Py<PyArray2<bool>>,
    final_mask: Py<PyArray1<bool>>,
    final_obs: Py<PyArray2<f64>>,
    final_info: Py<PyArray2<f64>>,
    final_info_mask: Py<PyArray2<bool>>,
}

#[pyclass(module = "mjil._mjil")]
pub struct VecEnv {
    venv: Mutex<RustVecEnv>,
    arrays: Arrays,
}

/// Runs `f` on the vector env with every result array lent out as a slice.
fn with_buffers<'py, R>(
    py: Python<'py>,
    venv: &mut RustVecEnv,
    a: &Arrays,
    f: impl FnOnce(&mut RustVecEnv, StepBuffers<'_>) -> R + Send,
) -> PyResult<R>
where
    R: Send,
{
    let mut obs = a.obs.bind(py).readwrite();
    let mut reward = a.reward.bind(py).readwrite();
    let mut terminated = a.terminated.bind(py).readwrite();
    let mut truncated = a.truncated.bind(py).readwrite();
    let mut info = a.info.bind(py).readwrite();
    let mut info_mask = a.info_mask.bind(py).readwrite();
    let mut final_mask = a.final_mask.bind(py).readwrite();
    let mut final_obs = a.final_obs.bind(py).readwrite();
    let mut final_info = a.final_info.bind(py).readwrite();
    let mut final_info_mask = a.final_info_mask.bind(py).readwrite();
    let bufs = StepBuffers {
        obs: obs.as_slice_mut()?,
        reward: reward.as_slice_mut()?,
        terminated: terminated.as_slice_mut()?,
        truncated: truncated.as_slice_mut()?,
        info: info.as_slice_mut()?,
        info_mask: info_mask.as_slice_mut()?,
        final_mask: final_mask.as_slice_mut()?,
        final_obs: final_obs.as_slice_mut()?,
        final_info: final_info.as_slice_mut()?,
        final_info_mask: final_info_mask.as_slice_mut()?,
    };
    // The arrays are only ever handed to Python read-only views between calls, and the
    // borrows above keep them alive and unaliased by Rust while the GIL is released.
    Ok(py.detach(|| f(venv, bufs)))
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (id, kwargs, num_envs, num_threads=1, max_episode_steps=None, autoreset_mode="NextStep"))]
    fn new(
        py: Python<'_>,
        id: &str,
        kwargs: Vec<(String, String)>,
        num_envs: usize,
        num_threads: usize,
        max_episode_steps: Option<usize>,
        autoreset_mode: &str,
    ) -> PyResult<VecEnv> {
        let mode = AutoresetMode::parse(autoreset_mode).map_err(to_py)?;
        if num_threads > mjil::il::MAX_THREADS {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "num_threads is {num_threads}, at most {} is allowed",
                mjil::il::MAX_THREADS
            )));
        }
        let opts = options(kwargs, max_episode_steps);
        let venv = py
            .detach(|| RustVecEnv::with_mode(id, &opts, num_envs, num_threads, mode))
            .map_err(to_py)?;
        let (n, d, k) = (venv.len(), venv.spec().obs_dim, venv.info_keys().len());
        let arrays = Arrays {
            obs: PyArray2::zeros(py, [n, d], false).unbind(),
            reward: PyArray1::zeros(py, n, false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            info: PyArray2::zeros(py, [n, k], false).unbind(),
            info_mask: PyArray2::from_vec2(py, &vec![vec![false; k]; n])?.unbind(),
            final_mask: PyArray1::from_vec(py, vec![false; n]).unbind(),
            final_obs: PyArray2::zeros(py, [n, d], false).unbind(),
            final_info: PyArray2::zeros(py, [n, k], false).unbind(),
            final_info_mask: PyArray2::from_vec2(py, &vec![vec![false; k]; n])?.unbind(),
        };
        Ok(VecEnv {
            venv: Mutex::new(venv),
            arrays,
        })
    }

    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let venv = self.venv.lock().unwrap_or_else(|e| e.into_inner());
        spec_dict(py, venv.spec())
    }

    /// The info keys, in the column order of `info` / `info_mask`.
    fn info_keys(&self) -> Vec<&'static str> {
        let venv = self.venv.lock().unwrap_or_else(|e| e.into_inner());
        venv.info_keys().to_vec()
    }

    /// The result arrays: obs, reward, terminated, truncated, info, info_mask, final_mask,
    /// final_obs, final_info, final_info_mask (overwritten by each call).
    fn arrays<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyAny>> {
        let a = &self.arrays;
        vec![
            a.obs.bind(py).clone().into_any(),
            a.reward.bind(py).clone().into_any(),
            a.terminated.bind(py).clone().into_any(),
            a.truncated.bind(py).clone().into_any(),
            a.info.bind(py).clone().into_any(),
            a.info_mask.bind(py).clone().into_any(),
            a.final_mask.bind(py).clone().into_any(),
            a.final_obs.bind(py).clone().into_any(),
            a.final_info.bind(py).clone().into_any(),
            a.final_info_mask.bind(py).clone().into_any(),
        ]
    }

    /// Resets env i with `seeds[i]` (None: continue its stream) where `mask` is None or true.
    #[pyo3(signature = (seeds, mask=None))]
    fn reset(
        &self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        mask: Option<PyReadonlyArray1<'_, bool>>,
    ) -> PyResult<()> {
        let mask: Option<Vec<bool>> = match &mask {
            Some(m) => Some(m.as_slice()?.to_vec()),
            None => None,
        };
        let mut venv = self.venv.lock().unwrap_or_else(|e| e.into_inner());
        with_buffers(py, &mut venv, &self.arrays, |v, b| {
            v.reset_into(&seeds, mask.as_deref(), b)
        })?
        .map_err(to_py)
    }

    /// Steps every env with its row of float64 `actions` (`[num_envs, act_dim]`).
    fn step(&self, py: Python<'_>, actions: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let actions = actions.as_slice()?;
        let mut venv = self.venv.lock().unwrap_or_else(|e| e.into_inner());
        with_buffers(py, &mut venv, &self.arrays, |v, b| {
            v.step_into(Actions::F64(actions), b)
        })?
        .map_err(to_py)
    }

    /// `step` with float32 actions (numpy's float32 control cost, as Gymnasium computes it).
    fn step_f32(&self, py: Python<'_>, actions: PyReadonlyArray2<'_, f32>) -> PyResult<()> {
        let actions = actions.as_slice()?;
        let mut venv = self.venv.lock().unwrap_or_else(|e| e.into_inner());
        with_buffers(py, &mut venv, &self.arrays, |v, b| {
            v.step_into(Actions::F32(actions), b)
        })?
        .map_err(to_py)
    }
}
