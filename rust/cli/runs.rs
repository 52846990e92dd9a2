//! Run folders as the figures and tables see them: the metrics (metrics.csv, or the
//! TensorBoard event file), and who the run is — BC or DAgger, env, exp name, flags — from
//! params.json, else from CS285's folder name.
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::env::ENV_IDS;
use crate::log::{read_metrics_csv, read_scalars};

/// One run's metrics by name: (step, value) pairs in step order.
pub struct RunMetrics {
    pub series: Vec<(String, Vec<(f64, f64)>)>,
}

impl RunMetrics {
    pub fn get(&self, key: &str) -> Option<&[(f64, f64)]> {
        self.series
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_slice())
    }
    /// The last value of `key`, NaN when absent.
    pub fn last(&self, key: &str) -> f64 {
        self.get(key)
            .and_then(|v| v.last())
            .map_or(f64::NAN, |p| p.1)
    }
    pub fn keys(&self) -> Vec<&str> {
        self.series.iter().map(|(k, _)| k.as_str()).collect()
    }
}

/// A run: where it is, what it logged, and its identity.
pub struct Run {
    pub dir: PathBuf,
    pub metrics: RunMetrics,
    pub dagger: bool,
    /// params.json's `algorithm` (`hw1` for BC and DAgger, `sac`, `iqlearn`, ...); runs
    /// written before it was recorded are `hw1`, or `sac` by their folder's name.
    pub algorithm: String,
    /// What figures and tables call the method (`Algorithm::method` of its settings).
    method: String,
    pub env: String,
    pub exp_name: String,
    /// params.json's `args` (empty when the run has none).
    pub args: serde_json::Value,
}

impl Run {
    /// `BC`, `DAgger`, `SAC`, `IQ-Learn`, ...
    pub fn method(&self) -> &str {
        &self.method
    }

    /// The return of the expert data it learned from: run_hw1's
    /// `Initial_DataCollection_AverageReturn` or an imitation run's `Expert_AverageReturn`.
    pub fn expert_return(&self) -> Option<f64> {
        [
            "Initial_DataCollection_AverageReturn",
            "Expert_AverageReturn",
        ]
        .iter()
        .find_map(|k| self.get_first(k))
    }

    fn get_first(&self, key: &str) -> Option<f64> {
        self.metrics.get(key)?.first().map(|p| p.1)
    }

