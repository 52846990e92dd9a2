//! Tick labels: one number format per axis, and the swept values' labels (1e-3, 0.05, 250).
use plotters::coord::ranged1d::Ranged;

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
