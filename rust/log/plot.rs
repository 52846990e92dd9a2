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

/// A figure's size as matplotlib's `figsize` (inches) and `dpi` (PNG pixels per inch; SVG and
/// PDF are drawn in points, 72 an inch, so a PDF's page is the figure's size in points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigSize {
    pub width_in: f64,
    pub height_in: f64,
    pub dpi: f64,
}

impl Default for FigSize {
    /// matplotlib's defaults: 6.4 × 4.8 inches at 100 dpi.
    fn default() -> FigSize {
        FigSize {
            width_in: 6.4,
            height_in: 4.8,
            dpi: 100.0,
        }
    }
}

impl FigSize {
    /// The canvas in the output's units (pixels for PNG; tenths of a point for SVG and PDF,
    /// which say their size in points) and how many of them make a point.
    fn canvas(&self, raster: bool) -> ((u32, u32), f64) {
        let per_inch = if raster { self.dpi } else { 720.0 };
        let size = |inches: f64| (inches * per_inch).round().max(1.0) as u32;
        ((size(self.width_in), size(self.height_in)), per_inch / 72.0)
    }

    /// The size's own rules: positive, finite, and at most 50 inches by 100 000 pixels.
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(Error::Config {
                name: name.into(),
                message,
            })
        };
        for v in [self.width_in, self.height_in] {
            if !(v > 0.0 && v <= 50.0) {
                return bad("figsize", format!("inches must lie in (0, 50] (got {v})"));
            }
        }
        if !(self.dpi >= 10.0 && self.dpi <= 1000.0) {
            return bad("dpi", format!("must lie in [10, 1000] (got {})", self.dpi));
        }
        Ok(())
    }
}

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
    pub size: FigSize,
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
            size: FigSize::default(),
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
            let (dims, k) = fig.size.canvas(true);
            let root = BitMapBackend::new(tmp, dims).into_drawing_area();
            render(fig, &root, path, k)?;
            root.present().map_err(|e| draw_err(path, e))
        }
        "svg" => {
            let svg = svg_text(fig, path, "pt")?;
            std::fs::write(tmp, svg).map_err(|e| draw_err(path, e))
        }
        _ => {
            let pdf = pdf_bytes(&svg_text(fig, path, "")?).map_err(|e| draw_err(path, e))?;
            std::fs::write(tmp, pdf).map_err(|e| draw_err(path, e))
        }
    })
}

