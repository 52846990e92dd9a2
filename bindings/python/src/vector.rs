//! `_mjil.VecEnv`: mjil's threaded vector env, stepped with the GIL released into buffers of
//! its own, then copied (with the GIL held) into numpy arrays it lends to Python read-only. The
//! Gymnasium `VectorEnv` around it is `mjil._vector.MjilVectorEnv`.
use std::sync::Mutex;

use numpy::ndarray::{Array1, Array2};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use mjil::env::InfoKind;
use mjil::env::vec_env::{Actions, AutoresetMode, VecEnv as RustVecEnv, VecStep};

use crate::env::{check_seed, options, spec_dict};
use crate::errors::to_py;

/// The arrays results are copied into; Python reads them after each call. Each is a view of
/// memory a Rust container owns (rust-numpy's `from_owned_array`), not memory the array owns,
/// so numpy refuses to make it writeable again (`flags.writeable = True` raises).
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

/// The vector env with the buffers it steps into while the GIL is released (Python never
/// sees these) and which envs have been reset (Gymnasium's vector envs refuse to step an env
/// before its first reset).
struct State {
    venv: RustVecEnv,
    out: VecStep,
    was_reset: Vec<bool>,
}

#[pyclass(module = "mjil._mjil")]
pub struct VecEnv {
    state: Mutex<State>,
    arrays: Arrays,
}

/// Copies `src` into `dst`'s memory.
fn copy_into<T: numpy::Element + Copy, D: numpy::ndarray::Dimension>(
    dst: &Bound<'_, numpy::PyArray<T, D>>,
    src: &[T],
) {
    assert_eq!(dst.len(), src.len(), "a result array of another size");
    // SAFETY: the caller holds the GIL (a `Bound` proves it), so no Python code runs; `dst`
    // is one of this env's arrays, contiguous, `len()` elements long (numpy cannot resize an
    // array that does not own its memory) and not aliased by `src`, a Rust buffer. Writing
    // through numpy's data pointer with the GIL held is what numpy's own C code does; no Rust
    // reference to the array's memory is made, so a C extension reading it with the GIL
    // released at worst reads values mid-update, as with any numpy array.
    unsafe { std::ptr::copy_nonoverlapping(src.as_ptr(), dst.data(), src.len()) }
}

impl VecEnv {
    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Copies the last results from the env's buffers into the arrays Python reads.
    fn publish(&self, py: Python<'_>, out: &VecStep) {
        let a = &self.arrays;
        copy_into(a.obs.bind(py), &out.obs);
        copy_into(a.reward.bind(py), &out.reward);
        copy_into(a.terminated.bind(py), &out.terminated);
        copy_into(a.truncated.bind(py), &out.truncated);
        copy_into(a.info.bind(py), &out.info);
        copy_into(a.info_mask.bind(py), &out.info_mask);
        copy_into(a.final_mask.bind(py), &out.final_mask);
        copy_into(a.final_obs.bind(py), &out.final_obs);
        copy_into(a.final_info.bind(py), &out.final_info);
        copy_into(a.final_info_mask.bind(py), &out.final_info_mask);
    }
}

/// A read-only `[rows, cols]` array over a Rust container.
fn array2<'py, T: numpy::Element + Clone + Default>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
) -> PyResult<Py<PyArray2<T>>> {
    let a = PyArray2::from_owned_array(py, Array2::<T>::default((rows, cols)));
    a.getattr("flags")?.setattr("writeable", false)?;
    Ok(a.unbind())
}

fn array1<'py, T: numpy::Element + Clone + Default>(
    py: Python<'py>,
    n: usize,
) -> PyResult<Py<PyArray1<T>>> {
    let a = PyArray1::from_owned_array(py, Array1::<T>::default(n));
    a.getattr("flags")?.setattr("writeable", false)?;
    Ok(a.unbind())
}

/// Actions `[num_envs, act_dim]` copied out of a float32 or float64 numpy array.
/// What a pickle of the vector env carries (`save_state`).
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    envs: Vec<mjil::env::EnvState>,
    ended: Vec<bool>,
    was_reset: Vec<bool>,
}

