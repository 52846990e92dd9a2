//! numpy's `dot` (and so `np.linalg.norm`) bit for bit: the OpenBLAS kernel that numpy's
//! bundled OpenBLAS picks on this CPU, and that kernel's summation order.
//!
//! numpy 2.4.6 ships scipy-openblas 0.3.31 built with `DYNAMIC_ARCH` for the Prescott, Nehalem,
//! Sandybridge, Haswell and SkylakeX kernel tables, chosen once at load from
//! `OPENBLAS_CORETYPE` or, without it, from cpuid (`driver/others/dynamic.c`). Their `ddot`
//! (`kernel/x86_64/ddot.c`, `dot_sse2.S`) differ in how they round: the SkylakeX table is built
//! with `-march=skylake-avx512`, so clang fuses the tail's `dot += y[i] * x[i]` into an FMA, while
//! the Haswell table's C code is built without `-mfma`. For a 2-vector that is
//! `sqrt(fma(y, y, x*x))` against `sqrt(x*x + y*y)`: one ulp apart in 8% of cases. Each order
//! below was read from the kernel sources, checked against the shipped binary's disassembly and
//! against numpy under every `OPENBLAS_CORETYPE` (tests/numpy_dot.py runs the comparison).
use std::sync::OnceLock;

/// One of the kernel tables numpy's OpenBLAS has, named as `openblas_get_corename` reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OpenBlasKernel {
    SkylakeX,
    Haswell,
    Sandybridge,
    Nehalem,
    /// `dot_sse2.S`, which OpenBLAS reports as "Katmai" (the first alias of its table).
    Prescott,
}

/// What OpenBLAS's core selection reads from cpuid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuFeatures {
    pub intel: bool,
    /// cpuid's base family and the model with its extended bits (`exmodel << 4 | model`).
    pub family: u32,
    pub model: u32,
    pub avx: bool,
    pub avx2: bool,
    /// AVX512VL with the OS saving the opmask and ZMM state: OpenBLAS's `support_avx512`.
    pub avx512: bool,
}

impl CpuFeatures {
    /// This machine's.
    pub fn detect() -> CpuFeatures {
        detect_cpu()
    }
}

