//! `mjil tune`: an algorithm's flags (run_hw1's by default) tuned on Ray Tune. The flags, their distributions and the
//! folder are decided and checked here; the Python package's driver (`python -m mjil._ray
//! tune`) runs Tune (random search or Optuna's TPE, ASHA or FIFO), each trial a normal log
//! folder reporting every iteration; then `tune.csv` and `tune.png` (the best trials' curves).
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Parser;
use serde_json::Value;

use super::experiment::expand_aliases;
use super::sweep::{
    Kind, folders_with_spec, given_flags, param_kind, parse_value, unknown_algorithm, without,
};
use crate::exp::setting::{find, from_given};
use crate::exp::{Algorithm, Setting};
use crate::outputs::{create_dir_exclusive, write_atomic};

#[derive(Debug, clap::Args)]
pub struct TuneArgs {
    /// The algorithm whose runs are tuned: hw1 (run_hw1's BC and DAgger), sac, sqil, iqlearn
    /// or dac.
    #[arg(long, default_value = "hw1")]
    pub algorithm: String,
    /// NAME=DIST: loguniform:LO,HI, uniform:LO,HI, randint:LO,HI (both ends included) or
    /// choice:A,B,...; NAME is a flag `mjil sweep` can vary. Repeat for each flag.
    #[arg(long = "param", required = true)]
    pub param: Vec<String>,
    /// Trials to run.
    #[arg(long = "num_samples", default_value_t = 8, value_parser = super::hw1::count)]
    pub num_samples: usize,
    /// Ray: `local` (start one here), `auto` (this machine's cluster) or an address.
    #[arg(long, default_value = "local")]
    pub ray: String,
    /// `asha` stops trials whose metric falls behind at an iteration (a rung); `fifo` runs
    /// every trial to the end.
    #[arg(long, default_value = "fifo", value_parser = ["fifo", "asha"])]
    pub scheduler: String,
    /// `random` (Tune's), or `optuna` (Optuna's TPE through Tune).
    #[arg(long, default_value = "random", value_parser = ["random", "optuna"])]
    pub search: String,
    /// The metrics.csv column to optimize.
    #[arg(long, default_value = "Eval_AverageReturn")]
    pub metric: String,
    #[arg(long, default_value = "max", value_parser = ["max", "min"])]
    pub mode: String,
    /// ASHA's minimum iterations before a trial may be stopped.
    #[arg(long = "grace_period", default_value_t = 1, value_parser = super::hw1::count)]
    pub grace_period: usize,
    /// The search's seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Continue the interrupted tune of this same spec in --output_dir (Tune's restore).
    #[arg(long)]
    pub resume: bool,
    /// The algorithm's flags (run_hw1's by default), after `--`.
    #[arg(last = true, required = true)]
    pub flags: Vec<String>,
}

/// One tuned flag and its distribution.
#[derive(Debug, Clone, serde::Serialize, PartialEq)]
pub struct Param {
    pub name: String,
    pub dist: String,
    pub args: Vec<String>,
}

