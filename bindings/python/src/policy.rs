//! Experts, trained policies and expert data from Python: `_mjil.Expert` (a CS285 pickle
//! through the restricted unpickler), `_mjil.Policy` (an mjil safetensors file), and
//! `load_paths` / `save_paths` for CS285's expert-data files.
use std::path::{Path, PathBuf};
use std::sync::Arc;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use mjil::il::ExpertPolicy;
use mjil::run::{Policy as _, Trajectory};
use mjil_bindings::python::NdArray;

use crate::errors::{InputError, to_py};

/// An expert file as the command line takes it: the path when it exists, else (relative) its
/// name in the expert folders (`MJIL_EXPERTS`, `experts/`, `../shared/experts`).
fn resolve(path: &Path) -> PyResult<PathBuf> {
    mjil::resolve_expert_path(path).map_err(InputError::new_err)
}

/// Actions for a batch `[n, width]` of observations, computed with the GIL released; `width`
/// must be `obs_dim` when given (an expert takes any width: `ExpertPolicy::act_batch`
/// zero-pads or truncates, the course loader's rule, as the command line does).
fn act<'py>(
    py: Python<'py>,
    obs: PyReadonlyArray2<'py, f64>,
    obs_dim: Option<usize>,
    act_dim: usize,
    f: impl Fn(&[f64], usize, &mut Vec<f64>) + Send + Sync,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let shape = obs.shape().to_vec();
    let width = shape[1];
    if obs_dim.is_some_and(|d| d != width) || width == 0 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "obs has shape {shape:?}; expected (n, {})",
            obs_dim.map_or("obs_dim ≥ 1".to_string(), |d| d.to_string())
        )));
    }
    let x = obs.as_slice()?;
    let mut out = Vec::with_capacity(shape[0] * act_dim);
    py.detach(|| f(x, width, &mut out));
    PyArray1::from_vec(py, out).reshape([shape[0], act_dim])
}

#[pyclass(module = "mjil._mjil", frozen)]
pub struct Expert {
    expert: Arc<ExpertPolicy>,
}

#[pymethods]
impl Expert {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Expert> {
        let path = resolve(&path)?;
        let expert = py.detach(|| ExpertPolicy::load(&path)).map_err(to_py)?;
        Ok(Expert {
            expert: Arc::new(expert),
        })
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.expert.obs_dim()
    }
    #[getter]
    fn act_dim(&self) -> usize {
        self.expert.act_dim()
    }
    #[getter]
    fn path(&self) -> PathBuf {
        self.expert.path().to_path_buf()
    }
    /// Mean actions `[n, act_dim]` for observations `[n, obs_dim]` (float64).
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = &self.expert;
        act(py, obs, None, e.act_dim(), |x, w, out| {
            e.act_batch(x, w, out)
        })
    }
}

#[pyclass(module = "mjil._mjil", frozen)]
pub struct Policy {
    file: mjil::nn::PolicyFile,
    path: PathBuf,
}

