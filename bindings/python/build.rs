//! The extension finds libmujoco beside it in site-packages, inside the installed `mujoco`
//! package (`site-packages/mujoco/libmujoco.so.X`), so no LD_LIBRARY_PATH is needed.
fn main() {
    println!("cargo::rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN/../mujoco");
}
