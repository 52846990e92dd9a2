//! How well a recovered reward follows the env's: Pearson's correlation and the mean over a
//! row's updates, kept as sums so a checkpoint carries them exactly.

/// Sums of (recovered, env) reward pairs: n, Σx, Σy, Σxx, Σyy, Σxy.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Correlation([f64; 6]);

impl Correlation {
    pub fn add(&mut self, x: f32, y: f32) {
        let (x, y) = (x as f64, y as f64);
        let s = &mut self.0;
        s[0] += 1.0;
        s[1] += x;
        s[2] += y;
        s[3] += x * x;
        s[4] += y * y;
        s[5] += x * y;
    }

    /// Pearson's r of the pairs (NaN with fewer than two, or a constant side).
    pub fn r(&self) -> f64 {
        let [n, sx, sy, sxx, syy, sxy] = self.0;
        let cov = n * sxy - sx * sy;
        let (vx, vy) = (n * sxx - sx * sx, n * syy - sy * sy);
        if n < 2.0 || vx <= 0.0 || vy <= 0.0 {
            return f64::NAN;
        }
        cov / (vx.sqrt() * vy.sqrt())
    }

    /// The recovered reward's mean (NaN with no pairs).
    pub fn mean_x(&self) -> f64 {
        if self.0[0] == 0.0 {
            f64::NAN
        } else {
            self.0[1] / self.0[0]
        }
    }

    pub fn sums(&self) -> [f64; 6] {
        self.0
    }

    pub fn from_sums(s: [f64; 6]) -> Correlation {
        Correlation(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pearson_of_a_line_is_one_and_of_its_mirror_minus_one() {
        let (mut up, mut down) = (Correlation::default(), Correlation::default());
        for i in 0..10 {
            up.add(i as f32, 2.0 * i as f32 + 1.0);
            down.add(i as f32, -(i as f32));
        }
        assert!((up.r() - 1.0).abs() < 1e-12 && (down.r() + 1.0).abs() < 1e-12);
        assert_eq!(up.mean_x(), 4.5);
        assert!(Correlation::default().r().is_nan());
    }
}
