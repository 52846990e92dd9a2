//! The embedded Python bridge: a restricted unpickler for CS285's files, numpy file I/O and
//! version queries. Nothing but plain Rust values (arrays as `Vec<f64>` with shapes) leaves it.
use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyList, PyModule, PyTuple};

use crate::error::BridgeError;

/// A numeric numpy array, copied out as `f64` (exact for the `f32`/`f64`/integer arrays the
/// course files hold). `dtype` is numpy's `dtype.str` (e.g. `<f4`), kept so a save round-trips.
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    pub dtype: String,
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

impl NdArray {
    pub fn new(dtype: &str, shape: Vec<usize>, data: Vec<f64>) -> NdArray {
        debug_assert_eq!(shape.iter().product::<usize>(), data.len());
        NdArray {
            dtype: dtype.to_string(),
            shape,
            data,
        }
    }
}

/// The plain data a pickle may hold once every global it names has been vetted.
#[derive(Debug, Clone, PartialEq)]
pub enum PyData {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    /// Shared: a file may refer to one array from many places.
    Array(Arc<NdArray>),
    List(Vec<PyData>),
    Dict(Vec<(String, PyData)>),
}

impl PyData {
    /// The value under `key` when this is a dict.
    pub fn get(&self, key: &str) -> Option<&PyData> {
        match self {
            PyData::Dict(items) => items.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }
    /// A short name of the variant, for error messages.
    pub fn kind(&self) -> &'static str {
        match self {
            PyData::None => "None",
            PyData::Bool(_) => "bool",
            PyData::Int(_) => "int",
            PyData::Float(_) => "float",
            PyData::Str(_) => "str",
            PyData::Array(_) => "ndarray",
            PyData::List(_) => "list",
            PyData::Dict(_) => "dict",
        }
    }
}

// The helper's source, a Python file of its own (scripts/fuzz_loaders.py runs it as is).
const HELPER: &str = include_str!("bridge.py");

/// The most bytes one input file may hold, pickles and npz files (the helper's
/// `MAX_FILE_BYTES`, set from here when it loads) and every file mjil reads itself alike.
pub const MAX_INPUT_BYTES: u64 = 1 << 30;

/// The helper module from its source, its file limits set from `MAX_INPUT_BYTES`.
fn helper_module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    let code = CString::new(HELPER).expect("helper has no NUL");
    let m = PyModule::from_code(py, &code, c"mjil_bridge.py", c"mjil_bridge")?;
    m.call_method1("set_limits", (MAX_INPUT_BYTES,))?;
    Ok(m)
}

