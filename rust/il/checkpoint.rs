//! A run's checkpoint (`--resume`): after each completed iteration, one file written
//! atomically (write, fsync, rename) holding the policy, Adam's moments and step, the
//! minibatch and dropout RNG states and the counters; the buffer is rebuilt from the expert
//! data and each DAgger iteration's relabelled paths (`paths_itr_<N>.npz`, written once).
use std::collections::HashMap;

use rand_pcg::Pcg64;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use crate::error::{Error, Result};
use crate::folder::Folder;
use crate::nn::io::{f32_bytes, f32_values};
use crate::nn::{Linear, Mlp};
use crate::run::markers::{STATE, made_dir, own_dir};

const FORMAT: &str = "mjil-checkpoint-1";

/// Everything a run carries from one iteration to the next.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// Iterations completed: the resumed run starts at this one.
    pub itr_done: usize,
    pub policy: Mlp,
    pub adam_step: u64,
    pub exp_avg: Vec<Vec<f32>>,
    pub exp_avg_sq: Vec<Vec<f32>>,
    pub rng_batch: Pcg64,
    pub rng_dropout: Pcg64,
    pub total_envsteps: usize,
    pub initial_return: Option<f64>,
    /// The size and crc32c (`<bytes>:<crc>`) of each done DAgger iteration's
    /// `paths_itr_<N>.npz` (N = 1, 2, ...): a resume reads back only the files this run wrote.
    pub paths_crc: Vec<String>,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Scalars {
    itr_done: usize,
    adam_step: u64,
    adam_tensors: usize,
    rng_batch: Pcg64,
    rng_dropout: Pcg64,
    total_envsteps: usize,
    /// f64 bits: JSON's decimal text need not give back the same float.
    initial_return_bits: Option<u64>,
    /// An earlier mjil's checkpoint has none: its paths are taken as they are.
    #[serde(default)]
    paths_crc: Vec<String>,
}

/// The name in the checkpoint folder of DAgger iteration `itr`'s relabelled paths, kept for
/// a resume.
pub fn paths_name(itr: usize) -> String {
    format!("paths_itr_{itr}.npz")
}

