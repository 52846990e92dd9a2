//! `mjil plot`: CS285's `parse_tensorboard.py` in Rust, with its flags and short forms —
//! learning curves of run folders (metrics.csv, or the TensorBoard event file) or event files,
//! one expert line per env, BC as lines beside DAgger; a sweep folder is redrawn from its
//! sweep.csv. PNG, SVG or PDF.
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use plotters::style::RGBColor;

use super::runs::{Run, read_run, run_names};
use crate::log::{Curve, Dash, Figure, PALETTE, RefLine, Spread, check_format, draw_panels};

#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// Run folders, sweep folders or event files (or after -i).
    pub logdirs: Vec<PathBuf>,
    /// Run folders or event files, as parse_tensorboard.py takes them.
    #[arg(long = "input_log_files", short = 'i', num_args = 1..)]
    pub input_log_files: Vec<PathBuf>,
    /// Legend names, one per input (one with --plot_mean_std).
    #[arg(long = "human_readable_names", short = 'n', num_args = 1..)]
    pub human_readable_names: Vec<String>,
    /// Colours, one per curve: matplotlib's names (C0..C9, tab:blue, r, k), CSS names, #rrggbb.
    #[arg(long = "colors", short = 'c', num_args = 1..)]
    pub colors: Vec<String>,
    /// Metrics to draw (one or more).
    #[arg(long = "data_key", short = 'd', num_args = 1.., default_value = "Eval_AverageReturn")]
    pub data_key: Vec<String>,
    /// One curve of the mean over the inputs with a ± std band, as parse_tensorboard.py
    /// computes it (100 points, population std). Alias -std.
    #[arg(long = "plot_mean_std")]
    pub plot_mean_std: bool,
    /// The figure's title, in place of the metric's name.
    #[arg(long, short = 't')]
    pub title: Option<String>,
    /// The x axis's label, in place of the default.
    #[arg(long = "x_label_name", short = 'x')]
    pub x_label_name: Option<String>,
    /// The y axis's label, in place of the default.
    #[arg(long = "y_label_name", short = 'y')]
    pub y_label_name: Option<String>,
    /// .png, .svg or .pdf
    #[arg(long = "output_file", short = 'o', default_value = "output_plot.png")]
    pub output_file: PathBuf,
    /// The figure's width and height in inches, as matplotlib's figsize (a PDF's page is
    /// their size in points: 6.4 4.8 is 460.8 x 345.6 pt).
    #[arg(long, num_args = 2, value_names = ["W", "H"], default_values_t = [6.4, 4.8])]
    pub figsize: Vec<f64>,
    /// Pixels per inch of a PNG (matplotlib's dpi).
    #[arg(long, default_value_t = 100.0)]
    pub dpi: f64,
    /// One panel per env, each with its own axes (envs of very different scales), in one
    /// figure of --figsize.
    #[arg(long)]
    pub subplots: bool,
}

/// parse_tensorboard.py's one multi-letter short flag, rewritten for clap.
pub fn expand_aliases(args: Vec<String>) -> Vec<String> {
    if args.get(1).map(String::as_str) != Some("plot") {
        return args;
    }
    args.into_iter()
        .map(|a| {
            if a == "-std" {
                "--plot_mean_std".into()
            } else {
                a
            }
        })
        .collect()
}

/// A colour by matplotlib's or CSS's name, or `#rrggbb`.
pub fn parse_color(name: &str) -> Result<RGBColor> {
    let hex = |h: &str| -> Option<RGBColor> {
        let v = u32::from_str_radix(h, 16).ok()?;
        (h.len() == 6).then_some(RGBColor((v >> 16) as u8, (v >> 8) as u8, v as u8))
    };
    let named = [
        ("b", "1f77b4"),
        ("g", "2ca02c"),
        ("r", "d62728"),
        ("c", "17becf"),
        ("m", "e377c2"),
        ("y", "bcbd22"),
        ("k", "000000"),
        ("w", "ffffff"),
        ("blue", "1f77b4"),
        ("orange", "ff7f0e"),
        ("green", "2ca02c"),
        ("red", "d62728"),
        ("purple", "9467bd"),
        ("brown", "8c564b"),
        ("pink", "e377c2"),
        ("gray", "7f7f7f"),
        ("grey", "7f7f7f"),
        ("olive", "bcbd22"),
        ("cyan", "17becf"),
        ("black", "000000"),
        ("magenta", "ff00ff"),
        ("yellow", "ffff00"),
        ("navy", "000080"),
        ("teal", "008080"),
    ];
    let lower = name.trim().to_ascii_lowercase();
    let key = lower.strip_prefix("tab:").unwrap_or(&lower);
    if let Some(h) = lower.strip_prefix('#') {
        if let Some(c) = hex(h) {
            return Ok(c);
        }
    } else if let Some(i) = key.strip_prefix('c').and_then(|d| d.parse::<usize>().ok()) {
        if i < PALETTE.len() {
            return Ok(PALETTE[i]);
        }
    } else if let Some((_, h)) = named.iter().find(|(n, _)| *n == key) {
        return Ok(hex(h).expect("valid table"));
    }
    bail!(
        "--colors: '{name}' is not a colour; use #rrggbb, C0..C9, tab:<name>, or one of {}",
        named.iter().map(|n| n.0).collect::<Vec<_>>().join(", ")
    )
}

