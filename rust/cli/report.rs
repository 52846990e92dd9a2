//! `mjil report`: the homework's table from run or sweep folders — env, method, final eval
//! return mean ± std, eval rollouts, expert return, % of expert — with a caption of what a
//! report must state; Markdown, LaTeX or CSV. `--submission data/` sizes the zip to hand in.
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

use super::runs::{Run, read_run};
use crate::exp::setting::value_text;
use crate::exp::{Report, Setting};
use crate::il::BcDaggerConfig;
use crate::log::value_label;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Markdown,
    Latex,
    Csv,
}

#[derive(Debug, clap::Args)]
pub struct ReportArgs {
    /// Run folders and sweep folders.
    pub logdirs: Vec<PathBuf>,
    #[arg(long, value_enum, default_value = "markdown")]
    pub format: Format,
    /// Size the zip of this folder (the course's rule: under 15 MB without videos) and say
    /// what to drop.
    #[arg(long)]
    pub submission: Option<PathBuf>,
    /// The table of imitation runs from one demonstration in this folder (scripts/imitation):
    /// return and fraction of the demonstrations' at 100k, 250k and 500k env steps.
    #[arg(long)]
    pub imitation: Option<PathBuf>,
}

/// The settings a report states of this kind (`Report::Homework` or `Report::Lab`) for runs
/// of `algorithm` (run_hw1's for one this build does not know), in their declared rank.
fn stated_settings(algorithm: &str, lab: bool) -> Vec<&'static Setting> {
    let mut out: Vec<(u8, &'static Setting)> = algorithm_settings(algorithm)
        .iter()
        .filter_map(|s| match s.meta.report {
            Report::Homework(rank) if !lab => Some((rank, s)),
            Report::Lab(rank) if lab => Some((rank, s)),
            _ => None,
        })
        .collect();
    out.sort_by_key(|(rank, _)| *rank);
    out.into_iter().map(|(_, s)| s).collect()
}

/// Every setting of `algorithm` (run_hw1's for one this build does not know).
fn algorithm_settings(algorithm: &str) -> &'static [Setting] {
    use crate::exp::Algorithm;
    crate::with_algorithm!(algorithm, A => A::settings(), _other => BcDaggerConfig::SETTINGS)
}

/// The homework's settings a report states (an off-policy algorithm's: CleanRL's ranked ones).
fn homework_stated(algorithm: &str) -> Vec<&'static str> {
    stated_settings(algorithm, false)
        .iter()
        .map(|s| s.name)
        .collect()
}

/// mjil's lab settings, with the value a run that did not set them had: a column when they
/// vary, in the caption only when a run changed them from the homework's behaviour.
fn lab_stated(algorithm: &str) -> Vec<(&'static str, String)> {
    stated_settings(algorithm, true)
        .iter()
        .map(|s| {
            let default = match (s.default)() {
                serde_json::Value::Number(n) => value_label(n.as_f64().unwrap_or(f64::NAN)),
                serde_json::Value::Null => s.meta.unset.unwrap_or("?").to_string(),
                other => value_text(&other).unwrap_or_default(),
            };
            (s.name, default)
        })
        .collect()
}

struct Row {
    cells: Vec<String>,
}

/// A run, with the swept flag and its value as the sweep wrote it (None for a lone run).
type Entry = (Option<(String, String)>, Run);

fn pm(mean: f64, std: f64) -> (String, String) {
    (format!("{mean:.1}"), format!("{std:.1}"))
}

/// The flag a run states, as written on the command line (`5e-3`, `l1`, `1000`).
fn stated(run: &Run, name: &str) -> String {
    if name == "ep_len" && run.args.get("ep_len").is_none_or(|v| v.is_null()) {
        // The env's own time limit (Reacher's 50), as the run used it.
        let limit = crate::env::facts(&run.env).map(|f| f.max_episode_steps);
        return limit.unwrap_or(crate::env::MAX_EPISODE_STEPS).to_string();
    }
    if let Some((_, default)) = (lab_stated(&run.algorithm).into_iter()).find(|(f, _)| *f == name)
        && run.args.get(name).is_none_or(|v| v.is_null())
    {
        return default;
    }
    if name == "init_policy" {
        // The policy's folder and file: enough to tell warm starts apart, short in a table.
        let path = PathBuf::from(run.arg_str(name).unwrap_or_default());
        let parts: Vec<String> = path
            .iter()
            .rev()
            .take(2)
            .map(|c| c.to_string_lossy().into_owned())
            .collect();
        return parts.into_iter().rev().collect::<Vec<_>>().join("/");
    }
    match run.arg_f64(name) {
        Some(x) => value_label(x),
        None => run.arg_str(name).unwrap_or_else(|| "?".into()),
    }
}

