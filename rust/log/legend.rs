//! The legend panel right of the axes: its entries (curves, reference lines, the marker and
//! the note), rows wrapped to the panel's width, and their drawing.
use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{Dash, Figure, PALETTE};
use super::plot::Pt;

pub(super) struct Entry {
    pub(super) text: String,
    pub(super) color: RGBColor,
    pub(super) kind: EntryKind,
}

pub(super) enum EntryKind {
    Line,
    Dashed,
    Dotted,
    Text,
}

/// Legend text longer than this many characters wraps onto further rows (fewer where the
/// figure is narrow: the legend panel takes at most 40% of it).
pub(super) const LEGEND_CHARS: usize = 26;

/// `text` in rows of at most `chars` characters, broken at spaces; a word longer than a row
/// (a flag's or an env's name) is broken at its own joints (`joints`), and cut only where a
/// part is still longer than a row.
pub(super) fn wrap(text: &str, chars: usize) -> Vec<String> {
    let chars = chars.max(1);
    let mut rows: Vec<String> = vec![String::new()];
    let mut push = |piece: &str, glue: &str| {
        let last = rows.last_mut().expect("one row");
        let n = |s: &str| s.chars().count();
        if !last.is_empty() && n(last) + n(glue) + n(piece) > chars {
            rows.push(piece.to_string());
        } else {
            if !last.is_empty() {
                last.push_str(glue);
            }
            last.push_str(piece);
        }
    };
    for word in text.split(' ') {
        if word.chars().count() <= chars {
            push(word, " ");
            continue;
        }
        for (i, part) in joints(word).into_iter().enumerate() {
            let c: Vec<char> = part.chars().collect();
            for (j, cut) in c.chunks(chars).enumerate() {
                let glue = if i == 0 && j == 0 { " " } else { "" };
                push(&cut.iter().collect::<String>(), glue);
            }
        }
    }
    rows
}

/// `word` in parts that end after a `_`, `-`, `/` or `.`, or before a capital that follows a
/// small letter (`InvertedDouble|Pendulum`).
fn joints(word: &str) -> Vec<String> {
    let mut parts = vec![String::new()];
    let mut prev: Option<char> = None;
    for c in word.chars() {
        let camel = c.is_uppercase() && prev.is_some_and(char::is_lowercase);
        if camel && !parts.last().expect("one part").is_empty() {
            parts.push(String::new());
        }
        parts.last_mut().expect("one part").push(c);
        if matches!(c, '_' | '-' | '/' | '.') {
            parts.push(String::new());
        }
        prev = Some(c);
    }
    parts.retain(|p| !p.is_empty());
    parts
}

pub(super) fn entries(fig: &Figure) -> Vec<Entry> {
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
            kind: match l.dash {
                Dash::Dashed => EntryKind::Dashed,
                Dash::Dotted => EntryKind::Dotted,
            },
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

pub(super) fn line_color(fig: &Figure, i: usize) -> RGBColor {
    // Reference lines without their own colour continue the palette after the curves, from
    // its far end.
    fig.lines[i].color.unwrap_or(
        PALETTE[(PALETTE.len() - 1 + PALETTE.len() * 4 - fig.curves.len() - i) % PALETTE.len()],
    )
}

/// The legend panel's width: as wide as its longest entry (within reason), right of the axes.
pub(super) fn legend_width<DB: DrawingBackend>(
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

/// The legend panel: one row per entry, a line sample and its text, from the top of the axes.
pub(super) fn draw_legend<DB: DrawingBackend>(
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
    fn legend_rows_break_at_spaces_and_long_words_at_their_own_joints() {
        assert_eq!(wrap("default --lr 5e-3", 26), ["default --lr 5e-3"]);
        assert_eq!(
            wrap("default --num_agent_train_steps_per_iter 1000", 20),
            ["default --num_agent_", "train_steps_per_iter", "1000"]
        );
        // An env's name breaks between its words, never leaving its ")" alone.
        assert_eq!(
            wrap("SAC (InvertedDoublePendulum-v5)", 26),
            ["SAC (InvertedDouble", "Pendulum-v5)"]
        );
        assert_eq!(
            wrap("SAC (InvertedDoublePendulum-v5)", 14),
            ["SAC (Inverted", "Double", "Pendulum-v5)"]
        );
        assert_eq!(wrap("abcdefghij", 4), ["abcd", "efgh", "ij"]);
    }
}