/// parse_tensorboard.py's compute_mean_std: every run interpolated at 100 steps from the
/// first to the last step seen (NaN outside a run's own steps), then mean and population std.
pub fn mean_std(series: &[&[(f64, f64)]]) -> Vec<(f64, f64, f64)> {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter().map(|p| p.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return vec![];
    }
    let interp = |s: &[(f64, f64)], x: f64| -> f64 {
        match s.iter().position(|p| p.0 >= x) {
            Some(0) if s[0].0 == x => s[0].1,
            Some(0) | None => f64::NAN,
            Some(j) => {
                let (a, b) = (s[j - 1], s[j]);
                a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
            }
        }
    };
    (0..100)
        .map(|k| {
            let x = if hi > lo {
                lo + (hi - lo) * k as f64 / 99.0
            } else {
                lo
            };
            let ys: Vec<f64> = series.iter().map(|s| interp(s, x)).collect();
            let n = ys.len() as f64;
            let mean = ys.iter().sum::<f64>() / n;
            let var = ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / n;
            (x, mean, var.sqrt())
        })
        .filter(|p| p.1.is_finite())
        .collect()
}

/// `--figsize` and `--dpi`, checked.
pub fn fig_size(args: &PlotArgs) -> Result<crate::log::FigSize> {
    let size = crate::log::FigSize {
        width_in: args.figsize[0],
        height_in: args.figsize[1],
        dpi: args.dpi,
    };
    size.check()?;
    Ok(size)
}

pub fn run(args: &PlotArgs) -> Result<()> {
    check_format(&args.output_file)?;
    let inputs: Vec<PathBuf> = args
        .logdirs
        .iter()
        .chain(&args.input_log_files)
        .cloned()
        .collect();
    if inputs.is_empty() {
        bail!("no inputs: give run folders, sweep folders or event files (or -i ...)");
    }
    if let [one] = inputs.as_slice()
        && one.join("sweep.csv").is_file()
    {
        if args.subplots {
            bail!(
                "--subplots: {} is a sweep folder, one env's figure",
                one.display()
            );
        }
        let opts = super::sweep::FigureOptions {
            title: args.title.clone(),
            x_label_name: args.x_label_name.clone(),
            y_label_name: args.y_label_name.clone(),
            metric: args.data_key.first().cloned(),
            size: fig_size(args)?,
        }
        .or_sweeps(one);
        super::sweep::redraw(one, &opts, &args.output_file)?;
        eprintln!("plot: wrote {}", args.output_file.display());
        return Ok(());
    }
    let runs: Vec<Run> = inputs
        .iter()
        .map(|d| read_run(d).with_context(|| format!("reading {}", d.display())))
        .collect::<Result<_>>()?;
    for run in &runs {
        for key in &args.data_key {
            if run.metrics.get(key).is_none() {
                bail!(
                    "{}: no metric '{key}'; it has: {}",
                    run.dir.display(),
                    run.metrics.keys().join(", ")
                );
            }
        }
    }
    let want_names = if args.plot_mean_std { 1 } else { runs.len() };
    if !args.human_readable_names.is_empty() && args.human_readable_names.len() != want_names {
        bail!(
            "--human_readable_names: {} names for {want_names} {}",
            args.human_readable_names.len(),
            if args.plot_mean_std {
                "mean curve (--plot_mean_std draws one)"
            } else {
                "inputs"
            }
        );
    }
    let colors = args
        .colors
        .iter()
        .map(|c| parse_color(c))
        .collect::<Result<Vec<_>>>()?;
    let size = fig_size(args)?;
    let mut figs = figures(args, &runs, &colors)?;
    for fig in &mut figs {
        fig.size = size;
    }
    draw_panels(&figs, &args.output_file)?;
    eprintln!("plot: wrote {}", args.output_file.display());
    Ok(())
}

