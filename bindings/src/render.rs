//! Headless rendering through Gymnasium's own MuJoCo renderer, fed states the Rust env
//! visited: the GL backend probe (EGL, then OSMesa), render workers (child interpreters, so
//! rollouts draw in parallel), and the ffmpeg binary that ships in `imageio-ffmpeg`.
use std::io::{Read, Write};
use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{Arc, Mutex, OnceLock};

use pyo3::prelude::*;

use crate::error::BridgeError;
use crate::python::{py_err, venv_dir, with_helper};

/// The backends tried when `MUJOCO_GL` is not set, in order: EGL (a GPU driver, or Mesa's
/// software one), then OSMesa (the CPU).
pub const BACKENDS: [&str; 2] = ["egl", "osmesa"];

/// What to run when no backend works.
pub const INSTALL_HINT: &str = "install OSMesa for CPU rendering (Debian/Ubuntu: `sudo apt-get install \
     libosmesa6`; ./scripts/setup does it when run as root), or use a machine with a GPU for EGL; \
     --video_log_freq -1 turns video logging off";

// The GL probe (`_gl_check()`) and the render worker (`main()`): see the file's head.
const WORKER_PY: &str = include_str!("render_worker.py");

/// The worker's first word: its GL backend renders (`_gl_check` of [`WORKER_PY`] passed, or
/// was not asked for).
const GL_OK: u64 = 0x6b6f5f6c67;

static BACKEND: OnceLock<Result<String, BridgeError>> = OnceLock::new();
// Held while render workers probe the backends, so that workers started side by side probe
// once: the others then start on what the first found.
static PROBING: Mutex<()> = Mutex::new(());

fn python_exe() -> PathBuf {
    crate::python::python_executable().unwrap_or_else(|_| venv_dir().join("bin").join("python"))
}

/// The backends to try: `MUJOCO_GL` when set, else [`BACKENDS`].
fn candidates() -> Vec<String> {
    match std::env::var("MUJOCO_GL") {
        Ok(b) if !b.is_empty() => vec![b],
        _ => BACKENDS.iter().map(|s| s.to_string()).collect(),
    }
}

fn no_gl(tried: &[String]) -> BridgeError {
    BridgeError::NoGl {
        tried: tried.join("; "),
        hint: INSTALL_HINT,
    }
}

/// The last line a child printed, which names why it failed.
fn last_line(text: &str) -> String {
    text.lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("failed without a message")
        .trim()
        .to_string()
}

/// Tries one backend in a child interpreter; `Err` holds the last line it printed.
pub fn probe_backend(name: &str) -> Result<(), String> {
    let out = Command::new(python_exe())
        .process_group(0)
        .arg("-I")
        .arg("-c")
        .arg(format!("{WORKER_PY}\n_gl_check()\nprint('ok')\n"))
        .env("MUJOCO_GL", name)
        .env("PYOPENGL_PLATFORM", name)
        .output()
        .map_err(|e| format!("{}: {e}", python_exe().display()))?;
    if out.status.success() && String::from_utf8_lossy(&out.stdout).contains("ok") {
        return Ok(());
    }
    Err(last_line(&String::from_utf8_lossy(&out.stderr)))
}

/// The backend this process renders with: `MUJOCO_GL` when set, else the first of
/// [`BACKENDS`] that renders a frame. Found once per process, by this probe or by the first
/// render worker's start.
pub fn gl_backend() -> Result<String, BridgeError> {
    BACKEND
        .get_or_init(|| {
            let mut tried = Vec::new();
            for b in candidates() {
                match probe_backend(&b) {
                    Ok(()) => return Ok(b),
                    Err(why) => tried.push(format!("{b}: {why}")),
                }
            }
            Err(no_gl(&tried))
        })
        .clone()
}

/// The ffmpeg binary of the `imageio-ffmpeg` package in `.venv`.
pub fn ffmpeg_exe() -> Result<PathBuf, BridgeError> {
    with_helper(|py, m| {
        let path: String = m
            .call_method0("ffmpeg_exe")
            .and_then(|p| p.extract())
            .map_err(|e| BridgeError::Python {
                message: format!("{} (run ./scripts/setup)", py_err(py, e)),
            })?;
        Ok(PathBuf::from(path))
    })
}

/// One env's renderer, a child interpreter: Gymnasium's `rgb_array` frames of given states.
pub struct Renderer {
    args: WorkerArgs,
    backend: String,
    child: Child,
    stdin: Option<ChildStdin>,
    stdout: ChildStdout,
    stderr: Arc<Mutex<String>>,
    nq: usize,
    nv: usize,
    nu: usize,
    // The first state this renderer drew, as a one-state request: a worker started in place
    // of a crashed one draws it first, so that a free camera is aimed where the first one's was.
    first: Option<Vec<u8>>,
    restarts: usize,
}

