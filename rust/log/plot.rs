//! Drawing figures with plotters: PNG, SVG or PDF by the output's extension, one figure or a
//! grid of panels; axes that fit the data, the curves, reference lines and custom ticks. The
//! legend has its own panel right of the axes (`legend`), so it never covers data.
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{Curve, Dash, FigSize, Figure, PALETTE, Spread, XAxis, check_format};
use super::legend::{LEGEND_CHARS, draw_legend, entries, legend_width, line_color};
use super::pdf::PdfBackend;
use super::ticks::{TickFormat, value_label, value_labels};
use crate::error::{Error, Result};

fn draw_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io(path, format!("drawing failed: {e}"))
}

/// Writes `fig` to `path` (`.png`, `.svg` or `.pdf`), replacing any earlier figure atomically.
pub fn draw(fig: &Figure, path: &Path) -> Result<()> {
    draw_panels(std::slice::from_ref(fig), path)
}

/// `figs` as panels of one file the size of the first (matplotlib's `subplots`): up to three
/// stacked in one column (matplotlib's `subplots(n)`), more in a grid of ⌈√n⌉ columns, each
/// panel with its own axes and legend.
pub fn draw_panels(figs: &[Figure], path: &Path) -> Result<()> {
    check_format(path)?;
    let Some(size) = figs.first().map(|f| f.size) else {
        return Err(nothing_to_plot());
    };
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    crate::outputs::write_atomic_with(path, |tmp| match ext {
        "png" => {
            let (dims, k) = size.canvas(true);
            let root = BitMapBackend::new(tmp, dims).into_drawing_area();
            render_panels(figs, &root, path, k)?;
            root.present().map_err(|e| draw_err(path, e))
        }
        "svg" => {
            let svg = svg_text(figs, size, path)?;
            std::fs::write(tmp, svg).map_err(|e| draw_err(path, e))
        }
        _ => {
            // The SVG's canvas (tenths of a point), drawn as PDF: the page is in points.
            let (dims, k) = size.canvas(false);
            let mut pdf = Vec::new();
            {
                let root = PdfBackend::new(&mut pdf, dims).into_drawing_area();
                render_panels(figs, &root, path, k)?;
                root.present().map_err(|e| draw_err(path, e))?;
            }
            std::fs::write(tmp, pdf).map_err(|e| draw_err(path, e))
        }
    })
}

fn nothing_to_plot() -> Error {
    Error::Config {
        name: "plot".into(),
        message: "nothing to plot".into(),
    }
}

/// Each figure in its cell of the grid; `k` canvas units make a point.
fn render_panels<DB: DrawingBackend>(
    figs: &[Figure],
    root: &DrawingArea<DB, Shift>,
    path: &Path,
    k: f64,
) -> Result<()> {
    if let [fig] = figs {
        return render(fig, root, path, k);
    }
    root.fill(&WHITE)
        .map_err(|x| draw_err(path, x.to_string()))?;
    let cols = if figs.len() <= 3 {
        1
    } else {
        (figs.len() as f64).sqrt().ceil() as usize
    };
    let rows = figs.len().div_ceil(cols);
    for (fig, cell) in figs.iter().zip(root.split_evenly((rows, cols))) {
        render(fig, &cell, path, k)?;
    }
    Ok(())
}

/// The figures as SVG, their size in points (as matplotlib writes it).
fn svg_text(figs: &[Figure], size: FigSize, path: &Path) -> Result<String> {
    let mut svg = String::new();
    {
        let (dims, k) = size.canvas(false);
        let root = SVGBackend::with_string(&mut svg, dims).into_drawing_area();
        render_panels(figs, &root, path, k)?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    // The canvas is in tenths of a point: the document says its size in points (so a PDF's
    // page is figsize × 72 pt, 460.8 × 345.6 for matplotlib's 6.4 × 4.8).
    let (w, h) = size.canvas(false).0;
    let units = format!("width=\"{w}\" height=\"{h}\"");
    let points = format!(
        "width=\"{}pt\" height=\"{}pt\"",
        w as f64 / 10.0,
        h as f64 / 10.0
    );
    Ok(svg.replacen(&units, &points, 1))
}

fn y_range(fig: &Figure) -> Option<(f64, f64)> {
    let mut ys: Vec<f64> = fig
        .curves
        .iter()
        .flat_map(|c| c.points.iter().flat_map(|p| [p.1 - p.2, p.1 + p.2]))
        .collect();
    ys.extend(fig.lines.iter().map(|l| l.y));
    let (lo, hi) = ys
        .iter()
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    if !lo.is_finite() {
        return None;
    }
    // 5% of the span either side; a flat series gets 5% of its value (a loss of 0.02 is drawn
    // around 0.02, not flat in [-1, 1]).
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        0.5
    };
    Some((lo - pad, hi + pad))
}

