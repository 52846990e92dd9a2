//! Minari's HDF5 files (`main_data.hdf5`) through the embedded Python's h5py (`hdf5.py`):
//! episodes read checked and bounded, as the pickles are, and written to bytes that the caller
//! stores atomically. Nothing but arrays leaves it.
use std::ffi::CString;
use std::path::Path;

use pyo3::IntoPyObjectExt;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyList, PyModule};

use crate::error::BridgeError;
use crate::python::{NdArray, PyData, array_from, check_exists, file_error, py_err, to_node};

const SOURCE: &str = include_str!("hdf5.py");

// Built once per process, after the bridge's helper (which it imports as `mjil_bridge`).
static MODULE: PyOnceLock<Result<Py<PyModule>, String>> = PyOnceLock::new();

/// The arrays of one episode by field (`observations`, `actions`, `rewards`, `terminations`,
/// `truncations`), each as the file stores it.
pub type Episode = Vec<(String, NdArray)>;

/// A field of an episode as the helper returns it: its name and array node.
type Field<'py> = (String, Bound<'py, PyAny>);

fn with_module<R>(
    f: impl for<'py> FnOnce(Python<'py>, &Bound<'py, PyModule>) -> Result<R, BridgeError>,
) -> Result<R, BridgeError> {
    crate::python::with_helper(|py, _bridge| {
        let module = MODULE.get_or_init(py, || {
            let code = CString::new(SOURCE).map_err(|e| e.to_string())?;
            PyModule::from_code(py, &code, c"mjil_hdf5.py", c"mjil_hdf5")
                .map(Bound::unbind)
                .map_err(|e| format!("{e} (h5py is in requirements.txt: run ./scripts/setup)"))
        });
        match module {
            Ok(m) => f(py, m.bind(py)),
            Err(message) => Err(BridgeError::Init {
                message: message.clone(),
            }),
        }
    })
}

/// The number of episodes in the Minari HDF5 file at `path` and the arrays of its first
/// `first` (all when `None`). Links out of the file, external storage, non-numeric arrays and
/// sizes past the bridge's limit are refused before any data is read.
pub fn load_episodes(
    path: &Path,
    first: Option<usize>,
) -> Result<(usize, Vec<Episode>), BridgeError> {
    check_exists(path)?;
    with_module(|py, m| {
        let on_file = |e: PyErr| file_error(py, e, path);
        let out = m
            .call_method1("load_episodes", (path.to_string_lossy().to_string(), first))
            .map_err(on_file)?;
        let (count, rows, joined): (usize, Vec<Vec<usize>>, Vec<Field<'_>>) =
            out.extract().map_err(on_file)?;
        let mut fields = Vec::with_capacity(joined.len());
        for (name, node) in joined {
            let (_, payload): (String, Bound<'_, PyAny>) = node.extract().map_err(on_file)?;
            fields.push((name, array_from(&payload).map_err(on_file)?));
        }
        Ok((count, split(&fields, &rows)))
    })
}

/// Each field's episodes back out of its joined array, by the rows each held.
fn split(fields: &[(String, NdArray)], rows: &[Vec<usize>]) -> Vec<Episode> {
    let episodes = rows.first().map_or(0, Vec::len);
    let mut out: Vec<Episode> = (0..episodes).map(|_| Vec::new()).collect();
    for ((name, joined), rows) in fields.iter().zip(rows) {
        let tail: Vec<usize> = joined.shape.iter().skip(1).copied().collect();
        let width: usize = tail.iter().product();
        let mut at = 0;
        for (ep, &n) in out.iter_mut().zip(rows) {
            let mut shape = vec![n];
            shape.extend(&tail);
            let data = joined.data[at..at + n * width].to_vec();
            at += n * width;
            ep.push((name.clone(), NdArray::new(&joined.dtype, shape, data)));
        }
    }
    out
}

/// What one episode's group holds when written: its attributes (`id`, `seed`, `total_steps`
/// and the like, `PyData::Int` or `PyData::Float`) and its arrays.
pub struct EpisodeOut {
    pub attrs: Vec<(String, PyData)>,
    pub arrays: Episode,
}

/// The bytes of a `main_data.hdf5` holding `episodes` in Minari's layout (`episode_<i>`
/// groups, chunked arrays resizable along time, an empty `infos` group each).
pub fn episodes_bytes(episodes: &[EpisodeOut]) -> Result<Vec<u8>, BridgeError> {
    with_module(|py, m| {
        let err = |e: PyErr| py_err(py, e);
        let list = PyList::empty(py);
        for ep in episodes {
            let attrs = PyList::empty(py);
            for (name, value) in &ep.attrs {
                let value = match value {
                    PyData::Int(i) => i.into_bound_py_any(py).map_err(err)?,
                    PyData::Float(x) => x.into_bound_py_any(py).map_err(err)?,
                    other => {
                        return Err(BridgeError::Python {
                            message: format!("attribute {name}: {} is not written", other.kind()),
                        });
                    }
                };
                attrs.append((name.as_str(), value)).map_err(err)?;
            }
            let arrays = PyList::empty(py);
            for (name, a) in &ep.arrays {
                let node = to_node(py, &PyData::Array(a.clone().into())).map_err(err)?;
                arrays.append((name.as_str(), node)).map_err(err)?;
            }
            list.append((attrs, arrays)).map_err(err)?;
        }
        let out = m.call_method1("dump_episodes", (list,)).map_err(err)?;
        let bytes = out.cast::<PyBytes>().map_err(|e| err(e.into()))?;
        Ok(bytes.as_bytes().to_vec())
    })
}

/// Gymnasium's `EnvSpec.to_json()` of `env_id` with `max_episode_steps` as its time limit:
/// the env spec a Minari dataset records.
pub fn gymnasium_spec_json(env_id: &str, max_episode_steps: usize) -> Result<String, BridgeError> {
    with_module(|py, m| {
        m.call_method1("env_spec_json", (env_id, max_episode_steps))
            .and_then(|s| s.extract::<String>())
            .map_err(|e| py_err(py, e))
    })
}
