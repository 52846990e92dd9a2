//! The lab's own experts (experts/*.safetensors): each scores as experts/README.md states,
//! episode for episode against tests/golden/lab_expert_returns.json, on any CPU that runs the
//! suite: the policies' products take the same SIMD path on AVX2 and AVX-512, and the envs'
//! norms (Reacher's, Pusher's) follow numpy's OpenBLAS kernel, pinned to Haswell's here as in
//! scripts/expert-returns (SkylakeX's fused norms move some returns by an ulp).
use std::path::Path;
use std::process::Command;

use crate::common::mjil_bin;

/// `mjil expert --json` of a file for `episodes` episodes (seed 0): its episode returns.
fn expert_returns(env: &str, file: &Path, episodes: usize) -> Vec<f64> {
    let o = Command::new(mjil_bin())
        .args(["expert", "--env", env, "--json", "--episodes"])
        .arg(episodes.to_string())
        .arg("--expert_policy_file")
        .arg(file)
        // mjil's emulation of the kernel's summation order, whatever this CPU runs.
        .env("OPENBLAS_CORETYPE", "Haswell")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let returns: Vec<f64> = serde_json::from_value(v["returns"].clone()).unwrap();
    let mean = returns.iter().sum::<f64>() / returns.len() as f64;
    assert_eq!(
        v["mean_return"].as_f64(),
        Some(mean),
        "{env}: the mean of its returns"
    );
    returns
}

/// experts/README.md's table: each of the lab's experts, `mjil expert --episodes 10`'s mean
/// (seed 0) as stated there. `scripts/expert-returns` wrote the column and, from the same
/// runs, tests/golden/lab_expert_returns.json (the ten returns); the README must state the
/// golden's mean, and the first two episodes, rerun here, must give the golden's first two
/// returns exactly (a changed file, env or policy changes them). (`suite.rs` runs BC and DAgger
/// from these experts on every id.)
#[test]
fn the_labs_experts_score_as_experts_readme_states() {
    let root = crate::common::root();
    let experts = root.join("experts");
    let readme = std::fs::read_to_string(experts.join("README.md")).unwrap();
    let golden_file = root.join("tests/golden/lab_expert_returns.json");
    let golden: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&golden_file).unwrap()).unwrap();
    let mut checked = Vec::new();
    for line in readme.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split(" | ").collect();
        let file = cells[0].trim_start_matches("| `").trim_end_matches('`');
        let env = file.trim_end_matches(".safetensors");
        let stated = cells.last().unwrap().split(" ± ").next().unwrap();
        let g = &golden[env];
        assert_eq!(
            (g["episodes"].as_u64(), g["seed"].as_u64()),
            (Some(10), Some(0)),
            "{env}"
        );
        let want: Vec<f64> = serde_json::from_value(g["returns"].clone()).unwrap();
        let mean = want.iter().sum::<f64>() / want.len() as f64;
        // Stated as scripts/expert-returns rounds it: to the digits the README shows.
        let decimals = stated.split('.').nth(1).map_or(0, str::len);
        assert_eq!(
            format!("{mean:.decimals$}"),
            stated,
            "{env}: README against golden"
        );
        let got = expert_returns(env, &experts.join(file), 2);
        assert_eq!(
            got,
            want[..2],
            "{env}: first two episodes against the golden"
        );
        checked.push(env.to_string());
    }
    let files = std::fs::read_dir(&experts)
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "safetensors"));
    assert_eq!(
        checked.len(),
        files.count(),
        "one row per committed expert: {checked:?}"
    );
    assert_eq!(
        golden.as_object().unwrap().len(),
        checked.len(),
        "{}: one entry per row",
        golden_file.display()
    );
}

/// Why the golden holds on AVX2 and AVX-512 machines alike: an actor acts on one observation
/// at a time, and faer runs a one-row product as a matrix-vector product through pulp's SIMD
/// dispatch, which picks x86-v3 (AVX2 and FMA) on both: no crate here enables pulp's x86-v4
/// (faer's `nightly` would). Only private-gemm-x86, for products of more than one row past
/// 16³ multiply-adds (the training batches), has AVX-512 kernels. With x86-v4 on, an AVX-512
/// machine reports V4 here and the golden would be this CPU's alone.
#[test]
fn one_row_products_run_the_same_simd_path_on_avx2_and_avx512() {
    let arch = format!("{:?}", faer::traits::pulp::Arch::new());
    let v3 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
    let want = if v3 { "V3(" } else { "Scalar" };
    assert!(
        arch.starts_with(want),
        "pulp's Arch is {arch}, expected {want}: the lab's expert returns in \
         tests/golden/lab_expert_returns.json were made on the V3 path"
    );
}