#[cfg(target_arch = "x86_64")]
fn detect_cpu() -> CpuFeatures {
    use std::arch::x86_64::__cpuid;
    // cpuid exists on every x86-64 CPU (safe since Rust 1.87); leaves 0 and 1 always answer.
    let (vendor, leaf1) = (__cpuid(0), __cpuid(1));
    let intel = (vendor.ebx, vendor.edx, vendor.ecx) == (0x756e_6547, 0x4965_6e69, 0x6c65_746e);
    let family = (leaf1.eax >> 8) & 0xf;
    let model = ((leaf1.eax >> 12) & 0xf0) | ((leaf1.eax >> 4) & 0xf);
    CpuFeatures {
        intel,
        family,
        model,
        avx: std::is_x86_feature_detected!("avx"),
        avx2: std::is_x86_feature_detected!("avx2"),
        // std's detection checks XCR0 for the opmask and ZMM state, as support_avx512 does.
        avx512: std::is_x86_feature_detected!("avx512vl"),
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn detect_cpu() -> CpuFeatures {
    CpuFeatures::default()
}

impl OpenBlasKernel {
    pub const ALL: [OpenBlasKernel; 5] = [
        OpenBlasKernel::SkylakeX,
        OpenBlasKernel::Haswell,
        OpenBlasKernel::Sandybridge,
        OpenBlasKernel::Nehalem,
        OpenBlasKernel::Prescott,
    ];

    /// The kernel numpy's OpenBLAS uses in this process: `OPENBLAS_CORETYPE` as the process
    /// started with it (OpenBLAS reads it once, when numpy loads it), else this CPU's.
    pub fn numpy() -> OpenBlasKernel {
        static KERNEL: OnceLock<OpenBlasKernel> = OnceLock::new();
        *KERNEL.get_or_init(|| {
            let coretype = std::env::var("OPENBLAS_CORETYPE").ok();
            OpenBlasKernel::select(coretype.as_deref(), &CpuFeatures::detect())
        })
    }

    /// OpenBLAS's `gotoblas_dynamic_init`: a set `OPENBLAS_CORETYPE` (even empty) replaces
    /// detection; a name it does not know ("SapphireRapids" among them) falls back to the
    /// feature chain. A forced name is not checked against the CPU, as in OpenBLAS.
    pub fn select(coretype: Option<&str>, cpu: &CpuFeatures) -> OpenBlasKernel {
        match coretype {
            Some(name) => OpenBlasKernel::forced(name).unwrap_or_else(|| fallback(cpu)),
            None => detected(cpu),
        }
    }

    /// The table `force_coretype` gives a name (case-insensitive, as `strncasecmp`), through
    /// this build's `DYNAMIC_LIST` aliases.
    fn forced(name: &str) -> Option<OpenBlasKernel> {
        use OpenBlasKernel::*;
        Some(match name.to_ascii_lowercase().as_str() {
            "skylakex" | "cooperlake" => SkylakeX,
            "haswell" | "zen" => Haswell,
            "sandybridge" | "bulldozer" | "piledriver" | "steamroller" | "excavator" => Sandybridge,
            "nehalem" | "atom" | "barcelona" | "bobcat" => Nehalem,
            "katmai" | "coppermine" | "northwood" | "prescott" | "banias" | "core2" | "penryn"
            | "dunnington" | "athlon" | "opteron" | "opteron_sse3" | "nano" => Prescott,
            _ => return None,
        })
    }

    /// `openblas_get_corename()` for this table.
    pub fn name(self) -> &'static str {
        match self {
            OpenBlasKernel::SkylakeX => "SkylakeX",
            OpenBlasKernel::Haswell => "Haswell",
            OpenBlasKernel::Sandybridge => "Sandybridge",
            OpenBlasKernel::Nehalem => "Nehalem",
            OpenBlasKernel::Prescott => "Katmai",
        }
    }

    /// The `OPENBLAS_CORETYPE` value that forces this table.
    pub fn coretype(self) -> &'static str {
        match self {
            OpenBlasKernel::Prescott => "Prescott",
            k => k.name(),
        }
    }

    /// Whether this CPU can execute the table (a forced AVX-512 table would fault elsewhere).
    pub fn runs_on(self, cpu: &CpuFeatures) -> bool {
        match self {
            OpenBlasKernel::SkylakeX => cpu.avx512,
            OpenBlasKernel::Haswell => cpu.avx2,
            OpenBlasKernel::Sandybridge => cpu.avx,
            OpenBlasKernel::Nehalem | OpenBlasKernel::Prescott => true,
        }
    }

    /// `cblas_ddot(n, x, 1, y, 1)` as this table computes it (contiguous vectors; `y` 16-byte
    /// aligned for the Prescott table, as every array numpy allocates is).
    pub fn ddot(self, x: &[f64], y: &[f64]) -> f64 {
        assert_eq!(x.len(), y.len(), "ddot of vectors of different lengths");
        match self {
            OpenBlasKernel::SkylakeX => ddot_skylakex(x, y),
            OpenBlasKernel::Haswell => ddot_haswell(x, y, true),
            OpenBlasKernel::Sandybridge => ddot_haswell(x, y, false),
            OpenBlasKernel::Nehalem => ddot_nehalem(x, y),
            OpenBlasKernel::Prescott => ddot_sse2(x, y),
        }
    }
}

/// `get_coretype` where it differs from the feature chain: Cannon Lake (family 6, model 0x66)
/// has AVX-512 but is given Haswell's table, and the Pentium 4 family the Prescott one.
/// (Pre-AVX CPUs get Nehalem or Core2 tables by model there and Prescott here: the same sums
/// for n = 2, Ant's and Swimmer's norms, but not for Reacher's and Pusher's 3-vectors.)
fn detected(cpu: &CpuFeatures) -> OpenBlasKernel {
    if cpu.intel && cpu.family == 6 && cpu.model == 0x66 && cpu.avx2 {
        return OpenBlasKernel::Haswell;
    }
    if cpu.intel && cpu.family == 0xf {
        return OpenBlasKernel::Prescott;
    }
    fallback(cpu)
}

/// dynamic.c's fallback: AVX-512 (bf16 or not: this build's Cooperlake is SkylakeX), AVX2, AVX.
fn fallback(cpu: &CpuFeatures) -> OpenBlasKernel {
    if cpu.avx512 {
        OpenBlasKernel::SkylakeX
    } else if cpu.avx2 {
        OpenBlasKernel::Haswell
    } else if cpu.avx {
        OpenBlasKernel::Sandybridge
    } else {
        OpenBlasKernel::Prescott
    }
}

/// `np.linalg.norm(x)` (and `ord=2` of a vector): `sqrt(x.dot(x))` through numpy's OpenBLAS.
pub fn norm(x: &[f64]) -> f64 {
    OpenBlasKernel::numpy().ddot(x, x).sqrt()
}

