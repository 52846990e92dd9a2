//! The homework's figures, drawn with plotters: learning curves of a metric over iterations
//! (with std error bars and the expert's and BC's returns as lines) and sweep plots (final
//! return against a hyperparameter). PNG or SVG by the output's extension.
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

pub const WIDTH: u32 = 800;
pub const HEIGHT: u32 = 600;

/// One curve: a name for the legend and (x, y, error) points.
#[derive(Debug, Clone)]
pub struct Curve {
    pub name: String,
    pub points: Vec<(f64, f64, f64)>,
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    /// Horizontal reference lines (name, y).
    pub lines: Vec<(String, f64)>,
    pub log_x: bool,
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io(path, format!("drawing failed: {e}"))
}

/// Writes `fig` to `path` (`.png` or `.svg`), replacing any earlier figure atomically.
pub fn draw(fig: &Figure, path: &Path) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg" | "png") => crate::outputs::write_atomic_with(path, |tmp| draw_to(fig, tmp)),
        _ => draw_to(fig, path),
    }
}

fn draw_to(fig: &Figure, path: &Path) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => {
            let root = SVGBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
            render(fig, &root, path)?;
            root.present().map_err(|e| draw_err(path, e))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
            render(fig, &root, path)?;
            root.present().map_err(|e| draw_err(path, e))
        }
        other => Err(Error::Config {
            name: "output_file".into(),
            message: format!(
                "{}: extension {other:?} is neither png nor svg",
                path.display()
            ),
        }),
    }
}

fn render<DB: DrawingBackend>(
    fig: &Figure,
    root: &DrawingArea<DB, Shift>,
    path: &Path,
) -> Result<()> {
    let e = |x| draw_err(path, x);
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let all: Vec<(f64, f64, f64)> = fig
        .curves
        .iter()
        .flat_map(|c| c.points.iter().copied())
        .collect();
    if all.is_empty() {
        return Err(Error::Config {
            name: "plot".into(),
            message: "nothing to plot".into(),
        });
    }
    let (mut x0, mut x1) = all
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
    let mut ys: Vec<f64> = all.iter().flat_map(|p| [p.1 - p.2, p.1 + p.2]).collect();
    ys.extend(fig.lines.iter().map(|l| l.1));
    let (y0, y1) = ys
        .iter()
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    let pad = ((y1 - y0) * 0.05).max(1.0);
    if x0 == x1 {
        x0 -= 0.5;
        x1 += 0.5;
    }
    let mut chart = ChartBuilder::on(root);
    chart
        .caption(&fig.title, ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70);
    let colors = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    macro_rules! body {
        ($chart:expr, $xs:expr) => {{
            let mut c = $chart;
            c.configure_mesh()
                .x_desc(&fig.x_label)
                .y_desc(&fig.y_label)
                .x_labels(8)
                .x_label_formatter(&|x| short(*x))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(|x| e(x.to_string()))?;
            for (i, curve) in fig.curves.iter().enumerate() {
                let color = colors[i % colors.len()];
                c.draw_series(LineSeries::new(
                    curve.points.iter().map(|p| (p.0, p.1)),
                    color.stroke_width(2),
                ))
                .map_err(|x| e(x.to_string()))?
                .label(&curve.name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
                c.draw_series(curve.points.iter().filter(|p| p.2 > 0.0).map(|p| {
                    ErrorBar::new_vertical(p.0, p.1 - p.2, p.1, p.1 + p.2, color.filled(), 8)
                }))
                .map_err(|x| e(x.to_string()))?;
                c.draw_series(
                    curve
                        .points
                        .iter()
                        .map(|p| Circle::new((p.0, p.1), 3, color.filled())),
                )
                .map_err(|x| e(x.to_string()))?;
            }
            for (i, (name, y)) in fig.lines.iter().enumerate() {
                let color = colors[(fig.curves.len() + i) % colors.len()];
                let y = *y;
                c.draw_series(DashedLineSeries::new(
                    $xs.iter().map(|&x| (x, y)),
                    8,
                    6,
                    color.stroke_width(2),
                ))
                .map_err(|x| e(x.to_string()))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::MiddleRight)
                .draw()
                .map_err(|x| e(x.to_string()))?;
        }};
    }
    if fig.log_x && x0 > 0.0 {
        let (lo, hi) = (x0 / 1.5, x1 * 1.5);
        let c = chart
            .build_cartesian_2d((lo..hi).log_scale(), (y0 - pad)..(y1 + pad))
            .map_err(|x| e(x.to_string()))?;
        body!(c, [lo, hi]);
    } else {
        let span = (x1 - x0) * 0.05;
        let (lo, hi) = (x0 - span, x1 + span);
        let c = chart
            .build_cartesian_2d(lo..hi, (y0 - pad)..(y1 + pad))
            .map_err(|x| e(x.to_string()))?;
        body!(c, [lo, hi]);
    }
    Ok(())
}

/// A tick label with at most 3 significant digits (1e-3, 0.005, 250, 1.5e4).
fn short(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-2 || x.abs() >= 1e5) {
        format!("{x:.1e}")
    } else {
        let s = format!("{x:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}
