//! `_mjil.Env`: one of mjil's Rust envs with Gymnasium's `reset`/`step` (its result types,
//! checks and errors), stepped with the GIL released. The Gymnasium class around it (spaces,
//! seeding, render mode) is `mjil._env.MjilEnv`, whose `step` is this one.
use std::sync::Mutex;

use numpy::{
    PyArray1, PyArray3, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray1,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString};

use mjil::env::{Env as RustEnv, EnvOptions, EnvSpec, Info, InfoKind as Kind, InfoValue, OptValue};

use crate::errors::to_py;
use crate::frames::{FrameState, Frames};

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

/// Gymnasium's seed rule, the one place mjil states it: None, or a non-negative Python (or
/// numpy) integer, not a bool; mjil's generator takes it below 2^64. `offset` is added first
/// (a vector env seeds env i with `seed + i`), and a sum past 2^64 is the same error.
pub fn check_seed(seed: &Bound<'_, PyAny>, what: &str, offset: u64) -> PyResult<Option<u64>> {
    if seed.is_none() {
        return Ok(None);
    }
    let py = seed.py();
    let np = py.import("numpy")?;
    let is_bool =
        seed.is_instance_of::<pyo3::types::PyBool>() || seed.is_instance(&np.getattr("bool_")?)?;
    let is_int =
        seed.is_instance_of::<pyo3::types::PyInt>() || seed.is_instance(&np.getattr("integer")?)?;
    if is_bool || !is_int {
        let err = py.import("gymnasium.error")?.getattr("Error")?;
        return Err(PyErr::from_value(err.call1((format!(
            "{what} must be a python integer, actual type: {}",
            seed.get_type().repr()?
        ),))?));
    }
    // A negative value or one past 2^64 does not extract.
    let value: Option<u64> = seed.call_method0("__index__")?.extract().ok();
    match value.and_then(|s| s.checked_add(offset)) {
        Some(s) => Ok(Some(s)),
        None => {
            let shown = seed.call_method0("__int__")?.str()?;
            let plus = if offset > 0 {
                format!(" + {offset}")
            } else {
                String::new()
            };
            Err(PyValueError::new_err(format!(
                "{what} must be in [0, 2**64), got {shown}{plus}"
            )))
        }
    }
}

/// `check_seed(seed, what="seed", offset=0)`: the seed rule above, for the Python side.
#[pyfunction]
#[pyo3(name = "check_seed", signature = (seed, what="seed", offset=0))]
pub fn py_check_seed(seed: &Bound<'_, PyAny>, what: &str, offset: u64) -> PyResult<Option<u64>> {
    check_seed(seed, what, offset)
}

/// What mjil declares about env `id` (its `EnvFacts`) as a dict: `id`, `version` (4 or 5),
/// `xml_file`, `max_episode_steps`, `excluded_positions`, `options` (name to default, as
/// `make` parses it), `defaults` (the same, as Python values: float, bool, (low, high), str,
/// int), `info` (key to type: "float64", "action", "float" or "int"), both in
/// order, `obs_layout` ("state" or "features") and `reward` (the reward's type, as `info`'s).
#[pyfunction]
pub fn env_facts<'py>(py: Python<'py>, id: &str) -> PyResult<Bound<'py, PyDict>> {
    let facts = mjil::env::facts(id).map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("id", facts.id)?;
    let version = match facts.version {
        mjil::env::Version::V4 => 4,
        mjil::env::Version::V5 => 5,
    };
    d.set_item("version", version)?;
    d.set_item("xml_file", facts.xml_file)?;
    d.set_item("max_episode_steps", facts.max_episode_steps)?;
    d.set_item("excluded_positions", facts.excluded_positions)?;
    let options = PyDict::new(py);
    for (name, default) in facts.options() {
        options.set_item(name, default)?;
    }
    d.set_item("options", options)?;
    // The same defaults as the Python values Gymnasium's constructor takes.
    let defaults = PyDict::new(py);
    for (name, value) in facts.defaults() {
        let v = match value {
            OptValue::F64(x) => x.into_pyobject(py)?.into_any(),
            OptValue::Bool(b) => pyo3::types::PyBool::new(py, b).to_owned().into_any(),
            OptValue::Range(lo, hi) => (lo, hi).into_pyobject(py)?.into_any(),
            OptValue::Str(t) => t.into_pyobject(py)?.into_any(),
            OptValue::Usize(n) => n.into_pyobject(py)?.into_any(),
        };
        defaults.set_item(name, v)?;
    }
    d.set_item("defaults", defaults)?;
    let info = PyDict::new(py);
    for &(key, kind) in facts.info {
        info.set_item(key, kind.name())?;
    }
    d.set_item("info", info)?;
    let layout = match facts.obs_layout {
        mjil::env::ObsLayout::State => "state",
        mjil::env::ObsLayout::Features => "features",
    };
    d.set_item("obs_layout", layout)?;
    d.set_item("reward", facts.reward.name())?;
    Ok(d)
}

