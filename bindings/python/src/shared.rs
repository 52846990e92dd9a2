//! `_mjil.mujoco_objects(env)`: an env's model and data as mujoco's own Python `MjModel` and
//! `MjData` over the memory the Rust env steps (Gymnasium's `unwrapped.model`/`.data`), so
//! an edit of `body_mass` or `qpos` in Python is what the next Rust step sees.
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use mjil_bindings::mujoco::{Data, Keeper, library_version, library_version_string};

use crate::env::Env;

/// The Python object a keeper holds (this module only ever stores `Py<PyAny>` in one).
fn object(py: Python<'_>, keeper: Option<&Keeper>) -> PyResult<Py<PyAny>> {
    keeper
        .and_then(|k| k.downcast_ref::<Py<PyAny>>())
        .map(|o| o.clone_ref(py))
        .ok_or_else(|| PyRuntimeError::new_err("mjil: the env's MuJoCo objects were not shared"))
}

/// The env's (model, data) as `mujoco.MjModel` and `mujoco.MjData`, made the first time
/// and the same objects after. The mujoco package must run the libmujoco mjil steps with.
#[pyfunction]
pub fn mujoco_objects(py: Python<'_>, env: PyRef<'_, Env>) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    share(py, &env)
}

fn share(py: Python<'_>, env: &Env) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    share_data(py, env.lock().data_mut())
}

/// `data`'s model handed to a `mujoco.MjModel` and `data` adopted into a `mujoco.MjData`
/// (once): the two objects.
pub fn share_data(py: Python<'_>, data: &mut Data) -> PyResult<(Py<PyAny>, Py<PyAny>)> {
    let mujoco = py.import("mujoco")?;
    let theirs: i32 = mujoco.getattr("mj_version")?.call0()?.extract()?;
    if theirs != library_version() {
        return Err(PyRuntimeError::new_err(format!(
            "mjil steps libmujoco {} but the imported mujoco package runs {theirs}: their \
             MjModel and MjData layouts differ, so the env's model cannot be shared; install \
             mujoco=={} (requirements.txt)",
            library_version_string(),
            library_version_string()
        )));
    }
    let model = data.model().clone();
    // SAFETY: `MjModel._from_model_ptr` wraps the pointer it is given and takes ownership
    // of it (its wrapper frees it with mj_deleteModel when collected; mujoco's own
    // `mj_embedAssets` hands it new models this way); when the call raises, nothing wrapped it.
    unsafe {
        model.hand_over(|address| -> PyResult<Keeper> {
            let wrapped = mujoco
                .getattr("MjModel")?
                .call_method1("_from_model_ptr", (address,))?;
            Ok(Box::new(wrapped.unbind()))
        })
    }?;
    let py_model = object(py, model.keeper())?;
    if !data.adopted() {
        let made = mujoco.getattr("MjData")?.call1((&py_model,))?;
        let address: usize = made.getattr("_address")?.extract()?;
        // SAFETY: `MjData(model)` made it with mj_makeData for this very model; `made`,
        // kept by the data, owns it. Python code that writes it while another thread steps
        // the env races as it would on mujoco's own objects: the env's lock orders mjil's use.
        unsafe { data.adopt(address, Box::new(made.unbind())) }
            .map_err(|e| crate::errors::to_py(e.into()))?;
    }
    let py_data = object(py, data.keeper())?;
    Ok((py_model, py_data))
}

/// Copies `source` (a `mujoco.MjModel` of the same env: a copy's edited model, unpickled)
/// into the env's shared model.
#[pyfunction]
pub fn copy_model(py: Python<'_>, env: PyRef<'_, Env>, source: &Bound<'_, PyAny>) -> PyResult<()> {
    // Only mujoco's own MjModel: its `_address` is then a live mjModel.
    let class = py.import("mujoco")?.getattr("MjModel")?;
    if !source.is_instance(&class)? {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "copy_model takes a mujoco.MjModel, got {}",
            source.get_type().name()?
        )));
    }
    let address: usize = source.getattr("_address")?.extract()?;
    share(py, &env)?;
    let mut guard = env.lock();
    let model = guard.data_mut().model().clone();
    // SAFETY: `source` is a live `MjModel` (its `_address`), which the caller holds, and no
    // Rust code writes it.
    unsafe { model.copy_from(address) }.map_err(|e| crate::errors::to_py(e.into()))
}
