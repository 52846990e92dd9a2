//! `mjil doctor`: what this installation found (MuJoCo, gymnasium, Python, assets, the GL
//! backend and ffmpeg for videos, experts)
//! and, for anything missing, the command that fixes it.
use anyhow::Result;

use crate::env::assets_dir;
use crate::experts_dir;

pub fn run() -> Result<bool> {
    let mut ok = true;
    let mut line = |name: &str, value: Result<String, String>| match value {
        Ok(v) => println!("{name:<12} {v}"),
        Err(fix) => {
            ok = false;
            println!("{name:<12} MISSING — {fix}");
        }
    };
    let mj = mjil_bindings::mujoco::check_version()
        .map(|_| mjil_bindings::mujoco::library_version_string())
        .map_err(|e| format!("{e}"));
    line("mujoco", mj);
    let venv = mjil_bindings::python::venv_dir();
    let setup = "run ./scripts/setup".to_string();
    match mjil_bindings::python::site_packages() {
        None => {
            line(
                "venv",
                Err(format!("{} not found; {setup}", venv.display())),
            );
            line("python", Err(setup.clone()));
            line("gymnasium", Err(setup.clone()));
        }
        Some(_) => match mjil_bindings::python::python_info() {
            Ok(info) => {
                line("venv", Ok(venv.display().to_string()));
                line("python", Ok(format!("{} ({})", info.python, info.prefix)));
                let need = |v: String, name: &str| {
                    if v.is_empty() {
                        Err(format!("python package {name} not installed; {setup}"))
                    } else {
                        Ok(v)
                    }
                };
                line("gymnasium", need(info.gymnasium, "gymnasium"));
                line("numpy", need(info.numpy, "numpy"));
                // One thread unless the user set a count (one_blas_thread): numpy serves
                // arrays only here.
                if !info.openblas.is_empty() {
                    line("openblas", Ok(info.openblas));
                }
                line("py-mujoco", need(info.mujoco, "mujoco"));
            }
            Err(e) => line("python", Err(format!("{e}; {setup}"))),
        },
    }
    line(
        "assets",
        assets_dir()
            .map(|p| p.display().to_string())
            .map_err(|e| e.to_string()),
    );
    // Videos (run_hw1's default --video_log_freq 5) need a GL backend and ffmpeg.
    line(
        "gl",
        mjil_bindings::render::gl_backend()
            .map(|b| format!("{b} renders (MUJOCO_GL={b}; videos work)"))
            .map_err(|e| e.to_string()),
    );
    line(
        "ffmpeg",
        mjil_bindings::render::ffmpeg_exe()
            .map(|p| p.display().to_string())
            .map_err(|e| format!("{e}; {setup}")),
    );
    line(
        "experts",
        experts_dir().map(|p| p.display().to_string()).map_err(|tried| {
            format!("no expert folder (tried {tried}); set MJIL_EXPERTS or copy the .pkl files into experts/")
        }),
    );
    Ok(ok)
}
