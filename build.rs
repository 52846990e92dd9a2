//! Gives mjil's binaries and tests the run-time search path of the native libraries that
//! the bindings crate found (libmujoco in .venv, libpython) and libpython itself, so they run as they are.
fn main() {
    if let Ok(rpath) = std::env::var("DEP_MJIL_NATIVE_RPATH") {
        for dir in rpath.split(':').filter(|d| !d.is_empty()) {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        }
    }
    // libpython for the binaries and tests, which embed the interpreter (see bindings/build.rs).
    if let Ok(pylink) = std::env::var("DEP_MJIL_NATIVE_PYLINK") {
        for arg in pylink.split(';').filter(|a| !a.is_empty()) {
            println!("cargo::rustc-link-arg={arg}");
        }
    }
    let commit = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo::rustc-env=MJIL_GIT_COMMIT={commit}");
    println!("cargo::rerun-if-changed=.git/HEAD");
}
