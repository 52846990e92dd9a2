//! The reset-noise generator: the one type every env draws its initial-state noise from.
//!
//! Draws follow numpy's `Generator` semantics (`uniform` as `low + (high - low) * u` with a
//! 53-bit `u`, `standard_normal`), on PCG64. The stream is not numpy's bit for bit; keeping
//! it behind this type lets a numpy-exact generator replace it without touching the envs.
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;

#[derive(Debug, Clone)]
pub struct ResetRng {
    inner: Pcg64,
}

impl ResetRng {
    pub fn from_seed(seed: u64) -> ResetRng {
        ResetRng {
            inner: Pcg64::seed_from_u64(seed),
        }
    }

    /// A generator seeded from the OS, as Gymnasium's env before its first seeded reset.
    pub fn from_entropy() -> ResetRng {
        ResetRng {
            inner: rand::make_rng::<Pcg64>(),
        }
    }

    /// One draw of `Generator.uniform(low, high)`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        // numpy's random_standard_uniform: the top 53 bits of a 64-bit draw.
        let u = (self.inner.next_u64() >> 11) as f64 * (1.0 / 9007199254740992.0);
        low + (high - low) * u
    }

    /// One draw of `Generator.standard_normal()`.
    pub fn standard_normal(&mut self) -> f64 {
        self.inner.sample(StandardNormal)
    }
}