/// `NAME=DIST:ARGS`, checked against the kind of the setting of `settings` it names.
pub fn parse_param(settings: &'static [Setting], s: &str) -> Result<Param> {
    let expected = "NAME=loguniform:LO,HI, uniform:LO,HI, randint:LO,HI or choice:A,B,...";
    let (name, rest) = s
        .split_once('=')
        .with_context(|| format!("--param '{s}': expected {expected}"))?;
    let Some((name, kind)) = param_kind(settings, name.trim()) else {
        bail!(
            "--param '{s}': '{}' is not a flag mjil tune can vary; those are {}",
            name.trim(),
            super::sweep::param_names(settings)
        );
    };
    let (dist, args) = rest
        .split_once(':')
        .with_context(|| format!("--param '{s}': expected {expected}"))?;
    let args: Vec<String> = args.split(',').map(|a| a.trim().to_string()).collect();
    let dist = dist.trim();
    match (dist, kind) {
        ("choice", _) => {
            if args.iter().any(|a| a.is_empty()) {
                bail!("--param '{s}': an empty choice");
            }
            for a in &args {
                parse_value(name, kind, a).with_context(|| format!("--param '{s}'"))?;
            }
        }
        ("loguniform" | "uniform", Kind::Float) | ("randint", Kind::Int) => {
            let [lo, hi] = args.as_slice() else {
                bail!("--param '{s}': {dist} takes two values, LO,HI");
            };
            let (lo, hi) = (
                parse_value(name, kind, lo).with_context(|| format!("--param '{s}'"))?,
                parse_value(name, kind, hi).with_context(|| format!("--param '{s}'"))?,
            );
            if lo >= hi || (dist == "loguniform" && lo <= 0.0) {
                bail!(
                    "--param '{s}': needs LO < HI{}",
                    if dist == "loguniform" {
                        " and LO > 0"
                    } else {
                        ""
                    }
                );
            }
        }
        ("loguniform" | "uniform" | "randint", _) => bail!(
            "--param '{s}': {name} is {}, so it takes {}",
            match kind {
                Kind::Int => "a whole number",
                Kind::Float => "a number",
                _ => "a name",
            },
            match kind {
                Kind::Int => "randint or choice",
                Kind::Float => "loguniform, uniform or choice",
                _ => "choice",
            }
        ),
        _ => bail!("--param '{s}': unknown distribution '{dist}'; expected {expected}"),
    }
    Ok(Param {
        name: name.to_string(),
        dist: dist.to_string(),
        args,
    })
}

pub fn run(args: &TuneArgs) -> Result<i32> {
    crate::with_algorithm!(args.algorithm.as_str(), A => run_with::<A>(args), other => Err(unknown_algorithm(other)))
}

/// What a tune's flags give, checked before anything is made.
struct Checked<C> {
    params: Vec<Param>,
    names: Vec<String>,
    base: Vec<String>,
    probe: C,
    max_t: usize,
}

/// The flags of `mjil tune` checked without a folder, a file or Ray (the manual's check too).
pub(crate) fn check_args<A: Algorithm>(args: &TuneArgs) -> Result<()> {
    checked::<A>(args).map(|_| ())
}

fn checked<A: Algorithm>(args: &TuneArgs) -> Result<Checked<A::Config>> {
    let params = args
        .param
        .iter()
        .map(|p| parse_param(A::settings(), p))
        .collect::<Result<Vec<_>>>()?;
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.name == p.name) {
            bail!("--param {} is given twice", p.name);
        }
    }
    let flags = expand_aliases(A::settings(), args.flags.iter().cloned());
    let names: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
    let base = without(
        &flags,
        &[names.as_slice(), &["num_threads", "logdir"]].concat(),
    );
    let given = given_flags::<A>(&base)?;
    // A tuned flag is left out of the base flags, so each check takes the other tuned flags at
    // their first value (a tuned n_iter of a DAgger run must not fall back to BC's 1).
    let config = |values: &[(&str, &str)]| -> Result<A::Config> {
        let mut given = given.clone();
        for q in &params {
            let v = values
                .iter()
                .find(|(n, _)| *n == q.name)
                .map_or(q.args[0].as_str(), |(_, v)| *v);
            let s = find(A::settings(), &q.name).expect("a tunable setting");
            let v = (s.parse)(v).map_err(|e| anyhow::anyhow!("--param {}: {v}: {e}", q.name))?;
            given.insert(q.name.clone(), v);
        }
        Ok(from_given(A::settings(), &given)?)
    };
    let probe = config(&[])?;
    A::validate(&probe)?;
    // Every end of every range and every choice must make a valid run; ASHA's `max_t` is the
    // most rows any of them logs.
    let mut max_t = A::iterations(&probe);
    for p in &params {
        for v in &p.args {
            let cfg = config(&[(p.name.as_str(), v.as_str())])?;
            A::validate(&cfg).with_context(|| format!("--param {}: the value {v}", p.name))?;
            max_t = max_t.max(A::iterations(&cfg));
        }
    }
    if !args.metric.is_empty() && !A::columns().contains(&args.metric.as_str()) {
        bail!(
            "--metric {}: not a metrics.csv column; those are {}",
            args.metric,
            A::columns().join(", ")
        );
    }
    Ok(Checked {
        names: names.iter().map(|n| n.to_string()).collect(),
        params,
        base,
        probe,
        max_t,
    })
}

