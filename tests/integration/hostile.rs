//! The attack on the loaders kept as tests: crafted pickles and npz files (code payloads,
//! memory and time bombs, broken data) are refused with exit 2 in well under a second, within
//! a 2 GB address-space limit, naming the file, never running code and never leaving a half
//! log folder; the embedded interpreter ignores PYTHONPATH, PYTHONHOME and PYTHONWARNINGS.
use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use crate::common::{mjil_bin, run_hw1_bin, run_python, tempdir};

/// Runs `bin args` under `ulimit -v` (2 GB of address space: a loader that balloons fails
/// instead of swapping) and a 60 s timeout; returns the output and the wall time.
pub(crate) fn bounded(bin: &Path, args: &[&str], dir: &Path) -> (Output, Duration) {
    let t = Instant::now();
    let out = Command::new("bash")
        .arg("-c")
        .arg("ulimit -v 2000000; exec timeout 60 \"$@\"")
        .arg("bounded")
        .arg(bin)
        .args(args)
        .current_dir(dir)
        .output()
        .expect("start bash");
    (out, t.elapsed())
}

/// `mjil expert` rolling the policy file out once on Hopper-v4.
pub(crate) fn expert_args(policy: &str) -> Vec<&str> {
    let head = ["expert", "--env", "Hopper-v4", "--episodes", "1"];
    head.into_iter()
        .chain(["--expert_policy_file", policy])
        .collect()
}

pub(crate) fn check_refused(file: &str, needle: &str, out: &Output, took: Duration, marker: &Path) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{file}: exit code; stderr: {stderr}"
    );
    assert!(
        stderr.contains(needle) && stderr.contains(file),
        "{file}: expected '{needle}' and the file name in: {stderr}"
    );
    assert!(
        !out.stderr.contains(&0x1b) && !out.stderr.contains(&0x07),
        "{file}: control characters reached the terminal: {stderr:?}"
    );
    assert!(took < Duration::from_secs(10), "{file}: took {took:?}");
    assert!(!marker.exists(), "{file}: the payload ran");
}

/// Writes the crafted files (and their synthetic well-formed references, `reference.pkl` and
/// `reference_data.pkl`: no course file is needed) into `dir`.
fn make_bad_pickles(dir: &Path, marker: &Path) {
    let script = crate::common::root().join("tests/make_bad_pickles.py");
    run_python(&[
        script.to_str().unwrap(),
        dir.to_str().unwrap(),
        marker.to_str().unwrap(),
    ]);
}