impl Checkpoint {
    pub fn save(&self, run: &Folder) -> Result<()> {
        let dir = made_dir(run)?;
        let path = dir.join(STATE);
        let mut owned: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
        for (l, layer) in self.policy.layers.iter().enumerate() {
            let shape = vec![layer.out_dim, layer.in_dim];
            owned.push((format!("layer{l}.weight"), shape, f32_bytes(&layer.weight)));
            owned.push((
                format!("layer{l}.bias"),
                vec![layer.out_dim],
                f32_bytes(&layer.bias),
            ));
        }
        owned.push((
            "logstd".into(),
            vec![self.policy.ac_dim],
            f32_bytes(&self.policy.logstd),
        ));
        for (i, (m, v)) in self.exp_avg.iter().zip(&self.exp_avg_sq).enumerate() {
            owned.push((format!("adam.exp_avg.{i}"), vec![m.len()], f32_bytes(m)));
            owned.push((format!("adam.exp_avg_sq.{i}"), vec![v.len()], f32_bytes(v)));
        }
        let views = owned
            .iter()
            .map(|(n, shape, data)| {
                TensorView::new(Dtype::F32, shape.clone(), data)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| Error::io(&path, e))
            })
            .collect::<Result<Vec<_>>>()?;
        let scalars = Scalars {
            itr_done: self.itr_done,
            adam_step: self.adam_step,
            adam_tensors: self.exp_avg.len(),
            rng_batch: self.rng_batch.clone(),
            rng_dropout: self.rng_dropout.clone(),
            total_envsteps: self.total_envsteps,
            initial_return_bits: self
                .initial_return
                .filter(|r| r.is_finite())
                .map(f64::to_bits),
            paths_crc: self.paths_crc.clone(),
        };
        let mut meta: HashMap<String, String> = [
            ("format".to_string(), FORMAT.to_string()),
            (
                "state".to_string(),
                serde_json::to_string(&scalars).map_err(|e| Error::io(&path, e))?,
            ),
        ]
        .into();
        meta.extend(crate::exp::binding::stamp(run, &owned)?.map(|(k, v)| (k.to_string(), v)));
        let data = safetensors::serialize(views, Some(meta)).map_err(|e| Error::io(&path, e))?;
        dir.write(STATE, &data)
    }

    /// The checkpoint in `run`, `None` when the run stopped before its first iteration
    /// ended. `like` is a fresh policy of the run's architecture: the file must match it.
    pub fn load(run: &Folder, like: &Mlp) -> Result<Option<Checkpoint>> {
        let Some(dir) = own_dir(run, false)? else {
            return Ok(None);
        };
        let path = dir.join(STATE);
        let Some(f) = dir.open_own(STATE)? else {
            return Ok(None);
        };
        // The policy and Adam's two moments of each of its tensors, at most.
        let params: usize = like
            .layers
            .iter()
            .map(|l| l.weight.len() + l.bias.len())
            .sum();
        let most = 3 * 4 * (params + like.ac_dim) as u64;
        let raw = crate::safetensors_input::read(f, &path, Box::new(move |_| Ok(Some(most))))?;
        let bad = |field: &str, message: String| Error::BadFile {
            path: path.clone(),
            field: field.to_string(),
            message,
        };
        let st = SafeTensors::deserialize(&raw)
            .map_err(|e| bad("header", format!("not a safetensors file: {e}")))?;
        let (_, header) = SafeTensors::read_metadata(&raw).map_err(|e| Error::io(&path, e))?;
        let meta = header.metadata().clone().unwrap_or_default();
        if meta.get("format").map(String::as_str) != Some(FORMAT) {
            return Err(bad(
                "metadata.format",
                format!("expected {FORMAT}, found {:?}", meta.get("format")),
            ));
        }
        crate::exp::binding::check(&path, run, &raw, &meta)?;
        let state = meta
            .get("state")
            .ok_or_else(|| bad("metadata.state", "missing".into()))?;
        let s: Scalars =
            serde_json::from_str(state).map_err(|e| bad("metadata.state", e.to_string()))?;
        let tensor = |name: &str, len: usize| -> Result<Vec<f32>> {
            let t = st
                .tensor(name)
                .map_err(|_| bad(name, "missing tensor".into()))?;
            f32_values(&t, len).map_err(|m| bad(name, m))
        };
        let mut policy = like.clone();
        for (l, layer) in policy.layers.iter_mut().enumerate() {
            let w = tensor(&format!("layer{l}.weight"), layer.weight.len())?;
            let b = tensor(&format!("layer{l}.bias"), layer.bias.len())?;
            *layer = Linear::from_parts(layer.in_dim, layer.out_dim, w, b);
        }
        policy.logstd = tensor("logstd", policy.ac_dim)?;
        let (mut exp_avg, mut exp_avg_sq) = (Vec::new(), Vec::new());
        for i in 0..s.adam_tensors {
            let len = st
                .tensor(&format!("adam.exp_avg.{i}"))
                .map(|t| t.shape().iter().product())
                .unwrap_or(0);
            exp_avg.push(tensor(&format!("adam.exp_avg.{i}"), len)?);
            exp_avg_sq.push(tensor(&format!("adam.exp_avg_sq.{i}"), len)?);
        }
        Ok(Some(Checkpoint {
            itr_done: s.itr_done,
            policy,
            adam_step: s.adam_step,
            exp_avg,
            exp_avg_sq,
            rng_batch: s.rng_batch,
            rng_dropout: s.rng_dropout,
            total_envsteps: s.total_envsteps,
            initial_return: s.initial_return_bits.map(f64::from_bits),
            paths_crc: s.paths_crc,
        }))
    }
}