/// The settings a table states, in its column order: the swept ones first, then the seed,
/// then the rest as declared; `batch_size` only when a run is DAgger's (BC collects nothing).
fn stated_names(runs: &[Entry], lab: &[(&'static str, String)]) -> Vec<&'static str> {
    let any_dagger = runs.iter().any(|(_, r)| r.method() == "DAgger");
    let first = &runs[0].1;
    // run_hw1's batch_size is DAgger's collection; an off-policy algorithm's its minibatch.
    let batch_matters = any_dagger || first.by_env_steps();
    let mut all: Vec<&'static str> = homework_stated(&first.algorithm)
        .into_iter()
        .chain(lab.iter().map(|(f, _)| *f))
        .filter(|f| batch_matters || *f != "batch_size")
        .collect();
    let swept: Vec<&str> = runs
        .iter()
        .filter_map(|(p, _)| p.as_ref().map(|(n, _)| n.as_str()))
        .collect();
    // A swept setting is stated whether or not the report ranks it (IQ-Learn's method_alpha).
    for s in algorithm_settings(&first.algorithm) {
        if swept.contains(&s.name) && !all.contains(&s.name) {
            all.push(s.name);
        }
    }
    let rank = |f: &&str| {
        if swept.contains(f) {
            0
        } else if *f == "seed" {
            1
        } else {
            2
        }
    };
    let mut ordered = all;
    ordered.sort_by_key(rank);
    ordered
}

/// Transitions in a run's expert data file (the size a report states), when it can be read.
fn expert_data_size(run: &Run) -> Option<usize> {
    let file = run.arg_str("expert_data")?;
    let paths = crate::run::load_paths(Path::new(&file)).ok()?;
    let n = run
        .arg_f64("num_expert_trajs")
        .map_or(paths.len(), |n| n as usize);
    Some(paths.iter().take(n).map(|p| p.len()).sum())
}

/// Prints the table (or sizes a submission); returns the exit code.
pub fn run(args: &ReportArgs) -> Result<i32> {
    if let Some(dir) = &args.submission {
        return super::submission::run(dir);
    }
    if let Some(dir) = &args.imitation {
        print!("{}", super::imitation_table::table(dir)?);
        return Ok(0);
    }
    if args.logdirs.is_empty() {
        bail!("no folders: give run folders or sweep folders (or --submission data/)");
    }
    let mut runs: Vec<Entry> = Vec::new();
    for dir in &args.logdirs {
        if dir.join("sweep.csv").is_file() {
            let spec = super::sweep_figure::SweepSpec::read(dir)?;
            let (param, values) = (spec.param, spec.values);
            // Members in the sweep's own order: by value as given, then seed.
            let mut members: Vec<(usize, String, PathBuf)> = Vec::new();
            for e in std::fs::read_dir(dir)?.flatten() {
                let p = e.path();
                if !p.join("done").is_file() {
                    continue;
                }
                let name = e.file_name().to_string_lossy().into_owned();
                let value = name
                    .split_once(&format!("_{param}"))
                    .and_then(|(_, rest)| rest.rsplit_once("_seed"))
                    .map(|(v, _)| v.to_string())
                    .unwrap_or_default();
                let at = values
                    .iter()
                    .position(|v| *v == value)
                    .unwrap_or(usize::MAX);
                members.push((at, name, p));
            }
            members.sort();
            for (at, _, m) in members {
                let value = values.get(at).cloned().unwrap_or_default();
                runs.push((Some((param.clone(), value)), read_run(&m)?));
            }
        } else {
            runs.push((None, read_run(dir)?));
        }
    }
    let (header, rows, caption) = table(&runs);
    print!("{}", render(args.format, &header, &rows, &caption));
    Ok(0)
}

/// The table: one row per run, or per swept value (mean ± sample std over its seeds).
fn table(runs: &[Entry]) -> (Vec<String>, Vec<Row>, String) {
    // Flags that differ between runs get a column; the rest go in the caption.
    let value_of = |(swept, run): &Entry, f: &str| match swept {
        Some((p, v)) if p == f => v.clone(),
        _ => stated(run, f),
    };
    let lab = lab_stated(&runs[0].1.algorithm);
    let names = stated_names(runs, &lab);
    let varying: Vec<&str> = names
        .iter()
        .copied()
        .filter(|f| {
            let first = value_of(&runs[0], f);
            runs.iter().any(|r| value_of(r, f) != first)
        })
        .collect();
    let swept = runs.iter().find_map(|(p, _)| p.clone());
    let groups = group(runs, &varying, &value_of);
    // The expert data each row trained on: a column when it differs between rows.
    let data: Vec<String> = groups
        .iter()
        .map(|(_, e)| expert_data_size(&e[0].1).map_or("?".into(), |n| n.to_string()))
        .collect();
    let data_varies = data.iter().any(|d| *d != data[0]);
    let mut header: Vec<String> = ["env", "method"].map(String::from).to_vec();
    header.extend(varying.iter().map(|f| f.to_string()));
    if data_varies {
        header.push("expert data".into());
    }
    header.extend(
        [
            "Eval return",
            "± std",
            "eval rollouts per run",
            "expert return",
            "% of expert",
        ]
        .map(String::from),
    );
    let rows: Vec<Row> = groups
        .iter()
        .zip(&data)
        .map(|((_, entries), data)| {
            let g: Vec<&Run> = entries.iter().map(|e| &e.1).collect();
            let first = g[0];
            let mut cells = vec![first.env.clone(), first.method().to_string()];
            for f in &varying {
                if *f == "seed" && g.len() > 1 {
                    let seeds: Vec<String> = g.iter().map(|r| stated(r, "seed")).collect();
                    cells.push(seeds.join(","));
                } else {
                    cells.push(value_of(entries[0], f));
                }
            }
            if data_varies {
                cells.push(data.clone());
            }
            let rets: Vec<f64> = g
                .iter()
                .map(|r| r.metrics.last("Eval_AverageReturn"))
                .collect();
            let (mean, std) = if g.len() > 1 {
                let n = rets.len() as f64;
                let m = rets.iter().sum::<f64>() / n;
                let s = (rets.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                (m, s)
            } else {
                (rets[0], first.metrics.last("Eval_StdReturn"))
            };
            let (m, s) = pm(mean, std);
            cells.push(m);
            cells.push(s);
            cells.push(rollouts_per_run(&g));
            let expert = first.expert_return().unwrap_or(f64::NAN);
            // SAC's runs imitate no one: no expert return, no share.
            cells.push(if expert.is_nan() {
                "—".into()
            } else {
                format!("{expert:.1}")
            });
            // A share of a cost (Reacher's and Pusher's returns are negative) means nothing.
            cells.push(if expert > 0.0 {
                format!("{:.1}", 100.0 * mean / expert)
            } else {
                "—".into()
            });
            Row { cells }
        })
        .collect();
    let first = &runs[0].1;
    let fixed: Vec<String> = homework_stated(&first.algorithm)
        .into_iter()
        .chain(
            lab.iter()
                .filter(|(f, default)| stated(first, f) != *default)
                .map(|(f, _)| *f),
        )
        .filter(|f| !varying.contains(f) && names.contains(f))
        .map(|f| format!("{f} {}", stated(first, f)))
        .collect();
    let data = if data_varies {
        "; expert data: transitions per row".to_string()
    } else if data[0] != "?" {
        format!("; expert data {} transitions", data[0])
    } else if first.by_env_steps() {
        // SAC learns from the env's reward alone.
        String::new()
    } else {
        "; expert data: size unknown".to_string()
    };
    let spread = if swept.is_some() && runs.len() > 1 {
        "± is the sample std over seeds where a row has several, else over the final evaluation's rollouts"
    } else {
        "± is the std over the final evaluation's rollouts"
    };
    // A share left out for a cost, not for a run with no expert (SAC's).
    let costs = rows.iter().any(|r| {
        let n = r.cells.len();
        n >= 2 && r.cells[n - 1] == "—" && r.cells[n - 2] != "—"
    });
    let what = if first.by_env_steps() {
        format!(
            "Final evaluation's Eval_AverageReturn. {}, {h}-{h} ReLU actor and critics",
            first.method(),
            h = stated(first, "hidden_size")
        )
    } else {
        "Final iteration's Eval_AverageReturn. MLP policy (tanh)".to_string()
    };
    let caption = format!(
        "{what}; {}{data}; {spread}{}.",
        fixed.join(", "),
        if costs {
            "; — where the expert's return is not positive (a cost), whose share means nothing"
        } else {
            ""
        }
    );
    (header, rows, caption)
}

/// Rows of the table: the runs of one sweep value (its seeds) together, each other run alone.
fn group<'a>(
    runs: &'a [Entry],
    varying: &[&str],
    value_of: &dyn Fn(&Entry, &str) -> String,
) -> Vec<(String, Vec<&'a Entry>)> {
    let mut groups: Vec<(String, Vec<&Entry>)> = Vec::new();
    for entry in runs {
        let (param, run) = entry;
        let key = match param {
            Some((p, _)) => {
                let others: Vec<String> = varying
                    .iter()
                    .filter(|f| **f != "seed")
                    .map(|f| value_of(entry, f))
                    .collect();
                format!("{}|{}|{p}|{}", run.env, run.method(), others.join("|"))
            }
            None => run.dir.display().to_string(),
        };
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, g)) => g.push(entry),
            None => groups.push((key, vec![entry])),
        }
    }
    groups
}

