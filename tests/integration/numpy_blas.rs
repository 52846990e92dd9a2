//! numpy's `dot` and `np.linalg.norm` against `env::numpy_blas` under every OpenBLAS kernel
//! this CPU runs (tests/numpy_dot.py in .venv, numpy 2.4.6's bundled scipy-openblas 0.3.31,
//! one process per `OPENBLAS_CORETYPE`): the kernel chosen, and every result bit for bit.
use std::collections::BTreeMap;

use mjil::env::{CpuFeatures, OpenBlasKernel};
use mjil_bindings::python::{NdArray, load_npz};

use crate::common::{ran_under_kernel, root, run_python_coretype, tempdir};

fn script() -> String {
    root().join("tests/numpy_dot.py").display().to_string()
}

/// OpenBLAS's own answer for `OPENBLAS_CORETYPE` = `coretype` (None: unset).
fn openblas_corename(coretype: Option<&str>) -> String {
    run_python_coretype(&[&script(), "corename"], coretype)
        .trim()
        .to_string()
}

#[test]
fn the_kernel_chosen_is_openblass_for_every_coretype_name() {
    let cpu = CpuFeatures::detect();
    // Every name OpenBLAS knows, other spellings, a name it refuses, an empty one and none.
    let names = [
        None,
        Some("Haswell"),
        Some("HASWELL"),
        Some("haswell"),
        Some("SkylakeX"),
        Some("Cooperlake"),
        Some("SapphireRapids"),
        Some("Zen"),
        Some("Sandybridge"),
        Some("Bulldozer"),
        Some("Excavator"),
        Some("Nehalem"),
        Some("Atom"),
        Some("Barcelona"),
        Some("Prescott"),
        Some("Core2"),
        Some("Katmai"),
        Some("Opteron_SSE3"),
        Some("NoSuchCore"),
        Some(""),
    ];
    for name in names {
        let want = openblas_corename(name);
        let got = OpenBlasKernel::select(name, &cpu);
        assert_eq!(
            got.name(),
            want,
            "OPENBLAS_CORETYPE={name:?}: mjil chose {got:?}, numpy's OpenBLAS {want}"
        );
    }
}

fn get<'a>(a: &'a BTreeMap<String, NdArray>, k: &str) -> &'a [f64] {
    &a.get(k)
        .unwrap_or_else(|| panic!("numpy_dot.py wrote no {k}"))
        .data
}

#[test]
fn ddot_and_norm_are_numpys_bit_for_bit_under_every_kernel_this_cpu_runs() {
    let cpu = CpuFeatures::detect();
    let dir = tempdir();
    let mut ran = Vec::new();
    for kernel in OpenBlasKernel::ALL {
        if !kernel.runs_on(&cpu) {
            continue;
        }
        let out = dir.path().join(format!("{}.npz", kernel.name()));
        let out_s = out.to_str().unwrap();
        run_python_coretype(&[&script(), "dots", out_s], Some(kernel.coretype()));
        let corename = std::fs::read_to_string(format!("{out_s}.corename")).unwrap();
        assert_eq!(corename.trim(), kernel.name(), "the kernel numpy loaded");
        let a: BTreeMap<String, NdArray> = load_npz(&out).unwrap().into_iter().collect();
        for n in 1..=80usize {
            let (x, y) = (get(&a, &format!("x_{n}")), get(&a, &format!("y_{n}")));
            for (i, want) in get(&a, &format!("dot_{n}")).iter().enumerate() {
                let row = i * n..(i + 1) * n;
                let got = kernel.ddot(&x[row.clone()], &y[row]);
                assert_eq!(
                    got.to_bits(),
                    want.to_bits(),
                    "{kernel:?} n = {n} pair {i}: mjil {got:e}, numpy {want:e}"
                );
            }
        }
        let (v, norms) = (get(&a, "norm_x"), get(&a, "norm"));
        let mut differ_elsewhere = 0;
        for (i, want) in norms.iter().enumerate() {
            let p = &v[2 * i..2 * i + 2];
            let got = kernel.ddot(p, p).sqrt();
            assert_eq!(got.to_bits(), want.to_bits(), "{kernel:?} norm of {p:?}");
            let other = match kernel {
                OpenBlasKernel::SkylakeX => OpenBlasKernel::Haswell,
                _ => OpenBlasKernel::SkylakeX,
            };
            differ_elsewhere += (other.ddot(p, p).sqrt() != got) as usize;
        }
        // The kernels do disagree on these vectors (about 8% of them): the test can tell.
        assert!(differ_elsewhere > 1000, "{kernel:?}: {differ_elsewhere}");
        ran.push(kernel);
        ran_under_kernel("numpy dot and norm", kernel);
    }
    assert!(
        ran.contains(&OpenBlasKernel::Haswell) || !cpu.avx2,
        "{ran:?}"
    );
    assert_eq!(
        ran.contains(&OpenBlasKernel::SkylakeX),
        cpu.avx512,
        "{ran:?}"
    );
}

#[test]
fn this_process_uses_the_kernel_numpy_loads_here() {
    // The test binary's own environment, as numpy in a child with the same environment sees it.
    let coretype = std::env::var("OPENBLAS_CORETYPE").ok();
    let want = openblas_corename(coretype.as_deref());
    assert_eq!(OpenBlasKernel::numpy().name(), want);
}
