//! `mjil._mjil`: the native half of the `mjil` Python package. It exposes mjil's own envs,
//! vector env, expert loader, policies, expert-data files and trainer; the Gymnasium classes
//! and the registration are the Python files in `python/mjil/`.
use pyo3::prelude::*;

mod env;
mod errors;
mod files;
mod frames;
mod policy;
mod shared;
mod train;
mod vector;

#[pymodule]
fn _mjil(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    mjil_bindings::mujoco::check_version().map_err(|e| errors::to_py(e.into()))?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "MUJOCO_VERSION",
        mjil_bindings::mujoco::library_version_string(),
    )?;
    m.add("ENV_IDS", mjil::env::ENV_IDS.to_vec())?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add_class::<env::Env>()?;
    m.add_class::<vector::VecEnv>()?;
    m.add_class::<policy::Expert>()?;
    m.add_class::<policy::Policy>()?;
    m.add_function(wrap_pyfunction!(policy::load_paths, m)?)?;
    m.add_function(wrap_pyfunction!(policy::save_paths, m)?)?;
    m.add_function(wrap_pyfunction!(train::run, m)?)?;
    m.add_function(wrap_pyfunction!(train::settings_help, m)?)?;
    m.add_function(wrap_pyfunction!(files::write_csv, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_csv, m)?)?;
    m.add_function(wrap_pyfunction!(files::write_atomic, m)?)?;
    m.add_function(wrap_pyfunction!(errors::raise_panic, m)?)?;
    m.add_function(wrap_pyfunction!(env::py_check_seed, m)?)?;
    m.add_function(wrap_pyfunction!(env::openblas_kernel, m)?)?;
    m.add_function(wrap_pyfunction!(env::env_facts, m)?)?;
    m.add_function(wrap_pyfunction!(shared::mujoco_objects, m)?)?;
    m.add_function(wrap_pyfunction!(shared::copy_model, m)?)?;
    Ok(())
}
