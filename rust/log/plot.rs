//! The homework's figures, drawn with plotters: learning curves over iterations and sweep
//! plots, PNG, SVG or PDF by the output's extension. The legend has its own panel right of
//! the axes, so it never covers data; axes fit the data; each axis has one tick format.
use std::path::Path;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{Error, Result};

pub const WIDTH: u32 = 800;
pub const HEIGHT: u32 = 600;

/// The output formats, by extension.
pub const FORMATS: [&str; 3] = ["png", "svg", "pdf"];

/// matplotlib's default cycle (tab10), so figures look as students expect.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// How a curve shows its spread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spread {
    None,
    /// Vertical error bars of ± the third value of each point.
    Bars,
    /// A shaded band of ± the third value (parse_tensorboard.py's `--plot_mean_std`).
    Band,
}

/// One curve: a legend name, (x, y, spread) points, an optional colour.
#[derive(Debug, Clone)]
pub struct Curve {
    pub name: String,
    pub points: Vec<(f64, f64, f64)>,
    pub color: Option<RGBColor>,
    pub spread: Spread,
}

/// A horizontal reference line (an expert's or BC's return).
#[derive(Debug, Clone)]
pub struct RefLine {
    pub name: String,
    pub y: f64,
}

/// The x axis: linear, logarithmic, or named categories at 0, 1, 2, ...
#[derive(Debug, Clone, PartialEq)]
pub enum XAxis {
    Linear,
    Log,
    Categories(Vec<String>),
}

/// What to draw.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
    pub lines: Vec<RefLine>,
    pub x_axis: XAxis,
    /// Label exactly these x values (the swept values) instead of plotters' choice.
    pub x_ticks: Option<Vec<f64>>,
    /// A vertical dotted marker with its legend text (the swept flag's default).
    pub marker: Option<(f64, String)>,
    /// A last legend line saying what the error bars or bands are.
    pub note: Option<String>,
}

impl Figure {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Figure {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            curves: vec![],
            lines: vec![],
            x_axis: XAxis::Linear,
            x_ticks: None,
            marker: None,
            note: None,
        }
    }
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io(path, format!("drawing failed: {e}"))
}

/// Checks an output name's extension before anything is drawn or run.
pub fn check_format(path: &Path) -> Result<()> {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if FORMATS.contains(&e) => Ok(()),
        other => Err(Error::Config {
            name: "output_file".into(),
            message: format!(
                "{}: extension {} is not one of {}",
                path.display(),
                other.map_or_else(|| "(none)".into(), |e| format!("'{e}'")),
                FORMATS.join(", ")
            ),
        }),
    }
}

/// Writes `fig` to `path` (`.png`, `.svg` or `.pdf`), replacing any earlier figure atomically.
pub fn draw(fig: &Figure, path: &Path) -> Result<()> {
    check_format(path)?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    crate::outputs::write_atomic_with(path, |tmp| match ext {
        "png" => {
            let root = BitMapBackend::new(tmp, (WIDTH, HEIGHT)).into_drawing_area();
            render(fig, &root, path)?;
            root.present().map_err(|e| draw_err(path, e))
        }
        "svg" => {
            let svg = svg_text(fig, path)?;
            std::fs::write(tmp, svg).map_err(|e| draw_err(path, e))
        }
        _ => {
            let pdf = pdf_bytes(&svg_text(fig, path)?).map_err(|e| draw_err(path, e))?;
            std::fs::write(tmp, pdf).map_err(|e| draw_err(path, e))
        }
    })
}

fn svg_text(fig: &Figure, path: &Path) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        render(fig, &root, path)?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    Ok(svg)
}

/// A vector PDF of the SVG (svg2pdf, with the system's fonts), for LaTeX reports.
fn pdf_bytes(svg: &str) -> std::result::Result<Vec<u8>, String> {
    let mut options = svg2pdf::usvg::Options::default();
    let db = options.fontdb_mut();
    db.load_system_fonts();
    // The SVG asks for "sans-serif"; fontdb maps it to Arial, which Linux rarely has: use the
    // first common sans-serif family installed (fontconfig gives plotters' PNGs DejaVu Sans).
    let installed: Vec<String> = db
        .faces()
        .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
        .collect();
    let family = [
        "DejaVu Sans",
        "Liberation Sans",
        "Arial",
        "Helvetica",
        "Noto Sans",
    ]
    .into_iter()
    .find(|f| installed.iter().any(|i| i == f))
    .map(String::from)
    .or_else(|| installed.first().cloned())
    .ok_or("no fonts installed (Debian: fonts-dejavu-core)")?;
    db.set_sans_serif_family(family);
    let tree = svg2pdf::usvg::Tree::from_str(svg, &options).map_err(|e| e.to_string())?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions::default(),
    )
    .map_err(|e| e.to_string())
}

