//! `mjil plot`: CS285's `parse_tensorboard.py` in Rust — learning curves from run folders
//! (metrics.csv, or the TensorBoard event file when there is none) as PNG or SVG.
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::log::{Curve, Figure, draw, read_metrics_csv, read_scalars};

#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// Run folders (as run_hw1 writes them).
    #[arg(required = true)]
    pub logdirs: Vec<PathBuf>,
    #[arg(long = "data_key", default_value = "Eval_AverageReturn")]
    pub data_key: String,
    #[arg(long)]
    pub title: Option<String>,
    #[arg(long = "x_label_name", default_value = "Iteration")]
    pub x_label_name: String,
    #[arg(long = "y_label_name")]
    pub y_label_name: Option<String>,
    /// .png or .svg
    #[arg(long = "output_file", default_value = "out.png")]
    pub output_file: PathBuf,
}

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
}

/// Reads `metrics.csv`, or else the folder's TensorBoard event file.
pub fn read_run(dir: &Path) -> Result<RunMetrics> {
    let csv = dir.join("metrics.csv");
    if csv.is_file() {
        let (header, rows) = read_metrics_csv(&csv)?;
        let series = header
            .iter()
            .enumerate()
            .skip(1)
            .map(|(i, name)| {
                let pts = rows
                    .iter()
                    .filter(|r| r[i].is_finite())
                    .map(|r| (r[0], r[i]))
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
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (tag, step, value) in read_scalars(&events)? {
        match series.iter_mut().find(|(k, _)| *k == tag) {
            Some((_, pts)) => pts.push((step as f64, value)),
            None => series.push((tag, vec![(step as f64, value)])),
        }
    }
    Ok(RunMetrics { series })
}

fn is_bc(dir: &Path) -> bool {
    dir.file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with("q1_"))
}

pub fn run(args: &PlotArgs) -> Result<()> {
    let runs: Vec<(PathBuf, RunMetrics)> = args
        .logdirs
        .iter()
        .map(|d| read_run(d).map(|m| (d.clone(), m)))
        .collect::<Result<_>>()?;
    let with_std = args.data_key == "Eval_AverageReturn";
    let only_bc = runs.iter().all(|(d, _)| is_bc(d));
    let mut fig = Figure {
        title: args.title.clone().unwrap_or_else(|| args.data_key.clone()),
        x_label: args.x_label_name.clone(),
        y_label: args
            .y_label_name
            .clone()
            .unwrap_or_else(|| args.data_key.clone()),
        curves: vec![],
        lines: vec![],
        log_x: false,
    };
    for (dir, m) in &runs {
        let name = dir.file_name().map_or_else(
            || dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let pts = m
            .get(&args.data_key)
            .with_context(|| format!("{}: no metric '{}'", dir.display(), args.data_key))?;
        let std = if with_std {
            m.get("Eval_StdReturn").unwrap_or(&[])
        } else {
            &[]
        };
        let points: Vec<(f64, f64, f64)> = pts
            .iter()
            .map(|&(x, y)| (x, y, std.iter().find(|s| s.0 == x).map_or(0.0, |s| s.1)))
            .collect();
        if is_bc(dir) && !only_bc {
            let last = points.last().map_or(f64::NAN, |p| p.1);
            fig.lines.push((format!("BC ({name})"), last));
        } else {
            fig.curves.push(Curve { name, points });
        }
    }
    if with_std
        && let Some(expert) = runs.iter().find_map(|(_, m)| {
            m.get("Initial_DataCollection_AverageReturn")?
                .first()
                .map(|p| p.1)
        })
    {
        fig.lines.insert(0, ("expert".into(), expert));
    }
    draw(&fig, &args.output_file)?;
    eprintln!("plot: wrote {}", args.output_file.display());
    Ok(())
}
