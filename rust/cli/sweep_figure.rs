//! The sweep's figure, from the sweep folder's sweep.json and sweep.csv alone (so `mjil plot
//! SWEEPDIR` redraws it): a final metric (Eval_AverageReturn unless asked) against the swept
//! value, mean ± sample std over seeds (none claimed with one seed), the expert's return, the
//! flag's default marked.
use std::path::Path;

use anyhow::{Context, Result, bail};

use super::sweep::{Kind, given_flags, param_kind, unknown_algorithm, value_positions};
use crate::exp::Algorithm;
use crate::log::{Curve, Figure, RefLine, Spread, XAxis, draw, value_label};

/// The figure's texts, as run_hw1's homework scripts name them.
#[derive(Debug, Clone, Default)]
pub struct FigureOptions {
    pub title: Option<String>,
    pub x_label_name: Option<String>,
    pub y_label_name: Option<String>,
    /// The metrics.csv column to draw (default Eval_AverageReturn).
    pub metric: Option<String>,
    pub size: crate::log::FigSize,
}

/// The sweep folder's file holding the figure's texts the sweep was given.
pub const FIGURE_FILE: &str = "figure.json";

impl FigureOptions {
    /// The title and axis names as figure.json keeps them.
    pub fn texts(&self) -> serde_json::Value {
        serde_json::json!({
            "title": self.title,
            "x_label_name": self.x_label_name,
            "y_label_name": self.y_label_name,
        })
    }

    /// These options, each text not given taken from the sweep's figure.json (when it has one).
    pub fn or_sweeps(mut self, dir: &Path) -> FigureOptions {
        let saved: serde_json::Value = std::fs::read_to_string(dir.join(FIGURE_FILE))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        let text = |key: &str| saved[key].as_str().map(String::from);
        self.title = self.title.or_else(|| text("title"));
        self.x_label_name = self.x_label_name.or_else(|| text("x_label_name"));
        self.y_label_name = self.y_label_name.or_else(|| text("y_label_name"));
        self
    }
}

/// A sweep folder's sweep.json: the algorithm (`hw1` when it names none), the swept flag,
/// its values as given, the algorithm's other flags.
pub struct SweepSpec {
    pub algorithm: String,
    pub param: String,
    pub values: Vec<String>,
    pub flags: Vec<String>,
}

impl SweepSpec {
    pub fn read(dir: &Path) -> Result<SweepSpec> {
        let spec: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("sweep.json"))
                .with_context(|| format!("{}: no sweep.json", dir.display()))?,
        )
        .with_context(|| format!("{}/sweep.json is not JSON", dir.display()))?;
        let strings = |key: &str| -> Vec<String> {
            spec[key]
                .as_array()
                .map(|v| {
                    v.iter()
                        .filter_map(|x| x.as_str().map(|s| s.trim().to_string()))
                        .collect()
                })
                .unwrap_or_default()
        };
        Ok(SweepSpec {
            algorithm: spec["algorithm"].as_str().unwrap_or("hw1").to_string(),
            param: spec["param"].as_str().unwrap_or_default().to_string(),
            values: strings("values"),
            flags: strings("flags"),
        })
    }
}

/// The default of `A`'s setting `param`, as written in its help (run_hw1's `ep_len` is the
/// env's episode limit).
fn default_of<A: Algorithm>(param: &str) -> Option<String> {
    if param == "ep_len" {
        return Some(crate::env::MAX_EPISODE_STEPS.to_string());
    }
    let s = crate::exp::setting::find(A::settings(), param)?;
    crate::exp::setting::value_text(&(s.default)())
}