type QposQvel<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Env `i` of `venv`, or IndexError.
fn env_at(venv: &mut RustVecEnv, i: usize) -> PyResult<&mut Box<dyn mjil::env::Env>> {
    let n = venv.len();
    venv.envs_mut().get_mut(i).ok_or_else(|| {
        pyo3::exceptions::PyIndexError::new_err(format!("env {i} of a vector env of {n}"))
    })
}

fn read_actions<T: numpy::Element + Copy>(a: &Bound<'_, PyAny>) -> PyResult<Vec<T>> {
    let a = a.cast::<PyArray2<T>>()?;
    Ok(a.to_vec()
        .unwrap_or_else(|_| a.to_owned_array().iter().copied().collect()))
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (id, kwargs, num_envs, num_threads=None, max_episode_steps=None, autoreset_mode="NextStep"))]
    fn new(
        py: Python<'_>,
        id: &str,
        kwargs: Vec<(String, String)>,
        num_envs: usize,
        num_threads: Option<usize>,
        max_episode_steps: Option<usize>,
        autoreset_mode: &str,
    ) -> PyResult<VecEnv> {
        let mode = AutoresetMode::parse(autoreset_mode).map_err(to_py)?;
        // The command line's default: every core (results do not depend on it).
        let num_threads = num_threads.unwrap_or_else(mjil::run::default_threads);
        if num_threads > mjil::run::MAX_THREADS {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "num_threads is {num_threads}, at most {} is allowed",
                mjil::run::MAX_THREADS
            )));
        }
        // About 2 MB of MuJoCo data per env (measured: Ant-v5 1.9 MB, Walker2d-v4 1.0 MB);
        // a count that cannot fit is refused before anything is allocated.
        const BYTES_PER_ENV: u64 = 4 << 20;
        if let Some(available) = mjil::run::available_memory()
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
        let (n, d, k) = (venv.len(), venv.spec().obs_dim, venv.info_columns());
        let arrays = Arrays {
            obs: array2(py, n, d)?,
            reward: array1(py, n)?,
            terminated: array1(py, n)?,
            truncated: array1(py, n)?,
            info: array2(py, n, k)?,
            info_mask: array2(py, n, k)?,
            final_mask: array1(py, n)?,
            final_obs: array2(py, n, d)?,
            final_info: array2(py, n, k)?,
            final_info_mask: array2(py, n, k)?,
        };
        let mut out = VecStep::default();
        out.buffers(&venv);
        Ok(VecEnv {
            state: Mutex::new(State {
                venv,
                out,
                was_reset: vec![false; n],
            }),
            arrays,
        })
    }

    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.lock().venv.spec())
    }

    /// The threads the envs step on.
    #[getter]
    fn num_threads(&self) -> usize {
        self.lock().venv.num_threads()
    }

    /// The info keys, in the column order of `info` / `info_mask`.
    fn info_keys(&self) -> Vec<&'static str> {
        self.lock().venv.info_keys().to_vec()
    }

    /// How many columns of `info` / `info_mask` each key takes, in `info_keys` order (1 for a
    /// number, the length of an array).
    fn info_widths(&self) -> Vec<usize> {
        self.lock().venv.info_widths().to_vec()
    }

    /// The Python type of each info key's values, in `info_keys` order: "float64", "action"
    /// (the action's dtype), "float", "int" or "array" (env.rs has the same rule for one env).
    fn info_kinds(&self) -> Vec<&'static str> {
        self.lock()
            .venv
            .info_kinds()
            .into_iter()
            .map(InfoKind::name)
            .collect()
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

    /// Resets env i where `mask` is None or true: with `seed + i` for an int `seed` (None:
    /// continue its stream), or with `seed[i]` for a list; the seed rule is env.rs's.
    #[pyo3(signature = (seed, mask=None))]
    fn reset(
        &self,
        py: Python<'_>,
        seed: &Bound<'_, PyAny>,
        mask: Option<PyReadonlyArray1<'_, bool>>,
    ) -> PyResult<()> {
        let mask: Option<Vec<bool>> = match &mask {
            Some(m) => Some(m.as_slice()?.to_vec()),
            None => None,
        };
        let mut state = self.lock();
        let n = state.venv.len();
        let seeds: Vec<Option<u64>> = if let Ok(list) = seed.cast::<pyo3::types::PyList>() {
            if list.len() != n {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "If seeds are passed as a list the length must match num_envs={n} but got length={}.",
                    list.len()
                )));
            }
            list.iter()
                .enumerate()
                .map(|(i, s)| check_seed(&s, &format!("seed[{i}]"), 0))
                .collect::<PyResult<_>>()?
        } else {
            // Checked once, at the last env's seed + (n - 1): then every seed + i fits.
            match check_seed(seed, "seed", n.saturating_sub(1) as u64)? {
                None => vec![None; n],
                Some(last) => (0..n as u64).rev().map(|k| Some(last - k)).collect(),
            }
        };
        let State {
            venv,
            out,
            was_reset,
        } = &mut *state;
        py.detach(|| {
            let bufs = out.buffers(venv);
            venv.reset_into(&seeds, mask.as_deref(), bufs)
        })
        .map_err(to_py)?;
        for (i, r) in was_reset.iter_mut().enumerate() {
            *r |= mask.as_ref().is_none_or(|m| m[i]);
        }
        self.publish(py, out);
        Ok(())
    }

    /// The whole state as JSON (each env's `EnvState`, which ended at the last step and
    /// which were ever reset): what a pickle of the vector env carries.
    fn save_state(&self) -> String {
        let state = self.lock();
        let (envs, ended) = state.venv.states();
        let saved = Saved {
            envs,
            ended,
            was_reset: state.was_reset.clone(),
        };
        serde_json::to_string(&saved).expect("a state serializes")
    }

    /// Continues from `save_state`'s text (a vector env of the same id, options and size).
    fn load_state(&self, text: &str) -> PyResult<()> {
        let saved: Saved = serde_json::from_str(text).map_err(|e| {
            pyo3::exceptions::PyValueError::new_err(format!("not a saved mjil vector env: {e}"))
        })?;
        let mut state = self.lock();
        state
            .venv
            .restore(&saved.envs, &saved.ended)
            .map_err(to_py)?;
        if saved.was_reset.len() == state.was_reset.len() {
            state.was_reset = saved.was_reset;
        }
        Ok(())
    }

    /// Env `i`'s `qpos` and `qvel` (copies), as its own env's attributes give them.
    fn env_state<'py>(&self, py: Python<'py>, i: usize) -> PyResult<QposQvel<'py>> {
        let mut state = self.lock();
        let env = env_at(&mut state.venv, i)?;
        Ok((
            PyArray1::from_slice(py, env.qpos()),
            PyArray1::from_slice(py, env.qvel()),
        ))
    }

    /// Env `i`'s model and data as mujoco's own `MjModel` and `MjData` (see `shared`).
    fn mujoco_objects(&self, py: Python<'_>, i: usize) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
        let mut state = self.lock();
        crate::shared::share_data(py, env_at(&mut state.venv, i)?.data_mut())
    }

    /// Steps every env with its row of `actions` (`[num_envs, act_dim]`, float32 — numpy's
    /// float32 control cost, as Gymnasium computes it — or float64). An env never reset is
    /// gymnasium's `ResetNeeded`, as Gymnasium's vector envs raise it.
    fn step(&self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut state = self.lock();
        if let Some(i) = state.was_reset.iter().position(|r| !r) {
            let err = py.import("gymnasium.error")?.getattr("ResetNeeded")?;
            return Err(PyErr::from_value(err.call1((format!(
                "Cannot call env.step() before calling env.reset() (env {i} was never reset)"
            ),))?));
        }
        let f32 = read_actions::<f32>(actions);
        let f64 = match &f32 {
            Ok(_) => Vec::new(),
            Err(_) => read_actions::<f64>(actions)?,
        };
        let batch = match &f32 {
            Ok(a) => Actions::F32(a),
            Err(_) => Actions::F64(&f64),
        };
        let State { venv, out, .. } = &mut *state;
        py.detach(|| {
            let bufs = out.buffers(venv);
            venv.step_into(batch, bufs)
        })
        .map_err(to_py)?;
        self.publish(py, out);
        Ok(())
    }
}
