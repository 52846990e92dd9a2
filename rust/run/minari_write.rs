//! Paths written as a Minari dataset that `minari.load_dataset` reads and whose
//! `recover_environment()` makes the env back: Minari's HDF5 layout, its `metadata.json`
//! (Gymnasium's own EnvSpec JSON, the spaces as Minari serializes them, the reference scores
//! `minari.get_normalized_score` needs), put in place whole or not at all.
use std::path::{Path, PathBuf};

use mjil_bindings::hdf5::{self, EpisodeOut};
use mjil_bindings::python::{NdArray, PyData};

use super::minari::{check_id, datasets_root};
use super::paths::Trajectory;
use super::rollout::{Roller, RolloutActor, uniform_episodes};
use crate::env::EnvSpec;
use crate::error::{Error, Result};
use crate::outputs::{io_error, write_atomic};

/// The Minari release whose dataset layout this is: every Minari since reads it (its
/// `supported_dataset_versions`), and Minari refuses versions it does not know.
pub const MINARI_VERSION: &str = "0.5.0";

/// A dataset's metadata besides its episodes, as Minari's `create_dataset` takes it: the
/// author fields are the user's, written only when given.
#[derive(Debug, Clone, Default)]
pub struct DatasetInfo {
    pub dataset_id: String,
    pub algorithm_name: Option<String>,
    pub author: Option<String>,
    pub author_email: Option<String>,
    pub code_permalink: Option<String>,
    pub description: Option<String>,
    /// `ref_min_score`, `ref_max_score` and the episodes each averages
    /// (`num_episodes_average_score`).
    pub ref_scores: Option<(f64, f64, usize)>,
}

/// One path and whether its last step was the env's termination (else a truncation).
pub struct Episode<'a> {
    pub path: &'a Trajectory,
    pub terminated: bool,
}

/// Minari's reference scores: the average return of uniformly random actions and of
/// `expert`, over `n` episodes each (Minari's `num_episodes_average_score`), from seeds
/// derived from `seed` (streams 2 and 3, apart from the data's).
pub fn reference_scores(
    roller: &mut Roller,
    expert: &dyn super::Policy,
    n: usize,
    seed: u64,
) -> Result<(f64, f64)> {
    let max_steps = roller.env().spec().max_episode_steps;
    let mean = |paths: &[Trajectory]| {
        paths.iter().map(Trajectory::total_reward).sum::<f64>() / paths.len() as f64
    };
    let random = uniform_episodes(roller.env_mut(), n, max_steps, seed, 3)?;
    let actor = RolloutActor::of(expert);
    let experts = roller.sample_n_trajectories(&actor, n, max_steps, seed, 2)?;
    Ok((mean(&random), mean(&experts)))
}