/// The OpenBLAS kernel whose `dot` the envs reproduce (`OPENBLAS_CORETYPE` as this process
/// started with it, else this CPU's), as `openblas_get_corename` names it.
#[pyfunction]
pub fn openblas_kernel() -> &'static str {
    mjil::env::OpenBlasKernel::numpy().name()
}

/// `numpy.asarray`, looked up once.
struct Types {
    asarray: Py<PyAny>,
}

static TYPES: PyOnceLock<Types> = PyOnceLock::new();

fn types(py: Python<'_>) -> PyResult<&Types> {
    TYPES.get_or_try_init(py, || {
        let np = py.import("numpy")?;
        Ok(Types {
            asarray: np.getattr("asarray")?.unbind(),
        })
    })
}

/// An action as the dtype it came in: float32 keeps numpy's float32 control cost.
pub(crate) enum Action {
    F32(Vec<f32>),
    F64(Vec<f64>),
}

/// A shape as Python prints it: `(4,)`, `(2, 3)`, `()`.
fn py_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn shape_error(id: &str, shape: &[usize], act_dim: usize) -> PyErr {
    PyValueError::new_err(format!(
        "action has shape {}; {id} expects ({act_dim},)",
        py_shape(shape)
    ))
}

/// Reads `action` (a numpy array of any numeric dtype, or anything `np.asarray` takes),
/// checking its shape and dtype; the values are copied before the GIL is released.
fn read_action(
    py: Python<'_>,
    id: &str,
    act_dim: usize,
    action: &Bound<'_, PyAny>,
) -> PyResult<Action> {
    if let Ok(a) = action.cast::<PyArray1<f32>>() {
        if a.len() != act_dim {
            return Err(shape_error(id, &[a.len()], act_dim));
        }
        return Ok(Action::F32(
            a.to_vec().unwrap_or_else(|_| a.to_owned_array().to_vec()),
        ));
    }
    if let Ok(a) = action.cast::<PyArray1<f64>>() {
        if a.len() != act_dim {
            return Err(shape_error(id, &[a.len()], act_dim));
        }
        return Ok(Action::F64(
            a.to_vec().unwrap_or_else(|_| a.to_owned_array().to_vec()),
        ));
    }
    let arr = types(py)?.asarray.bind(py).call1((action,))?;
    let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u" | "b") {
        return Err(PyTypeError::new_err(format!(
            "action has dtype {}; expected a float array",
            dtype.str()?
        )));
    }
    if shape != [act_dim] {
        return Err(shape_error(id, &shape, act_dim));
    }
    let arr = arr.call_method1("astype", ("float64",))?;
    let a = arr.cast::<PyArray1<f64>>()?;
    Ok(Action::F64(a.to_owned_array().to_vec()))
}

/// The largest frame side `render` draws (a 8192² RGB frame is 200 MB; MuJoCo's offscreen
/// buffer is allocated at that size).
const MAX_RENDER_SIZE: usize = 8192;

#[pyclass(module = "mjil._mjil")]
pub struct Env {
    env: Mutex<Box<dyn RustEnv>>,
    id: String,
    kwargs: Vec<(String, String)>,
    frames: Mutex<Frames>,
    /// The state the last step started from and its controls (see `FrameState`).
    last_step: Mutex<FrameState>,
    /// The keys of the last info built, with their kinds and Python strings (one cache for
    /// step and reset infos: it is rebuilt when the keys differ).
    info_keys: Mutex<Vec<(&'static str, Kind, Py<PyString>)>>,
    /// The Python type of a step's reward (`EnvFacts::reward`).
    reward_kind: Kind,
}

type StepOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyAny>,
    bool,
    bool,
    Bound<'py, PyDict>,
);