fn run_with<A: Algorithm>(args: &TuneArgs) -> Result<i32> {
    let Checked {
        params,
        names,
        base,
        mut probe,
        max_t,
    } = checked::<A>(args)?;
    A::resolve_paths(&mut probe)?;
    let inputs = A::shipped_files(&probe);
    // The trials' config: the tuned settings are Tune's to give; each trial one thread.
    let mut trial = serde_json::to_value(&probe)?;
    trial["num_threads"] = 1.into();
    if let Value::Object(m) = &mut trial {
        for n in &names {
            m.remove(n);
        }
    }
    let mut spec = serde_json::json!({
        "params": params, "num_samples": args.num_samples, "scheduler": args.scheduler,
        "search": args.search, "metric": args.metric, "mode": args.mode,
        "grace_period": args.grace_period, "seed": args.seed, "flags": base,
    });
    // run_hw1's tunes keep the spec they had before other algorithms could be tuned.
    if A::NAME != "hw1" {
        spec["algorithm"] = A::NAME.into();
    }
    let dir = tune_dir(
        args.resume,
        A::place(&probe).output_dir,
        A::env_name(&probe),
        &spec,
    )?;
    // Ray's storage takes an absolute path or a URI: a relative one (the default `data`) is
    // an empty URI scheme to pyarrow.
    let dir = std::path::absolute(&dir).with_context(|| format!("{}", dir.display()))?;
    // One tune at a time in a folder: a second is refused, naming the first.
    let _lock = crate::folder::lock_folder(&dir)?;
    println!("tune {}: {} trials", dir.display(), args.num_samples);
    let driver = serde_json::json!({
        "address": args.ray, "wheel": super::ray::wheel()?, "dir": dir,
        "algorithm": A::NAME, "config": trial,
        "inputs": inputs, "params": params, "num_samples": args.num_samples,
        "scheduler": args.scheduler, "search": args.search, "metric": args.metric,
        "mode": args.mode, "grace_period": args.grace_period, "seed": args.seed,
        "max_t": max_t, "n_iter": A::iterations(&probe),
        "resume": args.resume,
    });
    let code = super::ray::driver("tune", &driver, &dir.join(".tune_driver.json"))?;
    if code == 130 || !dir.join("tune.csv").is_file() {
        eprintln!(
            "tune stopped (exit code {code}); `mjil tune --resume` with the same flags continues it"
        );
        return Ok(if code == 130 { 130 } else { 2 });
    }
    figure(&dir, &args.metric)?;
    println!("wrote {}/tune.csv, tune.png", dir.display());
    Ok(if code == 0 { 0 } else { 2 })
}

/// The tune's folder: with `resume`, the newest one of this spec in `--output_dir`; else a
/// new one (made exclusively) holding `tune.json`.
fn tune_dir(
    resume: bool,
    output_dir: &Path,
    env_name: &str,
    spec: &serde_json::Value,
) -> Result<PathBuf> {
    std::fs::create_dir_all(output_dir)
        .with_context(|| format!("creating {}", output_dir.display()))?;
    let dir = if resume {
        // The newest, when there are several.
        folders_with_spec(output_dir, "tune_", "tune.json", spec)
            .pop()
            .with_context(|| {
                format!(
                    "--resume: no tune of this spec in {} (its tune.json must match)",
                    output_dir.display()
                )
            })?
    } else {
        let name = format!(
            "tune_{env_name}_{}",
            chrono::Local::now().format("%d-%m-%Y_%H-%M-%S")
        );
        let dir = create_dir_exclusive(output_dir, &name)?;
        write_atomic(
            &dir.join("tune.json"),
            (serde_json::to_string_pretty(spec)? + "\n").as_bytes(),
        )?;
        dir
    };
    Ok(dir)
}