/// The `.venv` whose site-packages the embedded interpreter uses: `MJIL_VENV` at run time,
/// else the one the build was made against.
pub fn venv_dir() -> PathBuf {
    std::env::var_os("MJIL_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("MJIL_BUILD_VENV")))
}

/// The site-packages folder of `venv_dir()`, if it exists.
pub fn site_packages() -> Option<PathBuf> {
    venv_site_packages(&venv_dir())
}

/// gymnasium's MuJoCo asset folder: that of the host's `gymnasium` inside a Python process,
/// else the one in `.venv`'s site-packages (found without starting the interpreter).
pub fn gymnasium_assets() -> Result<PathBuf, BridgeError> {
    let tail = |site: PathBuf| {
        site.join("gymnasium")
            .join("envs")
            .join("mujoco")
            .join("assets")
    };
    if hosted() {
        return python_info().map(|i| i.gymnasium_assets);
    }
    site_packages().map(tail).ok_or_else(|| BridgeError::Init {
        message: format!(
            "no site-packages under {}: run ./scripts/setup",
            venv_dir().join("lib").display()
        ),
    })
}

/// The Python executable for helper processes (the render workers): the host's
/// `sys.executable` inside a Python process, else `.venv`'s.
pub fn python_executable() -> Result<PathBuf, BridgeError> {
    if hosted() {
        return with_helper(|py, _| {
            let sys = py.import("sys").map_err(|e| py_err(py, e))?;
            let exe: String = sys
                .getattr("executable")
                .and_then(|e| e.extract())
                .map_err(|e| py_err(py, e))?;
            Ok(PathBuf::from(exe))
        });
    }
    Ok(venv_dir().join("bin").join("python"))
}

fn venv_site_packages(venv: &Path) -> Option<PathBuf> {
    let lib = venv.join("lib");
    std::fs::read_dir(&lib).ok()?.flatten().find_map(|e| {
        let p = e.path().join("site-packages");
        (e.file_name().to_string_lossy().starts_with("python") && p.is_dir()).then_some(p)
    })
}

pub(crate) fn py_err(py: Python<'_>, e: PyErr) -> BridgeError {
    let _ = py;
    BridgeError::Python {
        message: e.to_string(),
    }
}

// PyOnceLock, not OnceLock: imports during initialization release the GIL, and a second
// thread blocking on a plain OnceLock while holding the GIL would deadlock.
static HELPER_MODULE: PyOnceLock<Result<Py<PyModule>, String>> = PyOnceLock::new();

/// Gives numpy's OpenBLAS one thread in the binaries' embedded interpreter and the helpers they
/// start (render workers, the Ray driver), unless the user set a count (`OPENBLAS_NUM_THREADS`,
/// `GOTO_NUM_THREADS` or `OMP_NUM_THREADS`). They use numpy for arrays only, never for a product
/// large enough to share out, and OpenBLAS starts a thread per core when it loads, each spinning
/// about 0.1 s before it sleeps: a third of a short `run_hw1`'s CPU time on 2 cores. The
/// count changes no result (OpenBLAS splits only large products, by rows and columns).
///
/// # Safety
/// It changes the process environment: call it before any other thread exists (first in
/// `main`), when nothing can read the environment at the same time.
pub unsafe fn one_blas_thread() {
    let chosen = [
        "OPENBLAS_NUM_THREADS",
        "GOTO_NUM_THREADS",
        "OMP_NUM_THREADS",
    ]
    .iter()
    .any(|v| std::env::var_os(v).is_some());
    if !chosen {
        // SAFETY: the caller runs this while no other thread exists.
        unsafe { std::env::set_var("OPENBLAS_NUM_THREADS", "1") };
    }
}

static INTERPRETER: OnceLock<Result<(), String>> = OnceLock::new();

/// Whether this library runs inside a Python process (the `mjil` package's extension) rather
/// than embedding its own interpreter (the binaries). Known after `initialize()`.
static HOSTED: OnceLock<bool> = OnceLock::new();

/// True inside a Python process: the host's interpreter, `sys.path` and packages are used, and
/// `.venv` plays no part.
pub fn hosted() -> bool {
    // SAFETY: plain query, valid at any time.
    *HOSTED.get_or_init(|| unsafe { pyo3::ffi::Py_IsInitialized() } != 0)
}

/// Starts the embedded interpreter once, isolated from the environment: `PYTHONPATH`,
/// `PYTHONHOME`, `PYTHONWARNINGS` and the other `PYTHON*` settings, the user's site folder and
/// the working folder are ignored, so nothing outside `.venv` can plant a module into it. The
/// standard library comes from the Python the build was made with. Inside a Python process
/// (the interpreter is already running) this does nothing.
pub fn initialize() -> Result<(), BridgeError> {
    let started = INTERPRETER.get_or_init(|| {
        if hosted() {
            return Ok(());
        }
        let home = CString::new(env!("MJIL_BUILD_PYTHON_HOME")).map_err(|e| e.to_string())?;
        let mut config = std::mem::MaybeUninit::<pyo3::ffi::PyConfig>::uninit();
        // SAFETY: PyConfig_InitIsolatedConfig fully initializes the struct it is given; the
        // strings set on it are copied by Python; PyConfig_Clear frees them once the
        // interpreter has read them; Py_InitializeFromConfig runs once (the OnceLock).
        unsafe {
            pyo3::ffi::PyConfig_InitIsolatedConfig(config.as_mut_ptr());
            let config = config.assume_init_mut();
            let status =
                pyo3::ffi::PyConfig_SetBytesString(config, &mut config.home, home.as_ptr());
            if pyo3::ffi::PyStatus_Exception(status) != 0 {
                pyo3::ffi::PyConfig_Clear(config);
                return Err(status_message(&status));
            }
            let status = pyo3::ffi::Py_InitializeFromConfig(config);
            pyo3::ffi::PyConfig_Clear(config);
            if pyo3::ffi::PyStatus_Exception(status) != 0 {
                return Err(status_message(&status));
            }
            // Initialization leaves this thread holding the GIL; release it so that any thread
            // can attach (pyo3's own start-up does the same).
            pyo3::ffi::PyEval_SaveThread();
        }
        Ok(())
    });
    started.clone().map_err(|message| BridgeError::Init {
        message: format!("{message} (Python home {})", env!("MJIL_BUILD_PYTHON_HOME")),
    })
}

fn status_message(status: &pyo3::ffi::PyStatus) -> String {
    if status.err_msg.is_null() {
        return "Python failed to start".into();
    }
    // SAFETY: a PyStatus error message is a static NUL-terminated string.
    unsafe { std::ffi::CStr::from_ptr(status.err_msg) }
        .to_string_lossy()
        .into_owned()
}

/// Runs `f` with the helper module, starting the interpreter once per process.
pub(crate) fn with_helper<R>(
    f: impl for<'py> FnOnce(Python<'py>, &Bound<'py, PyModule>) -> Result<R, BridgeError>,
) -> Result<R, BridgeError> {
    initialize()?;
    Python::attach(|py| {
        let module = HELPER_MODULE.get_or_init(py, || {
            if hosted() {
                return helper_module(py)
                    .map(Bound::unbind)
                    .map_err(|e| e.to_string());
            }
            let venv = venv_dir();
            let site = venv_site_packages(&venv).ok_or_else(|| {
                format!(
                    "no site-packages under {}: run ./scripts/setup",
                    venv.join("lib").display()
                )
            })?;
            let init = || -> PyResult<Py<PyModule>> {
                let site_mod = py.import("site")?;
                site_mod.call_method1("addsitedir", (site.to_string_lossy().to_string(),))?;
                Ok(helper_module(py)?.unbind())
            };
            init().map_err(|e| format!("{e} (site-packages {})", site.display()))
        });
        match module {
            Ok(m) => f(py, m.bind(py)),
            Err(message) => Err(BridgeError::Init {
                message: message.clone(),
            }),
        }
    })
}

/// An array node `(dtype, shape, float64 bytes)` as an `NdArray`.
pub(crate) fn array_from(payload: &Bound<'_, PyAny>) -> PyResult<NdArray> {
    let parts = payload.cast::<PyTuple>()?;
    let dtype: String = parts.get_item(0)?.extract()?;
    let shape: Vec<usize> = parts.get_item(1)?.extract()?;
    let bytes = parts.get_item(2)?;
    let bytes = bytes.cast::<PyBytes>()?.as_bytes();
    let data: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk")))
        .collect();
    if shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d)) != Some(data.len()) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "array of shape {shape:?} came with {} values",
            data.len()
        )));
    }
    Ok(NdArray { dtype, shape, data })
}