/// Tick labels with one number of decimals for the whole axis, chosen from its span: `4500`,
/// not `4500.0`; `0.015` where the span needs it; scientific only for extreme magnitudes.
#[derive(Debug, Clone, Copy)]
pub struct TickFormat {
    decimals: usize,
    scientific: bool,
}

impl TickFormat {
    /// The format for these tick values (as plotters will place them): the fewest decimals
    /// that show every one of them exactly.
    pub fn for_ticks(ticks: &[f64]) -> TickFormat {
        let magnitude = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
        if magnitude >= 1e6 || (magnitude > 0.0 && magnitude < 1e-3) {
            return TickFormat {
                decimals: 1,
                scientific: true,
            };
        }
        let needed = |t: f64| {
            (0..=6)
                .find(|&d| {
                    let k = 10f64.powi(d as i32);
                    ((t * k).round() / k - t).abs() <= 1e-9 * t.abs().max(1.0)
                })
                .unwrap_or(6)
        };
        TickFormat {
            decimals: ticks.iter().map(|&t| needed(t)).max().unwrap_or(0),
            scientific: false,
        }
    }

    /// The format for an axis from `lo` to `hi` with about `n` ticks.
    pub fn for_range(lo: f64, hi: f64, n: usize) -> TickFormat {
        let coord: plotters::coord::types::RangedCoordf64 = (lo..hi).into();
        TickFormat::for_ticks(&coord.key_points(n))
    }

    pub fn label(&self, x: f64) -> String {
        if self.scientific {
            format!("{x:.1e}")
        } else {
            // -0 prints as "0".
            let s = format!("{:.*}", self.decimals, x);
            if s.trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                s.trim_start_matches('-').to_string()
            } else {
                s
            }
        }
    }
}