/// The final evaluation's rollouts of each run of a row: one number when they agree.
fn rollouts_per_run(g: &[&Run]) -> String {
    let n: Vec<f64> = g
        .iter()
        .map(|r| r.metrics.last("Eval_NumRollouts"))
        .collect();
    if n.iter().any(|x| !x.is_finite()) {
        return "?".into();
    }
    let (lo, hi) = n
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if lo == hi {
        format!("{lo:.0}")
    } else {
        format!("{lo:.0}–{hi:.0}")
    }
}

/// Whether column `c` holds numbers (aligned right) rather than text (aligned left).
fn numeric(rows: &[Row], c: usize) -> bool {
    rows.iter().all(|r| {
        r.cells
            .get(c)
            .is_some_and(|v| v.parse::<f64>().is_ok() || v == "?" || v == "—")
    })
}

fn render(format: Format, header: &[String], rows: &[Row], caption: &str) -> String {
    let mut out = String::new();
    match format {
        Format::Markdown => {
            out += &format!("| {} |\n", header.join(" | "));
            out += &format!(
                "| {} |\n",
                (0..header.len())
                    .map(|c| if numeric(rows, c) { "---:" } else { "---" })
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
            for r in rows {
                out += &format!("| {} |\n", r.cells.join(" | "));
            }
            out += &format!("\n{caption}\n");
        }
        Format::Latex => {
            let esc = |s: &str| {
                s.replace('_', "\\_")
                    .replace('%', "\\%")
                    .replace('±', "$\\pm$")
            };
            out += "\\begin{table}[t]\n\\centering\n";
            let align: String = (0..header.len())
                .map(|c| if numeric(rows, c) { 'r' } else { 'l' })
                .collect();
            out += &format!("\\begin{{tabular}}{{{align}}}\n\\toprule\n");
            out += &format!(
                "{} \\\\\n\\midrule\n",
                header
                    .iter()
                    .map(|h| esc(h))
                    .collect::<Vec<_>>()
                    .join(" & ")
            );
            for r in rows {
                out += &format!(
                    "{} \\\\\n",
                    r.cells
                        .iter()
                        .map(|c| esc(c))
                        .collect::<Vec<_>>()
                        .join(" & ")
                );
            }
            out += "\\bottomrule\n\\end{tabular}\n";
            out += &format!("\\caption{{{}}}\n\\end{{table}}\n", esc(caption));
        }
        Format::Csv => {
            let cells: Vec<Vec<String>> = rows.iter().map(|r| r.cells.clone()).collect();
            let bytes = crate::log::csv_file::table_bytes(header, &cells);
            out += &String::from_utf8(bytes).expect("the cells are text");
        }
    }
    out
}