/// The helper's `(root, table)`: nodes refer to earlier nodes by index, so each is built once
/// and arrays are shared between the places that refer to them, never copied.
fn from_table(converted: &Bound<'_, PyAny>) -> PyResult<PyData> {
    let (root, table): (usize, Bound<'_, PyList>) = converted.extract()?;
    let mut built: Vec<PyData> = Vec::with_capacity(table.len());
    let earlier = |built: &Vec<PyData>, j: usize| -> PyResult<PyData> {
        built.get(j).cloned().ok_or_else(|| {
            pyo3::exceptions::PyValueError::new_err(format!("node refers to later node {j}"))
        })
    };
    for node in table.iter() {
        let (tag, payload): (String, Bound<'_, PyAny>) = node.extract()?;
        let data = match tag.as_str() {
            "array" => PyData::Array(Arc::new(array_from(&payload)?)),
            "dict" => {
                let items: Vec<(String, usize)> = payload.extract()?;
                let mut out = Vec::with_capacity(items.len());
                for (k, j) in items {
                    out.push((k, earlier(&built, j)?));
                }
                PyData::Dict(out)
            }
            "list" => {
                let items: Vec<usize> = payload.extract()?;
                let mut out = Vec::with_capacity(items.len());
                for j in items {
                    out.push(earlier(&built, j)?);
                }
                PyData::List(out)
            }
            "none" => PyData::None,
            "bool" => PyData::Bool(payload.extract()?),
            "int" => PyData::Int(payload.extract()?),
            "float" => PyData::Float(payload.extract()?),
            "str" => PyData::Str(payload.extract()?),
            other => {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "unknown node tag {other}"
                )));
            }
        };
        built.push(data);
    }
    earlier(&built, root)
}

