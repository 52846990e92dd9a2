//! An off-policy run's checkpoint (`--resume`), written after each evaluation: the
//! transitions added since the last one as a chunk file (`replay_<start>.safetensors`, written
//! once), then one state file, written atomically, with the learner's every network, Adam and
//! scalar (log α, its last losses), the RNG states, the env's state and the loop's counters. A stop at any moment leaves the last
//! complete pair; a finished run keeps only the marker (`run::markers::finish`).
use std::collections::HashMap;
use std::path::PathBuf;

use rand_pcg::Pcg64;
use safetensors::tensor::SafeTensors;

use super::learner::Learner;
use super::replay::{Chunk, TransitionReplay};
use crate::env::EnvState;
use crate::error::{Error, Result};
use crate::folder::{Dest, Folder};
use crate::nn::Linear;
use crate::nn::io::{f32_bytes, f32_values, write_f32_tensors};
use crate::run::markers::{made_dir, own_dir};

const STATE: &str = "state.safetensors";
const REPLAY_FORMAT: &str = "mjil-sac-replay-1";

/// Everything the loop carries past an evaluation, the learner and the replay buffer aside.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LoopState {
    /// Env steps taken: the resumed run's next `global_step`.
    pub steps_done: usize,
    /// Transitions stored: the steps', and DAC's absorbing ones (none written: the steps').
    #[serde(default)]
    pub transitions: Option<usize>,
    pub rng_explore: Pcg64,
    pub rng_batch: Pcg64,
    pub rng_update: Pcg64,
    pub env: EnvState,
    #[serde(with = "crate::bits::one")]
    pub episode_return: f64,
    /// Returns of the episodes finished since the last row.
    #[serde(with = "crate::bits::many")]
    pub episode_returns: Vec<f64>,
    /// Wall seconds the run had run (`TimeSinceStart` goes on from it).
    #[serde(with = "crate::bits::one")]
    pub seconds: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Scalars {
    state: LoopState,
    /// The learner's own (`Learner::scalars`).
    learner: serde_json::Value,
    /// Each optimizer's step count, in the learner's order.
    adam_steps: Vec<u64>,
    /// The replay chunks that hold the buffer, as (start, end) transition indices.
    chunks: Vec<(usize, usize)>,
}

/// The replay chunks a run has written, kept between checkpoints.
#[derive(Debug, Clone, Default)]
pub struct Chunks(Vec<(usize, usize)>);

fn chunk_name(start: usize) -> String {
    format!("replay_{start}.safetensors")
}

impl Chunks {
    /// Saves the checkpoint after `state.steps_done` steps: the new transitions' chunk, the
    /// state, then removes the chunks the buffer no longer holds.
    pub fn save(
        &mut self,
        run: &Folder,
        learner: &impl Learner,
        replay: &TransitionReplay,
        state: &LoopState,
    ) -> Result<()> {
        let dir = made_dir(run)?;
        let from = self.0.last().map_or(0, |&(_, end)| end);
        let chunk = replay.chunk_since(from);
        if !chunk.is_empty() {
            save_chunk(run, &dir, &chunk, replay)?;
            self.0.push((chunk.start, chunk.start + chunk.len()));
        }
        let oldest_kept = replay.total() - replay.len();
        let (gone, kept): (Vec<_>, Vec<_>) =
            self.0.iter().partition(|&&(_, end)| end <= oldest_kept);
        self.0 = kept;
        save_state(run, &dir, learner, state, &self.0)?;
        for (start, _) in gone {
            dir.remove(&chunk_name(start))?;
        }
        Ok(())
    }
}

fn save_chunk(run: &Folder, dir: &Folder, c: &Chunk, replay: &TransitionReplay) -> Result<()> {
    let name = chunk_name(c.start);
    let (n, o, a) = (c.len(), replay.obs_dim(), replay.act_dim());
    let tensors = vec![
        ("obs".to_string(), vec![n, o], f32_bytes(&c.obs)),
        ("next_obs".to_string(), vec![n, o], f32_bytes(&c.next_obs)),
        ("actions".to_string(), vec![n, a], f32_bytes(&c.actions)),
        ("rewards".to_string(), vec![n], f32_bytes(&c.rewards)),
        (
            "terminations".to_string(),
            vec![n],
            f32_bytes(&c.terminations),
        ),
    ];
    let mut meta = vec![
        ("format", REPLAY_FORMAT.to_string()),
        ("start", c.start.to_string()),
    ];
    meta.extend(crate::exp::binding::stamp(run, &tensors)?);
    write_f32_tensors(Dest::In(dir, &name), &tensors, &meta)
}

