//! The embedded Python bridge: a restricted unpickler for CS285's files, numpy file I/O and
//! version queries. Nothing but plain Rust values (arrays as `Vec<f64>` with shapes) leaves it.
use std::ffi::CString;
use std::path::{Path, PathBuf};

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
    Array(NdArray),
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

const HELPER: &str = r#"
import io, pickle, sys, zipfile
import numpy as np

# The only globals CS285's expert files reference (policies: _reconstruct, ndarray, dtype,
# _codecs.encode; data: _frombuffer, dtype), under numpy 1's and numpy 2's module names.
ALLOWED = {
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("_codecs", "encode"),
}

class RefusedGlobal(Exception):
    pass

class SafeUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if (module, name) in ALLOWED:
            return super().find_class(module, name)
        raise RefusedGlobal(f"{module}.{name}")

    def persistent_load(self, pid):
        raise pickle.UnpicklingError("persistent ids are refused")

def plain(obj, where):
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "fiub":
            raise TypeError(f"{where}: array of dtype {obj.dtype} refused (only numeric arrays may be loaded)")
        data = np.ascontiguousarray(obj, dtype="<f8").tobytes()
        return ("array", (obj.dtype.str, list(obj.shape), data))
    if isinstance(obj, dict):
        items = []
        for k, v in obj.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: dict key {k!r} is not a string")
            items.append((k, plain(v, f"{where}[{k!r}]")))
        return ("dict", items)
    if isinstance(obj, (list, tuple)):
        return ("list", [plain(v, f"{where}[{i}]") for i, v in enumerate(obj)])
    if obj is None:
        return ("none", None)
    if isinstance(obj, (bool, np.bool_)):
        return ("bool", bool(obj))
    if isinstance(obj, (int, np.integer)):
        return ("int", int(obj))
    if isinstance(obj, (float, np.floating)):
        return ("float", float(obj))
    if isinstance(obj, str):
        return ("str", obj)
    raise TypeError(f"{where}: value of type {type(obj).__name__} refused")

def load_pickle(path):
    with open(path, "rb") as f:
        raw = f.read()
    try:
        obj = SafeUnpickler(io.BytesIO(raw)).load()
    except RefusedGlobal as e:
        return ("refused_global", str(e))
    except Exception as e:
        return ("unpickle_error", f"not a readable pickle ({type(e).__name__}: {e})")
    try:
        return ("ok", plain(obj, "pickle"))
    except TypeError as e:
        return ("refused", str(e))

def build(node):
    tag, payload = node
    if tag == "array":
        dtype, shape, data = payload
        return np.frombuffer(data, dtype="<f8").reshape(shape).astype(np.dtype(dtype))
    if tag == "dict":
        return {k: build(v) for k, v in payload}
    if tag == "list":
        return [build(v) for v in payload]
    return payload

def save_pickle(path, node):
    with open(path, "wb") as f:
        pickle.dump(build(node), f, protocol=4)

def load_npz(path):
    with np.load(path, allow_pickle=False) as z:
        return [(k, plain(z[k], k)) for k in z.files]

def load_npy(path):
    return plain(np.load(path, allow_pickle=False), path)

def save_npz(path, items):
    np.savez(path, **{k: build(v) for k, v in items})

def versions():
    import importlib.metadata as md
    out = {"python": sys.version.split()[0], "executable": sys.executable, "prefix": sys.prefix}
    for name in ("mujoco", "gymnasium", "numpy"):
        try:
            out[name] = md.version(name)
        except Exception:
            out[name] = ""
    try:
        import gymnasium, os
        out["gymnasium_assets"] = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")
    except Exception:
        out["gymnasium_assets"] = ""
    return out

def ffmpeg_exe():
    import imageio_ffmpeg
    return imageio_ffmpeg.get_ffmpeg_exe()
"#;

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

