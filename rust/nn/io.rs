//! Policy files: safetensors with torch's state-dict names (`mean_net.<i>.weight`,
//! `mean_net.<i>.bias`, `logstd`) and metadata (ob_dim, ac_dim, n_layers, size, activation, loss,
//! history_len).
use std::collections::HashMap;
use std::path::Path;

use crate::folder::Dest;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::linear::Linear;
use super::loss::Loss;
use super::mlp::Mlp;
use crate::error::{Error, Result};

/// The `format` a run_hw1 policy file's metadata names.
pub const FORMAT: &str = "mjil-policy-1";

/// A policy with the loss it was trained with and the observations it reads: the last
/// `history_len`, concatenated (`mlp.ob_dim` is `history_len` times the env's width).
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyFile {
    pub mlp: Mlp,
    pub loss: Loss,
    pub history_len: usize,
}

/// f32 values as safetensors stores them (little-endian).
pub fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// A stored F32 tensor's values, or what it is instead (dtype and shape) when it is not F32
/// of `len` values.
pub fn f32_values(t: &TensorView<'_>, len: usize) -> std::result::Result<Vec<f32>, String> {
    if t.dtype() != Dtype::F32 || t.shape().iter().product::<usize>() != len {
        return Err(format!(
            "expected F32 of {len} values, found {:?} {:?}",
            t.dtype(),
            t.shape()
        ));
    }
    Ok(t.data()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
        .collect())
}

/// A stored weight tensor's values (`f32_values`), all finite: a NaN or an infinity in a
/// policy's weights would be carried into every action and every policy saved after it.
pub fn weight_values(t: &TensorView<'_>, len: usize) -> std::result::Result<Vec<f32>, String> {
    let v = f32_values(t, len)?;
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(v),
        Some(i) => Err(format!(
            "value {i} is {}: a policy's weights must be finite",
            v[i]
        )),
    }
}

/// torch's Sequential index of layer `l` (Linear, Tanh, Linear, ...): 0, 2, 4, ...
fn name(l: usize, what: &str) -> String {
    format!("mean_net.{}.{what}", 2 * l)
}

pub fn save_policy(path: &Path, mlp: &Mlp, loss: Loss, history_len: usize) -> Result<()> {
    save_policy_to(Dest::Path(path), mlp, loss, history_len)
}

/// `save_policy` into `dest` (a run's folder, say).
pub fn save_policy_to(dest: Dest<'_>, mlp: &Mlp, loss: Loss, history_len: usize) -> Result<()> {
    let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    for (l, layer) in mlp.layers.iter().enumerate() {
        owned.push((
            name(l, "weight"),
            vec![layer.out_dim, layer.in_dim],
            f32_bytes(&layer.weight),
        ));
        owned.push((name(l, "bias"), vec![layer.out_dim], f32_bytes(&layer.bias)));
    }
    owned.push(("logstd".into(), vec![mlp.ac_dim], f32_bytes(&mlp.logstd)));
    let meta = [
        ("ob_dim", mlp.ob_dim.to_string()),
        ("ac_dim", mlp.ac_dim.to_string()),
        ("n_layers", mlp.n_layers.to_string()),
        ("size", mlp.size.to_string()),
        ("activation", "tanh".to_string()),
        ("loss", loss.name().to_string()),
        ("history_len", history_len.to_string()),
        ("format", FORMAT.to_string()),
    ];
    write_f32_tensors(dest, &owned, &meta)
}

/// F32 tensors (name, shape, little-endian bytes) and string metadata as a safetensors file,
/// its header sorted, written atomically.
pub(crate) fn write_f32_tensors(
    dest: Dest<'_>,
    tensors: &[(String, Vec<usize>, Vec<u8>)],
    meta: &[(&str, String)],
) -> Result<()> {
    let path = &dest.shown();
    let views = tensors
        .iter()
        .map(|(n, shape, data)| {
            TensorView::new(Dtype::F32, shape.clone(), data)
                .map(|v| (n.clone(), v))
                .map_err(|e| Error::io(path, e))
        })
        .collect::<Result<Vec<_>>>()?;
    let meta: HashMap<String, String> = meta
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect();
    let bytes = safetensors::serialize(views, Some(meta)).map_err(|e| Error::io(path, e))?;
    dest.write(&sorted_header(&bytes).map_err(|e| Error::io(path, e))?)
}

/// The file with its JSON header's keys sorted: safetensors writes the metadata map in hash
/// order, so identical tensors would give files that differ from run to run.
fn sorted_header(bytes: &[u8]) -> std::result::Result<Vec<u8>, String> {
    let len = bytes
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
        .ok_or("file shorter than its header length")?;
    let header = bytes.get(8..8 + len).ok_or("header runs past the end")?;
    // serde_json's map is a BTreeMap: parsing and printing sorts every object's keys.
    let value: serde_json::Value = serde_json::from_slice(header).map_err(|e| e.to_string())?;
    let mut sorted = serde_json::to_vec(&value).map_err(|e| e.to_string())?;
    // The same keys and values in another order: never longer; pad as safetensors pads.
    if sorted.len() > len {
        return Err("sorted header is longer than the original".into());
    }
    sorted.resize(len, b' ');
    let mut out = Vec::with_capacity(bytes.len());
    out.extend_from_slice(&bytes[..8]);
    out.extend_from_slice(&sorted);
    out.extend_from_slice(&bytes[8 + len..]);
    Ok(out)
}