fn x_extent(fig: &Figure) -> (f64, f64) {
    let xs = fig.curves.iter().flat_map(|c| c.points.iter().map(|p| p.0));
    let (lo, hi) = xs
        .chain(fig.marker.iter().map(|m| m.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    match &fig.x_axis {
        XAxis::Categories(c) => (-0.5, c.len() as f64 - 0.5),
        XAxis::Log if lo > 0.0 => (lo / 1.3, hi * 1.3),
        _ if hi > lo => (lo - 0.03 * (hi - lo), hi + 0.03 * (hi - lo)),
        _ => (lo - 0.5, hi + 0.5),
    }
}

pub(super) const FONT: &str = "sans-serif";
/// How many ticks plotters may place on each axis, at most and at least: one per 45 pt of
/// axes across, one per 28 pt up.
const X_LABELS: (f64, f64) = (8.0, 3.0);
const Y_LABELS: (f64, f64) = (11.0, 4.0);

/// Lengths in points, matplotlib's: 10 pt text (the title 12), 1.5 pt lines.
pub(super) struct Pt(pub(super) f64);

impl Pt {
    /// `v` points in the canvas's units.
    pub(super) fn px(&self, v: f64) -> f64 {
        v * self.0
    }
    /// A font of `v` points as plotters sizes fonts (it sets text at size / 1.24).
    pub(super) fn font(&self, v: f64) -> f64 {
        self.px(v * 1.24)
    }
    pub(super) fn u(&self, v: f64) -> u32 {
        self.px(v).round().max(1.0) as u32
    }
    pub(super) fn i(&self, v: f64) -> i32 {
        self.px(v).round() as i32
    }
}

/// Draws `fig` on `root`; `k` canvas units make a point.
fn render<DB: DrawingBackend>(
    fig: &Figure,
    root: &DrawingArea<DB, Shift>,
    path: &Path,
    k: f64,
) -> Result<()> {
    let pt = Pt(k);
    let (width, height) = root.dim_in_pixel();
    let width_pt = width as f64 / k;
    let chars = ((0.4 * width_pt - 34.0) / 5.6).clamp(10.0, LEGEND_CHARS as f64) as usize;
    let e = |x: String| draw_err(path, x);
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let Some((y0, y1)) = y_range(fig) else {
        return Err(nothing_to_plot());
    };
    let (x0, x1) = x_extent(fig);
    let legend = entries(fig);
    let font = (FONT, pt.font(10.0)).into_font();
    let panel = legend_width(root, &legend, &font, &pt, chars);
    let (plot_area, legend_area) = root.split_horizontally(width - panel);
    let title_size = title_size(
        root,
        &fig.title,
        (width - panel).saturating_sub(pt.u(18.0)),
        &pt,
    );
    let mut chart = ChartBuilder::on(&plot_area);
    chart
        .caption(&fig.title, (FONT, title_size))
        .margin(pt.u(9.0))
        .x_label_area_size(pt.u(34.0))
        .y_label_area_size(pt.u(50.0));
    let ticks = |room_pt: f64, per: f64, (most, least): (f64, f64)| {
        (room_pt / per).clamp(least, most) as usize
    };
    let n_x = ticks((width - panel) as f64 / k - 70.0, 45.0, X_LABELS);
    let n_y = ticks(height as f64 / k - 80.0, 28.0, Y_LABELS);
    let y_fmt = TickFormat::for_range(y0, y1, n_y);
    let x_fmt = TickFormat::for_range(x0, x1, n_x);
    let x_label = |x: &f64| x_tick_label(fig, &x_fmt, *x);
    let y_label = |y: &f64| y_fmt.label(*y);
    let axes = Axes {
        x: (x0, x1),
        y: (y0, y1),
        x_label: &x_label,
        y_label: &y_label,
        custom: custom_ticks(fig, (width - panel) as f64 / k - 70.0),
        n_x,
        n_y,
    };
    if fig.x_axis == XAxis::Log && x0 > 0.0 {
        let c = chart
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(|x| e(x.to_string()))?;
        plot_body(c, fig, &plot_area, &axes, &pt).map_err(e)?;
    } else {
        let c = chart
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(x.to_string()))?;
        plot_body(c, fig, &plot_area, &axes, &pt).map_err(e)?;
    }
    draw_legend(&legend_area, &legend, &font, &pt, chars).map_err(e)
}

/// A long title is set smaller until it fits over the axes, rather than cut at the edge.
fn title_size<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    room: u32,
    pt: &Pt,
) -> f64 {
    let title_w = |size: f64| {
        root.estimate_text_size(title, &TextStyle::from((FONT, size).into_font()))
            .map_or(0, |s| s.0)
    };
    // matplotlib's 12 pt ("large"), down to 8 pt in half points.
    (16..=24)
        .rev()
        .map(|half| pt.font(half as f64 / 2.0))
        .find(|&z| title_w(z) <= room)
        .unwrap_or(pt.font(8.0))
}

