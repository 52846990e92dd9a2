//! Headless rendering through Gymnasium's own MuJoCo renderer, fed states the Rust env
//! visited: the GL backend probe (EGL, then OSMesa), the per-env renderer, and the ffmpeg
//! binary that ships in `imageio-ffmpeg`.
use std::ffi::CString;
use std::path::PathBuf;
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyDict, PyModule};

use crate::error::BridgeError;
use crate::python::{py_err, venv_dir, with_helper};

/// The backends tried when `MUJOCO_GL` is not set, in order: EGL needs a GPU driver, OSMesa
/// renders on the CPU.
pub const BACKENDS: [&str; 2] = ["egl", "osmesa"];

/// What to run when no backend works.
pub const INSTALL_HINT: &str = "install OSMesa for CPU rendering (Debian/Ubuntu: `sudo apt-get install \
     libosmesa6`; ./scripts/setup does it when run as root), or use a machine with a GPU for EGL; \
     --video_log_freq -1 turns video logging off";

// Runs in a fresh interpreter: a backend that fails half-way leaves PyOpenGL bound to the
// wrong platform, so the choice is made outside the process that renders.
const PROBE: &str = r#"
import os, sys
b = sys.argv[1]
os.environ["MUJOCO_GL"] = b
os.environ["PYOPENGL_PLATFORM"] = b
import mujoco
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><light pos='0 0 3'/><geom size='1'/></worldbody></mujoco>")
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
r = mujoco.Renderer(m, 16, 16)
r.update_scene(d)
px = r.render()
r.close()
assert px.shape == (16, 16, 3) and px.max() > 0, "blank frame"
print("ok")
"#;

const RENDER_HELPER: &str = r#"
import os, warnings
import numpy as np

def use_backend(name):
    os.environ["MUJOCO_GL"] = name
    os.environ["PYOPENGL_PLATFORM"] = name

def ffmpeg_exe():
    import imageio_ffmpeg
    return imageio_ffmpeg.get_ffmpeg_exe()

class StateRenderer:
    """gymnasium.make(id, render_mode="rgb_array") with its default camera, drawing the
    states it is given (set_state, as Gymnasium's own envs do) instead of its own."""
    def __init__(self, env_id, width, height, shadowsize, frame_skip, kwargs):
        import gymnasium
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.env = gymnasium.make(env_id, render_mode="rgb_array", width=width,
                                      height=height, **kwargs)
            self.env.reset(seed=0)
        self.u = self.env.unwrapped
        if shadowsize > 0:
            # Read when the GL context is made, at the first render.
            self.u.model.vis.quality.shadowsize = shadowsize
        m = self.u.model
        self.nq, self.nv, self.nu = m.nq, m.nv, m.nu
        self.width, self.height, self.frame_skip = width, height, frame_skip

    def render(self, qpos, qvel, ctrl, n):
        qpos = np.frombuffer(qpos, dtype="<f8").reshape(n, self.nq)
        qvel = np.frombuffer(qvel, dtype="<f8").reshape(n, self.nv)
        ctrl = np.frombuffer(ctrl, dtype="<f8").reshape(n, self.nu) if len(ctrl) else None
        out = np.empty((n, self.height, self.width, 3), dtype=np.uint8)
        # Several renderers may take turns on one thread (runs of a sweep): make this one's
        # GL context current, which Gymnasium does only at its first frame.
        viewer = self.u.mujoco_renderer.viewer
        if viewer is not None:
            viewer.make_context_current()
        for i in range(n):
            self.u.set_state(qpos[i], qvel[i])
            if ctrl is not None:
                # After mj_step MuJoCo's poses (xpos, geom_xpos, ...) are those of the last
                # substep's start, not of the new qpos: redo Gymnasium's step so the frame
                # shows exactly what Gymnasium's env shows.
                self.u.do_simulation(ctrl[i], self.frame_skip)
            out[i] = self.env.render()
        return out.tobytes()

    def close(self):
        # Free the GL objects now, in this renderer's own context: left to the garbage
        # collector they would be freed in whatever context is current on the thread that
        # collects them, corrupting another renderer's.
        viewer = self.u.mujoco_renderer.viewer
        if viewer is not None:
            viewer.make_context_current()
            viewer.con.free()
            viewer.free()
        self.env.close()
"#;

static RENDER_MODULE: PyOnceLock<Result<Py<PyModule>, String>> = PyOnceLock::new();
// One renderer draws at a time in a process: GL calls of two contexts never interleave.
static GL_LOCK: Mutex<()> = Mutex::new(());
static BACKEND: OnceLock<Result<String, BridgeError>> = OnceLock::new();

fn python_exe() -> PathBuf {
    venv_dir().join("bin").join("python")
}

/// Tries one backend in a child interpreter; `Err` holds the last line it printed.
pub fn probe_backend(name: &str) -> Result<(), String> {
    let out = Command::new(python_exe())
        .arg("-c")
        .arg(PROBE)
        .arg(name)
        .env("MUJOCO_GL", name)
        .output()
        .map_err(|e| format!("{}: {e}", python_exe().display()))?;
    if out.status.success() && String::from_utf8_lossy(&out.stdout).contains("ok") {
        return Ok(());
    }
    let err = String::from_utf8_lossy(&out.stderr);
    Err(err
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("failed without a message")
        .trim()
        .to_string())
}

/// The backend this process renders with: `MUJOCO_GL` when set, else the first of
/// [`BACKENDS`] that renders a frame. Probed once per process.
pub fn gl_backend() -> Result<String, BridgeError> {
    BACKEND
        .get_or_init(|| {
            let candidates: Vec<String> = match std::env::var("MUJOCO_GL") {
                Ok(b) if !b.is_empty() => vec![b],
                _ => BACKENDS.iter().map(|s| s.to_string()).collect(),
            };
            let mut tried = Vec::new();
            for b in &candidates {
                match probe_backend(b) {
                    Ok(()) => return Ok(b.clone()),
                    Err(why) => tried.push(format!("{b}: {why}")),
                }
            }
            Err(BridgeError::NoGl {
                tried: tried.join("; "),
                hint: INSTALL_HINT,
            })
        })
        .clone()
}

