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

const HELPER: &str = r#"
import io, os, pickle, sys, zipfile
import numpy as np

# Limits on what one input file may produce (docs: README "Limits on input files"). Counts
# include every reference: a shared object is converted once, but each use of it downstream
# is a copy, so a file of 3000 references to one path is as big as 3000 paths.
MAX_FILE_BYTES = 1 << 30        # bytes on disk
MAX_ELEMENTS = 1 << 27          # array elements in all (1 GiB as float64)
MAX_NODES = 1 << 20             # lists, dicts and scalars in all
MAX_DEPTH = 64                  # nesting of lists and dicts
MAX_NPZ_MEMBERS = 100_000
MAX_EXPANSION = 16              # what a pickle may produce, as a multiple of its own size
MAX_NPZ_EXPANSION = 256         # what an .npz may inflate to, as a multiple of its size

class Refused(Exception):
    pass

class RefusedGlobal(Exception):
    pass

# Stands for numpy.ndarray, which pickles name only as the first argument of _reconstruct:
# calling ndarray itself would build arrays of any shape and stride over any buffer.
class _NdarrayToken:
    __slots__ = ()
    def __repr__(self):
        return "numpy.ndarray"
NDARRAY = _NdarrayToken()

SIMPLE_DTYPES = {"b1", "?", "bool", "f2", "f4", "f8", "float16", "float32", "float64",
                 "i1", "i2", "i4", "i8", "int8", "int16", "int32", "int64",
                 "u1", "u2", "u4", "u8", "uint8", "uint16", "uint32", "uint64"}

def simple_dtype(d):
    return d.kind in "biuf" and d.fields is None and d.subdtype is None and d.itemsize in (1, 2, 4, 8)

# numpy's own __setstate__ of dtypes and arrays is never called with a file's state (a
# 97-byte pickle found by scripts/fuzz_loaders.py crashes numpy's dtype.__setstate__): the
# stand-ins below take BUILD's state themselves, check it against the exact form numpy
# writes, and build arrays with np.frombuffer from the file's bytes.
class DtypeSpec:
    """numpy.dtype(name, align, copy) as a pickle builds it; BUILD may only set byte order."""
    __slots__ = ("dtype",)

    def __init__(self, name):
        self.dtype = np.dtype(name)

    def __setstate__(self, state):
        if (not isinstance(state, tuple) or len(state) != 8 or state[0] != 3
                or state[1] not in ("<", ">", "|", "=") or state[2:] != (None, None, None, -1, -1, 0)):
            raise Refused(f"dtype state {state!r} refused: not numpy's form for a plain dtype")
        if state[1] != "|":
            self.dtype = self.dtype.newbyteorder(state[1])

class ArraySpec:
    """_reconstruct(ndarray, (0,), b'b') as a pickle builds it; BUILD gives its contents."""
    __slots__ = ("array",)

    def __init__(self):
        self.array = None

    def __setstate__(self, state):
        if not isinstance(state, tuple) or len(state) != 5 or state[0] != 1:
            raise Refused(f"array state of type {type(state).__name__} refused: not numpy's form")
        _, shape, dtype, fortran, raw = state
        if not isinstance(dtype, DtypeSpec):
            raise Refused(f"array state: dtype {dtype!r} refused")
        if not isinstance(fortran, bool):
            raise Refused(f"array state: is_fortran {fortran!r} refused")
        self.array = _frombuffer(raw, dtype, tuple(shape) if isinstance(shape, tuple) else shape,
                                 "F" if fortran else "C")

def _dtype(obj, align=False, copy=False):
    name = obj.lstrip("<>|=") if isinstance(obj, str) else None
    if name not in SIMPLE_DTYPES:
        raise Refused(f"numpy.dtype({obj!r}) refused: only plain numeric dtypes may be loaded")
    return DtypeSpec(obj)

def _checked_dtype(d, what):
    if isinstance(d, DtypeSpec):
        d = d.dtype
    if not isinstance(d, np.dtype) or not simple_dtype(d):
        raise Refused(f"{what}: dtype {d!r} refused: only plain numeric dtypes may be loaded")
    return d