/// Sample standard deviation (n − 1), as a report states it over seeds.
fn sample_std(v: &[f64]) -> f64 {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

/// Draws the sweep in `dir` into `out` (.png, .svg or .pdf).
pub fn redraw(dir: &Path, opts: &FigureOptions, out: &Path) -> Result<()> {
    let spec = SweepSpec::read(dir)?;
    crate::with_algorithm!(
        spec.algorithm.as_str(),
        A => redraw_with::<A>(dir, &spec, opts, out),
        other => Err(unknown_algorithm(other))
    )
}

/// The sweep's points, (x, mean, sample std) per value, and the most seeds of any value.
fn points(
    values: &[String],
    positions: &[f64],
    rows: &SweepRows,
    col: usize,
) -> (Vec<(f64, f64, f64)>, usize) {
    let mut points = Vec::new();
    let mut seeds = 0;
    for (v, &x) in values.iter().zip(positions) {
        let ys: Vec<f64> = rows
            .iter()
            .filter(|(value, _)| value == v)
            .map(|(_, r)| r[col])
            .collect();
        if ys.is_empty() {
            continue;
        }
        seeds = seeds.max(ys.len());
        let mean = ys.iter().sum::<f64>() / ys.len() as f64;
        let spread = if ys.len() > 1 { sample_std(&ys) } else { 0.0 };
        points.push((x, mean, spread));
    }
    (points, seeds)
}

/// The expert's return over the data the runs trained on (column `col`, the runs'
/// `Initial_DataCollection_AverageReturn`): where the sweep varies that data
/// (`num_expert_trajs`), over the most of it, with that number.
fn expert_return(param: &str, rows: &SweepRows, col: usize) -> Option<(f64, Option<usize>)> {
    let most_data = (param == "num_expert_trajs")
        .then(|| {
            rows.iter()
                .filter_map(|(v, _)| v.parse::<usize>().ok())
                .max()
        })
        .flatten();
    let ys: Vec<f64> = rows
        .iter()
        .filter(|(v, _)| most_data.is_none_or(|n| v.parse() == Ok(n)))
        .map(|(_, r)| r[col])
        .filter(|e| e.is_finite())
        .collect();
    (!ys.is_empty()).then(|| (ys.iter().sum::<f64>() / ys.len() as f64, most_data))
}

fn redraw_with<A: Algorithm>(
    dir: &Path,
    spec: &SweepSpec,
    opts: &FigureOptions,
    out: &Path,
) -> Result<()> {
    let Some((param, kind)) = param_kind(A::settings(), &spec.param) else {
        bail!(
            "{}/sweep.json: unknown param '{}'",
            dir.display(),
            spec.param
        );
    };
    let values = &spec.values;
    let cfg: A::Config =
        crate::exp::setting::from_given(A::settings(), &given_flags::<A>(&spec.flags)?)
            .with_context(|| format!("{}/sweep.json: flags", dir.display()))?;
    let (method, env) = (A::method(&cfg), A::env_name(&cfg));
    let (header, rows) = read_sweep_csv(&dir.join("sweep.csv"))?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let metric = opts.metric.as_deref().unwrap_or("Eval_AverageReturn");
    let Some(ret) = col(metric) else {
        bail!(
            "{}/sweep.csv lacks {metric}; its columns: {}",
            dir.display(),
            header.join(", ")
        );
    };
    let positions = value_positions(param, kind, values)?;
    let (points, seeds) = points(values, &positions, &rows, ret);
    // The expert's return (BC's and DAgger's data) is a reference for returns only.
    let expert = col("Initial_DataCollection_AverageReturn")
        .filter(|_| metric == "Eval_AverageReturn")
        .and_then(|c| expert_return(param, &rows, c));
    let title = opts
        .title
        .clone()
        .unwrap_or_else(|| format!("{method} on {env}: final {metric} vs {param}"));
    let mut fig = Figure::new(
        &title,
        opts.x_label_name.as_deref().unwrap_or(param),
        opts.y_label_name
            .as_deref()
            .unwrap_or(&format!("final {metric}")),
    );
    fig.note = Some(if seeds > 1 {
        format!("error bars: sample std over n={seeds} seeds")
    } else {
        "one seed: no error bars".to_string()
    });
    let xs: Vec<f64> = points.iter().map(|p| p.0).collect();
    fig.curves.push(Curve {
        name: format!("{method} ({env})"),
        points,
        color: None,
        spread: if seeds > 1 {
            Spread::Bars
        } else {
            Spread::None
        },
    });
    if let Some((y, most_data)) = expert {
        let name = match most_data {
            Some(n) => format!("Expert ({env}, {n} trajectories)"),
            None => format!("Expert ({env})"),
        };
        fig.lines.push(RefLine::new(name, y));
    }
    set_x_axis(&mut fig, kind, param, values, &xs, default_of::<A>(param));
    fig.size = opts.size;
    draw(&fig, out)?;
    Ok(())
}

/// The x axis of a sweep of `param`: its choices or free-text values as categories, or its
/// numbers (a log axis past a factor of 10), with the default marked where it lies.
fn set_x_axis(
    fig: &mut Figure,
    kind: Kind,
    param: &str,
    values: &[String],
    xs: &[f64],
    default: Option<String>,
) {
    match kind {
        Kind::Choice(names) => {
            fig.x_axis = XAxis::Categories(names.iter().map(|s| s.to_string()).collect());
            if let Some(d) = &default
                && let Some(i) = names.iter().position(|n| n == d)
            {
                fig.marker = Some((i as f64, format!("default --{param} {d}")));
            }
        }
        Kind::Text => {
            fig.x_axis = XAxis::Categories(values.to_vec());
        }
        Kind::Float | Kind::Int => {
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            if lo > 0.0 && hi / lo > 10.0 {
                fig.x_axis = XAxis::Log;
            }
            fig.x_ticks = Some(xs.to_vec());
            if let Some(d) = default.as_deref().and_then(|d| d.parse::<f64>().ok()) {
                // Marked when it lies within the swept range.
                if d >= lo && d <= hi {
                    fig.marker = Some((d, format!("default --{param} {}", value_label(d))));
                }
            }
        }
    }
}

/// sweep.csv's rows: the value (a string, as given) and the row's numbers.
type SweepRows = Vec<(String, Vec<f64>)>;

/// sweep.csv: its header and its rows.
fn read_sweep_csv(path: &Path) -> Result<(Vec<String>, SweepRows)> {
    let mut records = crate::log::csv_file::read_records(path)?.into_iter();
    let header = records
        .next()
        .with_context(|| format!("{}: empty", path.display()))?;
    let mut rows = Vec::new();
    for (i, cells) in records.enumerate() {
        // The first cell is the value as given (a name: --loss l1; a β schedule); the others
        // are numbers.
        let value = cells.first().cloned().unwrap_or_default();
        let mut nums = vec![crate::log::csv_file::number(&value).unwrap_or(f64::NAN)];
        for c in cells.iter().skip(1) {
            nums.push(
                crate::log::csv_file::number(c)
                    .with_context(|| format!("{}: row {} is not numbers", path.display(), i + 1))?,
            );
        }
        nums.resize(header.len(), f64::NAN);
        rows.push((value, nums));
    }
    Ok((header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(cells: &[(&str, f64)]) -> SweepRows {
        cells
            .iter()
            .map(|&(v, y)| (v.to_string(), vec![y]))
            .collect()
    }

    #[test]
    fn the_expert_line_is_the_data_the_runs_used_the_most_of_it_when_swept() {
        // Two seeds of 1, 2 and 8 trajectories: the line is the 8-trajectory data's return.
        let swept = rows(&[
            ("1", 4620.6),
            ("1", 4620.6),
            ("2", 4601.0),
            ("2", 4601.0),
            ("8", 4659.5),
            ("8", 4659.5),
        ]);
        assert_eq!(
            expert_return("num_expert_trajs", &swept, 0),
            Some((4659.5, Some(8)))
        );
        // Any other sweep trains every run on the same data.
        let same = rows(&[("1e-3", 4659.5), ("1e-2", 4659.5), ("1e-1", f64::NAN)]);
        assert_eq!(
            expert_return("learning_rate", &same, 0),
            Some((4659.5, None))
        );
        assert_eq!(expert_return("learning_rate", &rows(&[]), 0), None);
    }
}