/// Runs `f` with the helper module, starting the interpreter once per process.
pub(crate) fn with_helper<R>(
    f: impl for<'py> FnOnce(Python<'py>, &Bound<'py, PyModule>) -> Result<R, BridgeError>,
) -> Result<R, BridgeError> {
    Python::attach(|py| {
        let module = HELPER_MODULE.get_or_init(py, || {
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
                let code = CString::new(HELPER).expect("helper has no NUL");
                let m = PyModule::from_code(py, &code, c"mjil_bridge.py", c"mjil_bridge")?;
                Ok(m.unbind())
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

fn to_data(node: &Bound<'_, PyAny>) -> PyResult<PyData> {
    let tuple = node.cast::<PyTuple>()?;
    let tag: String = tuple.get_item(0)?.extract()?;
    let payload = tuple.get_item(1)?;
    Ok(match tag.as_str() {
        "array" => {
            let parts = payload.cast::<PyTuple>()?;
            let dtype: String = parts.get_item(0)?.extract()?;
            let shape: Vec<usize> = parts.get_item(1)?.extract()?;
            let bytes = parts.get_item(2)?;
            let bytes = bytes.cast::<PyBytes>()?.as_bytes();
            let data = bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8-byte chunk")))
                .collect();
            PyData::Array(NdArray { dtype, shape, data })
        }
        "dict" => {
            let mut items = Vec::new();
            for item in payload.cast::<PyList>()?.iter() {
                let pair = item.cast::<PyTuple>()?;
                let key: String = pair.get_item(0)?.extract()?;
                items.push((key, to_data(&pair.get_item(1)?)?));
            }
            PyData::Dict(items)
        }
        "list" => {
            let mut items = Vec::new();
            for item in payload.cast::<PyList>()?.iter() {
                items.push(to_data(&item)?);
            }
            PyData::List(items)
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
    })
}

fn to_node<'py>(py: Python<'py>, data: &PyData) -> PyResult<Bound<'py, PyAny>> {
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

fn check_exists(path: &Path) -> Result<(), BridgeError> {
    if !path.is_file() {
        return Err(BridgeError::MissingFile {
            path: path.to_path_buf(),
        });
    }
    Ok(())
}

/// Unpickles `path` with the restricted unpickler: a global outside the allow-list stops the
/// load before anything it names runs, and non-numeric arrays are refused.
pub fn load_pickle(path: &Path) -> Result<PyData, BridgeError> {
    check_exists(path)?;
    with_helper(|py, m| {
        let out = m
            .call_method1("load_pickle", (path.to_string_lossy().to_string(),))
            .map_err(|e| BridgeError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let (status, payload): (String, Bound<'_, PyAny>) =
            out.extract().map_err(|e| py_err(py, e))?;
        match status.as_str() {
            "ok" => to_data(&payload).map_err(|e| py_err(py, e)),
            "refused_global" => Err(BridgeError::RefusedGlobal {
                path: path.to_path_buf(),
                global: payload.extract().map_err(|e| py_err(py, e))?,
            }),
            "refused" => Err(BridgeError::Refused {
                path: path.to_path_buf(),
                message: payload.extract().map_err(|e| py_err(py, e))?,
            }),
            _ => Err(BridgeError::Unpickle {
                path: path.to_path_buf(),
                message: payload.extract().map_err(|e| py_err(py, e))?,
            }),
        }
    })
}

/// Pickles plain data (dicts, lists, numpy arrays of each array's `dtype`) to `path`, so that a
/// bare `pickle.load` in Python reads it back.
pub fn save_pickle(path: &Path, data: &PyData) -> Result<(), BridgeError> {
    with_helper(|py, m| {
        let node = to_node(py, data).map_err(|e| py_err(py, e))?;
        m.call_method1("save_pickle", (path.to_string_lossy().to_string(), node))
            .map_err(|e| BridgeError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Ok(())
    })
}

/// Reads every array of an `.npz` file (`allow_pickle=False`).
pub fn load_npz(path: &Path) -> Result<Vec<(String, NdArray)>, BridgeError> {
    check_exists(path)?;
    with_helper(|py, m| {
        let out = m
            .call_method1("load_npz", (path.to_string_lossy().to_string(),))
            .map_err(|e| BridgeError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        let items: Vec<(String, Bound<'_, PyAny>)> = out.extract().map_err(|e| py_err(py, e))?;
        items
            .into_iter()
            .map(|(k, v)| match to_data(&v).map_err(|e| py_err(py, e))? {
                PyData::Array(a) => Ok((k, a)),
                other => Err(BridgeError::Refused {
                    path: path.to_path_buf(),
                    message: format!("entry {k} is a {}, not an array", other.kind()),
                }),
            })
            .collect()
    })
}

/// Reads one `.npy` array (`allow_pickle=False`).
pub fn load_npy(path: &Path) -> Result<NdArray, BridgeError> {
    check_exists(path)?;
    with_helper(|py, m| {
        let out = m
            .call_method1("load_npy", (path.to_string_lossy().to_string(),))
            .map_err(|e| BridgeError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        match to_data(&out).map_err(|e| py_err(py, e))? {
            PyData::Array(a) => Ok(a),
            other => Err(BridgeError::Refused {
                path: path.to_path_buf(),
                message: format!("holds a {}, not an array", other.kind()),
            }),
        }
    })
}

/// Writes arrays to an `.npz` file (numpy's `savez`).
pub fn save_npz(path: &Path, arrays: &[(String, NdArray)]) -> Result<(), BridgeError> {
    with_helper(|py, m| {
        let list = PyList::empty(py);
        for (k, a) in arrays {
            let node = to_node(py, &PyData::Array(a.clone())).map_err(|e| py_err(py, e))?;
            list.append((k.as_str(), node)).map_err(|e| py_err(py, e))?;
        }
        m.call_method1("save_npz", (path.to_string_lossy().to_string(), list))
            .map_err(|e| BridgeError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            })?;
        Ok(())
    })
}

/// What the embedded interpreter sees: Python version and prefix, the versions of mujoco,
/// gymnasium and numpy, and gymnasium's MuJoCo asset folder (empty strings where missing).
#[derive(Debug, Clone)]
pub struct PythonInfo {
    pub python: String,
    pub prefix: String,
    pub mujoco: String,
    pub gymnasium: String,
    pub numpy: String,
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
            gymnasium_assets: PathBuf::from(get("gymnasium_assets")?),
        })
    })
}
