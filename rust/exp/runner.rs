//! An experiment's run for any `Algorithm`: the config from what was given (or from a stopped
//! run's params.json), its log folder (made exclusively, after every input is read), the
//! params.json, stop requests, the observer and the closing summary. The command line,
//! Python and Ray tasks are thin mappings onto `configure` and `run`.
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use serde_json::{Map, Value};

use super::algorithm::{Algorithm, Observer, RunDir, RunSummary};
use super::setting::{self, Setting};
use super::signals::Signals;
use crate::error::{Error, Result};
use crate::folder::{Folder, lock_folder};
use crate::log::console;
use crate::outputs::create_dir_exclusive;

/// Where a run's stop request comes from.
pub enum Stop {
    /// The process's Ctrl-C and SIGTERM (the command line).
    Signals,
    /// A flag the caller sets (the Python package, which keeps Python's own signal handling).
    Flag(Arc<AtomicBool>),
}

/// How a run ended: the exit code the command line gives, and the log folder once made.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub code: i32,
    pub logdir: Option<PathBuf>,
    pub interrupted: bool,
}

/// The config of the settings `given` (by name, already typed or as text): with `resume`
/// given, the stopped run's own config from its params.json, where a setting given as well
/// must equal the recorded one unless a resume may change it.
pub fn configure<A: Algorithm>(given: &Map<String, Value>) -> Result<A::Config> {
    let settings = A::settings();
    let resume = match given.get("resume") {
        Some(v) if !v.is_null() => {
            let v = (setting::find(settings, "resume")
                .expect("a resume setting")
                .coerce)(v.clone())
            .map_err(|message| Error::Config {
                name: "resume".into(),
                message,
            })?;
            PathBuf::from(v.as_str().unwrap_or_default())
        }
        _ => {
            let mut cfg = setting::from_given::<A::Config>(settings, given)?;
            A::validate(&cfg)?;
            A::resolve_paths(&mut cfg)?;
            return Ok(cfg);
        }
    };
    let record = read_record::<A>(&resume)?;
    // A value of the wrong type in the record: the file is named, not only the setting.
    let before: A::Config = setting::from_record(settings, &record).map_err(|e| Error::Config {
        name: "resume".into(),
        message: format!("{}: {e}", resume.join("params.json").display()),
    })?;
    let mut merged = record.clone();
    for (name, v) in given {
        let s = setting::find(settings, name).ok_or_else(|| Error::UnknownSetting {
            name: name.clone(),
            known: names(settings),
        })?;
        let v = (s.coerce)(v.clone()).map_err(|message| Error::Config {
            name: s.name.into(),
            message,
        })?;
        merged.insert(s.name.to_string(), v);
    }
    let mut cfg: A::Config = setting::from_record(settings, &merged)?;
    A::set_resume(&mut cfg, resume.clone());
    A::validate(&cfg)?;
    A::resolve_paths(&mut cfg)?;
    check_same(settings, &A::record(&before), &A::record(&cfg), &resume)?;
    Ok(cfg)
}