/// The figure, or with `--subplots` one panel per env (in the order the envs first come).
fn figures(args: &PlotArgs, runs: &[Run], colors: &[RGBColor]) -> Result<Vec<Figure>> {
    let refs: Vec<&Run> = runs.iter().collect();
    let names = if args.human_readable_names.is_empty() {
        run_names(&refs)
    } else {
        args.human_readable_names.clone()
    };
    let mut groups: Vec<(&str, Vec<usize>)> = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let env = if args.subplots { run.env.as_str() } else { "" };
        match groups.iter_mut().find(|g| g.0 == env) {
            Some(g) => g.1.push(i),
            None => groups.push((env, vec![i])),
        }
    }
    let key_label = args.data_key.join(", ");
    let mut figs = Vec::new();
    let mut used = 0;
    for (env, members) in &groups {
        let title = args.title.as_deref().unwrap_or(&key_label);
        let title = if args.subplots {
            format!("{title}: {env}")
        } else {
            title.to_string()
        };
        let panel: Vec<&Run> = members.iter().map(|&i| &runs[i]).collect();
        let mut panel_names: Vec<String> = if args.plot_mean_std {
            let given = args.human_readable_names.first().cloned();
            vec![given.unwrap_or_else(|| run_names(&panel[..1])[0].clone())]
        } else {
            members.iter().map(|&i| names[i].clone()).collect()
        };
        if args.subplots {
            // The panel's title names the env: its legend need not.
            let suffix = format!(" ({env})");
            for name in &mut panel_names {
                if let Some(short) = name.strip_suffix(&suffix) {
                    *name = short.to_string();
                }
            }
        }
        let fig = figure(
            args,
            &title,
            &panel,
            &panel_names,
            &colors[used.min(colors.len())..],
        );
        used += fig.curves.len();
        figs.push(fig);
    }
    if !colors.is_empty() && colors.len() != used {
        bail!("--colors: {} colours for {used} curves", colors.len());
    }
    Ok(figs)
}

/// One figure of `runs` (named `names`, or the one mean curve's name): curves, the reference
/// lines in their env's colour, whole-number ticks.
fn figure(
    args: &PlotArgs,
    title: &str,
    runs: &[&Run],
    names: &[String],
    colors: &[RGBColor],
) -> Figure {
    let key_label = args.data_key.join(", ");
    // Off-policy runs' points are at env steps (see `read_run`).
    let by_steps = runs.iter().all(|r| r.by_env_steps());
    let x_label = if by_steps { "Env steps" } else { "Iteration" };
    let mut fig = Figure::new(
        title,
        args.x_label_name.as_deref().unwrap_or(x_label),
        args.y_label_name.as_deref().unwrap_or(&key_label),
    );
    // The env each curve and each reference line is about.
    let mut curve_envs: Vec<&str> = Vec::new();
    let mut line_envs: Vec<&str> = Vec::new();
    if args.plot_mean_std {
        mean_curves(&mut fig, args, runs, &names[0], colors);
        curve_envs.resize(fig.curves.len(), runs[0].env.as_str());
    } else {
        run_curves(
            &mut fig,
            args,
            runs,
            names,
            colors,
            &mut curve_envs,
            &mut line_envs,
        );
    }
    if args.data_key.iter().any(|k| k == "Eval_AverageReturn") {
        expert_lines(&mut fig, args, runs, &mut line_envs);
    }
    color_lines_by_env(&mut fig, &curve_envs, &line_envs);
    // Iterations are whole numbers: label each when there are few, never at 0.5.
    let mut xs: Vec<f64> = fig
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if !xs.is_empty()
        && xs.len() <= 15
        && xs.iter().all(|x| x.fract() == 0.0)
        && (!args.plot_mean_std || xs.len() == 1)
    {
        fig.x_ticks = Some(xs);
    }
    fig
}

