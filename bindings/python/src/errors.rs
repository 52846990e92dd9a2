//! mjil's errors as Python exceptions: bad values are `ValueError`, unknown options
//! `TypeError` (as an unexpected keyword argument is), unusable files `InputError`.
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;

use mjil::Error;

create_exception!(
    mjil,
    InputError,
    PyValueError,
    "A file mjil refuses or cannot use (a pickle naming a global outside the allow-list, a \
     wrong field, a missing file); the message is the command line's."
);

/// Text that may quote a file, made safe to print (as the command line prints it).
fn message(e: &dyn std::fmt::Display) -> String {
    mjil_bindings::python::escape_text(&e.to_string())
}

pub fn to_py(e: Error) -> PyErr {
    let text = message(&e);
    match e {
        Error::UnknownOption { .. } | Error::UnknownSetting { .. } => PyTypeError::new_err(text),
        Error::BadOption { .. }
        | Error::ActionLength { .. }
        | Error::NonFiniteAction { .. }
        | Error::StateLength { .. }
        | Error::StateMismatch { .. }
        | Error::Mujoco(mjil::error::MujocoError::StateSize { .. })
        | Error::Config { .. }
        | Error::UnknownEnv { .. } => PyValueError::new_err(text),
        Error::Interrupted => PyKeyboardInterrupt::new_err(text),
        // Another process holds the run's folder: not this call's input, a state of the world.
        Error::Mujoco(_) | Error::Busy { .. } => PyRuntimeError::new_err(text),
        Error::Bridge(_)
        | Error::MissingAssets { .. }
        | Error::BadFile { .. }
        | Error::WidthMismatch { .. }
        | Error::Io { .. }
        | Error::Video { .. } => InputError::new_err(text),
    }
}

/// Panics on purpose, for the test that a Rust panic reaches Python as an exception
/// (pyo3's `PanicException`) instead of aborting the interpreter.
#[pyfunction]
#[pyo3(name = "_raise_panic")]
pub fn raise_panic() {
    panic!("a deliberate panic inside mjil._mjil");
}