fn save_state(
    run: &Folder,
    dir: &Folder,
    learner: &impl Learner,
    state: &LoopState,
    chunks: &[(usize, usize)],
) -> Result<()> {
    let path = dir.join(STATE);
    let mut tensors = Vec::new();
    for (name, l) in learner.linears() {
        let w = (
            format!("{name}.weight"),
            vec![l.out_dim, l.in_dim],
            f32_bytes(&l.weight),
        );
        tensors.push(w);
        tensors.push((format!("{name}.bias"), vec![l.out_dim], f32_bytes(&l.bias)));
    }
    let optimizers = learner.optimizers();
    for o in &optimizers {
        let (name, (m, v)) = (o.name, o.adam.moments());
        for (i, (m, v)) in m.iter().zip(v).enumerate() {
            tensors.push((format!("{name}.exp_avg.{i}"), vec![m.len()], f32_bytes(m)));
            tensors.push((
                format!("{name}.exp_avg_sq.{i}"),
                vec![v.len()],
                f32_bytes(v),
            ));
        }
    }
    let scalars = Scalars {
        state: state.clone(),
        learner: learner.scalars(),
        adam_steps: optimizers.iter().map(|o| o.adam.steps()).collect(),
        chunks: chunks.to_vec(),
    };
    let mut meta = vec![
        ("format", learner.checkpoint_format().to_string()),
        (
            "state",
            serde_json::to_string(&scalars).map_err(|e| Error::io(&path, e))?,
        ),
    ];
    meta.extend(crate::exp::binding::stamp(run, &tensors)?);
    write_f32_tensors(Dest::In(dir, STATE), &tensors, &meta)
}

/// A safetensors file's tensors and its metadata, checked for `format`.
struct Read {
    path: PathBuf,
    raw: Vec<u8>,
    meta: HashMap<String, String>,
}

impl Read {
    /// The file `name` of `run`'s checkpoint folder `dir` (`None` when missing), its
    /// tensors at most `most` bytes (checked before they are read), checked for `format`
    /// and its binding.
    fn open(
        (run, dir): (&Folder, &Folder),
        name: &str,
        format: &str,
        most: u64,
    ) -> Result<Option<Read>> {
        let path = dir.join(name);
        let Some(f) = dir.open_own(name)? else {
            return Ok(None);
        };
        let raw = crate::safetensors_input::read(f, &path, Box::new(move |_| Ok(Some(most))))?;
        let (_, header) = SafeTensors::read_metadata(&raw).map_err(|e| Error::BadFile {
            path: path.clone(),
            field: "header".into(),
            message: format!("not a safetensors file: {e}"),
        })?;
        let meta = header.metadata().clone().unwrap_or_default();
        let read = Read { path, raw, meta };
        if read.meta.get("format").map(String::as_str) != Some(format) {
            return Err(read.bad(
                "metadata.format",
                format!("expected {format}, found {:?}", read.meta.get("format")),
            ));
        }
        crate::exp::binding::check(&read.path, run, &read.raw, &read.meta)?;
        Ok(Some(read))
    }

    fn bad(&self, field: &str, message: String) -> Error {
        Error::BadFile {
            path: self.path.clone(),
            field: field.to_string(),
            message,
        }
    }

    /// Tensor `name`, which must be F32 of `len` values.
    fn tensor(&self, name: &str, len: usize) -> Result<Vec<f32>> {
        let st = SafeTensors::deserialize(&self.raw)
            .map_err(|e| self.bad("header", format!("not a safetensors file: {e}")))?;
        let t = st
            .tensor(name)
            .map_err(|_| self.bad(name, "missing tensor".into()))?;
        f32_values(&t, len).map_err(|m| self.bad(name, m))
    }
}

/// What a resumed run continues from (the learner restored in place).
pub struct Loaded {
    pub state: LoopState,
    pub replay: TransitionReplay,
    pub chunks: Chunks,
}