    /// Its points are at env steps (an off-policy algorithm's evaluations), not iterations.
    pub fn by_env_steps(&self) -> bool {
        self.algorithm != <crate::il::BcDagger as crate::exp::Algorithm>::NAME
    }
    /// A flag of the run as a number (from params.json).
    pub fn arg_f64(&self, name: &str) -> Option<f64> {
        self.args.get(name).and_then(|v| v.as_f64())
    }
    pub fn arg_str(&self, name: &str) -> Option<String> {
        self.args.get(name).map(|v| match v {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
    }
}

/// A run folder's params.json (none: a run from before mjil recorded it, or another tool's
/// folder), through the bounded reader: a FIFO, a device or an oversized file is refused, as
/// is a file that is not a JSON object.
fn read_params(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("params.json");
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(serde_json::Value::Null);
    }
    let bytes = crate::input_file::read_input(&path)?;
    match serde_json::from_slice::<serde_json::Value>(&bytes) {
        Ok(v) if v.is_object() => Ok(v),
        Ok(v) => bail!("{}: expected a JSON object, got {v}", path.display()),
        Err(e) => bail!("{}: not JSON ({e})", path.display()),
    }
}

/// Reads a run from its folder, or from an event file given directly.
pub fn read_run(path: &Path) -> Result<Run> {
    let (dir, events) = if path.is_file() {
        (
            path.parent().unwrap_or(Path::new(".")).to_path_buf(),
            Some(path.to_path_buf()),
        )
    } else {
        (path.to_path_buf(), None)
    };
    let params = read_params(&dir)?;
    let args = params.get("args").cloned().unwrap_or_default();
    let name = dir
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let algorithm = match params.get("algorithm") {
        None => if name.starts_with("sac_") {
            "sac"
        } else {
            "hw1"
        }
        .to_string(),
        Some(v) => match v.as_str() {
            Some(a) if crate::algorithms::ALGORITHMS.contains(&a) => a.to_string(),
            _ => bail!(
                "{}: field algorithm: expected one of {}, got {v}",
                dir.join("params.json").display(),
                crate::algorithms::ALGORITHMS.join(", ")
            ),
        },
    };
    // The x of each point is the step its TensorBoard scalar has: run_hw1's iteration, an
    // off-policy algorithm's env step (each metrics.csv row is an evaluation).
    let hw1 = <crate::il::BcDagger as crate::exp::Algorithm>::NAME;
    let x = if algorithm != hw1 {
        "Train_EnvstepsSoFar"
    } else {
        "itr"
    };
    let metrics = match events {
        Some(file) => from_events(&file)?,
        None => read_metrics(&dir, x)?,
    };
    let (dagger, env, exp_name) = match (
        args.get("do_dagger").and_then(|v| v.as_bool()),
        args.get("env_name").and_then(|v| v.as_str()),
        args.get("exp_name").and_then(|v| v.as_str()),
    ) {
        (Some(d), Some(e), Some(x)) => (d, e.to_string(), x.to_string()),
        (None, Some(e), None) if algorithm != hw1 => (false, e.to_string(), algorithm.clone()),
        _ => parse_folder_name(&name),
    };
    let method = method_of(&algorithm, dagger, &args);
    Ok(Run {
        dir,
        metrics,
        dagger,
        method,
        algorithm,
        env,
        exp_name,
        args,
    })
}

/// The method's name as its algorithm gives it for the run's settings; BC or DAgger for
/// run_hw1's runs, and an unknown algorithm's name as params.json has it.
fn method_of(algorithm: &str, dagger: bool, args: &serde_json::Value) -> String {
    use crate::exp::Algorithm;
    if algorithm == <crate::il::BcDagger as Algorithm>::NAME {
        return if dagger { "DAgger" } else { "BC" }.to_string();
    }
    crate::with_algorithm!(algorithm, A => {
        match serde_json::from_value::<<A as Algorithm>::Config>(args.clone()) {
            Ok(cfg) => A::method(&cfg).to_string(),
            Err(_) => algorithm.to_uppercase(),
        }
    }, other => other.to_string())
}

/// (DAgger?, env, exp name) from `q1_<exp>_<env>_<time>` (or a sweep run's name).
pub fn parse_folder_name(name: &str) -> (bool, String, String) {
    let dagger = name.starts_with("q2_");
    let body = name
        .strip_prefix("q1_")
        .or_else(|| name.strip_prefix("q2_"))
        .unwrap_or(name);
    for env in ENV_IDS {
        if let Some(at) = body.find(&format!("_{env}")) {
            return (dagger, env.to_string(), body[..at].to_string());
        }
    }
    (dagger, String::new(), body.to_string())
}

/// The run's metrics by name, each point at column `x` (the first column where it is absent).
fn read_metrics(dir: &Path, x: &str) -> Result<RunMetrics> {
    let csv = dir.join("metrics.csv");
    if csv.is_file() {
        let (header, rows) = read_metrics_csv(&csv)?;
        let xi = header.iter().position(|h| h == x).unwrap_or(0);
        let series = header
            .iter()
            .enumerate()
            .skip(1)
            .map(|(i, name)| {
                let pts = rows
                    .iter()
                    .filter(|r| r.get(i).is_some_and(|v| v.is_finite()))
                    .map(|r| (r[xi], r[i]))
                    .collect();
                (name.clone(), pts)
            })
            .collect();
        return Ok(RunMetrics { series });
    }
    let events = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("events.out.tfevents"))
        });
    let Some(events) = events else {
        bail!(
            "{}: no metrics.csv and no TensorBoard event file (events.out.tfevents.*)",
            dir.display()
        );
    };
    from_events(&events)
}

fn from_events(events: &Path) -> Result<RunMetrics> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (tag, step, value) in read_scalars(events)? {
        match series.iter_mut().find(|(k, _)| *k == tag) {
            Some((_, pts)) => pts.push((step as f64, value)),
            None => series.push((tag, vec![(step as f64, value)])),
        }
    }
    Ok(RunMetrics { series })
}

/// Legend names for runs: `BC (Hopper-v4)`, `DAgger (Ant-v4)`; the exp name is added where
/// two runs would share a name, then a number. Never the timestamped folder name.
pub fn run_names(runs: &[&Run]) -> Vec<String> {
    let base = |r: &Run| {
        if r.env.is_empty() {
            format!("{} {}", r.method(), r.exp_name)
        } else {
            format!("{} ({})", r.method(), r.env)
        }
    };
    let mut names: Vec<String> = runs.iter().map(|r| base(r)).collect();
    let dup = |names: &[String], i: usize| names.iter().filter(|n| **n == names[i]).count() > 1;
    let with_exp: Vec<String> = (0..runs.len())
        .map(|i| {
            if dup(&names, i) && !runs[i].env.is_empty() {
                format!(
                    "{} {} ({})",
                    runs[i].method(),
                    runs[i].exp_name,
                    runs[i].env
                )
            } else {
                names[i].clone()
            }
        })
        .collect();
    names = with_exp;
    let mut out = names.clone();
    for i in 0..names.len() {
        if dup(&names, i) {
            let k = names[..=i].iter().filter(|n| **n == names[i]).count();
            out[i] = format!("{} #{k}", names[i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folder_names_give_method_env_and_exp() {
        assert_eq!(
            parse_folder_name("q2_dagger_ant_Ant-v4_14-12-2026_20-41-37_1"),
            (true, "Ant-v4".into(), "dagger_ant".into())
        );
        assert_eq!(
            parse_folder_name("q1_sw_Hopper-v4_learning_rate1e-3_seed1"),
            (false, "Hopper-v4".into(), "sw".into())
        );
    }
}