/// How a worker's start failed: its GL backend did not render (the probe's answer), or
/// anything else.
enum StartError {
    NoGl(String),
    Failed(BridgeError),
}

/// What a render worker is started with.
#[derive(Clone)]
struct WorkerArgs {
    env_id: String,
    kwargs: Vec<(String, String)>,
    size: (usize, usize),
    shadowsize: usize,
    frame_skip: usize,
    cpu_threads: usize,
}

/// The signals a crash in native code dies of (glibc's heap checks abort; a bad access is
/// SIGSEGV or SIGBUS): a worker (Gymnasium, mujoco and Mesa's software GL) was seen to abort
/// on a corrupted heap under load, once in many suite runs. Drawing is a function of the states sent, so a new worker draws the same
/// frames; any other end (a Python error, a kill) is an error.
const CRASH_SIGNALS: [i32; 5] = [
    libc::SIGABRT,
    libc::SIGSEGV,
    libc::SIGBUS,
    libc::SIGILL,
    libc::SIGFPE,
];

impl Renderer {
    /// Starts `gymnasium.make(env_id, render_mode="rgb_array", width, height, **kwargs)` in a
    /// child interpreter on this process's GL backend (the first worker to start, when none
    /// was found yet, tries each of [`BACKENDS`] itself, as `gl_backend` would); a positive
    /// `shadowsize` replaces the model's `visual/quality/shadowsize` (4096 in these assets);
    /// `frame_skip` is the env's, for redoing a step (see `render`). `cpu_threads` > 0 caps
    /// the threads a software GL (Mesa's llvmpipe) draws with, unless `LP_NUM_THREADS` is
    /// set: workers that draw side by side each take their share of the cores instead of all.
    pub fn new(
        env_id: &str,
        kwargs: &[(String, String)],
        size: (usize, usize),
        shadowsize: usize,
        frame_skip: usize,
        cpu_threads: usize,
    ) -> Result<Renderer, BridgeError> {
        let args = WorkerArgs {
            env_id: env_id.to_string(),
            kwargs: kwargs.to_vec(),
            size,
            shadowsize,
            frame_skip,
            cpu_threads,
        };
        let known = |b: &Result<String, BridgeError>| match args.spawn(&b.clone()?, false) {
            Ok(r) => args.ready(r),
            Err(StartError::Failed(e)) => Err(e),
            // (Without the probe nothing but the interpreter's start runs before GL_OK.)
            Err(StartError::NoGl(why)) => Err(args.fail(why)),
        };
        if let Some(b) = BACKEND.get() {
            return known(b);
        }
        let probing = PROBING.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(b) = BACKEND.get() {
            drop(probing);
            return known(b);
        }
        let mut tried = Vec::new();
        for b in candidates() {
            match args.spawn(&b, true) {
                Ok(r) => {
                    let _ = BACKEND.set(Ok(b));
                    // The others start now, beside this one's env.
                    drop(probing);
                    return args.ready(r);
                }
                Err(StartError::NoGl(why)) => tried.push(format!("{b}: {why}")),
                Err(StartError::Failed(e)) => return Err(e),
            }
        }
        let e = no_gl(&tried);
        let _ = BACKEND.set(Err(e.clone()));
        Err(e)
    }
}

impl WorkerArgs {
    fn fail(&self, message: String) -> BridgeError {
        BridgeError::Python {
            message: format!("the renderer of {}: {message}", self.env_id),
        }
    }

