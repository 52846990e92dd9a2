//! A plotters backend that draws a figure straight into a vector PDF (pdf-writer): lines,
//! rectangles, circles and polygons as PDF paths, text in the PDF's built-in Helvetica (one of
//! the 14 fonts every reader has, so no font file is looked up or embedded).
//!
//! The canvas is the SVG's (tenths of a point, y down) and the text is placed as the SVG
//! backend places it (its font size, anchors and rotations), so a PDF is the SVG figure in
//! Helvetica.
use std::io::Write;

use pdf_writer::{Content, Filter, Finish, Name, Pdf, Rect, Ref, Str};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontTransform,
};

/// Helvetica's advance widths (its AFM, in 1/1000 em) for ASCII 32..=126.
const HELVETICA: [u16; 95] = [
    278, 278, 355, 556, 556, 889, 667, 191, 333, 333, 389, 584, 278, 333, 278, 278, 556, 556, 556,
    556, 556, 556, 556, 556, 556, 556, 278, 278, 584, 584, 584, 556, 1015, 667, 667, 722, 722, 667,
    611, 778, 722, 278, 500, 667, 556, 833, 722, 778, 667, 778, 722, 667, 611, 722, 667, 944, 667,
    667, 611, 278, 278, 278, 469, 556, 333, 556, 556, 500, 556, 556, 278, 556, 556, 222, 222, 500,
    222, 833, 556, 556, 556, 556, 333, 500, 278, 556, 500, 722, 500, 500, 500, 334, 260, 334, 584,
];

/// The characters past ASCII that figures use, as (char, WinAnsiEncoding byte, Helvetica width).
const WIN_ANSI: [(char, u8, u16); 7] = [
    ('±', 0xB1, 584),
    ('–', 0x96, 556),
    ('—', 0x97, 1000),
    ('×', 0xD7, 584),
    ('°', 0xB0, 400),
    ('µ', 0xB5, 556),
    ('·', 0xB7, 278),
];

/// Helvetica's x-height in em: the SVG backend centres text with `dy="0.5ex"`.
const X_HEIGHT: f32 = 0.523;

/// `text` in WinAnsiEncoding with its width in em; a character Helvetica lacks becomes `?`.
fn encode(text: &str) -> (Vec<u8>, f32) {
    let mut width = 0u32;
    let bytes = text
        .chars()
        .map(|c| {
            let (byte, w) = match c as u32 {
                32..=126 => (c as u8, HELVETICA[c as usize - 32]),
                _ => WIN_ANSI
                    .iter()
                    .find(|(k, _, _)| *k == c)
                    .map_or((b'?', 556), |&(_, b, w)| (b, w)),
            };
            width += u32::from(w);
            byte
        })
        .collect();
    (bytes, width as f32 / 1000.0)
}

/// Draws into a PDF of one page the size of the canvas; `present` writes it into `out`.
pub struct PdfBackend<'a> {
    out: &'a mut Vec<u8>,
    size: (u32, u32),
    content: Content,
    /// Each transparency used, in the order of the page's graphics states `A0`, `A1`...
    alphas: Vec<f32>,
}

impl<'a> PdfBackend<'a> {
    /// A page of `size` canvas units (tenths of a point).
    pub fn new(out: &'a mut Vec<u8>, size: (u32, u32)) -> Self {
        let mut content = Content::new();
        // Canvas units are tenths of a point with y down; the page's are points with y up.
        content.transform([0.1, 0.0, 0.0, -0.1, 0.0, size.1 as f32 / 10.0]);
        PdfBackend {
            out,
            size,
            content,
            alphas: Vec::new(),
        }
    }

    /// Sets the colour (stroking or filling) and its transparency for what is drawn next.
    fn paint(&mut self, color: BackendColor, stroke: bool) {
        let [r, g, b] = color.rgb.into();
        let (r, g, b) = (r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0);
        if stroke {
            self.content.set_stroke_rgb(r, g, b);
        } else {
            self.content.set_fill_rgb(r, g, b);
        }
        let alpha = color.alpha.clamp(0.0, 1.0) as f32;
        let k = match self.alphas.iter().position(|&a| a == alpha) {
            Some(k) => k,
            None => {
                self.alphas.push(alpha);
                self.alphas.len() - 1
            }
        };
        self.content
            .set_parameters(Name(format!("A{k}").as_bytes()));
    }

    /// The polyline through `points` as the current path; false when there are none.
    fn trace(&mut self, points: impl IntoIterator<Item = BackendCoord>) -> bool {
        let mut points = points.into_iter();
        let Some((x, y)) = points.next() else {
            return false;
        };
        self.content.move_to(x as f32, y as f32);
        for (x, y) in points {
            self.content.line_to(x as f32, y as f32);
        }
        true
    }

    fn stroke_style<S: BackendStyle>(&mut self, style: &S) {
        self.paint(style.color(), true);
        self.content.set_line_width(style.stroke_width() as f32);
    }

