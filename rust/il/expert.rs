//! CS285's expert policies (`<Env>.pkl`, the GaussianPolicy dict): validated loading and
//! batched inference in Rust with the course loader's input rule.
use std::path::{Path, PathBuf};

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use mjil_bindings::python::{NdArray, PyData, load_pickle};

use crate::error::{Error, Result};

/// The hidden-layer nonlinearity named by `nonlin_type`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Nonlin {
    Tanh,
    /// CS285's leaky ReLU: `0.5(1+leak)x + 0.5(1-leak)|x|` with leak 0.01.
    Lrelu,
    /// A SAC actor's ReLU.
    Relu,
}

#[derive(Debug, Clone)]
struct Affine {
    rows: usize,
    cols: usize,
    /// `[in × out]` row-major, as the pickle's `W`, in f32.
    w: Vec<f32>,
    b: Vec<f32>,
}

/// A loaded expert. Observations are normalized in f64; the layers run in f32 (as the
/// course's PyTorch loader does), within 1e-5 of a float64 numpy evaluation.
#[derive(Debug, Clone)]
pub struct ExpertPolicy {
    path: PathBuf,
    obs_mean: Vec<f64>,
    obs_std: Vec<f64>,
    hidden: Vec<Affine>,
    out: Affine,
    nonlin: Nonlin,
    pub logstd: Vec<f64>,
    /// A SAC actor's output squash, `tanh(y) · scale + bias` (none for the course's experts).
    squash: Option<(Vec<f32>, Vec<f32>)>,
    /// The course's experts normalize observations; a SAC actor reads them as they are.
    normalize: bool,
    /// The env a SAC actor was trained on (a course pickle does not say).
    trained_on: Option<String>,
}

fn child<'a>(path: &Path, node: &'a PyData, at: &str, key: &str) -> Result<&'a PyData> {
    let field = if at.is_empty() {
        key.to_string()
    } else {
        format!("{at}.{key}")
    };
    match node {
        PyData::Dict(_) => node.get(key).ok_or_else(|| {
            Error::bad_file(
                path,
                &field,
                "missing (expected the CS285 GaussianPolicy format)",
            )
        }),
        other => Err(Error::bad_file(
            path,
            at,
            format!("expected a dict, found {}", other.kind()),
        )),
    }
}

fn array<'a>(path: &Path, node: &'a PyData, field: &str) -> Result<&'a NdArray> {
    match node {
        PyData::Array(a) => {
            if let Some(i) = a.data.iter().position(|x| !x.is_finite()) {
                return Err(Error::bad_file(
                    path,
                    field,
                    format!("element {i} is {}, not finite", a.data[i]),
                ));
            }
            Ok(a)
        }
        other => Err(Error::bad_file(
            path,
            field,
            format!("expected an array, found {}", other.kind()),
        )),
    }
}

/// A `(1, n)` or `(n,)` array as a vector.
fn row(path: &Path, node: &PyData, field: &str) -> Result<Vec<f64>> {
    let a = array(path, node, field)?;
    match a.shape.as_slice() {
        [1, _] | [_] => Ok(a.data.clone()),
        s => Err(Error::bad_file(
            path,
            field,
            format!("expected shape (1, n), found {s:?}"),
        )),
    }
}

fn affine(path: &Path, node: &PyData, at: &str) -> Result<Affine> {
    let layer = child(path, node, at, "AffineLayer")?;
    let at = format!("{at}.AffineLayer");
    let w = array(path, child(path, layer, &at, "W")?, &format!("{at}.W"))?;
    let [rows, cols] = w.shape[..] else {
        return Err(Error::bad_file(
            path,
            format!("{at}.W"),
            format!("expected 2 dimensions, found shape {:?}", w.shape),
        ));
    };
    if rows == 0 || cols == 0 {
        return Err(Error::bad_file(
            path,
            format!("{at}.W"),
            format!(
                "has shape {:?}; a layer needs a width of at least 1",
                w.shape
            ),
        ));
    }
    let b = row(path, child(path, layer, &at, "b")?, &format!("{at}.b"))?;
    if b.len() != cols {
        return Err(Error::bad_file(
            path,
            format!("{at}.b"),
            format!("has {} entries, W has {cols} columns", b.len()),
        ));
    }
    Ok(Affine {
        rows,
        cols,
        w: to_f32(path, &format!("{at}.W"), &w.data)?,
        b: to_f32(path, &format!("{at}.b"), &b)?,
    })
}

/// The f32 copy the layers run in; a value finite in f64 but not in f32 (1e300) is refused
/// here rather than turning into an infinity inside the network.
fn to_f32(path: &Path, field: &str, values: &[f64]) -> Result<Vec<f32>> {
    values
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let y = x as f32;
            if y.is_finite() {
                Ok(y)
            } else {
                Err(Error::bad_file(
                    path,
                    field,
                    format!("element {i} is {x:e}, beyond float32's range (±3.4e38)"),
                ))
            }
        })
        .collect()
}

