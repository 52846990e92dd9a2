//! Squashed-Gaussian actor files (what `mjil sac --save_params` writes): safetensors with
//! CleanRL's state-dict names (`fc1`, `fc2`, `fc_mean`, `fc_logstd`, `action_scale`,
//! `action_bias`) and metadata (format, ob_dim, ac_dim, hidden, env). The mean action is
//! `tanh(fc_mean(relu(fc2(relu(fc1(obs)))))) · action_scale + action_bias`.
use std::path::Path;

use safetensors::tensor::SafeTensors;

use super::io::{f32_bytes, weight_values, write_f32_tensors};
use super::linear::Linear;
use crate::error::{Error, Result};

pub const FORMAT: &str = "mjil-sac-actor-1";
const LAYERS: [&str; 4] = ["fc1", "fc2", "fc_mean", "fc_logstd"];

/// An actor's parameters as its file holds them.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorFile {
    /// fc1, fc2, fc_mean, fc_logstd.
    pub layers: Vec<Linear>,
    pub action_scale: Vec<f32>,
    pub action_bias: Vec<f32>,
    /// The env it was trained on.
    pub env: String,
}

/// The task of an env id: `Hopper` of `Hopper-v4`.
fn task(id: &str) -> &str {
    id.rsplit_once("-v").map_or(id, |(t, _)| t)
}

/// An actor trained on `trained` used on `env`: the same id is taken; another version of the
/// same task too (their widths are checked where the actor is used), with a note saying so;
/// another task is refused, whatever its widths (Walker2d's 17/6 are HalfCheetah's).
pub fn check_env(path: &Path, trained: &str, env: &str) -> Result<Option<String>> {
    if trained == env {
        Ok(None)
    } else if task(trained) == task(env) {
        Ok(Some(format!(
            "{}: an actor trained on {trained}, used on {env} (another version of its task)",
            path.display()
        )))
    } else {
        Err(Error::BadFile {
            path: path.to_path_buf(),
            field: "metadata.env".into(),
            message: format!(
                "the actor was trained on {trained}, not on {env}: another task, whose \
                 observations and actions mean other things even where the widths match"
            ),
        })
    }
}

/// Whether `path` is an actor file (a safetensors file whose metadata names this format).
pub fn is_actor_file(path: &Path) -> bool {
    file_format(path).as_deref() == Some(FORMAT)
}

/// The `format` a safetensors file's metadata names (`mjil-sac-actor-1`, run_hw1's
/// `mjil-policy-1`), or None for any other file. Only the header is read: a course pickle (or
/// anything else) is not loaded twice, and a huge file costs nothing here.
pub fn file_format(path: &Path) -> Option<String> {
    use std::io::Read;
    let mut f = crate::input_file::open_regular(path).ok()?;
    let mut len = [0u8; 8];
    f.read_exact(&mut len).ok()?;
    // safetensors' own bound on a header (100 MB); an actor's is a few hundred bytes.
    let len = u64::from_le_bytes(len);
    if len > 100_000_000 {
        return None;
    }
    let mut header = Vec::new();
    f.take(len).read_to_end(&mut header).ok()?;
    if header.len() as u64 != len {
        return None;
    }
    let h: serde_json::Value = serde_json::from_slice(&header).ok()?;
    Some(h.get("__metadata__")?.get("format")?.as_str()?.to_string())
}

pub fn save_actor(path: &Path, a: &ActorFile) -> Result<()> {
    save_actor_to(crate::folder::Dest::Path(path), a)
}

/// `save_actor` into `dest` (a run's folder, say).
pub fn save_actor_to(dest: crate::folder::Dest<'_>, a: &ActorFile) -> Result<()> {
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, l) in LAYERS.iter().zip(&a.layers) {
        owned.push((
            format!("{name}.weight"),
            vec![l.out_dim, l.in_dim],
            f32_bytes(&l.weight),
        ));
        owned.push((format!("{name}.bias"), vec![l.out_dim], f32_bytes(&l.bias)));
    }
    let ac = a.action_scale.len();
    owned.push((
        "action_scale".into(),
        vec![1, ac],
        f32_bytes(&a.action_scale),
    ));
    owned.push(("action_bias".into(), vec![1, ac], f32_bytes(&a.action_bias)));
    let meta = [
        ("format", FORMAT.to_string()),
        ("ob_dim", a.layers[0].in_dim.to_string()),
        ("ac_dim", ac.to_string()),
        ("hidden", a.layers[0].out_dim.to_string()),
        ("env", a.env.clone()),
    ];
    write_f32_tensors(dest, &owned, &meta)
}

/// The tensors' bytes of an actor file of its metadata's widths (`None` when they are not all
/// there: the load names the missing one).
fn actor_bytes(meta: &std::collections::HashMap<String, String>) -> Option<u64> {
    let [ob, ac, h] = crate::safetensors_input::numbers(meta, ["ob_dim", "ac_dim", "hidden"])?;
    let shapes = [
        (ob, h),
        (h, 1),
        (h, h),
        (h, 1),
        (h, ac),
        (ac, 1),
        (h, ac),
        (ac, 1),
        (ac, 2),
    ];
    Some(crate::safetensors_input::f32_bytes_of(&shapes).unwrap_or(0))
}

pub fn load_actor(path: &Path) -> Result<ActorFile> {
    let bad = |field: &str, message: String| Error::BadFile {
        path: path.to_path_buf(),
        field: field.to_string(),
        message,
    };
    let raw = crate::safetensors_input::read_path(path, Box::new(|meta| Ok(actor_bytes(meta))))?;
    let st = SafeTensors::deserialize(&raw)
        .map_err(|e| Error::io(path, format!("not a safetensors file: {e}")))?;
    let (_, header) = SafeTensors::read_metadata(&raw).map_err(|e| Error::io(path, e))?;
    let meta = header.metadata().clone().unwrap_or_default();
    let get = |k: &str| {
        meta.get(k)
            .cloned()
            .ok_or_else(|| bad(&format!("metadata.{k}"), "missing".into()))
    };
    let format = get("format")?;
    if format != FORMAT {
        return Err(bad(
            "metadata.format",
            format!("expected {FORMAT}, found {format}"),
        ));
    }
    let num = |k: &str| -> Result<usize> {
        let v = get(k)?;
        v.parse()
            .ok()
            .filter(|&n| n > 0 && n <= 1 << 16)
            .ok_or_else(|| bad(&format!("metadata.{k}"), format!("'{v}' is not a width")))
    };
    let (ob, ac, hidden) = (num("ob_dim")?, num("ac_dim")?, num("hidden")?);
    let tensor = |n: &str, len: usize| -> Result<Vec<f32>> {
        let t = st.tensor(n).map_err(|_| bad(n, "missing tensor".into()))?;
        weight_values(&t, len).map_err(|m| bad(n, m))
    };
    let dims = [(ob, hidden), (hidden, hidden), (hidden, ac), (hidden, ac)];
    let layers = LAYERS
        .iter()
        .zip(dims)
        .map(|(name, (i, o))| {
            Ok(Linear::from_parts(
                i,
                o,
                tensor(&format!("{name}.weight"), i * o)?,
                tensor(&format!("{name}.bias"), o)?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(ActorFile {
        layers,
        action_scale: tensor("action_scale", ac)?,
        action_bias: tensor("action_bias", ac)?,
        env: get("env")?,
    })
}