pub(crate) fn to_node<'py>(py: Python<'py>, data: &PyData) -> PyResult<Bound<'py, PyAny>> {
    let node: (&str, Bound<'py, PyAny>) = match data {
        PyData::None => ("none", py.None().into_bound(py)),
        PyData::Bool(b) => ("bool", b.into_pyobject(py)?.to_owned().into_any()),
        PyData::Int(i) => ("int", i.into_pyobject(py)?.into_any()),
        PyData::Float(x) => ("float", x.into_pyobject(py)?.into_any()),
        PyData::Str(s) => ("str", s.into_pyobject(py)?.into_any()),
        PyData::Array(a) => {
            let bytes: Vec<u8> = a.data.iter().flat_map(|x| x.to_le_bytes()).collect();
            let payload = (a.dtype.as_str(), a.shape.clone(), PyBytes::new(py, &bytes));
            ("array", payload.into_pyobject(py)?.into_any())
        }
        PyData::List(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_node(py, item)?)?;
            }
            ("list", list.into_any())
        }
        PyData::Dict(items) => {
            let list = PyList::empty(py);
            for (k, v) in items {
                list.append((k.as_str(), to_node(py, v)?))?;
            }
            ("dict", list.into_any())
        }
    };
    Ok(node.into_pyobject(py)?.into_any())
}

