//! `mjil sweep`: one setting of an algorithm (run_hw1's BC/DAgger by default, or
//! `--algorithm sac`) over several values and seeds, runs in parallel (each single-threaded,
//! so results match a lone run), resumable; writes sweep.csv, sweep.png and sweep.svg. It
//! reaches the algorithm only through the experiment core's `Algorithm` trait.
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicUsize, Ordering};

use serde_json::{Map, Value};

use super::experiment::expand_aliases;
pub use super::sweep_figure::{FigureOptions, redraw};
use crate::algorithms::ALGORITHMS;
use crate::exp::runner::write_params;
use crate::exp::{Algorithm, RunDir, Setting, Signals};
use crate::log::read_metrics_csv;
use crate::outputs::{create_dir_exclusive, write_atomic};

pub use crate::exp::SweepKind as Kind;

/// The settings a sweep (and a tune) may vary, in the declaration's order.
pub fn params(settings: &'static [Setting]) -> impl Iterator<Item = &'static Setting> {
    settings.iter().filter(|s| s.meta.sweep)
}

/// The setting a `--param` names, by its name or an alias (run_hw1's `lr`, `n`).
pub fn param_kind(settings: &'static [Setting], name: &str) -> Option<(&'static str, Kind)> {
    crate::exp::setting::find(settings, name)
        .filter(|s| s.meta.sweep)
        .and_then(|s| Some((s.name, s.sweep_kind?)))
}

/// The names a sweep may vary, for messages.
pub fn param_names(settings: &'static [Setting]) -> String {
    params(settings)
        .map(|s| s.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The algorithm named by `--algorithm`, or an error listing them.
pub(crate) fn unknown_algorithm(name: &str) -> anyhow::Error {
    anyhow::anyhow!(
        "unknown algorithm '{name}'; mjil has {} (hw1 is run_hw1's BC and DAgger)",
        ALGORITHMS.join(", ")
    )
}

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The algorithm whose runs the sweep makes: hw1 (run_hw1's BC and DAgger), sac, sqil,
    /// iqlearn or dac.
    #[arg(long, default_value = "hw1")]
    pub algorithm: String,
    /// The setting to vary, e.g. learning_rate.
    #[arg(long)]
    pub param: String,
    /// Comma-separated values (';'-separated for --param dagger_beta_schedule, whose values
    /// hold commas: "constant:0;exponential:1,0.9;linear:5").
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        allow_hyphen_values = true
    )]
    pub values: Vec<String>,
    /// Comma-separated seeds.
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub seeds: Vec<u64>,
    /// Runs at once (default: the cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The figure's title (default: what was swept, on which env, by which method).
    #[arg(long)]
    pub title: Option<String>,
    /// The figure's x label, in place of the default.
    #[arg(long = "x_label_name")]
    pub x_label_name: Option<String>,
    /// The figure's y label, in place of the default.
    #[arg(long = "y_label_name")]
    pub y_label_name: Option<String>,
    /// Run on Ray: `auto` (the cluster this machine belongs to), `local` (start one here) or
    /// a cluster's address (`10.0.0.1:6379`). Each run is a task of one CPU; the log folders
    /// come back to this machine's sweep folder.
    #[arg(long, conflicts_with = "jobs")]
    pub ray: Option<String>,
    /// The algorithm's flags (run_hw1's by default), after `--`.
    #[arg(last = true, required = true)]
    pub flags: Vec<String>,
}

/// Drops `--name v`, `--name=v` (and flag-only `--name`) from `flags`.
pub(crate) fn without(flags: &[String], names: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < flags.len() {
        let f = &flags[i];
        let hit = names
            .iter()
            .find(|n| f == &format!("--{n}") || f.starts_with(&format!("--{n}=")));
        match hit {
            Some(n) if f == &format!("--{n}") => i += 2,
            Some(_) => i += 1,
            None => {
                out.push(f.clone());
                i += 1;
            }
        }
    }
    out
}

pub(crate) struct Job<C> {
    pub(crate) value: String,
    pub(crate) seed: u64,
    pub(crate) config: C,
    pub(crate) logdir: PathBuf,
}

/// A value's position on the figure's x axis: the number, or a choice's index.
pub fn parse_value(param: &str, kind: Kind, v: &str) -> Result<f64> {
    if kind == Kind::Text {
        // A category: its place is its position among the values (`value_positions`).
        return Ok(f64::NAN);
    }
    if let Kind::Choice(names) = kind {
        return names
            .iter()
            .position(|n| *n == v.trim())
            .map(|i| i as f64)
            .with_context(|| {
                format!(
                    "--values: '{v}' is not one of {} (for --{param})",
                    names.join(", ")
                )
            });
    }
    let x: f64 = v
        .trim()
        .parse()
        .with_context(|| format!("--values: '{v}' is not a number (for --{param})"))?;
    if kind == Kind::Int && x.fract() != 0.0 {
        bail!("--values: '{v}' is not a whole number, which --{param} needs");
    }
    Ok(x)
}

/// Each value's position on the x axis: the number, a choice's index, or (free text) its
/// place among `values`.
pub fn value_positions(param: &str, kind: Kind, values: &[String]) -> Result<Vec<f64>> {
    values
        .iter()
        .enumerate()
        .map(|(i, v)| match kind {
            Kind::Text => Ok(i as f64),
            _ => parse_value(param, kind, v),
        })
        .collect()
}

/// The swept values as given: split on ',' (by clap), or on ';' for free text.
pub(crate) fn split_values(kind: Kind, values: &[String]) -> Vec<String> {
    match kind {
        Kind::Text => values
            .join(",")
            .split(';')
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty())
            .collect(),
        _ => values.to_vec(),
    }
}