def _reconstruct(cls, shape, typecode):
    # numpy's pickles always call _reconstruct(ndarray, (0,), b'b') and fill the array with
    # BUILD from the file's own bytes; any other shape would allocate from a number.
    if cls is not NDARRAY or tuple(shape) != (0,) or typecode != b"b":
        raise Refused(f"_reconstruct{(cls, shape, typecode)!r} refused: not numpy's own form")
    return ArraySpec()

def _frombuffer(buf, dtype, shape, order):
    if not isinstance(buf, (bytes, bytearray)):
        raise Refused(f"_frombuffer: buffer of type {type(buf).__name__} refused")
    d = _checked_dtype(dtype, "_frombuffer")
    if not isinstance(shape, tuple) or not all(type(n) is int and n >= 0 for n in shape):
        raise Refused(f"_frombuffer: shape {shape!r} refused")
    count = 1
    for n in shape:
        count *= n
    if count * d.itemsize != len(buf):
        raise Refused(f"_frombuffer: shape {shape} of {d} needs {count * d.itemsize} bytes, the file holds {len(buf)}")
    if order not in ("C", "F"):
        raise Refused(f"_frombuffer: order {order!r} refused")
    # A copy of the bytes: the array must not keep a view into the unpickler's buffers.
    return np.frombuffer(bytes(buf), dtype=d).reshape(shape, order=order)

def _encode(obj, encoding="utf-8", errors="strict"):
    # numpy stores raw array bytes as latin-1 text in protocol 2 pickles; nothing else may be
    # encoded (other codecs grow their input, nested they reach gigabytes).
    if not isinstance(obj, str) or encoding not in ("latin1", "latin-1") or errors != "strict":
        raise Refused(f"_codecs.encode of a {type(obj).__name__} as {encoding!r} refused: only numpy's latin-1 array bytes")
    return obj.encode("latin1")

# The only globals CS285's expert files reference (policies: _reconstruct, ndarray, dtype,
# _codecs.encode; data: _frombuffer, dtype), under numpy 1's and numpy 2's module names,
# each replaced by a checked stand-in.
ALLOWED = {
    ("numpy.core.multiarray", "_reconstruct"): _reconstruct,
    ("numpy._core.multiarray", "_reconstruct"): _reconstruct,
    ("numpy.core.numeric", "_frombuffer"): _frombuffer,
    ("numpy._core.numeric", "_frombuffer"): _frombuffer,
    ("numpy", "ndarray"): NDARRAY,
    ("numpy", "dtype"): _dtype,
    ("_codecs", "encode"): _encode,
}

class SafeUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        found = ALLOWED.get((module, name))
        if found is None:
            raise RefusedGlobal(f"{module}.{name}")
        return found

    def persistent_load(self, pid):
        raise pickle.UnpicklingError("persistent ids are refused")

