//! `mjil sweep --ray`: hands a sweep's runs to the Python package's Ray driver
//! (`python -m mjil._ray`), which runs each as a Ray task and unpacks the finished log folders
//! into the sweep folder; the sweep's own bookkeeping (which runs, their folders, `done`,
//! sweep.csv and the figures) stays here, shared with local sweeps.
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};

use super::sweep::Job;
use crate::exp::Algorithm;
use crate::outputs::write_atomic;

/// The wheel Ray ships to the workers: `MJIL_WHEEL`, else the one `scripts/build-wheel` made.
pub fn wheel() -> Result<PathBuf> {
    if let Some(w) = std::env::var_os("MJIL_WHEEL") {
        return Ok(PathBuf::from(w));
    }
    let venv = mjil_bindings::python::venv_dir();
    let dir = venv
        .parent()
        .map(|r| r.join("target").join("wheels"))
        .unwrap_or_default();
    let prefix = format!("mjil-{}-", env!("CARGO_PKG_VERSION"));
    let found = std::fs::read_dir(&dir).ok().and_then(|rd| {
        rd.flatten().map(|e| e.path()).find(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
                && p.extension().is_some_and(|e| e == "whl")
        })
    });
    match found {
        Some(w) => Ok(w),
        None => bail!(
            "--ray needs the mjil wheel for the workers, and {} holds no {prefix}*.whl: run \
             ./scripts/build-wheel (or set MJIL_WHEEL)",
            dir.display()
        ),
    }
}

/// Runs `todo` (runs of algorithm `A`) on the Ray cluster at `address`; returns the driver's
/// exit code.
pub(crate) fn run_sweep<A: Algorithm>(
    address: &str,
    dir: &Path,
    todo: &[&Job<A::Config>],
) -> Result<i32> {
    let wheel = wheel()?;
    let jobs: Vec<serde_json::Value> = todo
        .iter()
        .map(|j| {
            let name = j
                .logdir
                .file_name()
                .expect("a run folder's name")
                .to_string_lossy()
                .into_owned();
            serde_json::json!({
                "name": name,
                "algorithm": A::NAME,
                "config": j.config,
                "inputs": A::shipped_files(&j.config),
            })
        })
        .collect();
    let spec = serde_json::json!({
        "address": address, "wheel": wheel, "dir": dir, "jobs": jobs,
    });
    driver("sweep", &spec, &dir.join(".ray_jobs.json"))
}

/// Writes `spec` to `spec_path` and runs `python -m mjil._ray WHAT SPEC` (in `.venv`, where
/// the package and ray are) in the foreground; returns its exit code (130: stopped).
pub(crate) fn driver(what: &str, spec: &serde_json::Value, spec_path: &Path) -> Result<i32> {
    write_atomic(spec_path, serde_json::to_string_pretty(spec)?.as_bytes())?;
    let python = mjil_bindings::python::python_executable()?;
    let status = Command::new(&python)
        .args(["-m", "mjil._ray", what])
        .arg(spec_path)
        .status()
        .with_context(|| format!("starting {} -m mjil._ray {what}", python.display()))?;
    let _ = std::fs::remove_file(spec_path);
    Ok(status.code().unwrap_or(130))
}
