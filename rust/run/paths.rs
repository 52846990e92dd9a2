//! Expert data in CS285's paths format: a list of dicts of numpy arrays (`observation`,
//! `action`, `reward`, `next_observation`, `terminal`), read and written as `.pkl` or `.npz`.
use std::path::Path;

use mjil_bindings::python::{NdArray, PyData, load_npz, load_pickle, npz_bytes, pickle_bytes};

use crate::env::EnvSpec;
use crate::error::{Error, Result};

/// The five arrays of a path, in the order CS285's `Path` builds them.
pub const FIELDS: [&str; 5] = [
    "observation",
    "action",
    "reward",
    "next_observation",
    "terminal",
];

/// One trajectory. Arrays are row-major `f64` (exact for the files' f32/f64/bool); `dtypes`
/// keeps each field's numpy dtype so a save writes the same types back.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub ob_dim: usize,
    pub ac_dim: usize,
    pub observation: Vec<f64>,
    pub action: Vec<f64>,
    pub reward: Vec<f64>,
    pub next_observation: Vec<f64>,
    pub terminal: Vec<f64>,
    pub dtypes: [String; 5],
    /// What the env was given when it differs from the label in `action` (`mjil collect
    /// --action_noise`: the noisy action executed, the clean one the label), as the optional
    /// array `executed_action` (float64); the physics check replays these.
    pub executed_action: Option<Vec<f64>>,
}

/// The optional array of a path (see `Trajectory::executed_action`).
pub const EXECUTED_ACTION: &str = "executed_action";

impl Trajectory {
    /// An empty path with the expert data's dtypes: float64 observations and rewards,
    /// float32 actions, bool terminals.
    pub fn new(ob_dim: usize, ac_dim: usize) -> Trajectory {
        Trajectory {
            ob_dim,
            ac_dim,
            observation: vec![],
            action: vec![],
            reward: vec![],
            next_observation: vec![],
            terminal: vec![],
            dtypes: ["<f8", "<f4", "<f8", "<f8", "|b1"].map(String::from),
            executed_action: None,
        }
    }

    /// The actions the env was stepped with: `executed_action` when recorded, else `action`.
    pub fn stepped_actions(&self) -> &[f64] {
        self.executed_action.as_deref().unwrap_or(&self.action)
    }

    /// Every array of the path by name: the five of `FIELDS`, then `executed_action` if any.
    pub fn named_arrays(&self) -> Vec<(&'static str, NdArray)> {
        let mut v: Vec<(&'static str, NdArray)> = FIELDS.into_iter().zip(self.arrays()).collect();
        if let Some(e) = &self.executed_action {
            v.push((
                EXECUTED_ACTION,
                NdArray::new("<f8", vec![self.len(), self.ac_dim], e.clone()),
            ));
        }
        v
    }
    pub fn len(&self) -> usize {
        self.reward.len()
    }
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }
    pub fn total_reward(&self) -> f64 {
        self.reward.iter().sum()
    }

    /// The five arrays in `FIELDS` order, with their dtypes and shapes.
    pub fn arrays(&self) -> [NdArray; 5] {
        let t = self.len();
        let shapes = [
            vec![t, self.ob_dim],
            vec![t, self.ac_dim],
            vec![t],
            vec![t, self.ob_dim],
            vec![t],
        ];
        let data = [
            &self.observation,
            &self.action,
            &self.reward,
            &self.next_observation,
            &self.terminal,
        ];
        let mut i = 0;
        shapes.map(|shape| {
            let a = NdArray::new(&self.dtypes[i], shape, data[i].clone());
            i += 1;
            a
        })
    }