/// Rejects a value or seed given twice: the runs would share a folder and sweep.csv would
/// count one run twice.
fn check_unique(xs: &[f64], values: &[String], seeds: &[u64]) -> Result<()> {
    for (i, x) in xs.iter().enumerate() {
        if let Some(j) = xs[..i].iter().position(|y| y == x) {
            bail!(
                "--values: '{}' and '{}' are the same value; give each value once",
                values[j].trim(),
                values[i].trim()
            );
        }
    }
    for (i, s) in seeds.iter().enumerate() {
        if seeds[..i].contains(s) {
            bail!("--seeds: {s} is given twice; give each seed once");
        }
    }
    Ok(())
}

/// A handle on the folder `dir` to lock it with (flock on the folder itself: no lock file
/// is left in `data/`); the lock is held until the handle is dropped.
pub(crate) fn lock_handle(dir: &Path) -> Result<std::fs::File> {
    std::fs::File::open(dir).with_context(|| format!("opening {} to lock it", dir.display()))
}

/// The folders in `output_dir` named `<prefix>...` whose `spec_file` (sweep.json, tune.json)
/// holds `spec`, oldest first (by that file's time: it is written once, when the folder is made).
pub(crate) fn folders_with_spec(
    output_dir: &Path,
    prefix: &str,
    spec_file: &str,
    spec: &serde_json::Value,
) -> Vec<PathBuf> {
    let Ok(rd) = std::fs::read_dir(output_dir) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = rd
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
                && std::fs::read_to_string(p.join(spec_file))
                    .ok()
                    .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
                    .as_ref()
                    == Some(spec)
        })
        .collect();
    found.sort_by_key(|p| {
        std::fs::metadata(p.join(spec_file))
            .and_then(|m| m.modified())
            .ok()
    });
    found
}

