//! Finds the native libraries that scripts/setup prepared and tells the linker and the
//! crate where they are, so binaries run without LD_LIBRARY_PATH or PYTHONPATH.
use std::path::PathBuf;
use std::process::Command;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    println!("cargo::rerun-if-env-changed=PYO3_PYTHON");
    println!("cargo::rerun-if-env-changed=MJIL_VENV");
    let link_dir = std::env::var("MUJOCO_DYNAMIC_LINK_DIR").unwrap_or_else(|_| {
        panic!("MUJOCO_DYNAMIC_LINK_DIR is not set: run ./scripts/setup (it makes .venv/mjil-link)")
    });
    let link_dir = PathBuf::from(link_dir);
    if !link_dir.join("libmujoco.so").exists() {
        panic!(
            "{} has no libmujoco.so: run ./scripts/setup to create .venv and the link",
            link_dir.display()
        );
    }
    let python = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&python)
        .args([
            "-c",
            "import sysconfig, sys; print(sysconfig.get_config_var('LIBDIR')); print(sys.version.split()[0]); print(sys.base_prefix); print(sysconfig.get_config_var('LDVERSION'))",
        ])
        .output()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e}; run ./scripts/setup"));
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    let py_libdir = lines.next().unwrap_or("").to_string();
    let py_version = lines.next().unwrap_or("").to_string();
    let py_home = lines.next().unwrap_or("").to_string();
    let py_ldversion = lines.next().unwrap_or("").to_string();
    let venv = std::env::var("MJIL_VENV").unwrap_or_default();
    // A copy of the same library beside the build, searched after .venv's: the binaries then
    // still start when .venv is gone, so `mjil doctor` can say how to get it back.
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").expect("OUT_DIR"));
    let real = std::fs::canonicalize(link_dir.join("libmujoco.so")).expect("resolve libmujoco.so");
    let soname = real.file_name().expect("file name").to_owned();
    std::fs::copy(&real, out_dir.join(&soname)).expect("copy libmujoco next to the build");
    // Handed to dependents (the mjil package) as DEP_MJIL_NATIVE_RPATH.
    let rpath = format!("{}:{}:{}", link_dir.display(), py_libdir, out_dir.display());
    println!("cargo::metadata=rpath={rpath}");
    for dir in rpath.split(':') {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    // pyo3 is built as for an extension module (PYO3_BUILD_EXTENSION_MODULE in
    // .cargo/config.toml), so it never links libpython: the Python package's extension must
    // not (the host interpreter provides it), while the binaries and tests that embed Python
    // must. Dependents link it through these, for their executables only.
    let pylink = format!("-L{py_libdir};-lpython{py_ldversion}");
    println!("cargo::metadata=pylink={pylink}");
    for arg in pylink.split(';') {
        println!("cargo::rustc-link-arg={arg}");
    }
    println!("cargo::rustc-env=MJIL_BUILD_VENV={venv}");
    println!("cargo::rustc-env=MJIL_BUILD_PYTHON_VERSION={py_version}");
    // The embedded interpreter starts isolated from PYTHONHOME & co., so it is told its home.
    println!("cargo::rustc-env=MJIL_BUILD_PYTHON_HOME={py_home}");
}
