//! MuJoCo's error and warning handlers: an `mju_error` becomes a Rust error instead of ending
//! the process past every destructor, and warnings are said once on stderr and kept for the
//! run's log folder; nothing goes to `MUJOCO_LOG.TXT` in the working folder.
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::{Mutex, Once};

use mujoco_rs::mujoco_c as ffi;

use crate::error::MujocoError;

/// The payload an `mju_error` unwinds with.
struct EngineError(String);

/// One distinct warning and how often it came.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Warning {
    pub message: String,
    pub count: usize,
}

static WARNINGS: Mutex<Vec<Warning>> = Mutex::new(Vec::new());
static INSTALL: Once = Once::new();

fn text(msg: *const c_char) -> String {
    if msg.is_null() {
        return String::new();
    }
    // SAFETY: MuJoCo passes a NUL-terminated message buffer that lives for the call.
    unsafe { CStr::from_ptr(msg) }
        .to_string_lossy()
        .trim()
        .to_string()
}

extern "C-unwind" fn on_error(msg: *const c_char) {
    // resume_unwind, not panic!: no panic hook runs, so nothing is printed here; the error
    // is reported where `guarded` turns it into a Result.
    resume_unwind(Box::new(EngineError(text(msg))));
}

extern "C" fn on_warning(msg: *const c_char) {
    let message = text(msg);
    // A warning's text carries the simulated time; the rest says what it is.
    let key = message.split(" Time =").next().unwrap_or("").to_string();
    let Ok(mut seen) = WARNINGS.lock() else {
        return;
    };
    if let Some(w) = seen
        .iter_mut()
        .find(|w| w.message.split(" Time =").next() == Some(key.as_str()))
    {
        w.count += 1;
    } else {
        // Deprecation notes about Gymnasium's own model files (`settotalmass`) are kept but not
        // printed: the user has nothing to change.
        if !message.contains("is deprecated") {
            eprintln!("MuJoCo warning: {message}");
        }
        seen.push(Warning { message, count: 1 });
    }
}

/// Installs the handlers, once per process.
pub(super) fn install() {
    INSTALL.call_once(|| {
        type Handler = unsafe extern "C" fn(*const c_char);
        // SAFETY: the C-unwind handler has the C signature MuJoCo calls; only the unwinding
        // permission differs, and every call that can reach it is declared C-unwind
        // (`super::unwinding`) and wrapped in `guarded`. The globals are written once, here,
        // before any model exists.
        unsafe {
            let error: Handler =
                std::mem::transmute::<extern "C-unwind" fn(*const c_char), Handler>(on_error);
            ffi::mju_user_error = Some(error);
            ffi::mju_user_warning = Some(on_warning);
        }
    });
}

/// Runs a MuJoCo call, turning an `mju_error` raised inside it into `MujocoError::Engine`.
pub(super) fn guarded<R>(f: impl FnOnce() -> R) -> Result<R, MujocoError> {
    install();
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| match payload.downcast::<EngineError>() {
        Ok(e) => MujocoError::Engine { message: e.0 },
        Err(other) => resume_unwind(other),
    })
}

/// The distinct warnings MuJoCo gave in this process so far, with counts.
pub fn warnings() -> Vec<Warning> {
    WARNINGS.lock().map(|w| w.clone()).unwrap_or_default()
}