#[test]
fn crafted_inputs_are_refused_quickly_within_bounded_memory() {
    let dir = tempdir();
    let marker = dir.path().join("PWNED");
    make_bad_pickles(dir.path(), &marker);
    let policy = dir.path().join("reference.pkl");
    // The reference itself loads: the refusals below are the crafted changes'.
    let (out, _) = bounded(
        mjil_bin(),
        &expert_args(policy.to_str().unwrap()),
        dir.path(),
    );
    assert!(
        out.status.success(),
        "reference.pkl: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Policies, through `mjil expert`.
    let policies = [
        ("os_system.pkl", "refused global 'posix.system'"),
        ("builtins_eval.pkl", "refused global '__builtin__.eval'"),
        ("popen.pkl", "refused global"),
        ("object_array.pkl", "numpy.dtype('O8') refused"),
        ("structured_array.pkl", "refused: only plain numeric dtypes"),
        ("truncated.pkl", "not a readable pickle"),
        ("not_a_pickle.pkl", "not a readable pickle"),
        ("missing_obsnorm.pkl", "GaussianPolicy.obsnorm"),
        ("unchained.pkl", "layer_2.AffineLayer.W"),
        (
            "zero_width_layer.pkl",
            "a layer needs a width of at least 1",
        ),
        ("f32_overflow.pkl", "1e300, beyond float32's range"),
        (
            "billion_laughs.pkl",
            "values (counting every reference), the limit",
        ),
        (
            "codecs_bomb.pkl",
            "_codecs.encode of a bytes as 'hex' refused",
        ),
        ("stride0.pkl", "not callable"),
        ("reconstruct_alloc.pkl", "not numpy's own form"),
        ("deep.pkl", "nested deeper than 64 levels"),
        ("cycle.pkl", "refers to itself"),
        ("huge_int.pkl", "does not fit 64 bits"),
        (
            "escape_global.pkl",
            "refused global 'os.\\u{1b}]0;pwned\\u{7}",
        ),
    ];
    for (file, needle) in policies {
        let path = dir.path().join(file);
        let (out, took) = bounded(mjil_bin(), &expert_args(path.to_str().unwrap()), dir.path());
        check_refused(file, needle, &out, took, &marker);
    }
    // Expert data, through run_hw1: refused before any log folder is made.
    let datasets = [
        (
            "shared_paths.pkl",
            "array elements (counting every reference), the limit",
        ),
        ("zero_paths.pkl", "holds 0 paths"),
        (
            "f32_overflow_data.pkl",
            "[0].observation': element 35 is 1e300, beyond float32",
        ),
        ("zero_step_path.pkl", "the path has 0 steps"),
        ("bomb.npz", "entries expand to more than"),
        ("lying_header.npz", "header claims 800000000 bytes of data"),
    ];
    for (file, needle) in datasets {
        let path = dir.path().join(file);
        let logs = dir.path().join(format!("logs_{file}"));
        let (out, took) = bounded(
            run_hw1_bin(),
            &[
                "--expert_policy_file",
                policy.to_str().unwrap(),
                "--expert_data",
                path.to_str().unwrap(),
                "--env_name",
                "Hopper-v4",
                "--exp_name",
                "hostile",
                "--video_log_freq",
                "-1",
                "--output_dir",
                logs.to_str().unwrap(),
            ],
            dir.path(),
        );
        check_refused(file, needle, &out, took, &marker);
        let left = std::fs::read_dir(&logs).map_or(0, |d| d.count());
        assert_eq!(left, 0, "{file}: a log folder was made for a refused input");
    }
}

#[test]
fn the_environment_cannot_plant_modules_in_the_embedded_python() {
    let dir = tempdir();
    make_bad_pickles(dir.path(), &dir.path().join("PWNED"));
    let policy = dir.path().join("reference.pkl");
    let marker = dir.path().join("PLANTED");
    // A numpy.py (and a sitecustomize.py) that would run if PYTHONPATH were honoured.
    let payload = format!(
        "open({:?}, 'w').write('ran')\n",
        marker.display().to_string()
    );
    std::fs::write(dir.path().join("numpy.py"), &payload).unwrap();
    std::fs::write(dir.path().join("sitecustomize.py"), &payload).unwrap();
    let out = Command::new(mjil_bin())
        .current_dir(dir.path())
        .env("PYTHONPATH", dir.path())
        .env("PYTHONHOME", "/nonexistent")
        .env("PYTHONWARNINGS", "error")
        .env("PYTHONSTARTUP", dir.path().join("numpy.py"))
        .args([
            "expert",
            "--env",
            "Hopper-v4",
            "--episodes",
            "1",
            "--expert_policy_file",
        ])
        .arg(&policy)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("return mean "), "{stdout}");
    assert!(!marker.exists(), "a planted module ran");
}

/// What scripts/fuzz_loaders.py found, minimized (tests/fuzz_cases/README.md): each file loads
/// or is refused (exit 0 or 2), never crashes, hangs or balloons. The first was a 97-byte pickle whose dtype state
/// crashed numpy's dtype.__setstate__ (a segfault of mjil before the stand-ins).
#[test]
fn fuzzer_findings_stay_fixed() {
    let dir = tempdir();
    let cases = crate::common::root().join("tests/fuzz_cases");
    let mut files: Vec<_> = std::fs::read_dir(&cases)
        .expect("tests/fuzz_cases")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "pickle" || e == "npz"))
        .collect();
    files.sort();
    assert!(
        files
            .iter()
            .any(|f| f.ends_with("dtype_setstate_segfault.pickle")),
        "{files:?}"
    );
    let actions = dir.path().join("a.npy");
    run_python(&[
        "-c",
        &format!(
            "import numpy as np; np.save({:?}, np.zeros((2, 3)))",
            actions.display().to_string()
        ),
    ]);
    for case in files {
        let path = case.to_str().unwrap();
        let out_file = dir.path().join("r.npz");
        let (a, o) = (actions.to_str().unwrap(), out_file.to_str().unwrap());
        let args = if path.ends_with(".npz") {
            let init = ["replay", "--env", "Hopper-v4", "--init", path];
            init.into_iter()
                .chain(["--actions", a, "--out", o])
                .collect()
        } else {
            expert_args(path)
        };
        let (out, took) = bounded(mjil_bin(), &args, dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            matches!(out.status.code(), Some(0 | 2)),
            "{path}: {:?} {stderr}",
            out.status
        );
        assert!(took < Duration::from_secs(10), "{path}: took {took:?}");
    }
}