/// A swept value's label: as short as it reads (1e-3, 0.005, 250).
pub fn value_label(x: f64) -> String {
    if x != 0.0 && (x.abs() < 1e-2 || x.abs() >= 1e5) {
        format!("{x:e}")
    } else {
        let s = format!("{x:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// Labels for the swept values in one style: all scientific when any needs it
/// (1e-3, 5e-3, 2e-2), else plain (0.05, 0.1, 0.2).
pub fn value_labels(xs: &[f64]) -> Vec<String> {
    let scientific = xs
        .iter()
        .any(|&x| x != 0.0 && (x.abs() < 1e-2 || x.abs() >= 1e5));
    xs.iter()
        .map(|&x| {
            if scientific && x != 0.0 {
                format!("{x:e}")
            } else {
                value_label(x)
            }
        })
        .collect()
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

struct Entry {
    text: String,
    color: RGBColor,
    kind: EntryKind,
}

enum EntryKind {
    Line,
    Dashed,
    Dotted,
    Text,
}

/// Legend text longer than this many characters wraps onto further rows.
const LEGEND_CHARS: usize = 26;

/// `text` in rows of at most `LEGEND_CHARS` characters, broken at spaces.
fn wrap(text: &str) -> Vec<String> {
    let mut rows: Vec<String> = vec![String::new()];
    for word in text.split(' ') {
        let last = rows.last_mut().expect("one row");
        if !last.is_empty() && last.chars().count() + 1 + word.chars().count() > LEGEND_CHARS {
            rows.push(word.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(word);
        }
    }
    rows
}

fn entries(fig: &Figure) -> Vec<Entry> {
    let mut out = Vec::new();
    for (i, c) in fig.curves.iter().enumerate() {
        out.push(Entry {
            text: c.name.clone(),
            color: c.color.unwrap_or(PALETTE[i % PALETTE.len()]),
            kind: EntryKind::Line,
        });
    }
    for (i, l) in fig.lines.iter().enumerate() {
        out.push(Entry {
            text: l.name.clone(),
            color: line_color(fig, i),
            kind: EntryKind::Dashed,
        });
    }
    if let Some((_, text)) = &fig.marker {
        out.push(Entry {
            text: text.clone(),
            color: BLACK,
            kind: EntryKind::Dotted,
        });
    }
    if let Some(note) = &fig.note {
        out.push(Entry {
            text: note.clone(),
            color: BLACK,
            kind: EntryKind::Text,
        });
    }
    out
}

fn line_color(fig: &Figure, i: usize) -> RGBColor {
    // Reference lines continue the palette after the curves, from its far end.
    PALETTE[(PALETTE.len() - 1 + PALETTE.len() * 4 - fig.curves.len() - i) % PALETTE.len()]
}

const FONT: &str = "sans-serif";
/// How many ticks plotters may place on each axis.
const X_LABELS: usize = 8;
const Y_LABELS: usize = 11;

fn render<DB: DrawingBackend>(
    fig: &Figure,
    root: &DrawingArea<DB, Shift>,
    path: &Path,
) -> Result<()> {
    let e = |x: String| draw_err(path, x);
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let Some((y0, y1)) = y_range(fig) else {
        return Err(Error::Config {
            name: "plot".into(),
            message: "nothing to plot".into(),
        });
    };
    let (x0, x1) = x_extent(fig);
    let legend = entries(fig);
    let font = (FONT, 15).into_font();
    let panel = legend_width(root, &legend, &font);
    let (plot_area, legend_area) = root.split_horizontally(WIDTH - panel);
    let title_size = title_size(root, &fig.title, (WIDTH - panel).saturating_sub(24));
    let mut chart = ChartBuilder::on(&plot_area);
    chart
        .caption(&fig.title, (FONT, title_size))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72);
    let y_fmt = TickFormat::for_range(y0, y1, Y_LABELS);
    let x_fmt = TickFormat::for_range(x0, x1, X_LABELS);
    let x_label = |x: &f64| x_tick_label(fig, &x_fmt, *x);
    let y_label = |y: &f64| y_fmt.label(*y);
    let axes = Axes {
        x: (x0, x1),
        y: (y0, y1),
        x_label: &x_label,
        y_label: &y_label,
        custom: custom_ticks(fig),
    };
    if fig.x_axis == XAxis::Log && x0 > 0.0 {
        let c = chart
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)
            .map_err(|x| e(x.to_string()))?;
        plot_body(c, fig, &plot_area, &axes).map_err(e)?;
    } else {
        let c = chart
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|x| e(x.to_string()))?;
        plot_body(c, fig, &plot_area, &axes).map_err(e)?;
    }
    draw_legend(&legend_area, &legend, &font).map_err(e)
}

/// The legend panel's width: as wide as its longest entry (within reason), right of the axes.
fn legend_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    legend: &[Entry],
    font: &FontDesc<'_>,
) -> u32 {
    let text_w = legend
        .iter()
        .flat_map(|en| wrap(&en.text))
        .map(|row| {
            root.estimate_text_size(&row, &TextStyle::from(font.clone()))
                .map_or(0, |s| s.0)
        })
        .max()
        .unwrap_or(0);
    (text_w + 48).clamp(120, WIDTH / 2)
}

/// A long title is set smaller until it fits over the axes, rather than cut at the edge.
fn title_size<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str, room: u32) -> u32 {
    let title_w = |size: u32| {
        root.estimate_text_size(title, &TextStyle::from((FONT, size).into_font()))
            .map_or(0, |s| s.0)
    };
    (11..=22).rev().find(|&z| title_w(z) <= room).unwrap_or(11)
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

/// Swept values and categories are labelled exactly, under their own ticks.
fn custom_ticks(fig: &Figure) -> Option<Vec<(f64, String)>> {
    match (&fig.x_axis, &fig.x_ticks) {
        (XAxis::Categories(c), _) => Some(
            c.iter()
                .enumerate()
                .map(|(i, n)| (i as f64, n.clone()))
                .collect(),
        ),
        (_, Some(t)) => Some(t.iter().copied().zip(value_labels(t)).collect()),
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
}

/// The mesh, the curves, the reference lines, the marker and the custom ticks, on a linear
/// or a log x axis.
fn plot_body<DB, X>(
    mut c: ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    fig: &Figure,
    area: &DrawingArea<DB, Shift>,
    axes: &Axes<'_>,
) -> std::result::Result<(), String>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let n_x_labels = if axes.custom.is_some() { 0 } else { X_LABELS };
    c.configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .x_labels(n_x_labels)
        .y_labels(Y_LABELS)
        .x_label_formatter(axes.x_label)
        .y_label_formatter(axes.y_label)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(BLACK.mix(0.08))
        .draw()
        .map_err(err)?;
    for (i, curve) in fig.curves.iter().enumerate() {
        draw_curve(
            &mut c,
            curve,
            curve.color.unwrap_or(PALETTE[i % PALETTE.len()]),
        )
        .map_err(err)?;
    }
    let ((x0, x1), (y0, y1)) = (axes.x, axes.y);
    for (i, line) in fig.lines.iter().enumerate() {
        let color = line_color(fig, i);
        c.draw_series(DashedLineSeries::new(
            [(x0, line.y), (x1, line.y)],
            8,
            6,
            color.stroke_width(2),
        ))
        .map_err(err)?;
    }
    if let Some((x, _)) = fig.marker {
        c.draw_series(DashedLineSeries::new(
            [(x, y0), (x, y1)],
            2,
            4,
            BLACK.stroke_width(1),
        ))
        .map_err(err)?;
    }
    let style = TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Center, VPos::Top));
    for (x, label) in axes.custom.iter().flatten() {
        let (px, py) = c.backend_coord(&(*x, y0));
        area.draw(&PathElement::new(vec![(px, py), (px, py + 5)], BLACK))
            .map_err(err)?;
        area.draw(&Text::new(label.as_str(), (px, py + 8), style.clone()))
            .map_err(err)?;
    }
    Ok(())
}