/// The figure as SVG, its size in `unit` (`pt` for an SVG file, as matplotlib writes it; none
/// for svg2pdf, which takes user units as points).
fn svg_text(fig: &Figure, path: &Path, unit: &str) -> Result<String> {
    let mut svg = String::new();
    {
        let (dims, k) = fig.size.canvas(false);
        let root = SVGBackend::with_string(&mut svg, dims).into_drawing_area();
        render(fig, &root, path, k)?;
        root.present().map_err(|e| draw_err(path, e))?;
    }
    // The canvas is in tenths of a point: the document says its size in points (so a PDF's
    // page is figsize × 72 pt, 460.8 × 345.6 for matplotlib's 6.4 × 4.8).
    let (w, h) = fig.size.canvas(false).0;
    let units = format!("width=\"{w}\" height=\"{h}\"");
    let points = format!(
        "width=\"{}{unit}\" height=\"{}{unit}\"",
        w as f64 / 10.0,
        h as f64 / 10.0
    );
    Ok(svg.replacen(&units, &points, 1))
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

/// Legend text longer than this many characters wraps onto further rows (fewer where the
/// figure is narrow: the legend panel takes at most 40% of it).
const LEGEND_CHARS: usize = 26;

/// `text` in rows of at most `chars` characters, broken at spaces.
fn wrap(text: &str, chars: usize) -> Vec<String> {
    let mut rows: Vec<String> = vec![String::new()];
    // A word longer than a row (a flag's name) is cut into rows of its own.
    let words = text.split(' ').flat_map(|w| {
        let c: Vec<char> = w.chars().collect();
        c.chunks(chars.max(1))
            .map(|p| p.iter().collect::<String>())
            .collect::<Vec<_>>()
    });
    for word in words {
        let last = rows.last_mut().expect("one row");
        if !last.is_empty() && last.chars().count() + 1 + word.chars().count() > chars {
            rows.push(word);
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(&word);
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
/// How many ticks plotters may place on each axis, at most and at least: one per 45 pt of
/// axes across, one per 28 pt up.
const X_LABELS: (f64, f64) = (8.0, 3.0);
const Y_LABELS: (f64, f64) = (11.0, 4.0);

/// Lengths in points, matplotlib's: 10 pt text (the title 12), 1.5 pt lines.
struct Pt(f64);

impl Pt {
    /// `v` points in the canvas's units.
    fn px(&self, v: f64) -> f64 {
        v * self.0
    }
    /// A font of `v` points as plotters sizes fonts (it sets text at size / 1.24).
    fn font(&self, v: f64) -> f64 {
        self.px(v * 1.24)
    }
    fn u(&self, v: f64) -> u32 {
        self.px(v).round().max(1.0) as u32
    }
    fn i(&self, v: f64) -> i32 {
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
        return Err(Error::Config {
            name: "plot".into(),
            message: "nothing to plot".into(),
        });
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
        custom: custom_ticks(fig),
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

/// The legend panel's width: as wide as its longest entry (within reason), right of the axes.
fn legend_width<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    legend: &[Entry],
    font: &FontDesc<'_>,
    pt: &Pt,
    chars: usize,
) -> u32 {
    let text_w = legend
        .iter()
        .flat_map(|en| wrap(&en.text, chars))
        .map(|row| {
            root.estimate_text_size(&row, &TextStyle::from(font.clone()))
                .map_or(0, |s| s.0)
        })
        .max()
        .unwrap_or(0);
    let most = (root.dim_in_pixel().0 as f64 * 0.4) as u32;
    (text_w + pt.u(34.0)).clamp(pt.u(60.0).min(most), most)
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
        c.draw_series(DashedLineSeries::new(
            [(x0, line.y), (x1, line.y)],
            pt.u(5.5),
            pt.u(4.0),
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
    for (x, label) in axes.custom.iter().flatten() {
        let (px, py) = c.backend_coord(&(*x, y0));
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

/// The legend panel: one row per entry, a line sample and its text, from the top of the axes.
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    legend: &[Entry],
    font: &FontDesc,
    pt: &Pt,
    chars: usize,
) -> std::result::Result<(), String> {
    // Rows of 10 pt text, from the top of the axes (below the title).
    let row = pt.i(15.0);
    let mut y = pt.i(40.0);
    let (x0, x1) = (pt.i(3.0), pt.i(22.0));
    for en in legend {
        // Dash and gap lengths in points.
        let sample = match en.kind {
            EntryKind::Text => None,
            EntryKind::Line => Some((1.0, 0.0)),
            EntryKind::Dashed => Some((4.5, 3.0)),
            EntryKind::Dotted => Some((1.5, 2.2)),
        };
        let text_x = if let Some((dash, gap)) = sample {
            let style = en.color.stroke_width(pt.u(1.5));
            if gap == 0.0 {
                area.draw(&PathElement::new(vec![(x0, y), (x1, y)], style))
                    .map_err(|e| e.to_string())?;
            } else {
                let mut x = x0;
                while x < x1 {
                    let end = (x + pt.i(dash).max(1)).min(x1);
                    area.draw(&PathElement::new(vec![(x, y), (end, y)], style))
                        .map_err(|e| e.to_string())?;
                    x = end + pt.i(gap).max(1);
                }
            }
            pt.i(27.0)
        } else {
            x0
        };
        for line in wrap(&en.text, chars) {
            area.draw(&Text::new(
                line,
                (text_x, y - pt.i(5.5)),
                font.clone().color(&BLACK),
            ))
            .map_err(|e| e.to_string())?;
            y += row;
        }
        y += pt.i(3.0);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_rows_break_at_spaces_and_cut_longer_words() {
        assert_eq!(wrap("default --lr 5e-3", 26), ["default --lr 5e-3"]);
        assert_eq!(
            wrap("default --num_agent_train_steps_per_iter 1000", 20),
            ["default", "--num_agent_train_st", "eps_per_iter 1000"]
        );
    }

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