/// The sweep folder for this spec: the one an earlier identical sweep made (to resume it), or
/// a new one made exclusively. Chosen under a lock on `output_dir`, so two identical sweeps
/// started together find the same folder instead of making two.
fn sweep_dir(output_dir: &Path, prefix: &str, spec: &serde_json::Value) -> Result<PathBuf> {
    std::fs::create_dir_all(output_dir)
        .with_context(|| format!("creating {}", output_dir.display()))?;
    let guard = lock_handle(output_dir)?;
    guard
        .lock()
        .with_context(|| format!("locking {}", output_dir.display()))?;
    if let Some(dir) = folders_with_spec(output_dir, prefix, "sweep.json", spec).first() {
        return Ok(dir.clone());
    }
    let name = format!(
        "{prefix}{}",
        chrono::Local::now().format("%d-%m-%Y_%H-%M-%S")
    );
    let dir = create_dir_exclusive(output_dir, &name)?;
    write_atomic(
        &dir.join("sweep.json"),
        (serde_json::to_string_pretty(spec)? + "\n").as_bytes(),
    )?;
    Ok(dir)
}

/// The settings of `A` in the flags after `--`.
pub(crate) fn given_flags<A: Algorithm>(flags: &[String]) -> Result<Map<String, Value>> {
    let argv = std::iter::once(A::command().to_string()).chain(flags.iter().cloned());
    super::experiment::parse(super::experiment::command_of::<A>(), A::settings(), argv)
        .map_err(|e| anyhow::anyhow!("{} flags after --: {e}", A::command()))
}

/// Every run of the sweep, its config checked (the files are not looked for yet).
fn plan<A: Algorithm>(
    args: &SweepArgs,
    param: &'static str,
    values: &[String],
    base: &Map<String, Value>,
) -> Result<Vec<Job<A::Config>>> {
    let setting = crate::exp::setting::find(A::settings(), param).expect("a setting");
    let mut jobs = Vec::new();
    for value in values {
        let value = value.trim();
        for &seed in &args.seeds {
            let mut given = base.clone();
            let v =
                (setting.parse)(value).map_err(|e| anyhow::anyhow!("--{param} {value}: {e}"))?;
            given.insert(param.into(), v);
            given.insert("seed".into(), seed.into());
            given.insert("num_threads".into(), 1.into());
            let config: A::Config = crate::exp::setting::from_given(A::settings(), &given)
                .with_context(|| format!("--{param} {value}"))?;
            A::validate(&config).with_context(|| format!("--{param} {value}"))?;
            jobs.push(Job {
                value: value.to_string(),
                seed,
                logdir: PathBuf::from(A::sweep_run_name(&config, param, value, seed)),
                config,
            });
        }
    }
    Ok(jobs)
}

/// Runs the sweep; returns the exit code (130 or 143 when stopped: rerun to finish).
pub fn run(args: &SweepArgs) -> Result<i32> {
    crate::with_algorithm!(args.algorithm.as_str(), A => run_with::<A>(args), other => Err(unknown_algorithm(other)))
}