impl ExpertPolicy {
    /// Loads a CS285 expert pickle through the restricted unpickler and validates it.
    /// A CS285 expert pickle, or an actor file that `mjil sac --save_params` wrote.
    pub fn load(path: &Path) -> Result<ExpertPolicy> {
        match crate::nn::actor_file::file_format(path).as_deref() {
            Some(crate::nn::actor_file::FORMAT) => {
                return ExpertPolicy::from_actor(path, crate::nn::actor_file::load_actor(path)?);
            }
            // A safetensors file of another kind (run_hw1's policy): said as such, not read as
            // a broken pickle.
            Some(other) => {
                return Err(Error::bad_file(
                    path,
                    "metadata.format",
                    format!(
                        "is a {other} file, not an expert: an expert is a CS285 policy pickle or a \
                         SAC actor ({}); a run_hw1 policy starts a run with --init_policy",
                        crate::nn::actor_file::FORMAT
                    ),
                ));
            }
            None => {}
        }
        let data = load_pickle(path)?;
        ExpertPolicy::from_data(path, &data)
    }

    /// A SAC actor's deterministic policy: its trunk and mean head, squashed.
    pub fn from_actor(path: &Path, a: crate::nn::actor_file::ActorFile) -> Result<ExpertPolicy> {
        // The file's `[out × in]` weights as this type's `[in × out]`.
        let affine = |l: &crate::nn::Linear| Affine {
            rows: l.in_dim,
            cols: l.out_dim,
            w: (0..l.in_dim * l.out_dim)
                .map(|k| l.weight[(k % l.out_dim) * l.in_dim + k / l.out_dim])
                .collect(),
            b: l.bias.clone(),
        };
        let ob = a.layers[0].in_dim;
        let trained_on = Some(a.env.clone());
        Ok(ExpertPolicy {
            path: path.to_path_buf(),
            obs_mean: vec![0.0; ob],
            obs_std: vec![1.0; ob],
            hidden: vec![affine(&a.layers[0]), affine(&a.layers[1])],
            out: affine(&a.layers[2]),
            nonlin: Nonlin::Relu,
            logstd: Vec::new(),
            squash: Some((a.action_scale, a.action_bias)),
            normalize: false,
            trained_on,
        })
    }

