//! `_mjil.Env`: one of mjil's Rust envs, stepped with the GIL released. The Gymnasium class
//! around it (spaces, info types, checks) is `mjil._env.MjilEnv`.
use std::sync::Mutex;

use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use mjil::env::{Env as RustEnv, EnvOptions, EnvSpec, Info};
use mjil_bindings::render::Renderer;

use crate::errors::{anyhow_to_py, to_py};

/// The spec as a dict (`id`, `obs_dim`, `act_dim`, `action_low`, `action_high`, `frame_skip`,
/// `dt`, `max_episode_steps`, `nq`, `nv`).
pub fn spec_dict<'py>(py: Python<'py>, spec: &EnvSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("id", &spec.id)?;
    d.set_item("obs_dim", spec.obs_dim)?;
    d.set_item("act_dim", spec.act_dim)?;
    d.set_item("action_low", &spec.action_low)?;
    d.set_item("action_high", &spec.action_high)?;
    d.set_item("frame_skip", spec.frame_skip)?;
    d.set_item("dt", spec.dt)?;
    d.set_item("max_episode_steps", spec.max_episode_steps)?;
    d.set_item("nq", spec.nq)?;
    d.set_item("nv", spec.nv)?;
    Ok(d)
}

pub fn options(kwargs: Vec<(String, String)>, max_episode_steps: Option<usize>) -> EnvOptions {
    EnvOptions {
        args: kwargs,
        max_episode_steps,
    }
}

/// The keys of an info, as one tuple object that is reused while the keys stay the same
/// (Python compares it by identity to reuse its converters).
struct KeyCache {
    keys: Vec<&'static str>,
    tuple: Option<Py<PyTuple>>,
}

impl KeyCache {
    fn get<'py>(&mut self, py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyTuple>> {
        let same = self.keys.len() == info.entries().len()
            && self.keys.iter().zip(info.entries()).all(|(a, b)| *a == b.0);
        if !same || self.tuple.is_none() {
            self.keys = info.entries().iter().map(|e| e.0).collect();
            self.tuple = Some(PyTuple::new(py, &self.keys)?.unbind());
        }
        Ok(self.tuple.as_ref().expect("set above").bind(py).clone())
    }
}

fn values(info: &Info) -> Vec<f64> {
    info.entries().iter().map(|e| e.1).collect()
}

#[pyclass(module = "mjil._mjil")]
pub struct Env {
    env: Mutex<Box<dyn RustEnv>>,
    id: String,
    kwargs: Vec<(String, String)>,
    step_keys: Mutex<KeyCache>,
    reset_keys: Mutex<KeyCache>,
    renderer: Mutex<Option<Renderer>>,
}

type StepOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    f64,
    bool,
    bool,
    Bound<'py, PyTuple>,
    Vec<f64>,
);

/// (obs, info keys, info values) of a reset.
type ResetOut<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyTuple>, Vec<f64>);

impl Env {
    fn lock(&self) -> std::sync::MutexGuard<'_, Box<dyn RustEnv>> {
        // A panic inside a step (caught by pyo3) leaves the env usable: take it back.
        self.env.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn finish<'py>(
        &self,
        py: Python<'py>,
        env: &dyn RustEnv,
        (reward, terminated, truncated): (f64, bool, bool),
        info: &Info,
    ) -> PyResult<StepOut<'py>> {
        let keys = self
            .step_keys
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(py, info)?;
        Ok((
            PyArray1::from_slice(py, env.obs()),
            reward,
            terminated,
            truncated,
            keys,
            values(info),
        ))
    }
}

#[pymethods]
impl Env {
    #[new]
    #[pyo3(signature = (id, kwargs, max_episode_steps=None))]
    fn new(
        py: Python<'_>,
        id: &str,
        kwargs: Vec<(String, String)>,
        max_episode_steps: Option<usize>,
    ) -> PyResult<Env> {
        let opts = options(kwargs.clone(), max_episode_steps);
        let env = py.detach(|| mjil::env::make(id, &opts)).map_err(to_py)?;
        Ok(Env {
            env: Mutex::new(env),
            id: id.to_string(),
            kwargs,
            step_keys: Mutex::new(KeyCache {
                keys: vec![],
                tuple: None,
            }),
            reset_keys: Mutex::new(KeyCache {
                keys: vec![],
                tuple: None,
            }),
            renderer: Mutex::new(None),
        })
    }

    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.lock().spec())
    }

    /// Resets (reseeding the reset noise when `seed` is given); returns (obs, keys, values).
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&self, py: Python<'py>, seed: Option<u64>) -> PyResult<ResetOut<'py>> {
        let mut guard = self.lock();
        let env: &mut dyn RustEnv = &mut **guard;
        py.detach(|| {
            env.reset(seed);
        });
        let keys = self
            .reset_keys
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(py, env.reset_info())?;
        Ok((
            PyArray1::from_slice(py, env.obs()),
            keys,
            values(env.reset_info()),
        ))
    }

    /// One step of a float64 action: (obs, reward, terminated, truncated, info keys, values).
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<StepOut<'py>> {
        let action = action.as_slice()?;
        let mut guard = self.lock();
        let env: &mut dyn RustEnv = &mut **guard;
        let done = py
            .detach(|| {
                env.step(action)
                    .map(|s| (s.reward, s.terminated, s.truncated))
            })
            .map_err(to_py)?;
        self.finish(py, env, done, env.last_info())
    }

    /// `step` with a float32 action (numpy's float32 control cost, as Gymnasium computes it).
    fn step_f32<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<StepOut<'py>> {
        let action = action.as_slice()?;
        let mut guard = self.lock();
        let env: &mut dyn RustEnv = &mut **guard;
        let done = py
            .detach(|| {
                env.step_f32(action)
                    .map(|s| (s.reward, s.terminated, s.truncated))
            })
            .map_err(to_py)?;
        self.finish(py, env, done, env.last_info())
    }

    fn set_state(
        &self,
        qpos: PyReadonlyArray1<'_, f64>,
        qvel: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        self.lock()
            .set_state(qpos.as_slice()?, qvel.as_slice()?)
            .map_err(to_py)
    }

    fn qpos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().qpos())
    }

    fn qvel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().qvel())
    }

    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.lock().obs())
    }

    fn elapsed_steps(&self) -> usize {
        self.lock().elapsed_steps()
    }

    /// The current state drawn by Gymnasium's own MuJoCo renderer (a render worker), as an
    /// `(height, width, 3)` uint8 frame.
    #[pyo3(signature = (width=480, height=480))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (qpos, qvel, frame_skip) = {
            let env = self.lock();
            (
                env.qpos().to_vec(),
                env.qvel().to_vec(),
                env.spec().frame_skip,
            )
        };
        let mut guard = self.renderer.lock().unwrap_or_else(|e| e.into_inner());
        let slot: &mut Option<Renderer> = &mut guard;
        let (id, kwargs) = (&self.id, &self.kwargs);
        let frame = py
            .detach(|| -> Result<Vec<u8>, mjil_bindings::BridgeError> {
                if slot.is_none() {
                    *slot = Some(Renderer::new(
                        id,
                        kwargs,
                        (width, height),
                        0,
                        frame_skip,
                        1,
                    )?);
                }
                slot.as_mut()
                    .expect("made above")
                    .render(&qpos, &qvel, None)
            })
            .map_err(|e| anyhow_to_py(mjil::Error::from(e).into()))?;
        let flat = PyArray1::from_vec(py, frame);
        flat.reshape([height, width, 3])
    }

    /// Stops the render worker, if one was started.
    fn close(&self) {
        self.renderer
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
    }
}