/// A sweep's runs as its flags give them, every config checked (no file is read, no folder
/// made): the swept setting, its values, the base flags and the runs.
type Planned<C> = (&'static str, Vec<String>, Vec<String>, Vec<Job<C>>);

fn planned<A: Algorithm>(args: &SweepArgs) -> Result<Planned<A::Config>> {
    let Some((param, kind)) = param_kind(A::settings(), &args.param) else {
        bail!(
            "unknown sweep parameter '{}'; {} flags a sweep can vary: {}",
            args.param,
            A::command(),
            param_names(A::settings())
        );
    };
    let values = split_values(kind, &args.values);
    let xs = value_positions(param, kind, &values)?;
    check_unique(&xs, &values, &args.seeds)?;
    if kind == Kind::Text
        && let Some(i) = (0..values.len()).find(|&i| values[..i].contains(&values[i]))
    {
        bail!(
            "--values: '{}' is given twice; give each value once",
            values[i]
        );
    }
    let flags = expand_aliases(A::settings(), args.flags.iter().cloned());
    let base = without(&flags, &[param, "seed", "num_threads"]);
    let given = given_flags::<A>(&base)?;
    // Every run's settings are checked before any folder is made, and every value before
    // the input files are looked for.
    let jobs = plan::<A>(args, param, &values, &given)?;
    Ok((param, values, base, jobs))
}

/// The flags of `mjil sweep` checked without a folder or a file (the manual's check too).
pub(crate) fn check_args<A: Algorithm>(args: &SweepArgs) -> Result<()> {
    planned::<A>(args).map(|_| ())
}

fn run_with<A: Algorithm>(args: &SweepArgs) -> Result<i32> {
    let (param, values, base, mut jobs) = planned::<A>(args)?;
    for note in A::sweep_notes(&jobs[0].config) {
        eprintln!("{note}");
    }
    for job in &mut jobs {
        A::resolve_paths(&mut job.config)?;
    }
    let signals = Signals::install()?;
    // The sweep folder: an earlier one with the same spec is resumed. (run_hw1's sweeps keep
    // the spec they had before other algorithms could be swept.)
    let mut spec =
        serde_json::json!({ "param": param, "values": values, "seeds": args.seeds, "flags": base });
    if A::NAME != "hw1" {
        spec["algorithm"] = A::NAME.into();
    }
    let probe = &jobs[0].config;
    let dir = sweep_dir(
        A::place(probe).output_dir,
        &format!("sweep_{param}_{}_", A::env_name(probe)),
        &spec,
    )?;
    // One sweep at a time in a folder: a second identical one waits, then finds the first's
    // runs done and does not redo them.
    let lock = lock_handle(&dir)?;
    if lock.try_lock().is_err() {
        println!(
            "{} is running this sweep in {}; waiting for it to finish (Ctrl-C to leave it)",
            crate::folder::folder_holder(&dir),
            dir.display()
        );
        lock.lock()
            .with_context(|| format!("locking {}", dir.display()))?;
    }
    signals.outputs_started();
    for job in &mut jobs {
        job.logdir = dir.join(&job.logdir);
    }
    let todo: Vec<&Job<A::Config>> = jobs
        .iter()
        .filter(|j| !j.logdir.join("done").is_file())
        .collect();
    println!(
        "sweep {}: {} runs, {} already done, {} to run",
        dir.display(),
        jobs.len(),
        jobs.len() - todo.len(),
        todo.len()
    );
    let code = match &args.ray {
        Some(address) => super::ray::run_sweep::<A>(address, &dir, &todo)?,
        None => run_local::<A>(args, &todo, &signals)?,
    };
    if code != 0 {
        if args.ray.is_some() {
            eprintln!(
                "sweep on Ray ended with exit code {code}; rerun the same command to finish it \
                 (finished runs are kept)"
            );
            return Ok(if code == 130 { 130 } else { 2 });
        }
        eprintln!(
            "sweep stopped by {}; rerun the same command to finish it (finished runs are kept)",
            signals.name()
        );
        return Ok(code);
    }
    write_outputs::<A>(&dir, param, &jobs, args)?;
    Ok(0)
}

/// The runs on this machine's cores, each single-threaded; the exit code (0, or the
/// signal's when stopped).
fn run_local<A: Algorithm>(
    args: &SweepArgs,
    todo: &[&Job<A::Config>],
    signals: &Signals,
) -> Result<i32> {
    let threads = args
        .jobs
        .unwrap_or_else(super::expert::default_threads)
        .max(1);
    let pb = ProgressBar::new(todo.len() as u64);
    pb.set_style(
        ProgressStyle::with_template("sweep [{bar:30}] {pos}/{len} runs {elapsed}")
            .expect("template")
            .progress_chars("=> "),
    );
    let stop = &signals.stop;
    let (next, finished) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let running = AtomicUsize::new(0);
    // One plain thread per core, each taking the next run when its own is done: never a rayon
    // pool, whose workers take up queued runs while they wait on a run's inner pool, which
    // would start every run at once, interleaved on the cores (and each run's TimeSinceStart
    // would count the others' time).
    let one = |job: &Job<A::Config>| -> Result<bool> {
        // The runs' notes were the user's to read once, before the sweep.
        let (inputs, _notes) = A::load(&job.config)?;
        // A folder without `done` is what an interrupted run left: start it afresh.
        // The sweep lock makes sure no other sweep is writing into it.
        if job.logdir.exists() {
            std::fs::remove_dir_all(&job.logdir)
                .with_context(|| format!("removing {}", job.logdir.display()))?;
        }
        std::fs::create_dir(&job.logdir)
            .with_context(|| format!("creating {}", job.logdir.display()))?;
        let folder = crate::folder::Folder::open(&job.logdir)?;
        write_params::<A>(&job.config, &folder)?;
        let dir = RunDir {
            logdir: job.logdir.clone(),
            folder: std::sync::Arc::new(folder),
            resume: false,
            verbose: false,
        };
        let summary = A::train(&job.config, inputs, &dir, stop, None)?;
        if summary.interrupted {
            return Ok(false);
        }
        dir.folder.write("done", b"")?;
        // A line per finished run, with the counts (as a Ray sweep prints them).
        let done = finished.fetch_add(1, Ordering::SeqCst) + 1;
        let ret = summary
            .last_metrics
            .iter()
            .flatten()
            .find(|(k, _)| *k == "Eval_AverageReturn")
            .map_or(f64::NAN, |&(_, v)| v);
        let others = running.load(Ordering::SeqCst) - 1;
        let pending = todo.len().saturating_sub(next.load(Ordering::SeqCst));
        pb.suspend(|| {
            println!(
                "done {}: Eval_AverageReturn {ret:.1} ({done} done, {others} running, {pending} \
                 pending, {threads} at a time)",
                job.logdir.file_name().unwrap_or_default().to_string_lossy(),
            )
        });
        pb.inc(1);
        Ok(true)
    };
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..threads.min(todo.len()) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(job) = todo.get(i) else { break };
                    running.fetch_add(1, Ordering::SeqCst);
                    let r = one(job);
                    running.fetch_sub(1, Ordering::SeqCst);
                    let failed = !matches!(r, Ok(true));
                    results.lock().expect("no panic holds it").push(r);
                    if failed {
                        break;
                    }
                }
            });
        }
    });
    let results = results.into_inner().expect("no panic holds it");
    pb.finish_and_clear();
    let mut interrupted = false;
    for r in results {
        interrupted |= !r?;
    }
    Ok(if interrupted { signals.exit_code() } else { 0 })
}

