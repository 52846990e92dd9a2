//! A SAC run's checkpoint (`--resume`), written after each evaluation: the transitions added
//! since the last one as a chunk file (`replay_<start>.safetensors`, written once), then one
//! state file, written atomically, with every network, the three Adams, log α, the RNG
//! states, the env's state and the loop's counters. A stop at any moment leaves the last
//! complete pair; a finished run keeps only the marker (`il::checkpoint::finish`).
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rand_pcg::Pcg64;
use safetensors::tensor::SafeTensors;

use super::replay::{Chunk, TransitionReplay};
use super::update::{Agent, Losses};
use crate::env::EnvState;
use crate::error::{Error, Result};
use crate::il::checkpoint::{DIR, own_dir};
use crate::nn::Linear;
use crate::nn::io::{f32_bytes, f32_values, write_f32_tensors};

const STATE: &str = "state.safetensors";
const FORMAT: &str = "mjil-sac-checkpoint-1";
const REPLAY_FORMAT: &str = "mjil-sac-replay-1";

/// Everything a SAC run carries past an evaluation, the replay buffer aside.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct LoopState {
    /// Env steps taken: the resumed run's next `global_step`.
    pub steps_done: usize,
    pub rng_explore: Pcg64,
    pub rng_batch: Pcg64,
    pub rng_update: Pcg64,
    pub env: EnvState,
    #[serde(with = "crate::bits::one")]
    pub episode_return: f64,
    /// Returns of the episodes finished since the last row.
    #[serde(with = "crate::bits::many")]
    pub episode_returns: Vec<f64>,
    pub losses: Losses,
    /// Wall seconds the run had run (`TimeSinceStart` goes on from it).
    #[serde(with = "crate::bits::one")]
    pub seconds: f64,
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Scalars {
    state: LoopState,
    log_alpha_bits: u32,
    alpha_bits: u32,
    adam_steps: [u64; 3],
    /// The replay chunks that hold the buffer, as (start, end) transition indices.
    chunks: Vec<(usize, usize)>,
}

/// The replay chunks a run has written, kept between checkpoints.
#[derive(Debug, Clone, Default)]
pub struct Chunks(Vec<(usize, usize)>);

fn state_path(logdir: &Path) -> PathBuf {
    logdir.join(DIR).join(STATE)
}

fn chunk_path(logdir: &Path, start: usize) -> PathBuf {
    logdir.join(DIR).join(format!("replay_{start}.safetensors"))
}

/// Every linear layer of the agent by name: the actor, the critics and their targets.
fn linears(agent: &Agent) -> Vec<(String, &Linear)> {
    let mut out = Vec::new();
    for (i, l) in agent.actor.trunk.layers.iter().enumerate() {
        out.push((format!("actor.trunk.{i}"), l));
    }
    out.push(("actor.mean".to_string(), &agent.actor.mean));
    out.push(("actor.log_std".to_string(), &agent.actor.log_std));
    for (name, net) in [
        ("qf1", &agent.qf1.net),
        ("qf2", &agent.qf2.net),
        ("qf1_target", &agent.qf1_target.net),
        ("qf2_target", &agent.qf2_target.net),
    ] {
        for (i, l) in net.layers.iter().enumerate() {
            out.push((format!("{name}.{i}"), l));
        }
    }
    out
}