/// A trial of `tune.csv` that has a log folder: its legend and folder.
#[derive(Debug, PartialEq)]
struct TunedRun {
    name: String,
    logdir: PathBuf,
}

/// The trials of `tune.csv` in its order (best first), read as CSV (a sampled value may be
/// quoted: a `dagger_beta_schedule` choice holds commas). The tuned flags are the columns
/// between `trial` and `iterations`.
fn read_tune_csv(path: &Path) -> Result<Vec<TunedRun>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = reader
        .headers()
        .with_context(|| format!("reading {}", path.display()))?
        .clone();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(trial), Some(logdir), Some(iters)) = (col("trial"), col("logdir"), col("iterations"))
    else {
        bail!(
            "{} has no trial, iterations and logdir columns",
            path.display()
        );
    };
    let mut runs = Vec::new();
    for record in reader.records() {
        let cells = record.with_context(|| format!("reading {}", path.display()))?;
        let (Some(t), Some(l)) = (cells.get(trial), cells.get(logdir)) else {
            continue;
        };
        let flags: Vec<String> = (trial + 1..iters)
            .filter_map(|i| Some(format!("{} {}", header.get(i)?, short(cells.get(i)?))))
            .collect();
        runs.push(TunedRun {
            name: format!("{t}: {}", flags.join(", ")),
            logdir: PathBuf::from(l),
        });
    }
    Ok(runs)
}

/// `tune.png`: the metric over iterations of the (up to) five best trials, by tune.csv.
fn figure(dir: &Path, metric: &str) -> Result<()> {
    let (names, runs): (Vec<String>, Vec<PathBuf>) = read_tune_csv(&dir.join("tune.csv"))?
        .into_iter()
        .filter(|r| r.logdir.join("metrics.csv").is_file())
        .take(5)
        .map(|r| (r.name, r.logdir))
        .unzip();
    if runs.is_empty() {
        return Ok(());
    }
    let args = PlotCli::try_parse_from(
        [
            "plot".to_string(),
            "-o".into(),
            dir.join("tune.png").display().to_string(),
        ]
        .into_iter()
        .chain(["-d".into(), metric.to_string(), "-t".into()])
        .chain([format!("The {} best trials by {metric}", runs.len())])
        .chain(["-n".to_string()])
        .chain(names)
        .chain(["-i".to_string()])
        .chain(runs.iter().map(|r| r.display().to_string())),
    )?;
    super::plot::run(&args.plot)
}

/// `mjil plot`'s flags as a command line of their own.
#[derive(Debug, Parser)]
struct PlotCli {
    #[command(flatten)]
    plot: super::plot::PlotArgs,
}

/// A sampled value for a legend: a float to 3 significant digits (4.43e-3), else as written.
fn short(v: &str) -> String {
    match v.parse::<f64>() {
        Ok(x) if v.contains('.') || v.contains('e') => format!("{x:.2e}"),
        _ => v.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tune_csv_is_read_as_csv_with_quoted_choices() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tune.csv");
        std::fs::write(
            &path,
            "trial,dagger_beta_schedule,learning_rate,iterations,Eval_AverageReturn,status,why,logdir\n\
             t1,\"exponential:0.5,0.9\",0.001,3,12.5,completed,,/runs/t1\n\
             t2,linear:4,0.0004,1,3.5,stopped early,\"asha stopped it, after 1\",/runs/t2\n",
        )
        .unwrap();
        let runs = read_tune_csv(&path).unwrap();
        assert_eq!(
            runs,
            [
                TunedRun {
                    name: "t1: dagger_beta_schedule exponential:0.5,0.9, learning_rate 1.00e-3"
                        .into(),
                    logdir: "/runs/t1".into()
                },
                TunedRun {
                    name: "t2: dagger_beta_schedule linear:4, learning_rate 4.00e-4".into(),
                    logdir: "/runs/t2".into()
                },
            ]
        );
    }
}