pub(crate) fn check_exists(path: &Path) -> Result<(), BridgeError> {
    // Not `is_file`: a folder, a FIFO or a device is refused by the helper's reader, by kind.
    if !path.exists() {
        return Err(BridgeError::MissingFile {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// Unpickles `path` with the restricted unpickler: a global outside the allow-list stops the
/// load before anything it names runs; the allowed numpy helpers are replaced by checked
/// stand-ins; non-numeric arrays are refused; sizes are bounded (see the helper's limits).
pub fn load_pickle(path: &Path) -> Result<PyData, BridgeError> {
    check_exists(path)?;
    with_helper(|py, m| {
        let on_file = |e: PyErr| BridgeError::Unpickle {
            path: path.to_path_buf(),
            message: escape_text(&py_err(py, e).to_string()),
        };
        let out = m
            .call_method1("load_pickle", (path.to_string_lossy().to_string(),))
            .map_err(on_file)?;
        let (status, payload): (String, Bound<'_, PyAny>) = out.extract().map_err(on_file)?;
        let text = |p: &Bound<'_, PyAny>| -> Result<String, BridgeError> {
            Ok(escape_text(&p.extract::<String>().map_err(on_file)?))
        };
        match status.as_str() {
            "ok" => from_table(&payload).map_err(on_file),
            "refused_global" => Err(BridgeError::RefusedGlobal {
                path: path.to_path_buf(),
                global: text(&payload)?,
            }),
            "refused" => Err(BridgeError::Refused {
                path: path.to_path_buf(),
                message: text(&payload)?,
            }),
            _ => Err(BridgeError::Unpickle {
                path: path.to_path_buf(),
                message: text(&payload)?,
            }),
        }
    })
}

/// Text that came from a file, safe to print: control characters (ESC, BEL, CR...) are shown
/// as escapes, so a crafted name cannot drive the terminal.
pub fn escape_text(s: &str) -> String {
    s.chars()
        .flat_map(|c| {
            let keep = !c.is_control() || c == '\n' || c == '\t';
            let out: Vec<char> = if keep {
                vec![c]
            } else {
                c.escape_unicode().collect()
            };
            out
        })
        .collect()
}

/// A helper call on a file, with any Python error (a refusal included) naming the file.
fn call_on_file<'py>(
    py: Python<'py>,
    m: &Bound<'py, PyModule>,
    func: &str,
    path: &Path,
) -> Result<Bound<'py, PyAny>, BridgeError> {
    m.call_method1(func, (path.to_string_lossy().to_string(),))
        .map_err(|e| file_error(py, e, path))
}

/// A Python error raised reading `path`: the helper's `Refused` as a refusal, any other as an
/// I/O error, both naming the file.
pub(crate) fn file_error(py: Python<'_>, e: PyErr, path: &Path) -> BridgeError {
    let refused = e
        .get_type(py)
        .name()
        .is_ok_and(|n| n.to_string_lossy() == "Refused");
    let message = if refused {
        e.value(py).to_string()
    } else {
        e.to_string()
    };
    let message = escape_text(&message);
    if refused {
        BridgeError::Refused {
            path: path.to_path_buf(),
            message,
        }
    } else {
        BridgeError::Io {
            path: path.to_path_buf(),
            message,
        }
    }
}

/// The pickle of plain data (dicts, lists, numpy arrays of each array's `dtype`), which a bare
/// `pickle.load` in Python reads back. The caller writes the bytes (atomically).
pub fn pickle_bytes(data: &PyData) -> Result<Vec<u8>, BridgeError> {
    with_helper(|py, m| {
        let node = to_node(py, data).map_err(|e| py_err(py, e))?;
        let out = m
            .call_method1("dump_pickle", (node,))
            .map_err(|e| py_err(py, e))?;
        let bytes = out.cast::<PyBytes>().map_err(|e| py_err(py, e.into()))?;
        Ok(bytes.as_bytes().to_vec())
    })
}

/// Reads every array of an `.npz` file: headers and the zip's declared sizes are checked
/// before anything is inflated, and only plain numeric arrays are accepted.
pub fn load_npz(path: &Path) -> Result<Vec<(String, NdArray)>, BridgeError> {
    check_exists(path)?;
    with_helper(|py, m| {
        let on_file = |e: PyErr| BridgeError::Io {
            path: path.to_path_buf(),
            message: escape_text(&e.to_string()),
        };
        let out = call_on_file(py, m, "load_npz", path)?;
        npz_items(out, on_file)
    })
}

/// `load_npz` of a file's bytes, read by the caller (`path` names it in messages).
pub fn npz_arrays(raw: &[u8], path: &Path) -> Result<Vec<(String, NdArray)>, BridgeError> {
    with_helper(|py, m| {
        let on_file = |e: PyErr| BridgeError::Io {
            path: path.to_path_buf(),
            message: escape_text(&e.to_string()),
        };
        let out = m
            .call_method1("parse_npz", (PyBytes::new(py, raw),))
            .map_err(|e| file_error(py, e, path))?;
        npz_items(out, on_file)
    })
}

/// The `(name, ("array", payload))` items the helper's npz readers return, as arrays.
fn npz_items(
    out: Bound<'_, PyAny>,
    on_file: impl Fn(PyErr) -> BridgeError,
) -> Result<Vec<(String, NdArray)>, BridgeError> {
    let items: Vec<(String, Bound<'_, PyAny>)> = out.extract().map_err(&on_file)?;
    items
        .into_iter()
        .map(|(k, v)| {
            let (_, payload): (String, Bound<'_, PyAny>) = v.extract().map_err(&on_file)?;
            Ok((k, array_from(&payload).map_err(&on_file)?))
        })
        .collect()
}

/// Reads one `.npy` array, checked as `load_npz` checks each entry.
pub fn load_npy(path: &Path) -> Result<NdArray, BridgeError> {
    check_exists(path)?;
    with_helper(|py, m| {
        let on_file = |e: PyErr| BridgeError::Io {
            path: path.to_path_buf(),
            message: escape_text(&e.to_string()),
        };
        let out = call_on_file(py, m, "load_npy", path)?;
        let (_, payload): (String, Bound<'_, PyAny>) = out.extract().map_err(on_file)?;
        array_from(&payload).map_err(on_file)
    })
}

/// The bytes of an `.npz` file (numpy's `savez`) holding `arrays`; the caller writes them.
pub fn npz_bytes(arrays: &[(String, NdArray)]) -> Result<Vec<u8>, BridgeError> {
    with_helper(|py, m| {
        let list = PyList::empty(py);
        for (k, a) in arrays {
            let node = to_node(py, &PyData::Array(a.clone().into())).map_err(|e| py_err(py, e))?;
            list.append((k.as_str(), node)).map_err(|e| py_err(py, e))?;
        }
        let out = m
            .call_method1("dump_npz", (list,))
            .map_err(|e| py_err(py, e))?;
        let bytes = out.cast::<PyBytes>().map_err(|e| py_err(py, e.into()))?;
        Ok(bytes.as_bytes().to_vec())
    })
}

/// What the embedded interpreter sees: Python version and prefix, the versions of mujoco,
/// gymnasium and numpy, numpy's OpenBLAS (its kernel and threads) and gymnasium's MuJoCo
/// asset folder (empty strings where missing).
#[derive(Debug, Clone)]
pub struct PythonInfo {
    pub python: String,
    pub prefix: String,
    pub mujoco: String,
    pub gymnasium: String,
    pub numpy: String,
    pub openblas: String,
    pub gymnasium_assets: PathBuf,
}

pub fn python_info() -> Result<PythonInfo, BridgeError> {
    with_helper(|py, m| {
        let out = m.call_method0("versions").map_err(|e| py_err(py, e))?;
        let get = |k: &str| -> Result<String, BridgeError> {
            out.get_item(k)
                .and_then(|v| v.extract::<String>())
                .map_err(|e| py_err(py, e))
        };
        Ok(PythonInfo {
            python: get("python")?,
            prefix: get("prefix")?,
            mujoco: get("mujoco")?,
            gymnasium: get("gymnasium")?,
            numpy: get("numpy")?,
            openblas: get("openblas")?,
            gymnasium_assets: PathBuf::from(get("gymnasium_assets")?),
        })
    })
}