#[pymethods]
impl Policy {
    #[new]
    fn new(py: Python<'_>, path: PathBuf) -> PyResult<Policy> {
        let file = py
            .detach(|| mjil::nn::load_policy(&path, None))
            .map_err(to_py)?;
        Ok(Policy { file, path })
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.file.mlp.ob_dim
    }
    #[getter]
    fn act_dim(&self) -> usize {
        self.file.mlp.ac_dim
    }
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }
    /// How many observations it reads: `obs_dim` is `history_len` env observations,
    /// concatenated oldest first (`run_hw1 --history_len`).
    #[getter]
    fn history_len(&self) -> usize {
        self.file.history_len
    }
    /// The loss it was trained with (`l1`, `mse`, `nll`).
    #[getter]
    fn loss(&self) -> String {
        self.file.loss.name().to_string()
    }
    /// The action for the last of an episode's observations so far (`[t + 1, width]`, the
    /// env's width, oldest first), through the window `run_hw1 --history_len` trained on: the
    /// last `history_len` observations, the first one repeated before the episode's start.
    fn act_history<'py>(
        &self,
        py: Python<'py>,
        observations: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (k, m) = (self.file.history_len, &self.file.mlp);
        let width = m.ob_dim / k;
        let shape = observations.shape().to_vec();
        if shape[0] == 0 || shape[1] != width {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "observations has shape {shape:?}; expected (t + 1, {width}) with t + 1 >= 1, the \
                 episode's observations so far"
            )));
        }
        let rows = observations.as_slice()?;
        let mut window = Vec::with_capacity(m.ob_dim);
        mjil::run::window_into(rows, width, shape[0] - 1, k, &mut window);
        let mut out = Vec::with_capacity(m.ac_dim);
        py.detach(|| self.file.act_batch(&window, m.ob_dim, &mut out));
        Ok(PyArray1::from_vec(py, out))
    }
    /// Mean actions `[n, act_dim]` for observations `[n, obs_dim]` (float64).
    fn act<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = &self.file.mlp;
        act(py, obs, Some(m.ob_dim), m.ac_dim, |x, w, out| {
            m.act_batch(x, w, out)
        })
    }
}

/// numpy's `dtype.str` names as numpy dtypes, through numpy itself.
fn to_numpy<'py>(py: Python<'py>, a: &NdArray) -> PyResult<Bound<'py, PyAny>> {
    let arr = PyArray1::from_slice(py, &a.data).reshape(a.shape.clone())?;
    arr.call_method1("astype", (a.dtype.as_str(),))
}

/// CS285 expert data as a list of dicts of numpy arrays (`observation`, `action`, `reward`,
/// `next_observation`, `terminal`, in the file's dtypes).
#[pyfunction]
pub fn load_paths<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyList>> {
    let path = resolve(&path)?;
    let paths = py.detach(|| mjil::run::load_paths(&path)).map_err(to_py)?;
    let out = PyList::empty(py);
    for p in &paths {
        let d = PyDict::new(py);
        for (name, a) in p.named_arrays() {
            d.set_item(name, to_numpy(py, &a)?)?;
        }
        out.append(d)?;
    }
    Ok(out)
}

/// Writes paths (dicts with the five CS285 arrays) as a pickle, or `.npz` by the file name,
/// atomically; each array is checked as a loaded file's are.
#[pyfunction]
pub fn save_paths(py: Python<'_>, path: PathBuf, paths: Vec<Bound<'_, PyDict>>) -> PyResult<()> {
    let np = py.import("numpy")?;
    let mut out: Vec<Trajectory> = Vec::with_capacity(paths.len());
    for (i, d) in paths.iter().enumerate() {
        let mut arrays: Vec<(String, NdArray)> = Vec::new();
        let names = mjil::run::paths::FIELDS
            .into_iter()
            .chain([mjil::run::paths::EXECUTED_ACTION]);
        for name in names {
            let Some(v) = d.get_item(name)? else { continue };
            let arr = np.call_method1("asarray", (v,))?;
            let dtype: String = arr.getattr("dtype")?.getattr("str")?.extract()?;
            let shape: Vec<usize> = arr.getattr("shape")?.extract()?;
            let flat = arr
                .call_method1("astype", ("<f8",))?
                .call_method0("ravel")?;
            let data: Vec<f64> = flat.extract()?;
            arrays.push((name.to_string(), NdArray::new(&dtype, shape, data)));
        }
        let get = |name: &str| {
            arrays
                .iter()
                .find(|(k, _)| k == name)
                .map(|(_, a)| a.clone())
        };
        let t = Trajectory::from_arrays(Path::new("paths"), &format!("paths[{i}]"), get)
            .map_err(to_py)?;
        out.push(t);
    }
    py.detach(|| mjil::run::save_paths(&path, &out))
        .map_err(to_py)
}
