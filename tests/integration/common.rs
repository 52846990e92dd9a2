//! Helpers shared by the integration tests: the venv's Python, temp folders, expert files.
use std::path::{Path, PathBuf};
use std::process::Command;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `.venv/bin/python`, the interpreter of the pinned packages.
pub fn python() -> PathBuf {
    mjil_bindings::python::venv_dir().join("bin").join("python")
}

/// A Python with numpy 1.26.4 (CS285's environment pins numpy 1.x): `target/venv-numpy1`,
/// which scripts/setup-test makes before the tests (they install nothing).
pub fn numpy1_python() -> PathBuf {
    let venv = root().join("target").join("venv-numpy1");
    let py = venv.join("bin").join("python");
    assert!(
        venv.join(".stamp-numpy-1.26.4").is_file() && py.exists(),
        "{} is missing: ./scripts/test makes it (scripts/setup-test) before the tests",
        venv.display()
    );
    py
}

/// The working folder of the reference Pythons: Python's mujoco writes its warnings to
/// MUJOCO_LOG.TXT in the working folder, which must not be the checkout.
pub fn python_cwd() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(tempdir).path()
}

/// `.venv/bin/python ARGS` in `python_cwd()`, with one OpenBLAS thread as the binaries give
/// numpy (`one_blas_thread`): the references take no product large enough to share out, and
/// each idle thread of OpenBLAS spins about 0.1 s after it starts.
pub fn python_command(args: &[&str]) -> Command {
    let mut cmd = Command::new(python());
    cmd.args(args)
        .current_dir(python_cwd())
        .env("OPENBLAS_NUM_THREADS", "1");
    cmd
}

/// Runs `.venv/bin/python ARGS` (in `python_cwd()`), panicking with its stderr when it fails.
pub fn run_python(args: &[&str]) -> String {
    let out = python_command(args)
        .output()
        .expect("start .venv/bin/python");
    assert!(
        out.status.success(),
        "python {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs `.venv/bin/python ARGS` as `run_python` does, with `OPENBLAS_CORETYPE` set to
/// `coretype` (None: removed), so numpy's OpenBLAS loads that kernel.
pub fn run_python_coretype(args: &[&str], coretype: Option<&str>) -> String {
    let mut cmd = python_command(args);
    match coretype {
        Some(c) => cmd.env("OPENBLAS_CORETYPE", c),
        None => cmd.env_remove("OPENBLAS_CORETYPE"),
    };
    let out = cmd.output().expect("start .venv/bin/python");
    assert!(
        out.status.success(),
        "python {args:?} (OPENBLAS_CORETYPE {coretype:?}) failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Records which OpenBLAS kernel a parity test ran under: said on stderr and, when
/// `MJIL_KERNEL_LOG` names a file (./scripts/test sets it), appended there, so the suite says
/// plainly which kernels were covered.
pub fn ran_under_kernel(what: &str, kernel: mjil::env::OpenBlasKernel) {
    eprintln!("{what}: OpenBLAS kernel {}", kernel.name());
    if let Some(log) = std::env::var_os("MJIL_KERNEL_LOG") {
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(log)
        {
            let _ = writeln!(f, "{}\t{what}", kernel.name());
        }
    }
}

/// Writes test inputs as an `.npz` (numpy's `savez`, through the bridge).
pub fn save_npz(path: &Path, arrays: &[(String, mjil_bindings::python::NdArray)]) {
    let bytes = mjil_bindings::python::npz_bytes(arrays).expect("npz bytes");
    std::fs::write(path, bytes).expect("write npz");
}

/// Records that (part of) the running test was skipped: said on stderr and, when
/// `MJIL_SKIP_LOG` names a file (./scripts/test sets it), appended there with the test's name,
/// so the suite's closing line counts and names the skips instead of calling them passes.
pub fn skipped(why: &str) {
    let test = std::thread::current()
        .name()
        .unwrap_or("unknown test")
        .to_string();
    eprintln!("SKIPPED ({test}): {why}");
    if let Some(log) = std::env::var_os("MJIL_SKIP_LOG") {
        use std::io::Write;
        if let Ok(mut f) = std::fs::OpenOptions::new()
            .append(true)
            .create(true)
            .open(log)
        {
            let _ = writeln!(f, "{test}\t{why}");
        }
    }
}

pub fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// An expert file by name. When the experts are not found the test is skipped, saying so,
/// unless MJIL_REQUIRE_EXPERTS is set (as .ci/run sets it): then it fails.
pub fn expert(name: &str) -> Option<PathBuf> {
    match mjil::expert_file(name) {
        Ok(p) => Some(p),
        Err(why) => {
            if std::env::var_os("MJIL_REQUIRE_EXPERTS").is_some() {
                panic!("expert file {name} is required (MJIL_REQUIRE_EXPERTS) but: {why}");
            }
            skipped(&format!(
                "expert file {name} not found ({why}); set MJIL_EXPERTS"
            ));
            None
        }
    }
}

/// Runs a small Hopper-v4 sweep (`mjil sweep --param P --values V --seeds S`, 50 train steps,
/// 200 eval steps, no videos) into `out` and returns the sweep folder.
pub fn hopper_sweep(out: &Path, param: &str, values: &str, seeds: &str, exp: &str) -> PathBuf {
    let (epf, ed) = (
        expert("Hopper.pkl").expect("Hopper.pkl"),
        expert("expert_data_Hopper-v4.pkl").expect("Hopper data"),
    );
    let o = Command::new(mjil_bin())
        .args([
            "sweep", "--param", param, "--values", values, "--seeds", seeds, "--",
        ])
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args(["-env", "Hopper-v4", "-exp", exp, "--video_log_freq", "-1"])
        .args([
            "--num_agent_train_steps_per_iter",
            "50",
            "--eval_batch_size",
            "200",
        ])
        .arg("--output_dir")
        .arg(out)
        .output()
        .expect("start mjil sweep");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_dir(out)
        .expect("the output folder")
        .flatten()
        .map(|e| e.path())
        .find(|p| p.join("sweep.json").is_file())
        .expect("a sweep folder")
}

/// The mjil binary cargo built for these tests.
pub fn mjil_bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_mjil"))
}

pub fn run_hw1_bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_run_hw1"))
}

/// Whether a GL backend renders here. When none does the test is skipped, saying so, unless
/// MJIL_REQUIRE_GL is set (as .ci/run sets it): then it fails.
pub fn gl() -> bool {
    match mjil_bindings::render::gl_backend() {
        Ok(_) => true,
        Err(why) => {
            if std::env::var_os("MJIL_REQUIRE_GL").is_some() {
                panic!("a GL backend is required (MJIL_REQUIRE_GL) but: {why}");
            }
            skipped(&format!("no GL backend ({why})"));
            false
        }
    }
}

/// The one folder a run made in `out`.
pub fn only_logdir(out: &Path) -> PathBuf {
    let dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    dirs[0].clone()
}