fn names(settings: &[Setting]) -> String {
    settings
        .iter()
        .map(|s| s.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// params.json's `args` in a stopped run's folder: a run of algorithm `A` (a folder another
/// algorithm made names the command that continues it), every setting one `A` has.
fn read_record<A: Algorithm>(logdir: &Path) -> Result<Map<String, Value>> {
    let path = logdir.join("params.json");
    let bad = |message: String| Error::Config {
        name: "resume".into(),
        message: format!("{}: {message}", path.display()),
    };
    // The folder's own file: a link planted at its name is refused unread.
    let text = Folder::open(logdir)
        .and_then(|run| run.read("params.json", 1 << 20))
        .map_err(|e| bad(format!("cannot be read ({e})")))?
        .ok_or_else(|| {
            bad(
                "no such file: the run stopped before it wrote its settings, so nothing of it \
                 was trained; remove the folder and start the run again"
                    .into(),
            )
        })?;
    let params: Value =
        serde_json::from_slice(&text).map_err(|e| bad(format!("is not JSON ({e})")))?;
    // Folders made before params.json named the algorithm are run_hw1's.
    let made_by = params
        .get("algorithm")
        .and_then(Value::as_str)
        .unwrap_or("hw1");
    if made_by != A::NAME {
        let command = crate::with_algorithm!(made_by, B => B::command(), other => other);
        return Err(bad(format!(
            "records a run of {made_by}, not of {}: continue it with {command} --resume {}",
            A::NAME,
            logdir.display()
        )));
    }
    let args = params
        .get("args")
        .and_then(|a| a.as_object())
        .cloned()
        .ok_or_else(|| bad("has no \"args\" object".into()))?;
    let known = A::settings();
    if let Some(k) = args
        .keys()
        .find(|k| !known.iter().any(|s| s.name == k.as_str()))
    {
        return Err(bad(format!(
            "records a setting '{k}' that {} does not have; settings: {}",
            A::command(),
            names(known)
        )));
    }
    Ok(args)
}

/// A resumed run's settings must be the recorded ones, but for those a resume may change.
fn check_same(settings: &[Setting], before: &Value, now: &Value, logdir: &Path) -> Result<()> {
    let differ: Vec<String> = settings
        .iter()
        .filter(|s| !s.meta.resume_may_change)
        .filter(|s| before.get(s.name) != now.get(s.name))
        .map(|s| {
            let show = |v: &Value| v.get(s.name).cloned().unwrap_or(Value::Null).to_string();
            format!(
                "--{} (the run had {}, now {})",
                s.name,
                show(before),
                show(now)
            )
        })
        .collect();
    if differ.is_empty() {
        return Ok(());
    }
    Err(Error::Config {
        name: "resume".into(),
        message: format!(
            "{} was run with other flags: {}; resume with the run's own flags (or --resume \
             alone)",
            logdir.display(),
            differ.join(", ")
        ),
    })
}

fn versions() -> Value {
    let py = mjil_bindings::python::python_info().ok();
    serde_json::json!({
        "mjil": env!("CARGO_PKG_VERSION"),
        "git_commit": env!("MJIL_GIT_COMMIT"),
        "mujoco": mjil_bindings::mujoco::library_version_string(),
        "gymnasium": py.as_ref().map(|p| p.gymnasium.clone()),
        "numpy": py.as_ref().map(|p| p.numpy.clone()),
        "python": py.as_ref().map(|p| p.python.clone()),
    })
}

/// Writes `params.json` into the run's folder (atomically): the algorithm (`Algorithm::NAME`),
/// the config, the versions, the git commit. It is enough to rerun the run or to resume it.
pub fn write_params<A: Algorithm>(cfg: &A::Config, run: &Folder) -> Result<()> {
    let params = serde_json::json!({
        "algorithm": A::NAME,
        "args": A::record(cfg),
        "logdir": run.path(),
        "versions": versions(),
    });
    let text = serde_json::to_string_pretty(&params).expect("JSON values serialize") + "\n";
    run.write("params.json", text.as_bytes())
}

/// The run's folder: the stopped run's, exactly `logdir` (made, and it must be new), or a
/// new one in `output_dir`.
fn make_logdir<A: Algorithm>(cfg: &A::Config) -> Result<PathBuf> {
    let place = A::place(cfg);
    if let Some(dir) = place.resume {
        return Ok(dir.to_path_buf());
    }
    let Some(dir) = place.logdir else {
        let out = place.output_dir;
        // Something other than a folder at --output_dir's name (a file, a device) cannot
        // hold run folders: say so by the setting's name.
        if let Some(m) = std::fs::metadata(out).ok().filter(|m| !m.is_dir()) {
            return Err(Error::Config {
                name: "output_dir".into(),
                message: format!(
                    "{}: is a {}, not a folder to put run folders in",
                    out.display(),
                    if m.file_type().is_file() {
                        "file"
                    } else {
                        "special file"
                    }
                ),
            });
        }
        return create_dir_exclusive(out, &A::folder_name(cfg));
    };
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
    }
    std::fs::create_dir(dir).map_err(|e| Error::Config {
        name: "logdir".into(),
        message: format!(
            "{}: must be a folder that does not exist yet ({e})",
            dir.display()
        ),
    })?;
    Ok(dir.to_path_buf())
}

/// Removes a new log folder whose run failed before logging an iteration (a missing video
/// dependency at iteration 0, say): it holds nothing but the run's own set-up, and a folder
/// per failed attempt would only mislead. A folder with a logged row is kept.
fn discard_if_no_iteration(logdir: &Path) {
    let rows = std::fs::read_to_string(logdir.join("metrics.csv")).map_or(0, |t| t.lines().count());
    if rows <= 1 {
        let _ = std::fs::remove_dir_all(logdir);
    }
}

/// Runs `cfg` (from `configure`): every input read and checked before its folder exists (bad
/// input leaves nothing behind, and a signal meanwhile ends the process at once), then the
/// folder, params.json and the algorithm's training, telling `observer` each logged row.
pub fn run<A: Algorithm>(
    cfg: &A::Config,
    stop: Stop,
    observer: Option<Observer<'_>>,
) -> Result<Outcome> {
    let (signals, stop) = match stop {
        Stop::Signals => {
            let s = Signals::install()?;
            let stop = s.stop.clone();
            (Some(s), stop)
        }
        Stop::Flag(stop) => (None, stop),
    };
    let (inputs, notes) = A::load(cfg)?;
    for line in notes {
        eprintln!("{line}");
    }
    let resume = A::place(cfg).resume.is_some();
    let logdir = make_logdir::<A>(cfg)?;
    // Held open and locked until the run returns: a second run on this folder (a resume
    // started twice, or while the run itself goes on) is refused instead of writing beside
    // it, and the run's files are named through it.
    let folder = lock_folder(&logdir)?;
    if let Some(s) = &signals {
        s.outputs_started();
    }
    if !resume {
        write_params::<A>(cfg, &folder)?;
    }
    console::line(&format!(
        "########################\nlogging outputs to  {}\n########################",
        logdir.display()
    ));
    let dir = RunDir {
        logdir: logdir.clone(),
        folder: std::sync::Arc::new(folder),
        resume,
        verbose: true,
    };
    let summary = match A::train(cfg, inputs, &dir, &stop, observer) {
        Ok(summary) => summary,
        Err(e) => {
            if !resume {
                discard_if_no_iteration(&logdir);
            }
            return Err(diverged::<A>(cfg, e));
        }
    };
    let code = close(&summary, signals.as_ref(), &logdir, A::command());
    Ok(Outcome {
        code,
        logdir: Some(logdir),
        interrupted: summary.interrupted,
    })
}

/// A policy whose action became non-finite: training diverged, which the settings the run
/// changed from their defaults (a weight of 1e308, a learning rate of 10) usually explain;
/// said by name.
fn diverged<A: Algorithm>(cfg: &A::Config, e: Error) -> Error {
    if !matches!(e, Error::NonFiniteAction { .. }) {
        return e;
    }
    let record = A::record(cfg);
    // The real-valued ones (rates, weights, discounts, temperatures) scale the updates;
    // counts (steps, sizes) do not make numbers overflow.
    let changed: Vec<String> = A::settings()
        .iter()
        .filter_map(|s| {
            let v = record.get(s.name)?;
            (v.is_f64() && *v != (s.default)()).then(|| format!("--{} {v}", s.name))
        })
        .collect();
    let settings = if changed.is_empty() {
        "none of its rates and weights differ from their defaults".to_string()
    } else {
        format!(
            "the rates and weights this run changed: {}",
            changed.join(", ")
        )
    };
    Error::Config {
        name: "training".into(),
        message: format!(
            "diverged ({e}): its networks' outputs are no longer numbers; {settings}; a \
             smaller value of the one raised is the usual cure"
        ),
    }
}

/// The closing lines (where the time went; how to continue a stopped run) and the exit code.
fn close(summary: &RunSummary, signals: Option<&Signals>, logdir: &Path, command: &str) -> i32 {
    // Both are CPU time (the stepping threads' and the process's), so the share is <= 100%.
    let cpu = cpu_time::ProcessTime::now().as_duration().as_secs_f64();
    let share = summary.physics_seconds / cpu;
    console::line(&format!(
        "MuJoCo stepping: {:.2} s of {:.2} s process CPU time ({:.1}%); outside it: {:.1}%",
        summary.physics_seconds,
        cpu,
        100.0 * share,
        100.0 * (1.0 - share)
    ));
    if console::closed() {
        // `run_hw1 ... | head`: the reader is gone; stop as a closed pipe stops a Unix tool
        // (128 + SIGPIPE), quietly, with every file valid.
        return 141;
    }
    if summary.video_frames > 0 {
        console::line(&format!(
            "video logging: {} frames in {:.1} s wall ({:.1} frames/s, GL probe included; the \
             render workers' CPU time is not in the process time above)",
            summary.video_frames,
            summary.video_seconds,
            summary.video_frames as f64 / summary.video_seconds
        ));
    }
    if !summary.interrupted {
        return 0;
    }
    eprintln!(
        "stopped by {} after {} complete iteration(s); every file in {} is valid; continue \
         it with: {command} --resume {}",
        signals.map_or("a stop request", |s| s.name()),
        summary.iterations_done,
        logdir.display(),
        logdir.display()
    );
    signals.map_or(130, |s| s.exit_code())
}