/// sweep.csv (value, seed, the last row of each run's metrics) and the sweep figures.
fn write_outputs<A: Algorithm>(
    dir: &Path,
    param: &str,
    jobs: &[Job<A::Config>],
    args: &SweepArgs,
) -> Result<()> {
    let columns = A::columns();
    let header: Vec<&str> = [param, "seed"]
        .into_iter()
        .chain(columns.iter().copied())
        .collect();
    let mut rows = Vec::new();
    for job in jobs {
        let (header, metrics) = read_metrics_csv(&job.logdir.join("metrics.csv"))?;
        let last = metrics
            .last()
            .with_context(|| format!("{}: metrics.csv has no rows", job.logdir.display()))?;
        let get = |c: &str| {
            header
                .iter()
                .position(|h| h == c)
                .map_or(f64::NAN, |i| last[i])
        };
        let mut row = vec![job.value.clone(), job.seed.to_string()];
        row.extend(columns.iter().map(|c| format!("{:?}", get(c))));
        rows.push(row);
    }
    let csv = crate::log::csv_file::table_bytes(&header, &rows);
    write_atomic(&dir.join("sweep.csv"), &csv)?;
    let opts = FigureOptions {
        title: args.title.clone(),
        x_label_name: args.x_label_name.clone(),
        y_label_name: args.y_label_name.clone(),
        metric: None,
        size: crate::log::FigSize::default(),
    };
    // The figure's texts stay with the sweep, for `mjil plot SWEEPDIR` (beside sweep.json,
    // which is the spec a rerun matches and must not change with a title).
    write_atomic(
        &dir.join(super::sweep_figure::FIGURE_FILE),
        (serde_json::to_string_pretty(&opts.texts())? + "\n").as_bytes(),
    )?;
    for name in ["sweep.png", "sweep.svg"] {
        redraw(dir, &opts, &dir.join(name))?;
    }
    println!("wrote {}/sweep.csv, sweep.png, sweep.svg", dir.display());
    Ok(())
}