    /// A trajectory from its five arrays (`get` returns each by field name), checked as a
    /// file's are; `file` and `at` (e.g. `paths[3]`) name the source in errors.
    pub fn from_arrays(
        file: &Path,
        at: &str,
        get: impl Fn(&str) -> Option<NdArray>,
    ) -> Result<Trajectory> {
        let field = |name: &str| -> Result<NdArray> {
            let a = get(name).ok_or_else(|| Error::BadFile {
                path: file.to_path_buf(),
                field: format!("{at}.{name}"),
                message: "missing".into(),
            })?;
            if let Some(i) = a.data.iter().position(|x| !x.is_finite()) {
                return Err(Error::BadFile {
                    path: file.to_path_buf(),
                    field: format!("{at}.{name}"),
                    message: format!("element {i} is {}, not finite", a.data[i]),
                });
            }
            // Observations and actions are trained on as float32: refuse what it cannot hold
            // here, rather than as an infinity inside the replay buffer.
            let trained = name != "reward" && name != "terminal";
            if let Some(i) = a
                .data
                .iter()
                .position(|x| trained && x.abs() > f32::MAX as f64)
            {
                return Err(Error::BadFile {
                    path: file.to_path_buf(),
                    field: format!("{at}.{name}"),
                    message: format!(
                        "element {i} is {:e}, beyond float32's range (±3.4e38)",
                        a.data[i]
                    ),
                });
            }
            Ok(a)
        };
        let [o, a, r, no, term] = FIELDS.map(field);
        let (o, a, r, no, term) = (o?, a?, r?, no?, term?);
        let t = r.data.len();
        if t == 0 {
            return Err(Error::BadFile {
                path: file.to_path_buf(),
                field: format!("{at}.reward"),
                message: "the path has 0 steps; every path needs at least one".into(),
            });
        }
        let width = |x: &NdArray, name: &str| -> Result<usize> {
            match x.shape[..] {
                [rows, w] if rows == t => Ok(w),
                [rows] if rows == t => Ok(1),
                _ => Err(Error::BadFile {
                    path: file.to_path_buf(),
                    field: format!("{at}.{name}"),
                    message: format!(
                        "has shape {:?}, expected {t} rows (the length of reward)",
                        x.shape
                    ),
                }),
            }
        };
        let ob_dim = width(&o, "observation")?;
        let ac_dim = width(&a, "action")?;
        if width(&no, "next_observation")? != ob_dim {
            return Err(Error::BadFile {
                path: file.to_path_buf(),
                field: format!("{at}.next_observation"),
                message: format!("has shape {:?}, observation has width {ob_dim}", no.shape),
            });
        }
        width(&term, "terminal")?;
        let executed_action = match get(EXECUTED_ACTION) {
            None => None,
            Some(e) => {
                let e = field(EXECUTED_ACTION).map(|_| e)?;
                if width(&e, EXECUTED_ACTION)? != ac_dim {
                    return Err(Error::BadFile {
                        path: file.to_path_buf(),
                        field: format!("{at}.{EXECUTED_ACTION}"),
                        message: format!("has shape {:?}, action has width {ac_dim}", e.shape),
                    });
                }
                Some(e.data)
            }
        };
        for (name, w) in [("observation", ob_dim), ("action", ac_dim)] {
            if w == 0 {
                return Err(Error::BadFile {
                    path: file.to_path_buf(),
                    field: format!("{at}.{name}"),
                    message: "has width 0".into(),
                });
            }
        }
        Ok(Trajectory {
            ob_dim,
            ac_dim,
            dtypes: [&o, &a, &r, &no, &term].map(|x| x.dtype.clone()),
            observation: o.data,
            action: a.data,
            reward: r.data,
            next_observation: no.data,
            terminal: term.data,
            executed_action,
        })
    }
}

/// Reads CS285 paths from a `.pkl` (restricted unpickler) or an `.npz` written by `save_paths`,
/// or a local Minari dataset's episodes as paths (`minari:<dataset_id>`); a file without
/// paths, or with an empty one, is an error.
pub fn load_paths(path: &Path) -> Result<Vec<Trajectory>> {
    let paths = match super::minari::dataset_id(path) {
        Some(id) => super::minari::load(id)?,
        None => read_paths(path)?,
    };
    if paths.is_empty() {
        return Err(Error::BadFile {
            path: path.to_path_buf(),
            field: "(top level)".into(),
            message: "holds 0 paths; expert data needs at least one".into(),
        });
    }
    Ok(paths)
}