    /// Starts a worker on `backend` up to its GL_OK: it checks first that the backend
    /// renders when `probe` is set.
    fn spawn(&self, backend: &str, probe: bool) -> Result<Renderer, StartError> {
        let (width, height) = self.size;
        let mut cmd = Command::new(python_exe());
        // Its own process group: a terminal's Ctrl-C reaches mjil, which stops the run and
        // closes the worker, instead of killing the worker mid-frame.
        cmd.process_group(0);
        if self.cpu_threads > 0 && std::env::var_os("LP_NUM_THREADS").is_none() {
            cmd.env("LP_NUM_THREADS", self.cpu_threads.to_string());
        }
        // -I: isolated like the embedded interpreter (PYTHON* variables, the user's site folder
        // and the working folder are ignored).
        let mut child = cmd
            .arg("-I")
            .arg("-c")
            .arg(format!("{WORKER_PY}\nmain()\n"))
            .arg(&self.env_id)
            .args(
                [
                    width,
                    height,
                    self.shadowsize,
                    self.frame_skip,
                    probe as usize,
                ]
                .map(|v| v.to_string()),
            )
            .args(self.kwargs.iter().map(|(k, v)| format!("{k}={v}")))
            .env("MUJOCO_GL", backend)
            .env("PYOPENGL_PLATFORM", backend)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                StartError::Failed(self.fail(format!("{}: {e}", python_exe().display())))
            })?;
        let (stdin, stdout) = (child.stdin.take(), child.stdout.take().expect("piped"));
        let stderr = drain(child.stderr.take().expect("piped"));
        let mut r = Renderer {
            args: self.clone(),
            backend: backend.to_string(),
            child,
            stdin,
            stdout,
            stderr,
            nq: 0,
            nv: 0,
            nu: 0,
            first: None,
            restarts: 0,
        };
        let mut gl = [0u8; 8];
        if r.stdout.read_exact(&mut gl).is_err() || u64::from_le_bytes(gl) != GL_OK {
            // Before GL_OK only the backend's check has run.
            drop(r.stdin.take());
            let _ = r.child.wait();
            return Err(StartError::NoGl(last_line(&child_stderr(&r.stderr))));
        }
        Ok(r)
    }

    /// A spawned worker once its env is made: its answer (nq, nv, nu). A failure here (the
    /// env's options, say) is the worker's, not the backend's.
    fn ready(&self, mut r: Renderer) -> Result<Renderer, BridgeError> {
        let mut dims = [0u8; 24];
        if r.stdout.read_exact(&mut dims).is_err() {
            return Err(self.fail(r.failure().0));
        }
        let word = |i: usize| u64::from_le_bytes(dims[8 * i..8 * i + 8].try_into().unwrap());
        (r.nq, r.nv, r.nu) = (word(0) as usize, word(1) as usize, word(2) as usize);
        Ok(r)
    }
}

/// A child's stderr, drained on a thread so a chatty child never blocks; the tail kept
/// explains a failure.
fn drain(mut pipe: std::process::ChildStderr) -> Arc<Mutex<String>> {
    let stderr = Arc::new(Mutex::new(String::new()));
    let tail = stderr.clone();
    std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        while let Ok(k) = pipe.read(&mut buf) {
            if k == 0 {
                break;
            }
            let mut t = tail.lock().unwrap_or_else(|e| e.into_inner());
            t.push_str(&String::from_utf8_lossy(&buf[..k]));
            if t.len() > 8192 {
                let cut = t.len() - 4096;
                let cut = (cut..t.len()).find(|&i| t.is_char_boundary(i)).unwrap_or(0);
                t.drain(..cut);
            }
        }
    });
    stderr
}

impl Renderer {
    /// The frames' (width, height).
    pub fn size(&self) -> (usize, usize) {
        self.args.size
    }

    /// The worker's process id (a new one after a restart).
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// How many workers were started in place of crashed ones.
    pub fn restarts(&self) -> usize {
        self.restarts
    }

    /// Why the child stopped (its exit status and the last lines it printed), and whether
    /// it died of one of [`CRASH_SIGNALS`].
    fn failure(&mut self) -> (String, bool) {
        use std::os::unix::process::ExitStatusExt;
        drop(self.stdin.take());
        let status = self.child.wait();
        let crashed = status
            .as_ref()
            .ok()
            .and_then(|s| s.signal())
            .is_some_and(|s| CRASH_SIGNALS.contains(&s));
        let status = status.map(|s| s.to_string()).unwrap_or_default();
        let said = child_wait_message(&self.stderr);
        let why = if said.is_empty() {
            status
        } else {
            format!("{status}: {said}")
        };
        (why, crashed)
    }

    /// Sends one request of `n` states and reads its frames; `None` when the worker stopped.
    fn exchange(&mut self, msg: &[u8], n: usize) -> Option<Vec<u8>> {
        let (width, height) = self.args.size;
        // The child reads the whole request before it answers, so writing first is safe.
        let mut frames = vec![0u8; n * width * height * 3];
        let sent = self
            .stdin
            .as_mut()
            .map(|w| w.write_all(msg).and_then(|_| w.flush()));
        let read = matches!(sent, Some(Ok(()))) && self.stdout.read_exact(&mut frames).is_ok();
        read.then_some(frames)
    }

    /// Puts a new worker on the same backend in place of a crashed one; it draws this
    /// renderer's first state first (the frame dropped), as the crashed one had.
    fn restart(&mut self) -> Result<(), String> {
        let mut fresh = match self.args.spawn(&self.backend, false) {
            Ok(r) => self.args.ready(r).map_err(|e| e.to_string())?,
            Err(StartError::NoGl(why)) => return Err(why),
            Err(StartError::Failed(e)) => return Err(e.to_string()),
        };
        (fresh.first, fresh.restarts) = (self.first.take(), self.restarts);
        // (The crashed child is reaped already: dropping it waits for nothing.)
        *self = fresh;
        if let Some(first) = self.first.clone()
            && self.exchange(&first, 1).is_none()
        {
            return Err(self.failure().0);
        }
        Ok(())
    }