/// `--plot_mean_std`: one mean curve per metric with a ± std band; runs of one iteration (BC)
/// give one mean with its error bar instead of a band of no width.
fn mean_curves(fig: &mut Figure, args: &PlotArgs, runs: &[&Run], base: &str, colors: &[RGBColor]) {
    let mut single = false;
    for key in &args.data_key {
        let series: Vec<&[(f64, f64)]> = runs.iter().filter_map(|r| r.metrics.get(key)).collect();
        let mut points = mean_std(&series);
        let one_x = points.first().map(|p| p.0);
        if points.len() > 1 && points.iter().all(|p| Some(p.0) == one_x) {
            points.truncate(1);
        }
        let one = points.len() == 1;
        single |= one;
        fig.curves.push(Curve {
            name: metric_name(args, base, key),
            points,
            color: colors.get(fig.curves.len()).copied(),
            spread: if one { Spread::Bars } else { Spread::Band },
        });
    }
    let what = if single { "error bar" } else { "band" };
    fig.note = Some(format!("{what}: mean ± std over {} runs", runs.len()));
}

/// A curve's legend name: the run's, and the metric's when several are drawn.
fn metric_name(args: &PlotArgs, base: &str, key: &str) -> String {
    if args.data_key.len() > 1 {
        format!("{base}: {key}")
    } else {
        base.to_string()
    }
}

/// A curve per run and metric (returns with their rollouts' std as error bars); BC beside
/// DAgger is BC's final return as a dotted line (the homework's DAgger figure).
fn run_curves<'r>(
    fig: &mut Figure,
    args: &PlotArgs,
    runs: &[&'r Run],
    names: &[String],
    colors: &[RGBColor],
    curve_envs: &mut Vec<&'r str>,
    line_envs: &mut Vec<&'r str>,
) {
    let mixed = runs.iter().any(|r| r.dagger) && runs.iter().any(|r| !r.dagger);
    for (run, name) in runs.iter().zip(names) {
        for key in &args.data_key {
            let pts = run.metrics.get(key).unwrap_or(&[]);
            let bars = key == "Eval_AverageReturn";
            let std = if bars {
                run.metrics.get("Eval_StdReturn").unwrap_or(&[])
            } else {
                &[]
            };
            let points: Vec<(f64, f64, f64)> = pts
                .iter()
                .map(|&(x, y)| (x, y, std.iter().find(|s| s.0 == x).map_or(0.0, |s| s.1)))
                .collect();
            if mixed && !run.dagger && bars {
                let y = points.last().map_or(f64::NAN, |p| p.1);
                let mut line = RefLine::new(name.clone(), y);
                line.dash = Dash::Dotted;
                fig.lines.push(line);
                line_envs.push(&run.env);
            } else {
                fig.curves.push(Curve {
                    name: metric_name(args, name, key),
                    points,
                    color: colors.get(fig.curves.len()).copied(),
                    spread: if bars { Spread::Bars } else { Spread::None },
                });
                curve_envs.push(&run.env);
            }
        }
    }
    if args.data_key.iter().any(|k| k == "Eval_AverageReturn") {
        fig.note = Some("error bars: std over each evaluation's rollouts".into());
    }
}

/// One dashed expert line per env, first in the legend: the expert data's return (named
/// `Expert` alone in a `--subplots` panel, whose title names the env).
fn expert_lines<'r>(
    fig: &mut Figure,
    args: &PlotArgs,
    runs: &[&'r Run],
    line_envs: &mut Vec<&'r str>,
) {
    let mut envs: Vec<&str> = Vec::new();
    for run in runs {
        if !envs.contains(&run.env.as_str()) {
            envs.push(&run.env);
        }
    }
    let mut at = 0;
    for env in envs {
        let expert = runs
            .iter()
            .filter(|r| r.env == env)
            .find_map(|r| r.expert_return());
        if let Some(y) = expert {
            let name = if env.is_empty() || args.subplots {
                "Expert".to_string()
            } else {
                format!("Expert ({env})")
            };
            fig.lines.insert(at, RefLine::new(name, y));
            line_envs.insert(at, env);
            at += 1;
        }
    }
}

/// Each env's reference lines take the colour of its curve, where the env has exactly one
/// (with several, the lines keep colours of their own rather than look like one run's).
fn color_lines_by_env(fig: &mut Figure, curve_envs: &[&str], line_envs: &[&str]) {
    for (line, env) in fig.lines.iter_mut().zip(line_envs) {
        let mut curves = curve_envs.iter().enumerate().filter(|(_, e)| *e == env);
        if let (Some((i, _)), None) = (curves.next(), curves.next()) {
            line.color = Some(fig.curves[i].color.unwrap_or(PALETTE[i % PALETTE.len()]));
        }
    }
}