    /// The page, its Helvetica and its transparencies around the drawing, compressed.
    fn document(&mut self) -> std::io::Result<Vec<u8>> {
        let content = std::mem::replace(&mut self.content, Content::new()).finish();
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&content)?;
        let content = z.finish()?;
        let (catalog, pages, page, font, contents) = (
            Ref::new(1),
            Ref::new(2),
            Ref::new(3),
            Ref::new(4),
            Ref::new(5),
        );
        let alpha_ref = |k: usize| Ref::new(6 + k as i32);
        let mut pdf = Pdf::new();
        pdf.catalog(catalog).pages(pages);
        pdf.pages(pages).kids([page]).count(1);
        let mut p = pdf.page(page);
        let (w, h) = (self.size.0 as f32 / 10.0, self.size.1 as f32 / 10.0);
        p.media_box(Rect::new(0.0, 0.0, w, h));
        p.parent(pages);
        p.contents(contents);
        let mut resources = p.resources();
        resources.fonts().pair(Name(b"F1"), font);
        let mut states = resources.ext_g_states();
        for k in 0..self.alphas.len() {
            states.pair(Name(format!("A{k}").as_bytes()), alpha_ref(k));
        }
        states.finish();
        resources.finish();
        p.finish();
        pdf.type1_font(font)
            .base_font(Name(b"Helvetica"))
            .encoding_predefined(Name(b"WinAnsiEncoding"));
        for (k, &a) in self.alphas.iter().enumerate() {
            pdf.ext_graphics(alpha_ref(k))
                .stroking_alpha(a)
                .non_stroking_alpha(a);
        }
        pdf.stream(contents, &content).filter(Filter::FlateDecode);
        Ok(pdf.finish())
    }
}

type Outcome = Result<(), DrawingErrorKind<std::io::Error>>;

impl DrawingBackend for PdfBackend<'_> {
    type ErrorType = std::io::Error;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Outcome {
        Ok(())
    }

    fn present(&mut self) -> Outcome {
        *self.out = self.document().map_err(DrawingErrorKind::DrawingError)?;
        Ok(())
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Outcome {
        if color.alpha > 0.0 {
            self.paint(color, false);
            let (x, y) = (point.0 as f32, point.1 as f32);
            self.content.rect(x, y, 1.0, 1.0).fill_nonzero();
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        s: &S,
    ) -> Outcome {
        self.draw_path([from, to], s)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Outcome {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        let (x, y) = (upper_left.0 as f32, upper_left.1 as f32);
        let (w, h) = (bottom_right.0 as f32 - x, bottom_right.1 as f32 - y);
        if fill {
            self.paint(style.color(), false);
            self.content.rect(x, y, w, h).fill_nonzero();
        } else {
            self.stroke_style(style);
            self.content.rect(x, y, w, h).stroke();
        }
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Outcome {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        self.stroke_style(style);
        if self.trace(path) {
            self.content.stroke();
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Outcome {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        // Four cubic Béziers, each a quarter turn (the control points at 0.5523 r).
        // (A path's colour is set before it: no state may change between its segments.)
        if fill {
            self.paint(style.color(), false);
        } else {
            self.stroke_style(style);
        }
        let (cx, cy, r) = (center.0 as f32, center.1 as f32, radius as f32);
        let k = 0.552_284_8 * r;
        let c = &mut self.content;
        c.move_to(cx + r, cy);
        c.cubic_to(cx + r, cy + k, cx + k, cy + r, cx, cy + r);
        c.cubic_to(cx - k, cy + r, cx - r, cy + k, cx - r, cy);
        c.cubic_to(cx - r, cy - k, cx - k, cy - r, cx, cy - r);
        c.cubic_to(cx + k, cy - r, cx + r, cy - k, cx + r, cy);
        c.close_path();
        if fill {
            c.fill_nonzero();
        } else {
            c.stroke();
        }
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Outcome {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        self.paint(style.color(), false);
        if self.trace(vert) {
            self.content.close_path().fill_nonzero();
        }
        Ok(())
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Outcome {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        // The SVG backend's font size and anchors: `font-size` size / 1.24, `text-anchor`,
        // and `dy` 0.76em at the top, 0.5ex down for the centre and 0.5ex up at the bottom.
        let em = (style.size() / 1.24) as f32;
        let (bytes, width) = encode(text);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -0.5 * width * em,
            HPos::Right => -width * em,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.76 * em,
            VPos::Center => 0.5 * X_HEIGHT * em,
            VPos::Bottom => -0.5 * X_HEIGHT * em,
        };
        // Turned clockwise (y points down) about `pos`, as the SVG's rotate(θ, x, y).
        let (sin, cos): (f32, f32) = match style.transform() {
            FontTransform::None => (0.0, 1.0),
            FontTransform::Rotate90 => (1.0, 0.0),
            FontTransform::Rotate180 => (0.0, -1.0),
            FontTransform::Rotate270 => (-1.0, 0.0),
        };
        let x = pos.0 as f32 + dx * cos - dy * sin;
        let y = pos.1 as f32 + dx * sin + dy * cos;
        self.paint(style.color(), false);
        // Glyphs point up on the page: the text matrix flips the canvas's y back.
        self.content
            .begin_text()
            .set_font(Name(b"F1"), 1.0)
            .set_text_matrix([em * cos, em * sin, em * sin, -em * cos, x, y])
            .show(Str(&bytes))
            .end_text();
        Ok(())
    }
}