/// Writes `episodes` of `spec`'s env as dataset `info.dataset_id` under Minari's root, and
/// returns its folder. An existing dataset is never replaced; the files are made in a hidden
/// folder beside it (which Minari does not list) and renamed into place once complete, so a
/// stop at any moment leaves no dataset that loads in part.
pub fn save(info: &DatasetInfo, episodes: &[Episode<'_>], spec: &EnvSpec) -> Result<PathBuf> {
    let target = check_new(&info.dataset_id)?;
    if let Some(i) = episodes.iter().position(|e| e.path.is_empty()) {
        return Err(Error::Config {
            name: "dataset_id".into(),
            message: format!("episode {i} has no steps; a Minari episode needs at least one"),
        });
    }
    let root = datasets_root()?;
    let parent = target.parent().expect("an id has a name").to_path_buf();
    make_namespaces(&root, &parent)?;
    let name = target
        .file_name()
        .expect("an id has a name")
        .to_string_lossy();
    let tmp = parent.join(format!(".{name}.tmp{}", std::process::id()));
    let written = write_into(&tmp, info, episodes, spec).and_then(|()| rename_new(&tmp, &target));
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    written.map(|()| target)
}

/// The folder dataset `id` would be written to, refused when the id is not Minari's form or
/// a dataset is there already (checked again as it is put in place).
pub fn check_new(id: &str) -> Result<PathBuf> {
    check_id(id, "dataset_id")?;
    let target = datasets_root()?.join(id);
    if target.exists() {
        return Err(Error::Config {
            name: "dataset_id".into(),
            message: format!(
                "{} exists; a Minari dataset is never overwritten (give a new version, -v1)",
                target.display()
            ),
        });
    }
    Ok(target)
}

/// Minari's namespace folders between the root and `parent`, each with its
/// `namespace_metadata.json` (`{}` where none is there), as `minari.create_namespace` makes.
fn make_namespaces(root: &Path, parent: &Path) -> Result<()> {
    std::fs::create_dir_all(parent).map_err(|e| io_error(parent, &e))?;
    let mut dir = parent;
    while dir != root && dir.starts_with(root) {
        let meta = dir.join("namespace_metadata.json");
        if !meta.exists() {
            write_atomic(&meta, b"{}")?;
        }
        dir = dir.parent().expect("below the root");
    }
    Ok(())
}

fn write_into(
    tmp: &Path,
    info: &DatasetInfo,
    episodes: &[Episode<'_>],
    spec: &EnvSpec,
) -> Result<()> {
    let data = tmp.join("data");
    std::fs::create_dir(tmp).map_err(|e| io_error(tmp, &e))?;
    std::fs::create_dir(&data).map_err(|e| io_error(&data, &e))?;
    let groups: Vec<EpisodeOut> = episodes
        .iter()
        .enumerate()
        .map(|(i, e)| group(i, e))
        .collect();
    let bytes = hdf5::episodes_bytes(&groups)?;
    write_atomic(&data.join("main_data.hdf5"), &bytes)?;
    let env_spec = hdf5::gymnasium_spec_json(&spec.id, spec.max_episode_steps)?;
    let meta = metadata(info, episodes, spec, env_spec, bytes.len());
    write_atomic(&data.join("metadata.json"), meta.to_string().as_bytes())
}

/// Renames the complete folder `tmp` to `target`, failing if anything is there by then
/// (`RENAME_NOREPLACE`: two writers of one id cannot both succeed).
fn rename_new(tmp: &Path, target: &Path) -> Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        std::ffi::CString::new(p.as_os_str().as_bytes()).map_err(|_| Error::Io {
            path: p.to_path_buf(),
            message: "path holds a NUL byte".into(),
        })
    };
    let (from, to) = (c(tmp)?, c(target)?);
    // SAFETY: both are valid NUL-terminated paths that outlive the call; renameat2 reads them
    // and touches no memory of ours.
    let rc = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            from.as_ptr(),
            libc::AT_FDCWD,
            to.as_ptr(),
            libc::RENAME_NOREPLACE,
        )
    };
    if rc != 0 {
        return Err(io_error(target, &std::io::Error::last_os_error()));
    }
    if let Ok(d) = std::fs::File::open(target.parent().expect("below the root")) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Episode `i`'s group: Minari's arrays (the observations with the last next observation
/// appended; the last step a termination or a truncation) and the attributes its collector
/// writes (`id`, `total_steps`, the reward statistics).
fn group(i: usize, e: &Episode<'_>) -> EpisodeOut {
    let p = e.path;
    let (t, w) = (p.len(), p.ob_dim);
    let mut obs = p.observation.clone();
    obs.extend_from_slice(&p.next_observation[(t - 1) * w..]);
    let flag = |set: bool| {
        let mut v = vec![0.0; t];
        v[t - 1] = if set { 1.0 } else { 0.0 };
        NdArray::new("|b1", vec![t], v)
    };
    let r = &p.reward;
    let mean = r.iter().sum::<f64>() / t as f64;
    let std = (r.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / t as f64).sqrt();
    let max = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = r.iter().copied().fold(f64::INFINITY, f64::min);
    let ints = [("id", i as i64), ("total_steps", t as i64)];
    let floats = [
        ("rewards_max", max),
        ("rewards_mean", mean),
        ("rewards_min", min),
        ("rewards_std", std),
        ("rewards_sum", r.iter().sum()),
    ];
    let mut attrs: Vec<(String, PyData)> = ints
        .iter()
        .map(|(k, v)| (k.to_string(), PyData::Int(*v)))
        .collect();
    attrs.extend(
        floats
            .iter()
            .map(|(k, v)| (k.to_string(), PyData::Float(*v))),
    );
    EpisodeOut {
        attrs,
        arrays: vec![
            (
                "observations".into(),
                NdArray::new(&p.dtypes[0], vec![t + 1, w], obs),
            ),
            (
                "actions".into(),
                NdArray::new(&p.dtypes[1], vec![t, p.ac_dim], p.action.clone()),
            ),
            ("rewards".into(), NdArray::new("<f8", vec![t], r.clone())),
            ("terminations".into(), flag(e.terminated)),
            ("truncations".into(), flag(!e.terminated)),
        ],
    }
}

/// A Box space as Minari's `serialize_space` writes it (a JSON string inside the metadata;
/// infinite bounds as Python's `json` spells them).
fn box_space(dtype: &str, low: &[f64], high: &[f64]) -> String {
    let list = |v: &[f64]| {
        let items: Vec<String> = v
            .iter()
            .map(|&x| match x {
                f64::INFINITY => "Infinity".into(),
                f64::NEG_INFINITY => "-Infinity".into(),
                x => format!("{x:?}"),
            })
            .collect();
        format!("[{}]", items.join(", "))
    };
    format!(
        "{{\"type\": \"Box\", \"dtype\": \"{dtype}\", \"shape\": [{}], \"low\": {}, \"high\": {}}}",
        low.len(),
        list(low),
        list(high)
    )
}

fn metadata(
    info: &DatasetInfo,
    episodes: &[Episode<'_>],
    spec: &EnvSpec,
    env_spec: String,
    data_bytes: usize,
) -> serde_json::Value {
    let inf = vec![f64::INFINITY; spec.obs_dim];
    let neg: Vec<f64> = inf.iter().map(|x| -x).collect();
    // Gymnasium's MuJoCo spaces: float64 observations, float32 actions from ctrlrange.
    let mut m = serde_json::json!({
        "total_episodes": episodes.len(),
        "total_steps": episodes.iter().map(|e| e.path.len()).sum::<usize>(),
        "data_format": "hdf5",
        "jpeg_encoding": true,
        "observation_space": box_space("float64", &neg, &inf),
        "action_space": box_space("float32", &spec.action_low, &spec.action_high),
        "env_spec": env_spec,
        "dataset_id": info.dataset_id,
        "minari_version": MINARI_VERSION,
        "dataset_size": (data_bytes as f64 / 1e5).round() / 10.0,
    });
    let text = [
        ("algorithm_name", &info.algorithm_name),
        ("code_permalink", &info.code_permalink),
        ("description", &info.description),
    ];
    for (k, v) in text {
        if let Some(v) = v {
            m[k] = v.clone().into();
        }
    }
    // Minari keeps authors and emails as sets, written as lists.
    for (k, v) in [
        ("author", &info.author),
        ("author_email", &info.author_email),
    ] {
        if let Some(v) = v {
            m[k] = serde_json::json!([v]);
        }
    }
    if let Some((min, max, n)) = info.ref_scores {
        m["ref_min_score"] = min.into();
        m["ref_max_score"] = max.into();
        m["num_episodes_average_score"] = n.into();
    }
    m
}