fn with_render_module<R>(
    f: impl for<'py> FnOnce(Python<'py>, &Bound<'py, PyModule>) -> Result<R, BridgeError>,
) -> Result<R, BridgeError> {
    with_helper(|py, _| {
        let module = RENDER_MODULE.get_or_init(py, || {
            let code = CString::new(RENDER_HELPER).expect("helper has no NUL");
            PyModule::from_code(py, &code, c"mjil_render.py", c"mjil_render")
                .map(Bound::unbind)
                .map_err(|e| e.to_string())
        });
        match module {
            Ok(m) => f(py, m.bind(py)),
            Err(message) => Err(BridgeError::Init {
                message: message.clone(),
            }),
        }
    })
}

/// The ffmpeg binary of the `imageio-ffmpeg` package in `.venv`.
pub fn ffmpeg_exe() -> Result<PathBuf, BridgeError> {
    with_render_module(|py, m| {
        let path: String = m
            .call_method0("ffmpeg_exe")
            .and_then(|p| p.extract())
            .map_err(|e| BridgeError::Python {
                message: format!("{} (run ./scripts/setup)", py_err(py, e)),
            })?;
        Ok(PathBuf::from(path))
    })
}

/// One env's renderer: Gymnasium's `rgb_array` frames of given states.
pub struct Renderer {
    obj: Py<PyAny>,
    nq: usize,
    nv: usize,
    nu: usize,
    width: usize,
    height: usize,
}

impl Renderer {
    /// `gymnasium.make(env_id, render_mode="rgb_array", width, height, **kwargs)`; a positive
    /// `shadowsize` replaces the model's `visual/quality/shadowsize` (4096 in these assets).
    /// `frame_skip` is the env's, for redoing a step (see `render`).
    pub fn new(
        env_id: &str,
        kwargs: &[(String, String)],
        width: usize,
        height: usize,
        shadowsize: usize,
        frame_skip: usize,
    ) -> Result<Renderer, BridgeError> {
        let backend = gl_backend()?;
        let _gl = GL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        with_render_module(|py, m| {
            let err = |e| py_err(py, e);
            m.call_method1("use_backend", (backend.as_str(),))
                .map_err(err)?;
            let kw = PyDict::new(py);
            for (k, v) in kwargs {
                kw.set_item(k, v).map_err(err)?;
            }
            let obj = m
                .getattr("StateRenderer")
                .and_then(|c| c.call1((env_id, width, height, shadowsize, frame_skip, kw)))
                .map_err(|e| BridgeError::Python {
                    message: format!("making the renderer of {env_id}: {}", py_err(py, e)),
                })?;
            let nq: usize = obj.getattr("nq").and_then(|v| v.extract()).map_err(err)?;
            let nv: usize = obj.getattr("nv").and_then(|v| v.extract()).map_err(err)?;
            let nu: usize = obj.getattr("nu").and_then(|v| v.extract()).map_err(err)?;
            Ok(Renderer {
                obj: obj.unbind(),
                nq,
                nv,
                nu,
                width,
                height,
            })
        })
    }

    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// `n` RGB frames (`height × width × 3` bytes each, top row first) of the states in
    /// `qpos` (`n × nq`) and `qvel` (`n × nv`), row-major. With `ctrl` (`n × nu`), frame i
    /// is Gymnasium's env after stepping from state i with action i, which is what
    /// `env.render()` shows after `env.step` (MuJoCo's poses then lag the last substep).
    pub fn render(
        &self,
        qpos: &[f64],
        qvel: &[f64],
        ctrl: Option<&[f64]>,
    ) -> Result<Vec<u8>, BridgeError> {
        let n = qpos.len() / self.nq.max(1);
        let ctrl = ctrl.unwrap_or(&[]);
        let fits = qpos.len() == n * self.nq
            && qvel.len() == n * self.nv
            && (ctrl.is_empty() || ctrl.len() == n * self.nu);
        if !fits {
            return Err(BridgeError::Python {
                message: format!(
                    "render: {} qpos, {} qvel and {} ctrl values are not {n} whole states of \
                     nq {} / nv {} / nu {}",
                    qpos.len(),
                    qvel.len(),
                    ctrl.len(),
                    self.nq,
                    self.nv,
                    self.nu
                ),
            });
        }
        let bytes = |v: &[f64]| -> Vec<u8> { v.iter().flat_map(|x| x.to_le_bytes()).collect() };
        let _gl = GL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        with_helper(|py, _| {
            let args = (
                PyBytes::new(py, &bytes(qpos)),
                PyBytes::new(py, &bytes(qvel)),
                PyBytes::new(py, &bytes(ctrl)),
                n,
            );
            let out = self
                .obj
                .bind(py)
                .call_method1("render", args)
                .map_err(|e| py_err(py, e))?;
            let out = out.cast::<PyBytes>().map_err(|e| BridgeError::Python {
                message: e.to_string(),
            })?;
            Ok(out.as_bytes().to_vec())
        })
    }
}

impl Drop for Renderer {
    /// Frees the GL context and MuJoCo's GL objects on this thread, in this context.
    fn drop(&mut self) {
        let _gl = GL_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let _ = with_helper(|py, _| {
            if let Err(e) = self.obj.bind(py).call_method0("close") {
                eprintln!("warning: closing the renderer: {e}");
            }
            Ok(())
        });
    }
}