    /// The frames of a request whose worker stopped: drawn again by a new worker when the
    /// old one crashed (once per request), else the error.
    fn redraw(&mut self, msg: &[u8], n: usize) -> Result<Vec<u8>, BridgeError> {
        let env_id = self.args.env_id.clone();
        let stopped = |why: String| BridgeError::Python {
            message: format!("the renderer of {env_id} stopped: {why}"),
        };
        let (why, crashed) = self.failure();
        if !crashed {
            return Err(stopped(why));
        }
        let again = self
            .restart()
            .and_then(|()| self.exchange(msg, n).ok_or_else(|| self.failure().0));
        match again {
            Ok(frames) => {
                self.restarts += 1;
                eprintln!(
                    "mjil: the renderer of {env_id} crashed ({why}); a new one drew its frames \
                     again"
                );
                Ok(frames)
            }
            Err(e) => Err(stopped(format!(
                "{why}; the worker started in its place failed too: {e}"
            ))),
        }
    }

    /// `n` RGB frames (`height × width × 3` bytes each, top row first) of the states in
    /// `qpos` (`n × nq`) and `qvel` (`n × nv`), row-major. With `ctrl` (`n × nu`), frame i
    /// is Gymnasium's env after stepping from state i with action i, which is what
    /// `env.render()` shows after `env.step` (MuJoCo's poses then lag the last substep).
    /// A worker that crashes is replaced, and the new one draws the same frames.
    pub fn render(
        &mut self,
        qpos: &[f64],
        qvel: &[f64],
        ctrl: Option<&[f64]>,
    ) -> Result<Vec<u8>, BridgeError> {
        let n = qpos.len() / self.nq.max(1);
        let fits = qpos.len() == n * self.nq
            && qvel.len() == n * self.nv
            && ctrl.is_none_or(|c| c.len() == n * self.nu);
        if !fits {
            return Err(BridgeError::Python {
                message: format!(
                    "render: {} qpos, {} qvel and {} ctrl values are not {n} whole states of \
                     nq {} / nv {} / nu {}",
                    qpos.len(),
                    qvel.len(),
                    ctrl.map_or(0, <[f64]>::len),
                    self.nq,
                    self.nv,
                    self.nu
                ),
            });
        }
        let msg = request(n, qpos, qvel, ctrl);
        let frames = match self.exchange(&msg, n) {
            Some(frames) => frames,
            None => self.redraw(&msg, n)?,
        };
        if self.first.is_none() && n > 0 {
            let (nq, nv, nu) = (self.nq, self.nv, self.nu);
            let ctrl = ctrl.map(|c| &c[..nu]);
            self.first = Some(request(1, &qpos[..nq], &qvel[..nv], ctrl));
        }
        Ok(frames)
    }
}

/// A worker's request: (n, has_ctrl), then the rows of qpos, qvel and ctrl.
fn request(n: usize, qpos: &[f64], qvel: &[f64], ctrl: Option<&[f64]>) -> Vec<u8> {
    let len = ctrl.map_or(0, <[f64]>::len);
    let mut msg = Vec::with_capacity(16 + 8 * (qpos.len() + qvel.len() + len));
    msg.extend_from_slice(&(n as u64).to_le_bytes());
    msg.extend_from_slice(&(ctrl.is_some() as u64).to_le_bytes());
    for v in [qpos, qvel, ctrl.unwrap_or(&[])] {
        msg.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    msg
}

/// What an exited child printed last (the drained tail of its stderr).
fn child_stderr(stderr: &Mutex<String>) -> String {
    // Give the drain thread a moment to collect the child's last words.
    std::thread::sleep(std::time::Duration::from_millis(50));
    stderr.lock().unwrap_or_else(|e| e.into_inner()).clone()
}

fn child_wait_message(stderr: &Mutex<String>) -> String {
    let t = child_stderr(stderr);
    let lines: Vec<&str> = t.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(3)..].join(" | ")
}

/// How long a render worker gets to free its GL context and exit after its stdin closes.
const WORKER_EXIT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(5);

impl Drop for Renderer {
    /// Closes the child's stdin (it frees its GL context and exits) and reaps it; a worker
    /// that has not exited within `WORKER_EXIT_TIMEOUT` (hung in a GL driver) is killed.
    fn drop(&mut self) {
        drop(self.stdin.take());
        let deadline = std::time::Instant::now() + WORKER_EXIT_TIMEOUT;
        while matches!(self.child.try_wait(), Ok(None)) {
            if std::time::Instant::now() >= deadline {
                let _ = self.child.kill();
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let _ = self.child.wait();
    }
}