/// What plotters writes under an x tick: a category's name, nothing where the figure draws
/// its own ticks (plotters would add its own on a log axis), else the axis's one format.
fn x_tick_label(fig: &Figure, x_fmt: &TickFormat, x: f64) -> String {
    if let XAxis::Categories(c) = &fig.x_axis {
        let i = x.round();
        return if (x - i).abs() < 1e-9 && i >= 0.0 && (i as usize) < c.len() {
            c[i as usize].clone()
        } else {
            String::new()
        };
    }
    if fig.x_ticks.is_some() {
        String::new()
    } else if fig.x_axis == XAxis::Log {
        value_label(x)
    } else {
        x_fmt.label(x)
    }
}

/// Swept values and categories are labelled exactly, under their own ticks; values, where
/// their labels would not fit side by side in `room_pt` points of axis, every k-th of them
/// (the first kept), so that no two labels touch.
fn custom_ticks(fig: &Figure, room_pt: f64) -> Option<Vec<(f64, String)>> {
    match (&fig.x_axis, &fig.x_ticks) {
        (XAxis::Categories(c), _) => Some(
            c.iter()
                .enumerate()
                .map(|(i, n)| (i as f64, n.clone()))
                .collect(),
        ),
        (_, Some(t)) => {
            let ticks: Vec<(f64, String)> = t.iter().copied().zip(value_labels(t)).collect();
            // A 10 pt digit is about 6.4 pt wide; 10 pt between labels.
            let widest = ticks.iter().map(|(_, l)| l.chars().count()).max()?;
            let fit = ((room_pt / (widest as f64 * 6.4 + 10.0)).floor() as usize).max(2);
            let every = ticks.len().div_ceil(fit);
            Some(ticks.into_iter().step_by(every.max(1)).collect())
        }
        _ => None,
    }
}

/// The axes' extent and tick labels, whatever the x axis's scale.
struct Axes<'a> {
    x: (f64, f64),
    y: (f64, f64),
    x_label: &'a dyn Fn(&f64) -> String,
    y_label: &'a dyn Fn(&f64) -> String,
    custom: Option<Vec<(f64, String)>>,
    /// How many ticks plotters may place on each axis.
    n_x: usize,
    n_y: usize,
}