fn read_paths(path: &Path) -> Result<Vec<Trajectory>> {
    if path.extension().is_some_and(|e| e == "npz") {
        return npz_paths(path, load_npz(path)?);
    }
    let data = load_pickle(path)?;
    let PyData::List(items) = data else {
        return Err(Error::BadFile {
            path: path.to_path_buf(),
            field: "(top level)".into(),
            message: format!("expected a list of paths, found {}", data.kind()),
        });
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let at = format!("[{i}]");
            if !matches!(item, PyData::Dict(_)) {
                return Err(Error::BadFile {
                    path: path.to_path_buf(),
                    field: at,
                    message: format!("expected a dict, found {}", item.kind()),
                });
            }
            let get = |name: &str| match item.get(name) {
                Some(PyData::Array(a)) => Some(NdArray::clone(a)),
                _ => None,
            };
            Trajectory::from_arrays(path, &at, get)
        })
        .collect()
}

/// An expert-data input made absolute (params.json must name it wherever a rerun or resume
/// starts); a Minari dataset's `minari:<id>` stays as given, read from Minari's root.
pub fn absolute_input(path: &mut std::path::PathBuf) -> Result<()> {
    if super::minari::dataset_id(path).is_none() {
        *path = std::path::absolute(&*path).map_err(|e| Error::io(&*path, e))?;
    }
    Ok(())
}

/// Paths from the `path<i>_<field>` arrays of an `.npz` that `save_paths` wrote (`path`
/// names it in messages).
pub fn npz_paths(path: &Path, arrays: Vec<(String, NdArray)>) -> Result<Vec<Trajectory>> {
    let mut out = Vec::new();
    while arrays
        .iter()
        .any(|(k, _)| k.starts_with(&format!("path{}_", out.len())))
    {
        let i = out.len();
        let get = |name: &str| {
            let key = format!("path{i}_{name}");
            arrays
                .iter()
                .find(|(k, _)| *k == key)
                .map(|(_, a)| a.clone())
        };
        out.push(Trajectory::from_arrays(path, &format!("path{i}"), get)?);
    }
    Ok(out)
}

/// Writes paths as a pickle (a list of dicts of plain numpy arrays, loadable with a bare
/// `pickle.load`) or, when the name ends in `.npz`, as `path<i>_<field>` arrays. The file is
/// replaced atomically: a stop mid-write leaves the previous copy.
pub fn save_paths(path: &Path, paths: &[Trajectory]) -> Result<()> {
    save_paths_to(crate::folder::Dest::Path(path), paths)
}

/// `save_paths` into `dest` (a run's folder, say).
pub fn save_paths_to(dest: crate::folder::Dest<'_>, paths: &[Trajectory]) -> Result<()> {
    if dest.shown().extension().is_some_and(|e| e == "npz") {
        let mut arrays = Vec::new();
        for (i, p) in paths.iter().enumerate() {
            for (name, a) in p.named_arrays() {
                arrays.push((format!("path{i}_{name}"), a));
            }
        }
        return dest.write(&npz_bytes(&arrays)?);
    }
    let list = paths
        .iter()
        .map(|p| {
            PyData::Dict(
                p.named_arrays()
                    .into_iter()
                    .map(|(name, a)| (name.to_string(), PyData::Array(a.into())))
                    .collect(),
            )
        })
        .collect();
    dest.write(&pickle_bytes(&PyData::List(list))?)
}

/// Checks that expert data fits the env: a Minari dataset's recorded env, then observation
/// and action widths, naming both.
pub fn check_widths(file: &Path, paths: &[Trajectory], spec: &EnvSpec) -> Result<()> {
    super::minari::check_env(file, spec)?;
    for p in paths {
        for (what, actual, expected) in [
            ("observation", p.ob_dim, spec.obs_dim),
            ("action", p.ac_dim, spec.act_dim),
        ] {
            if actual != expected {
                let hint = guess_env(p.ob_dim, p.ac_dim)
                    .map(|g| format!(" (this looks like {g} data)"))
                    .unwrap_or_default();
                return Err(Error::WidthMismatch {
                    path: file.to_path_buf(),
                    what,
                    env: spec.id.clone(),
                    expected,
                    actual,
                    hint,
                });
            }
        }
    }
    Ok(())
}

fn guess_env(ob: usize, ac: usize) -> Option<&'static str> {
    match (ob, ac) {
        (27, 8) | (111, 8) => Some("Ant"),
        (17, 6) => Some("HalfCheetah or Walker2d"),
        (11, 3) => Some("Hopper"),
        (376, 17) => Some("Humanoid"),
        _ => None,
    }
}