/// The checkpoint in `run` (`None` when the run stopped before its first evaluation),
/// restored into `learner` (a new one of the run's settings) and `replay` (an empty buffer).
pub fn load(
    run: &Folder,
    learner: &mut impl Learner,
    mut replay: TransitionReplay,
) -> Result<Option<Loaded>> {
    let Some(dir) = own_dir(run, false)? else {
        return Ok(None);
    };
    // The networks, and two Adam moments of each optimized tensor, at most.
    let weights: usize = learner
        .linears()
        .iter()
        .map(|(_, l)| l.weight.len() + l.bias.len())
        .sum();
    let moments: usize = learner
        .optimizers()
        .iter()
        .map(|o| 2 * o.sizes.iter().sum::<usize>())
        .sum();
    let most = 4 * (weights + moments) as u64;
    let Some(file) = Read::open((run, &dir), STATE, learner.checkpoint_format(), most)? else {
        return Ok(None);
    };
    let text = file
        .meta
        .get("state")
        .ok_or_else(|| file.bad("metadata.state", "missing".into()))?;
    let s: Scalars =
        serde_json::from_str(text).map_err(|e| file.bad("metadata.state", e.to_string()))?;
    restore_learner(&file, learner, &s)?;
    for &(start, end) in &s.chunks {
        let chunk = load_chunk((run, &dir), start, end, &replay)?;
        replay.restore_chunk(&chunk).map_err(|expected| {
            file.bad(
                "metadata.state.chunks",
                format!("chunk {start}..{end} does not follow transition {expected}"),
            )
        })?;
    }
    let want = s.state.transitions.unwrap_or(s.state.steps_done);
    if replay.total() != want || replay.len() != want.min(replay.capacity()) {
        return Err(file.bad(
            "metadata.state.chunks",
            format!(
                "the chunks hold transitions {}..{}, the run stored {want}",
                replay.total() - replay.len(),
                replay.total()
            ),
        ));
    }
    Ok(Some(Loaded {
        state: s.state,
        replay,
        chunks: Chunks(s.chunks),
    }))
}

fn restore_learner(file: &Read, learner: &mut impl Learner, s: &Scalars) -> Result<()> {
    let names: Vec<(String, usize, usize)> = learner
        .linears()
        .into_iter()
        .map(|(n, l)| (n, l.weight.len(), l.bias.len()))
        .collect();
    let mut values = Vec::new();
    for (name, w, b) in &names {
        let weight = file.tensor(&format!("{name}.weight"), *w)?;
        let bias = file.tensor(&format!("{name}.bias"), *b)?;
        values.push((weight, bias));
    }
    for (layer, (weight, bias)) in learner.linears_mut().into_iter().zip(values) {
        *layer = Linear::from_parts(layer.in_dim, layer.out_dim, weight, bias);
    }
    let shapes: Vec<(&'static str, Vec<usize>)> = learner
        .optimizers()
        .into_iter()
        .map(|o| (o.name, o.sizes))
        .collect();
    if s.adam_steps.len() != shapes.len() {
        return Err(file.bad(
            "metadata.state.adam_steps",
            format!(
                "expected {} optimizers, found {}",
                shapes.len(),
                s.adam_steps.len()
            ),
        ));
    }
    let mut moments = Vec::new();
    for ((name, sizes), &steps) in shapes.iter().zip(&s.adam_steps) {
        let (mut m, mut v) = (Vec::new(), Vec::new());
        if steps > 0 {
            for (i, &len) in sizes.iter().enumerate() {
                m.push(file.tensor(&format!("{name}.exp_avg.{i}"), len)?);
                v.push(file.tensor(&format!("{name}.exp_avg_sq.{i}"), len)?);
            }
        }
        moments.push((steps, m, v));
    }
    for (opt, (steps, m, v)) in learner.optimizers_mut().into_iter().zip(moments) {
        opt.restore(steps, m, v);
    }
    learner
        .restore_scalars(&s.learner)
        .map_err(|m| file.bad("metadata.state.learner", m))
}

fn load_chunk(
    (run, dir): (&Folder, &Folder),
    start: usize,
    end: usize,
    replay: &TransitionReplay,
) -> Result<Chunk> {
    let name = chunk_name(start);
    // obs and next_obs, actions, rewards and terminations of each transition.
    let row = 2 * replay.obs_dim() + replay.act_dim() + 2;
    let most = 4 * (end.saturating_sub(start) as u64).saturating_mul(row as u64);
    let file = Read::open((run, dir), &name, REPLAY_FORMAT, most)?.ok_or_else(|| {
        Error::bad_file(
            dir.join(&name),
            "(file)",
            "no such file: the checkpoint's state lists this replay chunk",
        )
    })?;
    if end < start {
        return Err(file.bad(
            "metadata.start",
            format!("chunk {start}..{end} is reversed"),
        ));
    }
    let found = file.meta.get("start").cloned().unwrap_or_default();
    if found != start.to_string() {
        return Err(file.bad(
            "metadata.start",
            format!("expected {start}, found {found:?}"),
        ));
    }
    let (n, o, a) = (end - start, replay.obs_dim(), replay.act_dim());
    let (no, na) = (n.saturating_mul(o), n.saturating_mul(a));
    Ok(Chunk {
        start,
        obs: file.tensor("obs", no)?,
        next_obs: file.tensor("next_obs", no)?,
        actions: file.tensor("actions", na)?,
        rewards: file.tensor("rewards", n)?,
        terminations: file.tensor("terminations", n)?,
    })
}
