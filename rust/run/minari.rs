//! Minari datasets (Farama's offline-RL format, D4RL's successor): `minari:<dataset_id>` read
//! as expert paths from the local Minari root, and paths written as a dataset that Minari's
//! own loader reads. A dataset is `<root>/<dataset_id>/data/` holding `metadata.json` and
//! `main_data.hdf5` (bindings' `hdf5`: h5py through the bridge).
use std::path::{Path, PathBuf};

use mjil_bindings::hdf5;
use mjil_bindings::python::NdArray;
use serde::Deserialize;

use super::paths::Trajectory;
use crate::env::EnvSpec;
use crate::error::{Error, Result};

/// How an input names a Minari dataset instead of a file: `minari:mujoco/hopper/expert-v0`.
pub const SCHEME: &str = "minari:";
const METADATA: &str = "metadata.json";
const MAIN_DATA: &str = "main_data.hdf5";

/// The dataset id of a `minari:<id>` input; `None` for a file.
pub fn dataset_id(input: &Path) -> Option<&str> {
    input.to_str()?.strip_prefix(SCHEME)
}

/// Minari's datasets folder, by its own rule: `MINARI_DATASETS_PATH`, else
/// `~/.minari/datasets`.
pub fn datasets_root() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("MINARI_DATASETS_PATH") {
        return Ok(PathBuf::from(p));
    }
    let home = std::env::var_os("HOME").ok_or_else(|| Error::Config {
        name: "MINARI_DATASETS_PATH".into(),
        message: "not set, and no HOME for ~/.minari/datasets".into(),
    })?;
    Ok(PathBuf::from(home).join(".minari/datasets"))
}

/// Refuses an id that is not Minari's `(namespace/)name-v<version>` (its `DATASET_ID_RE`),
/// or that would leave the datasets folder.
pub fn check_id(id: &str, flag: &str) -> Result<()> {
    let word = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_alphanumeric() || c == '-' || c == '_')
    };
    let last = id.rsplit('/').next().unwrap_or_default();
    let versioned = last.rsplit_once("-v").is_some_and(|(name, v)| {
        word(name) && !v.is_empty() && v.chars().all(|c| c.is_ascii_digit())
    });
    if !id.split('/').all(word) || !versioned {
        return Err(Error::Config {
            name: flag.into(),
            message: format!(
                "{id:?} is not a Minari dataset id: (namespace/)name-v<version>, each part of \
                 letters, digits, '-' and '_' (e.g. mujoco/hopper/expert-v0)"
            ),
        });
    }
    Ok(())
}

/// The folder of dataset `id`'s files (`<root>/<id>/data`).
fn data_dir(id: &str) -> Result<PathBuf> {
    Ok(datasets_root()?.join(id).join("data"))
}

/// What mjil reads of `metadata.json`.
#[derive(Deserialize)]
struct Metadata {
    data_format: String,
    total_episodes: usize,
    total_steps: usize,
    /// Gymnasium's `EnvSpec.to_json()`, a JSON string.
    env_spec: Option<String>,
    observation_space: Option<String>,
    action_space: Option<String>,
}

/// What mjil reads of the env spec.
#[derive(Deserialize)]
struct GymSpec {
    id: String,
    #[serde(default)]
    kwargs: serde_json::Map<String, serde_json::Value>,
}

fn read_metadata(id: &str) -> Result<(PathBuf, Metadata)> {
    let dir = data_dir(id)?;
    let file = dir.join(METADATA);
    if !file.exists() {
        return Err(Error::Io {
            path: PathBuf::from(format!("{SCHEME}{id}")),
            message: format!(
                "no Minari dataset at {} (the Minari root is MINARI_DATASETS_PATH, else \
                 ~/.minari/datasets); mjil reads local datasets only: get it with `minari \
                 download {id}`",
                dir.parent().unwrap_or(&dir).display()
            ),
        });
    }
    let raw = crate::input_file::read_input(&file)?;
    let meta: Metadata = serde_json::from_slice(&raw).map_err(|e| {
        Error::bad_file(&file, "(top level)", format!("not Minari's metadata: {e}"))
    })?;
    if meta.data_format != "hdf5" {
        return Err(Error::bad_file(
            &file,
            "data_format",
            format!(
                "is {:?}; mjil reads Minari's \"hdf5\" datasets",
                meta.data_format
            ),
        ));
    }
    for (field, space) in [
        ("observation_space", &meta.observation_space),
        ("action_space", &meta.action_space),
    ] {
        let kind = space
            .as_deref()
            .and_then(|s| serde_json::from_str::<serde_json::Value>(s).ok())
            .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(String::from));
        if let Some(kind) = kind.filter(|k| k != "Box") {
            return Err(Error::bad_file(
                &file,
                field,
                format!("is a {kind} space; mjil reads Box observations and actions"),
            ));
        }
    }
    Ok((dir, meta))
}