/// A numpy scalar (`np.float64` or `np.float32`) of `value`, made by numpy's C API (a tenth
/// of the cost of calling the type from Python, which matters at 9 info values a step).
fn np_scalar<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    value: T,
) -> PyResult<Bound<'py, PyAny>> {
    let descr = numpy::dtype::<T>(py);
    let mut v = value;
    // SAFETY: `v` is a valid T that numpy copies into the new scalar; `descr` is T's dtype and
    // outlives the call; a null base is numpy's rule for non-object dtypes. The result is a new
    // reference (or null with a Python error set, which `from_owned_ptr_or_err` returns).
    unsafe {
        let ptr = numpy::npyffi::PY_ARRAY_API.PyArray_Scalar(
            py,
            (&mut v as *mut T).cast(),
            descr.as_dtype_ptr(),
            std::ptr::null_mut(),
        );
        Bound::from_owned_ptr_or_err(py, ptr)
    }
}

/// `value` as the Python type Gymnasium gives it (`f32`: the action was float32).
fn py_value<'py>(
    py: Python<'py>,
    kind: Kind,
    value: f64,
    f32: bool,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match kind {
        Kind::PyFloat => value.into_pyobject(py)?.into_any(),
        // Gymnasium's ints here are 0 or 1 (`int(not terminated)`).
        Kind::PyInt => (value as i64).into_pyobject(py)?.into_any(),
        Kind::ActionDtype if f32 => np_scalar(py, value as f32)?,
        // An array-valued key holding a number (never declared so): numpy's float64.
        Kind::ActionDtype | Kind::F64 | Kind::Array => np_scalar(py, value)?,
    })
}

impl Env {
    pub(crate) fn lock(&self) -> std::sync::MutexGuard<'_, Box<dyn RustEnv>> {
        // A panic inside a step (caught by pyo3) leaves the env usable: take it back.
        self.env.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn last_step(&self) -> std::sync::MutexGuard<'_, FrameState> {
        self.last_step.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn frames(&self) -> std::sync::MutexGuard<'_, Frames> {
        self.frames.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// `info` (one of `env`'s) as Gymnasium's dict: its keys in its order, each value of
    /// Gymnasium's type.
    fn info_dict<'py>(
        &self,
        py: Python<'py>,
        env: &dyn RustEnv,
        info: &Info,
        f32: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        // Each key's Python string and kind, made once (a config's keys never change).
        let mut cache = self.info_keys.lock().unwrap_or_else(|e| e.into_inner());
        let fits = cache.len() == info.len()
            && cache
                .iter()
                .zip(info.iter())
                .all(|(c, (key, _))| std::ptr::eq(c.0, key));
        if !fits {
            cache.clear();
            for (key, _) in info.iter() {
                let kind = env.info_kind(key);
                cache.push((key, kind, PyString::intern(py, key).unbind()));
            }
        }
        let d = PyDict::new(py);
        for ((_, kind, name), (_, value)) in cache.iter().zip(info.iter()) {
            let value = match value {
                InfoValue::Number(x) => py_value(py, *kind, x, f32)?,
                // Gymnasium's `array.copy()`: a new float64 array the caller owns.
                InfoValue::Array(a) => PyArray1::from_slice(py, a).into_any(),
            };
            d.set_item(name.bind(py), value)?;
        }
        Ok(d)
    }
}

