//! `_mjil.VecEnv`: mjil's threaded vector env writing its results straight into numpy arrays
//! it owns (no Python object per env and step), stepped with the GIL released. The Gymnasium
//! `VectorEnv` around it is `mjil._vector.MjilVectorEnv`.
use std::sync::Mutex;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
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

/// The memory of one of this env's own arrays as a Rust slice.
///
/// # Safety
/// The caller holds the GIL while making it, the array is one `VecEnv::new` made (contiguous,
/// never resized: numpy refuses to resize an array that others reference) and Python sees it
/// read-only (its `writeable` flag is off), so no Python code writes it; and no two slices of
/// one array are alive at once.
// The array is a Python object shared by reference; its memory is written through numpy's
// data pointer, as numpy's own C code does: hence a `&mut` from a `&`.
#[allow(clippy::mut_from_ref)]
unsafe fn slice_of<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: &'a Bound<'_, numpy::PyArray<T, D>>,
) -> &'a mut [T] {
    // SAFETY: as the function's contract says; `data()` points at `len()` elements.
    unsafe { std::slice::from_raw_parts_mut(a.data(), a.len()) }
}

/// Runs `f` on the vector env with every result array lent out as a slice, with the GIL
/// released.
fn with_buffers<'py, R>(
    py: Python<'py>,
    venv: &mut RustVecEnv,
    a: &Arrays,
    f: impl FnOnce(&mut RustVecEnv, StepBuffers<'_>) -> R + Send,
) -> R
where
    R: Send,
{
    let (obs, reward, terminated, truncated) = (
        a.obs.bind(py),
        a.reward.bind(py),
        a.terminated.bind(py),
        a.truncated.bind(py),
    );
    let (info, info_mask, final_mask) =
        (a.info.bind(py), a.info_mask.bind(py), a.final_mask.bind(py));
    let (final_obs, final_info, final_info_mask) = (
        a.final_obs.bind(py),
        a.final_info.bind(py),
        a.final_info_mask.bind(py),
    );
    // SAFETY: the GIL is held here; each array is this env's own (see `slice_of`), read-only
    // to Python, and lent once; `&mut self`'s lock keeps a second call from lending them again.
    let bufs = unsafe {
        StepBuffers {
            obs: slice_of(obs),
            reward: slice_of(reward),
            terminated: slice_of(terminated),
            truncated: slice_of(truncated),
            info: slice_of(info),
            info_mask: slice_of(info_mask),
            final_mask: slice_of(final_mask),
            final_obs: slice_of(final_obs),
            final_info: slice_of(final_info),
            final_info_mask: slice_of(final_info_mask),
        }
    };
    py.detach(|| f(venv, bufs))
}

/// Actions `[num_envs, act_dim]` copied out of a float32 or float64 numpy array.
fn read_actions<T: numpy::Element + Copy>(a: &Bound<'_, PyAny>) -> PyResult<Vec<T>> {
    let a = a.cast::<PyArray2<T>>()?;
    Ok(a.to_vec()
        .unwrap_or_else(|_| a.to_owned_array().iter().copied().collect()))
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
        // About 2 MB of MuJoCo data per env (measured: Ant-v5 1.9 MB, Walker2d-v4 1.0 MB);
        // a count that cannot fit is refused before anything is allocated.
        const BYTES_PER_ENV: u64 = 4 << 20;
        if let Some(available) = mjil::il::available_memory()
            && (num_envs as u64).saturating_mul(BYTES_PER_ENV) > available
        {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "num_envs is {num_envs}: at about 4 MiB each that needs {} MiB, and this machine \
                 has {} MiB available",
                (num_envs as u64).saturating_mul(BYTES_PER_ENV) >> 20,
                available >> 20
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
        // Python reads these between calls and must not write them: only Rust does.
        for arr in [
            arrays.obs.bind(py).as_any(),
            arrays.reward.bind(py).as_any(),
            arrays.terminated.bind(py).as_any(),
            arrays.truncated.bind(py).as_any(),
            arrays.info.bind(py).as_any(),
            arrays.info_mask.bind(py).as_any(),
            arrays.final_mask.bind(py).as_any(),
            arrays.final_obs.bind(py).as_any(),
            arrays.final_info.bind(py).as_any(),
            arrays.final_info_mask.bind(py).as_any(),
        ] {
            arr.getattr("flags")?.setattr("writeable", false)?;
        }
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
        })
        .map_err(to_py)
    }

    /// Steps every env with its row of `actions` (`[num_envs, act_dim]`, float32 — numpy's
    /// float32 control cost, as Gymnasium computes it — or float64).
    fn step(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let f32 = read_actions::<f32>(actions);
        let f64 = match &f32 {
            Ok(_) => Vec::new(),
            Err(_) => read_actions::<f64>(actions)?,
        };
        let batch = match &f32 {
            Ok(a) => Actions::F32(a),
            Err(_) => Actions::F64(&f64),
        };
        let mut venv = self.venv.lock().unwrap_or_else(|e| e.into_inner());
        with_buffers(py, &mut venv, &self.arrays, |v, b| v.step_into(batch, b)).map_err(to_py)
    }
}