/// The mesh, the curves, the reference lines, the marker and the custom ticks, on a linear
/// or a log x axis.
fn plot_body<DB, X>(
    mut c: ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    fig: &Figure,
    area: &DrawingArea<DB, Shift>,
    axes: &Axes<'_>,
    pt: &Pt,
) -> std::result::Result<(), String>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let n_x_labels = if axes.custom.is_some() { 0 } else { axes.n_x };
    c.configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .x_labels(n_x_labels)
        .y_labels(axes.n_y)
        .x_label_formatter(axes.x_label)
        .y_label_formatter(axes.y_label)
        .label_style((FONT, pt.font(10.0)))
        .axis_desc_style((FONT, pt.font(10.0)))
        .set_all_tick_mark_size(pt.u(3.5))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(err)?;
    for (i, curve) in fig.curves.iter().enumerate() {
        draw_curve(
            &mut c,
            curve,
            curve.color.unwrap_or(PALETTE[i % PALETTE.len()]),
            pt,
        )
        .map_err(err)?;
    }
    let ((x0, x1), (y0, y1)) = (axes.x, axes.y);
    for (i, line) in fig.lines.iter().enumerate() {
        let color = line_color(fig, i);
        let (dash, gap) = match line.dash {
            Dash::Dashed => (5.5, 4.0),
            Dash::Dotted => (1.5, 2.5),
        };
        c.draw_series(DashedLineSeries::new(
            [(x0, line.y), (x1, line.y)],
            pt.u(dash),
            pt.u(gap),
            color.stroke_width(pt.u(1.5)),
        ))
        .map_err(err)?;
    }
    if let Some((x, _)) = fig.marker {
        c.draw_series(DashedLineSeries::new(
            [(x, y0), (x, y1)],
            pt.u(1.5),
            pt.u(3.0),
            BLACK.stroke_width(pt.u(0.8)),
        ))
        .map_err(err)?;
    }
    let style =
        TextStyle::from((FONT, pt.font(10.0)).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    // The chart maps to the whole canvas; `area` draws relative to its own corner (a panel's).
    let (bx, by) = area.get_base_pixel();
    for (x, label) in axes.custom.iter().flatten() {
        let (px, py) = c.backend_coord(&(*x, y0));
        let (px, py) = (px - bx, py - by);
        area.draw(&PathElement::new(
            vec![(px, py), (px, py + pt.i(3.5))],
            BLACK,
        ))
        .map_err(err)?;
        area.draw(&Text::new(
            label.as_str(),
            (px, py + pt.i(5.5)),
            style.clone(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// One curve: its band, line, error bars and points.
fn draw_curve<DB, X>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    curve: &Curve,
    color: RGBColor,
    pt: &Pt,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
{
    if curve.spread == Spread::Band {
        let upper = curve.points.iter().map(|p| (p.0, p.1 + p.2));
        let lower = curve.points.iter().rev().map(|p| (p.0, p.1 - p.2));
        c.draw_series(std::iter::once(Polygon::new(
            upper.chain(lower).collect::<Vec<_>>(),
            color.mix(0.3).filled(),
        )))?;
    }
    c.draw_series(LineSeries::new(
        curve.points.iter().map(|p| (p.0, p.1)),
        color.stroke_width(pt.u(1.5)),
    ))?;
    if curve.spread == Spread::Bars {
        let (w, cap) = (pt.u(1.0), pt.u(6.0));
        c.draw_series(curve.points.iter().filter(|p| p.2 > 0.0).map(|p| {
            ErrorBar::new_vertical(p.0, p.1 - p.2, p.1, p.1 + p.2, color.stroke_width(w), cap)
        }))?;
    }
    if curve.spread != Spread::Band {
        let r = pt.u(2.2);
        c.draw_series(
            curve
                .points
                .iter()
                .map(|p| Circle::new((p.0, p.1), r, color.filled())),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_ticks_too_wide_to_sit_side_by_side_are_thinned_never_overlapped() {
        let mut fig = Figure::new("t", "Env steps", "Eval_AverageReturn");
        fig.x_ticks = Some(vec![2500.0, 5000.0, 7500.0, 10000.0, 12500.0]);
        let labels = |room: f64| -> Vec<String> {
            custom_ticks(&fig, room)
                .unwrap()
                .into_iter()
                .map(|(_, l)| l)
                .collect()
        };
        // Five 5-digit labels need about 210 pt side by side.
        assert_eq!(labels(300.0), ["2500", "5000", "7500", "10000", "12500"]);
        assert_eq!(labels(100.0), ["2500", "10000"]);
        assert_eq!(labels(170.0), ["2500", "7500", "12500"]);
    }
}