/// ddot.c with ddot_microk_skylakex-2.c: blocks of 32 into four 8-wide FMA accumulators, a
/// block of 16 into four 4-wide ones, then the tail fused (`-march=skylake-avx512`).
fn ddot_skylakex(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    let (n1, n32) = (n & !15, n & !31);
    let mut d = 0.0;
    if n1 > 0 {
        let mut b = [[0.0f64; 4]; 4];
        if n32 > 0 {
            let mut a = [[0.0f64; 8]; 4];
            for t in (0..n32).step_by(32) {
                for (k, acc) in a.iter_mut().enumerate() {
                    for (j, v) in acc.iter_mut().enumerate() {
                        let i = t + 8 * k + j;
                        *v = x[i].mul_add(y[i], *v);
                    }
                }
            }
            for (bk, ak) in b.iter_mut().zip(&a) {
                for j in 0..4 {
                    bk[j] = ak[j] + ak[j + 4];
                }
            }
        }
        for t in (n32..n1).step_by(16) {
            for (k, acc) in b.iter_mut().enumerate() {
                for (j, v) in acc.iter_mut().enumerate() {
                    let i = t + 4 * k + j;
                    *v = x[i].mul_add(y[i], *v);
                }
            }
        }
        let s: [f64; 4] = std::array::from_fn(|j| ((b[0][j] + b[1][j]) + b[2][j]) + b[3][j]);
        d = (s[0] + s[2]) + (s[1] + s[3]);
    }
    for i in n1..n {
        d = x[i].mul_add(y[i], d);
    }
    d
}

/// ddot.c with ddot_microk_haswell-2.c (`fused`: its asm uses vfmadd231pd) or
/// ddot_microk_sandy-2.c (multiply, then add): blocks of 16 into four 4-wide accumulators;
/// the C tail unfused in both (no `-mfma` in these tables).
fn ddot_haswell(x: &[f64], y: &[f64], fused: bool) -> f64 {
    let n = x.len();
    let n1 = n & !15;
    let mut d = 0.0;
    if n1 > 0 {
        let mut a = [[0.0f64; 4]; 4];
        for t in (0..n1).step_by(16) {
            for (k, acc) in a.iter_mut().enumerate() {
                for (j, v) in acc.iter_mut().enumerate() {
                    let i = t + 4 * k + j;
                    *v = if fused {
                        x[i].mul_add(y[i], *v)
                    } else {
                        *v + x[i] * y[i]
                    };
                }
            }
        }
        let r: [[f64; 2]; 4] = std::array::from_fn(|k| [a[k][0] + a[k][2], a[k][1] + a[k][3]]);
        let s: [f64; 2] = std::array::from_fn(|l| (r[0][l] + r[1][l]) + (r[2][l] + r[3][l]));
        d = s[0] + s[1];
    }
    for i in n1..n {
        d += x[i] * y[i];
    }
    d
}

/// ddot.c with ddot_microk_nehalem-2.c: blocks of 16 as pairs into four 2-wide accumulators.
fn ddot_nehalem(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    let n1 = n & !15;
    let mut d = 0.0;
    if n1 > 0 {
        let mut a = [[0.0f64; 2]; 4];
        for t in (0..n1).step_by(8) {
            for (k, acc) in a.iter_mut().enumerate() {
                for (l, v) in acc.iter_mut().enumerate() {
                    let i = t + 2 * k + l;
                    *v += x[i] * y[i];
                }
            }
        }
        let s: [f64; 2] = std::array::from_fn(|l| (a[0][l] + a[1][l]) + (a[2][l] + a[3][l]));
        d = s[0] + s[1];
    }
    for i in n1..n {
        d += x[i] * y[i];
    }
    d
}

/// dot_sse2.S on a 16-byte-aligned `y`: pairs into four 2-wide accumulators, eight pairs per
/// block of 16 (acc 0, 1, 2, 3, 0, 1, 2, 3), then 4, 2 and 1 pairs and a last single element.
fn ddot_sse2(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len();
    let mut acc = [[0.0f64; 2]; 4];
    let pair = |acc: &mut [f64; 2], i: usize| {
        acc[0] += x[i] * y[i];
        acc[1] += x[i + 1] * y[i + 1];
    };
    let mut i = 0;
    while i + 16 <= n {
        for p in 0..8 {
            pair(&mut acc[p % 4], i + 2 * p);
        }
        i += 16;
    }
    let m = n - i;
    if m & 8 != 0 {
        for (p, a) in acc.iter_mut().enumerate() {
            pair(a, i + 2 * p);
        }
        i += 8;
    }
    if m & 4 != 0 {
        for (p, a) in acc.iter_mut().take(2).enumerate() {
            pair(a, i + 2 * p);
        }
        i += 4;
    }
    if m & 2 != 0 {
        pair(&mut acc[0], i);
        i += 2;
    }
    if m & 1 != 0 {
        acc[0][0] += x[i] * y[i];
    }
    let s: [f64; 2] = std::array::from_fn(|l| (acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l]));
    s[0] + s[1]
}
