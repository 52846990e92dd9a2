//! The reset-noise generator, reproducing Gymnasium's `seeding.np_random(seed)` bit for bit:
//! numpy's `SeedSequence` (entropy hashing, `generate_state`), `PCG64` seeded from it (the same
//! generator as `rand_pcg::Pcg64`, seeded numpy's way), and the two draws the envs' resets use,
//! `Generator.uniform` and `Generator.standard_normal` (numpy's 256-layer ziggurat and its tail).
use rand::{Rng, RngExt};
use rand_pcg::Pcg64;

use super::ziggurat_tables::{FI, KI, WI, ZIGGURAT_NOR_INV_R, ZIGGURAT_NOR_R};

// numpy/random/bit_generator.pyx's SeedSequence constants.
const POOL_SIZE: usize = 4;
const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;

fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut v = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    v = v.wrapping_mul(*hash_const);
    v ^ (v >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

/// `SeedSequence(seed).generate_state(4, np.uint64)` for a non-negative integer seed.
pub fn seed_sequence_state(seed: u64) -> [u64; 4] {
    // The seed as little-endian 32-bit words ([0] for 0).
    let entropy: Vec<u32> = if seed >> 32 == 0 {
        vec![seed as u32]
    } else {
        vec![seed as u32, (seed >> 32) as u32]
    };
    let mut pool = [0u32; POOL_SIZE];
    let mut hash_const = INIT_A;
    for (i, p) in pool.iter_mut().enumerate() {
        *p = hashmix(entropy.get(i).copied().unwrap_or(0), &mut hash_const);
    }
    for i_src in 0..POOL_SIZE {
        for i_dst in 0..POOL_SIZE {
            if i_src != i_dst {
                let h = hashmix(pool[i_src], &mut hash_const);
                pool[i_dst] = mix(pool[i_dst], h);
            }
        }
    }
    for &word in entropy.iter().skip(POOL_SIZE) {
        for p in pool.iter_mut() {
            let h = hashmix(word, &mut hash_const);
            *p = mix(*p, h);
        }
    }
    let mut words = [0u32; 8];
    let mut hash_const = INIT_B;
    for (i, w) in words.iter_mut().enumerate() {
        let mut v = pool[i % POOL_SIZE] ^ hash_const;
        hash_const = hash_const.wrapping_mul(MULT_B);
        v = v.wrapping_mul(hash_const);
        *w = v ^ (v >> XSHIFT);
    }
    std::array::from_fn(|k| words[2 * k] as u64 | (words[2 * k + 1] as u64) << 32)
}

/// numpy's `Generator(PCG64(SeedSequence(seed)))`, for the draws the envs make.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ResetRng {
    inner: Pcg64,
}

impl ResetRng {
    pub fn from_seed(seed: u64) -> ResetRng {
        let s = seed_sequence_state(seed);
        // pcg64_set_seed: state = s[0]·2⁶⁴ + s[1], increment from s[2]·2⁶⁴ + s[3]; numpy's
        // srandom and rand_pcg's `new` then take the same steps.
        let state = (s[0] as u128) << 64 | s[1] as u128;
        let stream = (s[2] as u128) << 64 | s[3] as u128;
        ResetRng {
            inner: Pcg64::new(state, stream),
        }
    }

    /// A generator seeded from the OS, as Gymnasium's env before its first seeded reset.
    pub fn from_entropy() -> ResetRng {
        ResetRng::from_seed(rand::make_rng::<Pcg64>().random::<u64>())
    }

    /// `next_double`: the top 53 bits of a 64-bit draw.
    fn next_double(&mut self) -> f64 {
        (self.inner.next_u64() >> 11) as f64 * (1.0 / 9007199254740992.0)
    }

    /// One draw of `Generator.uniform(low, high)`.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.next_double()
    }

    /// One draw of `Generator.standard_normal()` (numpy's `random_standard_normal`).
    pub fn standard_normal(&mut self) -> f64 {
        loop {
            let r = self.inner.next_u64();
            let idx = (r & 0xff) as usize;
            let r = r >> 8;
            let sign = r & 1;
            let rabs = (r >> 1) & 0x000f_ffff_ffff_ffff;
            let mut x = rabs as f64 * WI[idx];
            if sign == 1 {
                x = -x;
            }
            if rabs < KI[idx] {
                return x; // 99.3% of draws
            }
            if idx == 0 {
                // The tail beyond r; 1 − U avoids log(0), as numpy does.
                loop {
                    let xx = -ZIGGURAT_NOR_INV_R * (-self.next_double()).ln_1p();
                    let yy = -(-self.next_double()).ln_1p();
                    if yy + yy > xx * xx {
                        return if (rabs >> 8) & 1 == 1 {
                            -(ZIGGURAT_NOR_R + xx)
                        } else {
                            ZIGGURAT_NOR_R + xx
                        };
                    }
                }
            } else if (FI[idx - 1] - FI[idx]) * self.next_double() + FI[idx] < (-0.5 * x * x).exp()
            {
                return x;
            }
        }
    }
}