/// One curve: its band, line, error bars and points.
fn draw_curve<DB, X>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, RangedCoordf64>>,
    curve: &Curve,
    color: RGBColor,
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
        color.stroke_width(2),
    ))?;
    if curve.spread == Spread::Bars {
        c.draw_series(curve.points.iter().filter(|p| p.2 > 0.0).map(|p| {
            ErrorBar::new_vertical(p.0, p.1 - p.2, p.1, p.1 + p.2, color.stroke_width(1), 8)
        }))?;
    }
    if curve.spread != Spread::Band {
        c.draw_series(
            curve
                .points
                .iter()
                .map(|p| Circle::new((p.0, p.1), 3, color.filled())),
        )?;
    }
    Ok(())
}

/// The legend panel: one row per entry, a line sample and its text, from the top of the axes.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    legend: &[Entry],
    font: &FontDesc,
) -> std::result::Result<(), String> {
    let row = 22;
    let mut y = 60;
    for en in legend {
        let sample = match en.kind {
            EntryKind::Text => None,
            EntryKind::Line => Some((1u32, 0u32)),
            EntryKind::Dashed => Some((6, 4)),
            EntryKind::Dotted => Some((2, 3)),
        };
        let text_x = if let Some((dash, gap)) = sample {
            let style = en.color.stroke_width(2);
            if gap == 0 {
                area.draw(&PathElement::new(vec![(4, y), (30, y)], style))
                    .map_err(|e| e.to_string())?;
            } else {
                let mut x = 4;
                while x < 30 {
                    let end = (x + dash as i32).min(30);
                    area.draw(&PathElement::new(vec![(x, y), (end, y)], style))
                        .map_err(|e| e.to_string())?;
                    x = end + gap as i32;
                }
            }
            38
        } else {
            4
        };
        for line in wrap(&en.text) {
            area.draw(&Text::new(
                line,
                (text_x, y - 8),
                font.clone().color(&BLACK),
            ))
            .map_err(|e| e.to_string())?;
            y += row;
        }
        y += 4;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_tick_format_per_axis() {
        let f = TickFormat::for_range(0.0, 4500.0, 11);
        assert_eq!(f.label(4500.0), "4500");
        assert_eq!(f.label(-0.0), "0");
        let f = TickFormat::for_range(-0.2, 7.2, 8);
        assert_eq!(f.label(3.0), "3");
        let f = TickFormat::for_ticks(&[0.015, 0.02, 0.025]);
        assert_eq!(
            (f.label(0.015), f.label(0.02), f.label(0.025)),
            ("0.015".into(), "0.020".into(), "0.025".into())
        );
        assert_eq!(value_label(1e-3), "1e-3");
        assert_eq!(value_label(5e-3), "5e-3");
        assert_eq!(value_label(0.05), "0.05");
        assert_eq!(value_label(250.0), "250");
        assert_eq!(value_labels(&[1e-3, 5e-3, 2e-2]), ["1e-3", "5e-3", "2e-2"]);
        assert_eq!(value_labels(&[0.05, 0.1]), ["0.05", "0.1"]);
    }
}