    /// Builds the policy from an unpickled GaussianPolicy dict; `path` names the source in errors.
    pub fn from_data(path: &Path, data: &PyData) -> Result<ExpertPolicy> {
        let nonlin = match child(path, data, "", "nonlin_type")? {
            PyData::Str(s) if s == "tanh" => Nonlin::Tanh,
            PyData::Str(s) if s == "lrelu" => Nonlin::Lrelu,
            other => {
                return Err(Error::bad_file(
                    path,
                    "nonlin_type",
                    format!("expected 'tanh' or 'lrelu', found {other:?}"),
                ));
            }
        };
        let policy = child(path, data, "", "GaussianPolicy")?;
        let at = "GaussianPolicy";
        let std_node = child(
            path,
            child(path, policy, at, "obsnorm")?,
            "GaussianPolicy.obsnorm",
            "Standardizer",
        )?;
        let sat = "GaussianPolicy.obsnorm.Standardizer";
        let mean = row(
            path,
            child(path, std_node, sat, "mean_1_D")?,
            &format!("{sat}.mean_1_D"),
        )?;
        let meansq = row(
            path,
            child(path, std_node, sat, "meansq_1_D")?,
            &format!("{sat}.meansq_1_D"),
        )?;
        if mean.len() != meansq.len() {
            return Err(Error::bad_file(
                path,
                format!("{sat}.meansq_1_D"),
                format!("has {} entries, mean_1_D has {}", meansq.len(), mean.len()),
            ));
        }
        to_f32(path, &format!("{sat}.mean_1_D"), &mean)?;
        to_f32(path, &format!("{sat}.meansq_1_D"), &meansq)?;
        // The course loader: std = sqrt(max(0, E[x²] − E[x]²)).
        let obs_std = mean
            .iter()
            .zip(&meansq)
            .map(|(m, sq)| (sq - m * m).max(0.0).sqrt())
            .collect();
        let net = child(
            path,
            child(path, policy, at, "hidden")?,
            "GaussianPolicy.hidden",
            "FeedforwardNet",
        )?;
        let PyData::Dict(layers) = net else {
            return Err(Error::bad_file(
                path,
                "GaussianPolicy.hidden.FeedforwardNet",
                "expected a dict of layers",
            ));
        };
        // Layers in name order, by their numeric suffix (layer_0, layer_2, ... layer_10).
        let mut names: Vec<(u64, &str)> = layers
            .iter()
            .map(|(k, _)| {
                let n = k
                    .rsplit('_')
                    .next()
                    .and_then(|d| d.parse().ok())
                    .unwrap_or(u64::MAX);
                (n, k.as_str())
            })
            .collect();
        names.sort();
        let hidden = names
            .iter()
            .map(|(_, name)| {
                let at = format!("GaussianPolicy.hidden.FeedforwardNet.{name}");
                affine(path, net.get(name).expect("listed key"), &at)
            })
            .collect::<Result<Vec<_>>>()?;
        let out = affine(path, child(path, policy, at, "out")?, "GaussianPolicy.out")?;
        let logstd = row(
            path,
            child(path, policy, at, "logstdevs_1_Da")?,
            "GaussianPolicy.logstdevs_1_Da",
        )?;
        // Shapes must chain: obs → hidden... → out.
        let mut width = mean.len();
        let named = names
            .iter()
            .map(|(_, n)| *n)
            .zip(&hidden)
            .chain([("out", &out)]);
        for (name, layer) in named {
            if layer.rows != width {
                return Err(Error::bad_file(
                    path,
                    format!("{name}.AffineLayer.W"),
                    format!("has {} rows, but its input has width {width}", layer.rows),
                ));
            }
            width = layer.cols;
        }
        if logstd.len() != out.cols {
            return Err(Error::bad_file(
                path,
                "GaussianPolicy.logstdevs_1_Da",
                format!("has {} entries, the action has {}", logstd.len(), out.cols),
            ));
        }
        Ok(ExpertPolicy {
            path: path.to_path_buf(),
            obs_mean: mean,
            obs_std,
            hidden,
            out,
            nonlin,
            logstd,
            squash: None,
            normalize: true,
            trained_on: None,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// This expert on `env`: a SAC actor trained on another task is refused; on another
    /// version of its own task it is taken, with a note saying so. A course pickle records no
    /// env (its widths are checked where it is used).
    pub fn check_env(&self, env: &str) -> Result<Option<String>> {
        match &self.trained_on {
            Some(trained) => crate::nn::actor_file::check_env(&self.path, trained, env),
            None => Ok(None),
        }
    }
    /// The observation width the expert was trained on (Ant: 111).
    pub fn obs_dim(&self) -> usize {
        self.obs_mean.len()
    }
    pub fn act_dim(&self) -> usize {
        self.out.cols
    }
    pub fn nonlin(&self) -> Nonlin {
        self.nonlin
    }

    /// The mean action for each row of `obs` (`[n × obs_width]`, row-major), into `actions`
    /// (`[n × act_dim]`). Rows narrower than the expert's input are zero-padded, wider ones
    /// truncated (the course loader's rule), then normalized as `(obs − mean) / (std + 1e-6)`.
    pub fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>) {
        let n = obs.len().checked_div(obs_width).unwrap_or(0);
        let d = self.obs_dim();
        let mut x: Vec<f32> = Vec::with_capacity(n * d);
        for row in obs.chunks_exact(obs_width.max(1)).take(n) {
            x.extend((0..d).map(|j| {
                let v = if j < obs_width { row[j] } else { 0.0 };
                if self.normalize {
                    ((v - self.obs_mean[j]) / (self.obs_std[j] + 1e-6)) as f32
                } else {
                    v as f32
                }
            }));
        }
        for layer in &self.hidden {
            x = affine_forward(&x, n, layer);
            match self.nonlin {
                Nonlin::Tanh => crate::nn::mlp::tanh_in_place(&mut x),
                Nonlin::Lrelu => x
                    .iter_mut()
                    .for_each(|v| *v = 0.5 * (1.0 + 0.01) * *v + 0.5 * (1.0 - 0.01) * v.abs()),
                Nonlin::Relu => crate::nn::relu_mlp::relu_in_place(&mut x),
            }
        }
        let mut y = affine_forward(&x, n, &self.out);
        if let Some((scale, bias)) = &self.squash {
            let ac = scale.len();
            for (i, v) in y.iter_mut().enumerate() {
                *v = crate::nn::tanh(*v) * scale[i % ac] + bias[i % ac];
            }
        }
        actions.clear();
        actions.extend(y.iter().map(|&a| a as f64));
    }

    /// The mean action for one observation.
    pub fn act(&self, obs: &[f64]) -> Vec<f64> {
        let mut out = Vec::new();
        self.act_batch(obs, obs.len(), &mut out);
        out
    }
}

/// `x W + b` for `x` `[n × in]` row-major.
fn affine_forward(x: &[f32], n: usize, layer: &Affine) -> Vec<f32> {
    let mut h = vec![0.0f32; n * layer.cols];
    matmul(
        MatMut::from_row_major_slice_mut(&mut h, n, layer.cols),
        Accum::Replace,
        MatRef::from_row_major_slice(x, n, layer.rows),
        MatRef::from_row_major_slice(&layer.w, layer.rows, layer.cols),
        1.0,
        Par::Seq,
    );
    for row in h.chunks_exact_mut(layer.cols) {
        for (v, b) in row.iter_mut().zip(&layer.b) {
            *v += b;
        }
    }
    h
}

impl crate::run::policy::Policy for ExpertPolicy {
    fn act_batch(&self, obs: &[f64], obs_width: usize, actions: &mut Vec<f64>) {
        ExpertPolicy::act_batch(self, obs, obs_width, actions)
    }
}
