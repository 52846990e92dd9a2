//! Ctrl-C and SIGTERM: the first asks the run to stop at its next step (every file stays
//! valid), a second ends the process at once; before any output exists, the first does.
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};

use crate::error::{Error, Result};

pub struct Signals {
    /// Set by the first signal; the loops check it every step.
    pub stop: Arc<AtomicBool>,
    /// While set (inputs are still being read, nothing is written yet) a signal exits at once.
    exit_now: Arc<AtomicBool>,
    /// The number of the last signal received, 0 for none.
    last: Arc<AtomicUsize>,
}

impl Signals {
    /// Installs the handlers, in the phase where a signal ends the process at once.
    pub fn install() -> Result<Signals> {
        let s = Signals {
            stop: Arc::new(AtomicBool::new(false)),
            exit_now: Arc::new(AtomicBool::new(true)),
            last: Arc::new(AtomicUsize::new(0)),
        };
        for sig in [SIGINT, SIGTERM] {
            let code = 128 + sig;
            // Order matters: the shutdown checks run before `stop` is set by this signal, so
            // only a second signal (or one in the reading phase) exits.
            signal_hook::flag::register_conditional_shutdown(sig, code, s.exit_now.clone())
                .and_then(|_| {
                    signal_hook::flag::register_conditional_shutdown(sig, code, s.stop.clone())
                })
                .and_then(|_| signal_hook::flag::register_usize(sig, s.last.clone(), sig as usize))
                .and_then(|_| signal_hook::flag::register(sig, s.stop.clone()))
                .map_err(|e| Error::Config {
                    name: "signals".into(),
                    message: format!("installing the handler of signal {sig}: {e}"),
                })?;
        }
        Ok(s)
    }

    /// From now on outputs exist: the first signal only asks the run to stop.
    pub fn outputs_started(&self) {
        self.exit_now.store(false, Ordering::SeqCst);
    }

    /// The conventional exit code of the signal that stopped the run: 130 for Ctrl-C, 143
    /// for SIGTERM.
    pub fn exit_code(&self) -> i32 {
        match self.last.load(Ordering::SeqCst) {
            0 => 130,
            sig => 128 + sig as i32,
        }
    }

    /// The name of the signal that stopped the run, for messages.
    pub fn name(&self) -> &'static str {
        if self.last.load(Ordering::SeqCst) == SIGTERM as usize {
            "SIGTERM"
        } else {
            "Ctrl-C"
        }
    }
}
