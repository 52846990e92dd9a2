//! `_mjil.run`: any algorithm of the experiment core (BC/DAgger as `hw1`, `sac`), in-process,
//! through the same runner as the command line. It runs on a thread of its own with the GIL
//! released; Ctrl-C in Python asks it to stop at its next step (every file stays valid, as
//! with the command line) and then raises `KeyboardInterrupt`.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde_json::{Map, Value};

use mjil::exp::setting::given_from_argv;
use mjil::exp::{Algorithm, Observer, Stop, configure};

use crate::errors::to_py;

/// The settings of a call: the command line's words `args` (CS285's aliases included), then
/// `settings` (a JSON object of settings by name, as Python gave them).
fn given<A: Algorithm>(args: &[String], settings: &str) -> PyResult<Map<String, Value>> {
    let mut given = given_from_argv(A::settings(), args).map_err(to_py)?;
    let named: Map<String, Value> = serde_json::from_str(settings)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    given.extend(named);
    Ok(given)
}

/// Runs `algorithm` (`hw1`: BC/DAgger; `sac`) with the settings `args` (the command line's
/// flags, without the program name) and `settings` (JSON, by name); returns
/// `(exit_code, logdir)`. A bad value raises `ValueError`, an unknown setting `TypeError`,
/// each naming it. `on_iteration(itr, metrics)` is called (with the GIL) after each logged
/// row, with it as a dict; an exception it raises ends the run there, files valid, and is
/// raised again here.
#[pyfunction]
#[pyo3(signature = (algorithm, args, settings, on_iteration = None))]
pub fn run(
    py: Python<'_>,
    algorithm: &str,
    args: Vec<String>,
    settings: &str,
    on_iteration: Option<Py<PyAny>>,
) -> PyResult<(i32, Option<PathBuf>)> {
    mjil::with_algorithm!(
        algorithm,
        A => run_algorithm::<A>(py, &args, settings, on_iteration),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "unknown algorithm '{other}'; mjil has {} (hw1 is BC and DAgger)",
            mjil::algorithms::ALGORITHMS.join(", ")
        )))
    )
}

/// The settings of `algorithm` as `(name, default, help)`, in the declaration's order: the
/// words of `--help` and the manual's flag tables, for the Python functions' docstrings.
#[pyfunction]
pub fn settings_help(algorithm: &str) -> PyResult<Vec<(&'static str, String, String)>> {
    mjil::with_algorithm!(
        algorithm,
        A => Ok(A::settings().iter().map(|s| (s.name, s.default_words(), s.doc_line())).collect()),
        other => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "unknown algorithm '{other}'; mjil has {}",
            mjil::algorithms::ALGORITHMS.join(", ")
        )))
    )
}

fn run_algorithm<A: Algorithm>(
    py: Python<'_>,
    args: &[String],
    settings: &str,
    on_iteration: Option<Py<PyAny>>,
) -> PyResult<(i32, Option<PathBuf>)>
where
    A::Config: 'static,
{
    let config = configure::<A>(&given::<A>(args, settings)?).map_err(to_py)?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let raised: Arc<Mutex<Option<PyErr>>> = Arc::new(Mutex::new(None));
    let observer: Option<Observer<'static>> = on_iteration.map(|cb| {
        let raised = raised.clone();
        Box::new(
            move |itr: usize, m: &[(&'static str, f64)]| -> mjil::error::Result<()> {
                Python::attach(|py| {
                    let row = PyDict::new(py);
                    row.set_item("itr", itr)?;
                    for &(k, v) in m {
                        row.set_item(k, v)?;
                    }
                    cb.call1(py, (itr, row)).map(|_| ())
                })
                .map_err(|e| {
                    *raised.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                    mjil::error::Error::Interrupted
                })
            },
        ) as Observer<'static>
    });
    let worker = std::thread::Builder::new()
        .name("mjil-run".into())
        .spawn(move || mjil::exp::run::<A>(&config, Stop::Flag(flag), observer))
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    let mut interrupt: Option<PyErr> = None;
    while !worker.is_finished() {
        py.detach(|| std::thread::sleep(Duration::from_millis(20)));
        if interrupt.is_none()
            && let Err(e) = py.check_signals()
        {
            stop.store(true, Ordering::SeqCst);
            interrupt = Some(e);
        }
    }
    let result = worker
        .join()
        .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the training thread panicked"))?;
    let outcome = result.map_err(to_py)?;
    if let Some(e) = interrupt {
        return Err(e);
    }
    if let Some(e) = raised.lock().unwrap_or_else(|p| p.into_inner()).take() {
        return Err(e);
    }
    Ok((outcome.code, outcome.logdir))
}