def limits(file_bytes):
    """(elements, nodes) a file of this size may produce: the absolute limits, and no more
    than MAX_EXPANSION times the file's own size (real files hold their data; only shared
    references can make a small file big)."""
    budget = MAX_EXPANSION * file_bytes + (1 << 24)
    return min(MAX_ELEMENTS, budget // 8), min(MAX_NODES, budget // 64)

def convert(root, where, file_bytes):
    """Plain nodes for a loaded object: (root index, table). Each object is converted once
    and referred to by index after; sizes count every reference, and the limits stop a file
    as soon as it passes one (a "billion laughs" of shared lists stops in microseconds)."""
    table, sizes, index, keep = [], [], {}, []
    max_elements, max_nodes = limits(file_bytes)

    def short(at):
        return at if len(at) <= 80 else at[:40] + "..." + at[-37:]

    def add(node, elements, nodes, at):
        at = short(at)
        if elements > max_elements:
            raise Refused(f"{at}: holds more than {max_elements} array elements (counting every reference), the limit for a file of {file_bytes} bytes")
        if nodes > max_nodes:
            raise Refused(f"{at}: holds more than {max_nodes} values (counting every reference), the limit for a file of {file_bytes} bytes")
        table.append(node)
        sizes.append((elements, nodes))
        return len(table) - 1

    def visit(obj, at, depth):
        key = id(obj)
        if key in index:
            i = index[key]
            if i is None:
                raise Refused(f"{short(at)}: refers to itself")
            return i
        if depth > MAX_DEPTH:
            raise Refused(f"{short(at)}: nested deeper than {MAX_DEPTH} levels")
        index[key] = None
        keep.append(obj)  # keeps ids unique while the table is built
        if isinstance(obj, ArraySpec):
            if obj.array is None:
                raise Refused(f"{short(at)}: an array without contents (no BUILD)")
            obj = obj.array
        if isinstance(obj, np.ndarray):
            d = obj.dtype
            if not simple_dtype(d):
                raise Refused(f"{short(at)}: array of dtype {d} refused (only plain numeric arrays may be loaded)")
            if obj.size > max_elements:
                raise Refused(f"{short(at)}: array of shape {obj.shape} has {obj.size} elements, more than the limit of {max_elements} for a file of {file_bytes} bytes")
            data = np.ascontiguousarray(obj, dtype="<f8").tobytes()
            i = add(("array", (d.str, list(obj.shape), data)), obj.size, 1, at)
        elif isinstance(obj, dict):
            items, elements, nodes = [], 0, 1
            for k, v in obj.items():
                if not isinstance(k, str):
                    raise Refused(f"{short(at)}: dict key {k!r} is not a string")
                j = visit(v, f"{at}[{k!r}]", depth + 1)
                items.append((k, j))
                elements += sizes[j][0]
                nodes += sizes[j][1]
                if elements > max_elements or nodes > max_nodes:
                    break
            i = add(("dict", items), elements, nodes, at)
        elif isinstance(obj, (list, tuple)):
            items, elements, nodes = [], 0, 1
            for n, v in enumerate(obj):
                j = visit(v, f"{at}[{n}]", depth + 1)
                items.append(j)
                elements += sizes[j][0]
                nodes += sizes[j][1]
                if elements > max_elements or nodes > max_nodes:
                    break
            i = add(("list", items), elements, nodes, at)
        elif obj is None:
            i = add(("none", None), 0, 1, at)
        elif isinstance(obj, (bool, np.bool_)):
            i = add(("bool", bool(obj)), 0, 1, at)
        elif isinstance(obj, (int, np.integer)):
            v = int(obj)
            if not -(1 << 63) <= v < (1 << 63):
                raise Refused(f"{short(at)}: integer with {v.bit_length()} bits does not fit 64 bits")
            i = add(("int", v), 0, 1, at)
        elif isinstance(obj, (float, np.floating)):
            i = add(("float", float(obj)), 0, 1, at)
        elif isinstance(obj, str):
            i = add(("str", obj), 0, 1, at)
        else:
            raise Refused(f"{short(at)}: value of type {type(obj).__name__} refused")
        index[key] = i
        return i

    return (visit(root, where, 0), table)

def check_size(path):
    size = os.path.getsize(path)
    if size > MAX_FILE_BYTES:
        raise Refused(f"file is {size} bytes, more than the limit of {MAX_FILE_BYTES}")
    return size

def load_pickle(path):
    try:
        size = check_size(path)
        with open(path, "rb") as f:
            raw = f.read()
        try:
            obj = SafeUnpickler(io.BytesIO(raw)).load()
        except RefusedGlobal as e:
            return ("refused_global", str(e))
        except Refused as e:
            return ("refused", str(e))
        except RecursionError:
            return ("refused", f"nested too deeply to load")
        except Exception as e:
            return ("unpickle_error", f"not a readable pickle ({type(e).__name__}: {e})")
        return ("ok", convert(obj, "pickle", size))
    except Refused as e:
        return ("refused", str(e))
    except RecursionError:
        return ("refused", "nested too deeply to load")
    except MemoryError:
        return ("refused", "ran out of memory while loading")

def read_npy(f, declared, what):
    """One array from an open .npy stream whose content is `declared` bytes long: the header
    is checked before anything is allocated, and no more than the header promises is read."""
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
    elif version in ((2, 0), (3, 0)):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
    else:
        raise Refused(f"{what}: .npy format version {version} is not supported")
    _checked_dtype(dtype, what)
    count = 1
    for n in shape:
        count *= n
    if count > MAX_ELEMENTS:
        raise Refused(f"{what}: array of shape {shape} has {count} elements, more than the limit of {MAX_ELEMENTS}")
    nbytes = count * dtype.itemsize
    if nbytes > declared:
        raise Refused(f"{what}: header claims {nbytes} bytes of data, the entry holds {declared}")
    data = f.read(nbytes)
    if len(data) != nbytes:
        raise Refused(f"{what}: truncated: {len(data)} of {nbytes} bytes")
    return np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")

def array_node(a, what):
    return convert(a, what, a.nbytes)[1][0]

def load_npz(path):
    size = check_size(path)
    most = min(MAX_ELEMENTS * 8, MAX_NPZ_EXPANSION * size + (1 << 24))
    out, total = [], 0
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
        if len(infos) > MAX_NPZ_MEMBERS:
            raise Refused(f"holds {len(infos)} entries, more than the limit of {MAX_NPZ_MEMBERS}")
        for info in infos:
            key = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            # The sizes the zip declares bound what is decompressed (zipfile stops there), so
            # they are checked before a byte is inflated.
            total += info.file_size
            if total > most:
                raise Refused(f"entries expand to more than {most} bytes, the limit for a file of {size} bytes")
            with z.open(info) as f:
                out.append((key, array_node(read_npy(f, info.file_size, key), key)))
    return out

def load_npy(path):
    check_size(path)
    with open(path, "rb") as f:
        return array_node(read_npy(f, os.path.getsize(path), os.path.basename(path)), "array")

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

class CompatPickler(pickle._Pickler):
    """Writes numpy's helpers under numpy 1's module names (numpy.core.multiarray), which
    numpy 2 still resolves: a file numpy 2 writes as-is names numpy._core, which numpy 1.x
    (CS285's own environment) cannot import."""

    def save_global(self, obj, name=None):
        module = getattr(obj, "__module__", None) or ""
        if self.proto >= 4 and module.startswith("numpy._core"):
            self.save(module.replace("numpy._core", "numpy.core", 1))
            self.save(name or obj.__qualname__)
            self.write(pickle.STACK_GLOBAL)
            self.memoize(obj)
            return
        super().save_global(obj, name)

def dump_pickle(node):
    buf = io.BytesIO()
    CompatPickler(buf, protocol=4).dump(build(node))
    return buf.getvalue()

def dump_npz(items):
    buf = io.BytesIO()
    np.savez(buf, **{k: build(v) for k, v in items})
    return buf.getvalue()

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

static INTERPRETER: OnceLock<Result<(), String>> = OnceLock::new();

/// Starts the embedded interpreter once, isolated from the environment: `PYTHONPATH`,
/// `PYTHONHOME`, `PYTHONWARNINGS` and the other `PYTHON*` settings, the user's site folder and
/// the working folder are ignored, so nothing outside `.venv` can plant a module into it. The
/// standard library comes from the Python the build was made with. Inside a Python process
/// (the interpreter is already running) this does nothing.
pub fn initialize() -> Result<(), BridgeError> {
    let started = INTERPRETER.get_or_init(|| {
        // SAFETY: plain query, valid before initialization.
        if unsafe { pyo3::ffi::Py_IsInitialized() } != 0 {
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

/// An array node `(dtype, shape, float64 bytes)` as an `NdArray`.
fn array_from(payload: &Bound<'_, PyAny>) -> PyResult<NdArray> {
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
    // Not `is_file`: a named pipe or a device is read like a file (and a read that blocks is
    // what Ctrl-C must be able to interrupt).
    if !path.exists() || path.is_dir() {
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
        .map_err(|e| {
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
        })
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
        let items: Vec<(String, Bound<'_, PyAny>)> = out.extract().map_err(on_file)?;
        items
            .into_iter()
            .map(|(k, v)| {
                let (_, payload): (String, Bound<'_, PyAny>) = v.extract().map_err(on_file)?;
                Ok((k, array_from(&payload).map_err(on_file)?))
            })
            .collect()
    })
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