/// Absurd flags are refused with exit 2 and their "must be" message before anything is
/// read or made: no 40 GB allocation (exit 134 before), no 10,000 envs, no header-only CSV,
/// no folder outside --output_dir.
#[test]
fn absurd_flags_are_refused_before_anything_is_made() {
    let dir = tempdir();
    let out = dir.path().join("data");
    let cases: [(&[&str], &str); 13] = [
        (&["--size", "100000"], "the run would need 484."),
        (
            &["--n_layers", "1000000000000"],
            "GiB of memory (n_layers 1000000000000",
        ),
        // 100000 layers of 64: its checkpoint's copies are counted too (it grew past the
        // estimate before).
        (&["--n_layers", "100000"], "(n_layers 100000, size 64"),
        // DAgger keeps every iteration's paths: n_iter is named among the settings.
        (
            &["--do_dagger", "--n_iter", "1000000000000"],
            "ep_len/n_iter: the run would need",
        ),
        (
            &["--num_threads", "10000"],
            "num_threads: must be at most 256 (got 10000)",
        ),
        (
            &["--scalar_log_freq", "0"],
            "scalar_log_freq: must be positive (got 0)",
        ),
        (
            &["--scalar_log_freq", "-3"],
            "scalar_log_freq: must be positive (got -3)",
        ),
        (&["--batch_size", "-5"], "must be positive (got -5)"),
        (
            &["--learning_rate", "-5e-3"],
            "learning_rate: must be a positive number (got -0.005)",
        ),
        (&["--ep_len", "-1"], "must be positive (got -1)"),
        (&["--exp_name", "../escape"], "must be a plain name"),
        (&["--exp_name", "a/b"], "must be a plain name"),
        (&["--env_name", "Nope-v4"], "unknown env id 'Nope-v4'"),
    ];
    for (flags, needle) in cases {
        let mut args = vec![
            "-epf",
            "missing.pkl",
            "-ed",
            "missing_data.pkl",
            "--output_dir",
        ];
        args.push(out.to_str().unwrap());
        if !flags.contains(&"--env_name") {
            args.extend(["--env_name", "Hopper-v4"]);
        }
        if !flags.contains(&"--exp_name") {
            args.extend(["--exp_name", "absurd"]);
        }
        args.extend(flags);
        let (o, took) = bounded(run_hw1_bin(), &args, dir.path());
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{flags:?}: expected {needle:?} in {stderr}"
        );
        assert!(took < Duration::from_secs(10), "{flags:?}: took {took:?}");
        assert!(!out.exists(), "{flags:?}: made {}", out.display());
        assert!(!dir.path().join("escape").exists());
    }
}

/// Rollouts too large for the machine (`mjil expert --episodes`, `--ep_len`, `mjil collect
/// --num_trajs`) are refused by their memory, naming the settings, within the 2 GB limit: no
/// abort on the allocation (exit 134 before) and no growth without end.
#[test]
fn rollouts_too_large_to_hold_are_refused_naming_their_settings() {
    let dir = tempdir();
    let actor = crate::common::root().join("experts/Hopper-v4.safetensors");
    let actor = actor.to_str().unwrap();
    let out = dir.path().join("c.pkl");
    let expert = [
        "expert",
        "--env",
        "Hopper-v4",
        "--expert_policy_file",
        actor,
    ];
    let collect = [
        "collect",
        "--env_name",
        "Hopper-v4",
        "--expert_policy_file",
        actor,
        "--output",
        out.to_str().unwrap(),
    ];
    let cases: [(Vec<&str>, &str); 3] = [
        (
            [&expert[..], &["--episodes", "1000000000"]].concat(),
            "(episodes 1000000000, ep_len 1000)",
        ),
        (
            [&expert[..], &["--ep_len", "1000000000000000"]].concat(),
            "ep_len 1000000000000000",
        ),
        (
            [&collect[..], &["--num_trajs", "1000000000"]].concat(),
            "(num_trajs 1000000000, ep_len 1000)",
        ),
    ];
    let refused = |args: &[&str], needle: &str, within: u64| {
        let (o, took) = bounded(mjil_bin(), args, dir.path());
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(
            took < Duration::from_secs(within),
            "{args:?}: took {took:?}"
        );
    };
    for (args, needle) in cases {
        refused(&args, needle, 20);
    }
    assert!(!out.exists());
    // A run_hw1 policy given as an expert: said to be one, not read as a broken pickle.
    let policy = dir.path().join("policy_itr_0.safetensors");
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(1);
    let mlp = mjil::nn::Mlp::new(11, 3, 2, 8, &mut rng);
    mjil::nn::io::save_policy(&policy, &mlp, mjil::nn::Loss::L1, 1).unwrap();
    // 900 MB of zeros (under the 1 GiB input limit) as a pickle: refused by its first bytes,
    // before the rest is read (it was read whole before, 1.9 GB at its peak).
    let zeros = dir.path().join("zeros.pkl");
    std::fs::File::create(&zeros)
        .unwrap()
        .set_len(900 << 20)
        .unwrap();
    for (file, needle) in [
        (&policy, "is a mjil-policy-1 file, not an expert"),
        (&zeros, "not a pickle: it starts with bytes 00"),
    ] {
        let args = [
            &expert[..3],
            &["--expert_policy_file", file.to_str().unwrap()],
        ]
        .concat();
        refused(&args, needle, 5);
    }
}