/// What `save_state` writes.
#[derive(serde::Serialize, serde::Deserialize)]
struct Saved {
    env: mjil::env::EnvState,
    /// What `render` redraws after a step (older saves have none: the state's own poses).
    #[serde(default)]
    last_step: FrameState,
    /// The first frame the env's renderer drew (its free camera's aim), if it rendered.
    #[serde(default)]
    aim: Option<FrameState>,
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
            frames: Mutex::new(Frames::default()),
            last_step: Mutex::new(FrameState::default()),
            info_keys: Mutex::new(Vec::new()),
            reward_kind: mjil::env::facts(id).map_err(to_py)?.reward,
        })
    }

    fn spec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        spec_dict(py, self.lock().spec())
    }

    /// Gymnasium's `reset`: (obs, info); `seed` reseeds the reset noise, None continues it.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyDict>)> {
        let seed = match seed {
            Some(s) => check_seed(s, "seed", 0)?,
            None => None,
        };
        let mut guard = self.lock();
        let env: &mut dyn RustEnv = &mut **guard;
        py.detach(|| {
            env.reset(seed);
        });
        self.last_step().stepped = false;
        Ok((
            PyArray1::from_slice(py, env.obs()),
            self.info_dict(py, env, env.reset_info(), false)?,
        ))
    }

    /// Gymnasium's `step`: (obs, reward, terminated, truncated, info) with Gymnasium's types,
    /// stepped with the GIL released. As Gymnasium's unwrapped MuJoCo env, it steps before a
    /// reset and after a termination alike (`gymnasium.make`'s OrderEnforcing wrapper is what
    /// refuses a step before the first reset).
    fn step<'py>(&self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<StepOut<'py>> {
        let mut guard = self.lock();
        let env: &mut dyn RustEnv = &mut **guard;
        let act_dim = env.spec().act_dim;
        let action = read_action(py, &self.id, act_dim, action)?;
        let f32 = matches!(action, Action::F32(_));
        let mut last = self.last_step();
        last.keep(env, &action);
        let (reward, terminated, truncated) = py
            .detach(|| {
                match &action {
                    Action::F32(a) => env.step_f32(a),
                    Action::F64(a) => env.step(a),
                }
                .map(|s| (s.reward, s.terminated, s.truncated))
            })
            .map_err(to_py)?;
        last.stepped = true;
        drop(last);
        Ok((
            PyArray1::from_slice(py, env.obs()),
            py_value(py, self.reward_kind, reward, f32)?,
            terminated,
            truncated,
            self.info_dict(py, env, env.last_info(), f32)?,
        ))
    }

    fn set_state(
        &self,
        qpos: PyReadonlyArray1<'_, f64>,
        qvel: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        self.lock()
            .set_state(qpos.as_slice()?, qvel.as_slice()?)
            .map_err(to_py)?;
        self.last_step().stepped = false;
        Ok(())
    }

    /// Gymnasium's `init_qpos`/`init_qvel` for the resets that follow.
    fn set_init_state(
        &self,
        qpos: PyReadonlyArray1<'_, f64>,
        qvel: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<()> {
        self.lock()
            .set_init_state(qpos.as_slice()?, qvel.as_slice()?)
            .map_err(to_py)
    }

    /// The env's whole state as JSON (`mjil::env::EnvState`, the last step's frame state):
    /// what a pickle or a `copy.deepcopy` of the Gymnasium env carries.
    fn save_state(&self) -> String {
        let saved = Saved {
            env: self.lock().state(),
            last_step: self.last_step().clone(),
            aim: self.frames().aim.clone(),
        };
        serde_json::to_string(&saved).expect("a state serializes")
    }

    /// Continues from `save_state`'s text, taken from an env of the same id and options.
    fn load_state(&self, text: &str) -> PyResult<()> {
        let saved: Saved = serde_json::from_str(text)
            .map_err(|e| PyValueError::new_err(format!("not a saved mjil env state: {e}")))?;
        self.lock().restore(&saved.env).map_err(to_py)?;
        *self.last_step() = saved.last_step;
        let mut frames = self.frames();
        frames.close();
        frames.aim = saved.aim;
        Ok(())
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

    /// Gymnasium's `(is_healthy, healthy_reward)` of the current state; None for envs without.
    fn health(&self) -> Option<(bool, f64)> {
        self.lock().health()
    }

    /// Thread CPU seconds spent inside MuJoCo's stepping over this env's life.
    fn physics_seconds(&self) -> f64 {
        self.lock().physics_seconds()
    }

    /// The current state drawn by Gymnasium's own MuJoCo renderer (a render worker), as an
    /// `(height, width, 3)` uint8 frame: after a step, MuJoCo's poses as that step left them,
    /// as Gymnasium's `render()` shows them (the worker redoes the step, see `FrameState`).
    #[pyo3(signature = (width=480, height=480))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if !(1..=MAX_RENDER_SIZE).contains(&width) || !(1..=MAX_RENDER_SIZE).contains(&height) {
            return Err(PyValueError::new_err(format!(
                "render size is {width}x{height}; width and height must be 1 to {MAX_RENDER_SIZE}"
            )));
        }
        let (frame, frame_skip) = {
            let env = self.lock();
            let last = self.last_step();
            let frame = if last.stepped {
                last.clone()
            } else {
                FrameState::of(&**env)
            };
            (frame, env.spec().frame_skip)
        };
        let mut guard = self.frames();
        let frames: &mut Frames = &mut guard;
        let env = (self.id.as_str(), self.kwargs.as_slice());
        let frame = py
            .detach(|| frames.draw(env, (width, height), frame_skip, &frame))
            .map_err(|e| to_py(mjil::Error::from(e)))?;
        let flat = PyArray1::from_vec(py, frame);
        flat.reshape([height, width, 3])
    }

    /// Stops the render worker, if one was started.
    fn close(&self) {
        self.frames().close();
    }
}