/// Dataset `id`'s episodes as CS285 paths: `observation` and `next_observation` the
/// episode's observations without their last and first row, `terminal` set on the last step
/// (as CS285 marks every path's end). Counts, lengths and the flags inside an episode are
/// checked against the metadata and each other, naming the episode and the field.
pub fn load(id: &str) -> Result<Vec<Trajectory>> {
    let (dir, meta) = read_metadata(id)?;
    let file = dir.join(MAIN_DATA);
    let (count, episodes) = hdf5::load_episodes(&file, None)?;
    if count != meta.total_episodes {
        return Err(Error::bad_file(
            &file,
            "(top level)",
            format!(
                "holds {count} episodes, its {METADATA} says total_episodes {} (a dataset cut \
                 short or written in part)",
                meta.total_episodes
            ),
        ));
    }
    let paths = episodes
        .into_iter()
        .enumerate()
        .map(|(i, ep)| to_path(&file, i, ep))
        .collect::<Result<Vec<_>>>()?;
    let steps: usize = paths.iter().map(Trajectory::len).sum();
    if steps != meta.total_steps {
        return Err(Error::bad_file(
            &file,
            "(top level)",
            format!(
                "holds {steps} steps, its {METADATA} says total_steps {}",
                meta.total_steps
            ),
        ));
    }
    Ok(paths)
}

fn to_path(file: &Path, i: usize, ep: hdf5::Episode) -> Result<Trajectory> {
    let at = format!("episode_{i}");
    let get = |name: &str| ep.iter().find(|(k, _)| k == name).map(|(_, a)| a);
    let field = |name: &str| get(name).expect("the reader returns every field");
    let rewards = field("rewards");
    let t = rewards.data.len();
    let obs = field("observations");
    let rows = obs.shape.first().copied().unwrap_or(0);
    if rows != t + 1 || obs.shape.len() > 2 {
        return Err(Error::bad_file(
            file,
            format!("{at}/observations"),
            format!(
                "has shape {:?}, expected {} rows (one more than the {t} of rewards) of a \
                 flat observation",
                obs.shape,
                t + 1
            ),
        ));
    }
    let width = obs.data.len() / rows.max(1);
    for name in ["terminations", "truncations"] {
        let flags = field(name);
        if flags.shape != [t] {
            return Err(Error::bad_file(
                file,
                format!("{at}/{name}"),
                format!(
                    "has shape {:?}, expected [{t}] (the length of rewards)",
                    flags.shape
                ),
            ));
        }
        if let Some(s) = flags.data[..t.saturating_sub(1)]
            .iter()
            .position(|&x| x != 0.0)
        {
            return Err(Error::bad_file(
                file,
                format!("{at}/{name}"),
                format!("is set at step {s} of {t}: an episode ends at its first"),
            ));
        }
    }
    let mut terminal = vec![0.0; t];
    if let Some(last) = terminal.last_mut() {
        *last = 1.0;
    }
    let arrays = [
        (
            "observation",
            NdArray::new(&obs.dtype, vec![t, width], obs.data[..t * width].to_vec()),
        ),
        ("action", field("actions").clone()),
        ("reward", rewards.clone()),
        (
            "next_observation",
            NdArray::new(&obs.dtype, vec![t, width], obs.data[width..].to_vec()),
        ),
        (
            "terminal",
            NdArray::new(&field("terminations").dtype, vec![t], terminal),
        ),
    ];
    Trajectory::from_arrays(file, &at, |name| {
        arrays
            .iter()
            .find(|(k, _)| *k == name)
            .map(|(_, a)| a.clone())
    })
}

/// Refuses a dataset recorded on another env than `spec`'s, or with constructor arguments
/// mjil's env does not take from a dataset: the ids named. Files pass.
pub fn check_env(input: &Path, spec: &EnvSpec) -> Result<()> {
    let Some(id) = dataset_id(input) else {
        return Ok(());
    };
    let (dir, meta) = read_metadata(id)?;
    let file = dir.join(METADATA);
    let Some(text) = meta.env_spec else {
        return Err(Error::bad_file(
            &file,
            "env_spec",
            format!(
                "missing: the dataset names no env, so it cannot be checked against {}",
                spec.id
            ),
        ));
    };
    let gym: GymSpec = serde_json::from_str(&text).map_err(|e| {
        Error::bad_file(
            &file,
            "env_spec",
            format!("not Gymnasium's EnvSpec JSON: {e}"),
        )
    })?;
    if gym.id != spec.id {
        return Err(Error::bad_file(
            &file,
            "env_spec",
            format!(
                "the dataset was recorded on {}, the run is on {}",
                gym.id, spec.id
            ),
        ));
    }
    let given: Vec<&String> = gym.kwargs.keys().filter(|k| *k != "render_mode").collect();
    if !given.is_empty() {
        return Err(Error::bad_file(
            &file,
            "env_spec",
            format!(
                "{} was made with {given:?} set ({}); mjil runs it with its defaults",
                gym.id,
                serde_json::Value::Object(gym.kwargs.clone())
            ),
        ));
    }
    Ok(())
}