/// The tensors' bytes of a policy file of its metadata's settings (`None` when they are not
/// all there: the load names the missing one).
fn policy_bytes(meta: &HashMap<String, String>) -> Option<u64> {
    use crate::safetensors_input::{f32_bytes_of, numbers};
    let [ob, ac, n_layers, size] = numbers(meta, ["ob_dim", "ac_dim", "n_layers", "size"])?;
    let mut shapes = vec![(ac, 1)];
    let mut width = ob;
    for l in 0..=n_layers.min(1 << 16) {
        let out = if l == n_layers { ac } else { size };
        shapes.extend([(out, width), (out, 1)]);
        width = out;
    }
    // Settings too large to hold any file say so: the file is then surely larger.
    Some(f32_bytes_of(&shapes).unwrap_or(0))
}

/// Loads a policy file; `expect` (the env's observation and action widths, env id) makes a
/// mismatch an error naming both. A file without `history_len` (mjil before it) reads one
/// observation.
pub fn load_policy(path: &Path, expect: Option<(usize, usize, &str)>) -> Result<PolicyFile> {
    let raw = crate::safetensors_input::read_path(path, Box::new(|meta| Ok(policy_bytes(meta))))?;
    let st = SafeTensors::deserialize(&raw)
        .map_err(|e| Error::io(path, format!("not a safetensors file: {e}")))?;
    let (_, header) = SafeTensors::read_metadata(&raw).map_err(|e| Error::io(path, e))?;
    let meta = header.metadata().clone().unwrap_or_default();
    let field = |k: &str| -> Result<usize> {
        let v = meta.get(k).ok_or_else(|| Error::BadFile {
            path: path.to_path_buf(),
            field: format!("metadata.{k}"),
            message: "missing".into(),
        })?;
        v.parse().map_err(|_| Error::BadFile {
            path: path.to_path_buf(),
            field: format!("metadata.{k}"),
            message: format!("'{v}' is not a whole number"),
        })
    };
    let (ob_dim, ac_dim, n_layers, size) = (
        field("ob_dim")?,
        field("ac_dim")?,
        field("n_layers")?,
        field("size")?,
    );
    let history_len = if meta.contains_key("history_len") {
        field("history_len")?
    } else {
        1
    };
    if history_len == 0 || ob_dim % history_len != 0 {
        return Err(Error::BadFile {
            path: path.to_path_buf(),
            field: "metadata.history_len".into(),
            message: format!(
                "{history_len} does not divide the input width ob_dim {ob_dim} into whole observations"
            ),
        });
    }
    if let Some((ob, ac, env)) = expect {
        let width = ob_dim / history_len;
        for (what, actual, expected) in [("observation", width, ob), ("action", ac_dim, ac)] {
            if actual != expected {
                return Err(Error::WidthMismatch {
                    path: path.to_path_buf(),
                    what,
                    env: env.to_string(),
                    expected,
                    actual,
                    hint: " (the policy was trained on another env)".into(),
                });
            }
        }
    }
    let loss = meta
        .get("loss")
        .map(|s| s.parse::<Loss>())
        .transpose()
        .map_err(|m| Error::BadFile {
            path: path.to_path_buf(),
            field: "metadata.loss".into(),
            message: m,
        })?
        .unwrap_or(Loss::L1);
    let tensor = |n: &str, shape: &[usize]| -> Result<Vec<f32>> {
        let t = st.tensor(n).map_err(|_| Error::BadFile {
            path: path.to_path_buf(),
            field: n.to_string(),
            message: "missing tensor".into(),
        })?;
        let len = shape.iter().product();
        if t.shape() != shape {
            return Err(Error::BadFile {
                path: path.to_path_buf(),
                field: n.to_string(),
                message: format!(
                    "expected F32 {shape:?}, found {:?} {:?}",
                    t.dtype(),
                    t.shape()
                ),
            });
        }
        weight_values(&t, len).map_err(|message| Error::BadFile {
            path: path.to_path_buf(),
            field: n.to_string(),
            message,
        })
    };
    let mut layers = Vec::new();
    let mut width = ob_dim;
    for l in 0..=n_layers {
        let out = if l == n_layers { ac_dim } else { size };
        let w = tensor(&name(l, "weight"), &[out, width])?;
        let b = tensor(&name(l, "bias"), &[out])?;
        layers.push(Linear::from_parts(width, out, w, b));
        width = out;
    }
    let logstd = tensor("logstd", &[ac_dim])?;
    Ok(PolicyFile {
        mlp: Mlp {
            ob_dim,
            ac_dim,
            n_layers,
            size,
            layers,
            grad_logstd: vec![0.0; ac_dim],
            logstd,
        },
        loss,
        history_len,
    })
}
