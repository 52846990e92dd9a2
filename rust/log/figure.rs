//! What a figure holds, apart from how it is drawn: its size (matplotlib's figsize and dpi),
//! the output formats, the palette, curves, reference lines and the axes' kind.
use std::path::Path;

use plotters::style::RGBColor;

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
    pub(super) fn canvas(&self, raster: bool) -> ((u32, u32), f64) {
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

/// A horizontal reference line (an expert's or BC's return): `color` None continues the
/// palette after the curves; a line about one env's curve takes that curve's colour.
#[derive(Debug, Clone)]
pub struct RefLine {
    pub name: String,
    pub y: f64,
    pub color: Option<RGBColor>,
    pub dash: Dash,
}

impl RefLine {
    /// A dashed line in the palette's next free colour.
    pub fn new(name: String, y: f64) -> RefLine {
        RefLine {
            name,
            y,
            color: None,
            dash: Dash::Dashed,
        }
    }
}

/// How a reference line is drawn: an expert's dashed, BC's beside DAgger dotted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dash {
    Dashed,
    Dotted,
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
