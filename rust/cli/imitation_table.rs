//! `mjil report --imitation DIR`: the table of imitation runs from one demonstration (IQ-Learn,
//! SQIL, and BC on the same trajectory) in DIR, as `scripts/imitation` makes them: per env
//! and method, the evaluation return and its fraction of the demonstrations' return at 100k,
//! 250k and 500k env steps (the mean over the seeds that got there), the seeds in (of those
//! DIR/plan.txt plans), each seed's first evaluation at 0.9 of that return within 500k, and
//! the published fraction beside it.
use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};

use super::runs::{Run, read_run};

/// The env steps a column reports.
const STEPS: [f64; 3] = [100_000.0, 250_000.0, 500_000.0];

/// The fraction of the demonstrations' return the goal asks for (issue #41: 0.9 within 500k).
const GOAL: f64 = 0.9;

/// IQ-Learn's Table 3 (MuJoCo v2, one expert trajectory): (task, return, fraction).
const PUBLISHED: [(&str, &str, f64, f64); 8] = [
    ("IQ-Learn", "Hopper", 3546.4, 1.00),
    ("IQ-Learn", "HalfCheetah", 5076.6, 1.00),
    ("IQ-Learn", "Walker2d", 5134.0, 0.97),
    ("IQ-Learn", "Ant", 4362.9, 0.93),
    ("DAC", "Hopper", 3305.1, 0.94),
    ("DAC", "HalfCheetah", 4080.6, 0.80),
    ("DAC", "Walker2d", 4107.9, 0.78),
    ("DAC", "Ant", 1437.5, 0.31),
];

/// The plan DIR's runs follow (`scripts/imitation` writes it): per params.json `algorithm`
/// and env, the seeds planned. Each line of `plan.txt` is `ALGORITHM ENV SEED`; no file, no
/// plan.
fn planned(dir: &Path) -> Result<Option<BTreeMap<(String, String), usize>>> {
    let path = dir.join("plan.txt");
    if !path.exists() {
        return Ok(None);
    }
    let text = crate::input_file::read_input(&path)?;
    let mut plan = BTreeMap::new();
    for (i, line) in String::from_utf8_lossy(&text).lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words[..] {
            [] => {}
            [algorithm, ..] if !crate::algorithms::ALGORITHMS.contains(&algorithm) => {
                anyhow::bail!(
                    "{}: line {}: field 'ALGORITHM': expected one of {}, got {algorithm:?}",
                    path.display(),
                    i + 1,
                    crate::algorithms::ALGORITHMS.join(", ")
                )
            }
            [algorithm, env, seed] if seed.parse::<u64>().is_ok() => {
                *plan
                    .entry((algorithm.to_string(), env.to_string()))
                    .or_default() += 1;
            }
            _ => anyhow::bail!(
                "{}: line {}: expected ALGORITHM ENV SEED, got {line:?}",
                path.display(),
                i + 1
            ),
        }
    }
    Ok(Some(plan))
}

/// A run's evaluation return and the demonstrations' return at env step `step`, if it got there.
fn at(run: &Run, step: f64) -> Option<(f64, f64)> {
    let ret = run.metrics.get("Eval_AverageReturn")?;
    let (_, r) = ret.iter().find(|(x, _)| *x == step)?;
    Some((*r, expert_return(run)?))
}

/// The return of the trajectories the run imitates.
fn expert_return(run: &Run) -> Option<f64> {
    [
        "Expert_AverageReturn",
        "Initial_DataCollection_AverageReturn",
    ]
    .iter()
    .map(|k| run.metrics.last(k))
    .find(|v| v.is_finite())
}

/// The env steps of the run's first evaluation at `GOAL` of the demonstrations' return or
/// more, within the last column's steps.
fn first_at_goal(run: &Run) -> Option<f64> {
    let expert = expert_return(run)?;
    run.metrics
        .get("Eval_AverageReturn")?
        .iter()
        .find(|(x, r)| *x <= STEPS[2] && *r >= GOAL * expert)
        .map(|(x, _)| *x)
}

fn cell(values: &[(f64, f64)]) -> String {
    if values.is_empty() {
        return "—".into();
    }
    let n = values.len() as f64;
    let mean = values.iter().map(|v| v.0).sum::<f64>() / n;
    let frac = values.iter().map(|v| v.0 / v.1).sum::<f64>() / n;
    format!("{mean:.0} / {frac:.2}")
}

/// The Markdown table of the runs in `dir`.
pub fn table(dir: &Path) -> Result<String> {
    let plan = planned(dir)?;
    let mut groups: BTreeMap<(String, String), Vec<Run>> = BTreeMap::new();
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| format!("--imitation {}", dir.display()))?
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        // A folder with no metrics.csv is no run; one whose metrics.csv is no regular file is
        // refused by the reader, not left out.
        if std::fs::symlink_metadata(p.join("metrics.csv")).is_err() {
            continue;
        }
        let run = read_run(&p)?;
        groups
            .entry((run.env.clone(), run.method().to_string()))
            .or_default()
            .push(run);
    }
    let mut out = String::from(
        "| env | method | seeds in | 100k steps | 250k steps | 500k steps | last evaluation | \
         first ≥ 0.9 at | published (IQ-Learn's Table 3) |\n\
         | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |\n",
    );
    for ((env, method), runs) in &groups {
        let cols: Vec<String> = STEPS
            .iter()
            .map(|&s| cell(&runs.iter().filter_map(|r| at(r, s)).collect::<Vec<_>>()))
            .collect();
        let steps: Vec<String> = runs
            .iter()
            .map(|r| {
                let x = r.metrics.get("Eval_AverageReturn").and_then(|v| v.last());
                match (r.by_env_steps(), x) {
                    (true, Some((s, _))) if *s < STEPS[2] => {
                        format!("{} at {:.0}k", seed_of(r), s / 1000.0)
                    }
                    (_, None) => format!("{} at 0k", seed_of(r)),
                    _ => seed_of(r),
                }
            })
            .collect();
        let of = plan.as_ref().map_or(String::new(), |p| {
            let key = (runs[0].algorithm.clone(), env.clone());
            format!(" of {}", p.get(&key).copied().unwrap_or(runs.len()))
        });
        let seeds = format!("{}{of}: {}", runs.len(), steps.join(", "));
        let last: Vec<(f64, f64)> = runs
            .iter()
            .filter_map(|r| Some((r.metrics.last("Eval_AverageReturn"), expert_return(r)?)))
            .collect();
        let task = env.split('-').next().unwrap_or_default();
        let published = PUBLISHED
            .iter()
            .find(|(m, t, _, _)| m == method && *t == task)
            .map_or("—".to_string(), |(_, _, r, f)| format!("{r:.0} / {f:.2}"));
        let reached: Vec<String> = runs
            .iter()
            .filter(|r| r.by_env_steps())
            .map(|r| first_at_goal(r).map_or("—".into(), |x| format!("{:.0}k", x / 1000.0)))
            .collect();
        let reached = if reached.is_empty() {
            "—".to_string()
        } else {
            reached.join(", ")
        };
        out.push_str(&format!(
            "| {env} | {method} | {seeds} | {} | {} | {} | {} | {reached} | {published} |\n",
            cols[0],
            cols[1],
            cols[2],
            cell(&last)
        ));
    }
    Ok(out)
}

fn seed_of(run: &Run) -> String {
    run.arg_str("seed")
        .map_or("seed ?".into(), |s| format!("seed {s}"))
}