fn optimizers(agent: &Agent) -> [(&'static str, &crate::nn::Adam); 3] {
    [
        ("actor_optimizer", &agent.actor_optimizer),
        ("q_optimizer", &agent.q_optimizer),
        ("a_optimizer", &agent.a_optimizer),
    ]
}

/// The parameter sizes each optimizer steps, in its order (the moments must match them).
fn optimized_sizes(agent: &mut Agent) -> [Vec<usize>; 3] {
    let actor = agent
        .actor
        .params_mut()
        .iter()
        .map(|(p, _)| p.len())
        .collect();
    let q = agent
        .qf1
        .net
        .params_mut()
        .chain(agent.qf2.net.params_mut())
        .map(|(p, _)| p.len())
        .collect();
    [actor, q, vec![1]]
}

impl Chunks {
    /// Saves the checkpoint after `state.steps_done` steps: the new transitions' chunk, the
    /// state, then removes the chunks the buffer no longer holds.
    pub fn save(
        &mut self,
        logdir: &Path,
        agent: &Agent,
        replay: &TransitionReplay,
        state: &LoopState,
    ) -> Result<()> {
        own_dir(logdir, true)?;
        let from = self.0.last().map_or(0, |&(_, end)| end);
        let chunk = replay.chunk_since(from);
        if !chunk.is_empty() {
            save_chunk(logdir, &chunk, replay)?;
            self.0.push((chunk.start, chunk.start + chunk.len()));
        }
        let oldest_kept = replay.total() - replay.len();
        let (gone, kept): (Vec<_>, Vec<_>) =
            self.0.iter().partition(|&&(_, end)| end <= oldest_kept);
        self.0 = kept;
        save_state(logdir, agent, state, &self.0)?;
        for (start, _) in gone {
            let path = chunk_path(logdir, start);
            std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
        }
        Ok(())
    }
}

fn save_chunk(logdir: &Path, c: &Chunk, replay: &TransitionReplay) -> Result<()> {
    let path = &chunk_path(logdir, c.start);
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
    meta.extend(crate::exp::binding::stamp(logdir, &tensors)?);
    write_f32_tensors(path, &tensors, &meta)
}

fn save_state(
    logdir: &Path,
    agent: &Agent,
    state: &LoopState,
    chunks: &[(usize, usize)],
) -> Result<()> {
    let path = state_path(logdir);
    let mut tensors = Vec::new();
    for (name, l) in linears(agent) {
        let w = (
            format!("{name}.weight"),
            vec![l.out_dim, l.in_dim],
            f32_bytes(&l.weight),
        );
        tensors.push(w);
        tensors.push((format!("{name}.bias"), vec![l.out_dim], f32_bytes(&l.bias)));
    }
    for (name, opt) in optimizers(agent) {
        let (m, v) = opt.moments();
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
        log_alpha_bits: agent.log_alpha.to_bits(),
        alpha_bits: agent.alpha.to_bits(),
        adam_steps: optimizers(agent).map(|(_, o)| o.steps()),
        chunks: chunks.to_vec(),
    };
    let mut meta = vec![
        ("format", FORMAT.to_string()),
        (
            "state",
            serde_json::to_string(&scalars).map_err(|e| Error::io(&path, e))?,
        ),
    ];
    meta.extend(crate::exp::binding::stamp(logdir, &tensors)?);
    write_f32_tensors(&path, &tensors, &meta)
}

/// A safetensors file's tensors and its metadata, checked for `format`.
struct Read {
    path: PathBuf,
    raw: Vec<u8>,
    meta: HashMap<String, String>,
}

impl Read {
    /// The file at `path` of `logdir`'s run, checked for `format` and its binding.
    fn open(path: PathBuf, logdir: &Path, format: &str) -> Result<Read> {
        let raw = crate::input_file::read_input(&path)?;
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
        crate::exp::binding::check(&read.path, logdir, &read.raw, &read.meta)?;
        Ok(read)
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

/// What a resumed run continues from.
pub struct Loaded {
    pub state: LoopState,
    pub agent: Agent,
    pub replay: TransitionReplay,
    pub chunks: Chunks,
}

/// The checkpoint in `logdir` (`None` when the run stopped before its first evaluation),
/// restored into `fresh` (a new agent of the run's settings) and `replay` (an empty buffer).
pub fn load(
    logdir: &Path,
    mut agent: Agent,
    mut replay: TransitionReplay,
) -> Result<Option<Loaded>> {
    own_dir(logdir, false)?;
    let path = state_path(logdir);
    if !path.exists() {
        return Ok(None);
    }
    let file = Read::open(path, logdir, FORMAT)?;
    let text = file
        .meta
        .get("state")
        .ok_or_else(|| file.bad("metadata.state", "missing".into()))?;
    let s: Scalars =
        serde_json::from_str(text).map_err(|e| file.bad("metadata.state", e.to_string()))?;
    restore_agent(&file, &mut agent, &s)?;
    for &(start, end) in &s.chunks {
        let chunk = load_chunk(logdir, start, end, &replay)?;
        replay.restore_chunk(&chunk).map_err(|expected| {
            file.bad(
                "metadata.state.chunks",
                format!("chunk {start}..{end} does not follow transition {expected}"),
            )
        })?;
    }
    let want = s.state.steps_done;
    if replay.total() != want || replay.len() != want.min(replay.capacity()) {
        return Err(file.bad(
            "metadata.state.chunks",
            format!(
                "the chunks hold transitions {}..{}, the run took {want} steps",
                replay.total() - replay.len(),
                replay.total()
            ),
        ));
    }
    Ok(Some(Loaded {
        state: s.state,
        agent,
        replay,
        chunks: Chunks(s.chunks),
    }))
}

fn restore_agent(file: &Read, agent: &mut Agent, s: &Scalars) -> Result<()> {
    let sizes = optimized_sizes(agent);
    let names: Vec<(String, usize, usize)> = linears(agent)
        .into_iter()
        .map(|(n, l)| (n, l.weight.len(), l.bias.len()))
        .collect();
    let mut values = Vec::new();
    for (name, w, b) in &names {
        let weight = file.tensor(&format!("{name}.weight"), *w)?;
        let bias = file.tensor(&format!("{name}.bias"), *b)?;
        values.push((weight, bias));
    }
    let mut layers: Vec<&mut Linear> = agent.actor.trunk.layers.iter_mut().collect();
    layers.push(&mut agent.actor.mean);
    layers.push(&mut agent.actor.log_std);
    for net in [
        &mut agent.qf1.net,
        &mut agent.qf2.net,
        &mut agent.qf1_target.net,
        &mut agent.qf2_target.net,
    ] {
        layers.extend(net.layers.iter_mut());
    }
    for (layer, (weight, bias)) in layers.into_iter().zip(values) {
        *layer = Linear::from_parts(layer.in_dim, layer.out_dim, weight, bias);
    }
    let opts = [
        ("actor_optimizer", &mut agent.actor_optimizer),
        ("q_optimizer", &mut agent.q_optimizer),
        ("a_optimizer", &mut agent.a_optimizer),
    ];
    for (k, (name, opt)) in opts.into_iter().enumerate() {
        let (mut m, mut v) = (Vec::new(), Vec::new());
        if s.adam_steps[k] > 0 {
            for (i, &len) in sizes[k].iter().enumerate() {
                m.push(file.tensor(&format!("{name}.exp_avg.{i}"), len)?);
                v.push(file.tensor(&format!("{name}.exp_avg_sq.{i}"), len)?);
            }
        }
        opt.restore(s.adam_steps[k], m, v);
    }
    agent.log_alpha = f32::from_bits(s.log_alpha_bits);
    agent.alpha = f32::from_bits(s.alpha_bits);
    Ok(())
}

fn load_chunk(logdir: &Path, start: usize, end: usize, replay: &TransitionReplay) -> Result<Chunk> {
    let file = Read::open(chunk_path(logdir, start), logdir, REPLAY_FORMAT)?;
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
