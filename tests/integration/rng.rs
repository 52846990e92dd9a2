//! The reset generator against numpy (tests/golden/rng_numpy.npz, written by
//! scripts/make_golden_rng.py with numpy 2.4.6) and the envs' resets against Gymnasium's
//! (tests/gym_resets.py): bit for bit.
use std::collections::BTreeMap;

use mjil::env::{ENV_IDS, EnvOptions, ResetRng, make, seed_sequence_state};
use mjil_bindings::python::{NdArray, load_npz};

use crate::common::{root, run_python, tempdir};

const SEEDS: [u64; 5] = [0, 1, 42, (1 << 32) - 1, 1 << 63];

fn golden() -> BTreeMap<String, NdArray> {
    load_npz(&root().join("tests/golden/rng_numpy.npz"))
        .unwrap()
        .into_iter()
        .collect()
}

#[test]
fn seed_sequence_uniform_and_normal_streams_equal_numpys_bit_for_bit() {
    let g = golden();
    let mut tails = 0;
    for seed in SEEDS {
        let state = seed_sequence_state(seed);
        let words: Vec<u64> = g[&format!("state_{seed}")]
            .data
            .iter()
            .map(|&x| x as u64)
            .collect();
        let want: Vec<u64> = words.chunks(2).map(|w| w[0] | w[1] << 32).collect();
        assert_eq!(state.to_vec(), want, "seed {seed}: SeedSequence state");
        let mut rng = ResetRng::from_seed(seed);
        for (i, &w) in g[&format!("uniform_{seed}")].data.iter().enumerate() {
            let x = rng.uniform(-0.1, 0.1);
            assert_eq!(
                x.to_bits(),
                w.to_bits(),
                "seed {seed}: uniform draw {i}: {x} vs numpy {w}"
            );
        }
        let mut rng = ResetRng::from_seed(seed);
        for (i, &w) in g[&format!("normal_{seed}")].data.iter().enumerate() {
            let x = rng.standard_normal();
            assert_eq!(
                x.to_bits(),
                w.to_bits(),
                "seed {seed}: normal draw {i}: {x} vs numpy {w}"
            );
            tails += (w.abs() > 3.654_152_885_361_009) as usize;
        }
    }
    assert!(tails > 0, "the goldens should include ziggurat tail draws");
}

#[test]
fn resets_equal_gymnasiums_seed_for_seed() {
    let dir = tempdir();
    let script = root().join("tests/gym_resets.py");
    let mut args = vec![script.to_str().unwrap(), "20", dir.path().to_str().unwrap()];
    args.extend(ENV_IDS);
    run_python(&args);
    for id in ENV_IDS {
        let out = dir.path().join(format!("{id}.npz"));
        let want = &load_npz(&out).unwrap()[0].1;
        let mut env = make(id, &EnvOptions::default()).unwrap();
        let d = env.spec().obs_dim;
        let mut got = Vec::new();
        for seed in 0..20 {
            got.extend_from_slice(env.reset(Some(seed)));
            for _ in 0..3 {
                got.extend_from_slice(env.reset(None));
            }
        }
        assert_eq!(want.shape, vec![20, 4, d]);
        for (k, (a, b)) in got.iter().zip(&want.data).enumerate() {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{id}: seed {} reset {} obs[{}]: {a} vs gymnasium {b}",
                k / (4 * d),
                (k / d) % 4,
                k % d
            );
        }
    }
}

#[test]
fn replay_starts_where_gymnasium_resets_and_checks_its_input() {
    use crate::common::save_npz;
    let dir = tempdir();
    let actions = dir.path().join("a.npy");
    // 30 steps of a fixed action pattern, written as float64 [T, 3].
    let data: Vec<f64> = (0..90)
        .map(|i| ((i * 37 % 17) as f64 / 8.0) - 1.0)
        .collect();
    let script = format!(
        "import numpy as np; np.save({:?}, np.array({:?}, dtype=np.float64).reshape(30, 3))",
        actions.display().to_string(),
        data
    );
    run_python(&["-c", &script]);
    let out = dir.path().join("traj.npz");
    let o = std::process::Command::new(crate::common::mjil_bin())
        .args(["replay", "--env", "Hopper-v5", "--seed", "42", "--actions"])
        .arg(&actions)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let traj: BTreeMap<String, NdArray> = load_npz(&out).unwrap().into_iter().collect();
    let t = traj["reward"].shape[0];
    assert!((1..=30).contains(&t));
    assert_eq!(traj["obs"].shape, vec![t + 1, 11]);
    let want = run_python(&[
        "-c",
        "import gymnasium as g; o, _ = g.make('Hopper-v5').reset(seed=42); print(' '.join(repr(float(x)) for x in o))",
    ]);
    let want: Vec<f64> = want
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(
        &traj["obs"].data[..11],
        &want[..],
        "replay --seed 42 starts at Gymnasium's reset(seed=42)"
    );
    assert!(traj.contains_key("reward_survive") && traj.contains_key("x_velocity"));
    // Bad input: a negative seed (Gymnasium's rule), a state of the wrong size.
    let o = std::process::Command::new(crate::common::mjil_bin())
        .args([
            "replay",
            "--env",
            "Hopper-v5",
            "--seed",
            "-1",
            "--actions",
            "a.npy",
            "--out",
            "b.npz",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("non-negative"));
    let init = dir.path().join("init.npz");
    save_npz(
        &init,
        &[
            ("qpos".into(), NdArray::new("<f8", vec![5], vec![0.0; 5])),
            ("qvel".into(), NdArray::new("<f8", vec![6], vec![0.0; 6])),
        ],
    );
    let o = std::process::Command::new(crate::common::mjil_bin())
        .args(["replay", "--env", "Hopper-v5", "--init"])
        .arg(&init)
        .arg("--actions")
        .arg(&actions)
        .arg("--out")
        .arg(dir.path().join("c.npz"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("init.npz") && err.contains("qpos has length 5, the model expects 6"),
        "{err}"
    );
}

/// `mjil replay` writes an array info (Humanoid-v5's tendons) as one row a step, each equal to
/// Gymnasium's `info["tendon_length"]` after the same actions from the same reset.
#[test]
fn replay_writes_array_infos_a_row_a_step() {
    let dir = tempdir();
    let actions = dir.path().join("a.npy");
    let out = dir.path().join("traj.npz");
    let script = format!(
        "import numpy as np, gymnasium as g
a = np.random.default_rng(5).uniform(-0.4, 0.4, (8, 17))
np.save({:?}, a)
e = g.make('Humanoid-v5'); e.reset(seed=3)
print(' '.join(repr(float(x)) for r in a for x in e.step(r)[4]['tendon_length']))",
        actions.display().to_string()
    );
    let want: Vec<f64> = run_python(&["-c", &script])
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    let o = std::process::Command::new(crate::common::mjil_bin())
        .args(["replay", "--env", "Humanoid-v5", "--seed", "3", "--actions"])
        .arg(&actions)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let traj: BTreeMap<String, NdArray> = load_npz(&out).unwrap().into_iter().collect();
    let t = traj["reward"].shape[0];
    assert_eq!(
        want.len(),
        2 * t,
        "Gymnasium's 8 steps ended where mjil's did"
    );
    assert_eq!(traj["tendon_length"].shape, vec![t, 2]);
    assert_eq!(traj["tendon_length"].data, want);
    assert_eq!(traj["tendon_velocity"].shape, vec![t, 2]);
    assert_eq!(traj["x_position"].shape, vec![t]);
}

/// The ziggurat tables are numpy's own, entry by entry: the installed numpy's compiled
/// constants (as scripts/make_ziggurat_tables.py reads them), and spot values written here
/// from numpy's ziggurat_constants.h.
#[test]
// The literals are numpy's header text, digit for digit.
#[allow(clippy::excessive_precision)]
fn ziggurat_tables_are_numpys_entry_by_entry() {
    use mjil::env::ziggurat_tables::{FI, KI, WI, ZIGGURAT_NOR_INV_R, ZIGGURAT_NOR_R};
    let script = crate::common::root().join("scripts");
    let out = run_python(&[
        "-c",
        &format!(
            "import sys, struct; sys.path.insert(0, {:?}); import make_ziggurat_tables as z\n\
             ki, wi, fi = z.numpy_tables()\n\
             b = lambda v: struct.unpack('<Q', struct.pack('<d', v))[0]\n\
             print(' '.join(str(v) for v in ki)); print(' '.join(str(b(v)) for v in wi)); \
             print(' '.join(str(b(v)) for v in fi))",
            script.display().to_string()
        ),
    ]);
    let rows: Vec<Vec<u64>> = out
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3);
    for i in 0..256 {
        assert_eq!(KI[i], rows[0][i], "KI[{i}]");
        assert_eq!(WI[i].to_bits(), rows[1][i], "WI[{i}]");
        assert_eq!(FI[i].to_bits(), rows[2][i], "FI[{i}]");
    }
    // From the header's text.
    assert_eq!(KI[2], 0x000C08BE98FBC6A8);
    assert_eq!(KI[255], 0x000F1A5A4B331C4A);
    assert_eq!(WI[255], 8.11384933765648418565e-16);
    assert_eq!(FI[1], 9.77101701267671596263e-01);
    assert_eq!(FI[255], 1.26028593049859797236e-03);
    assert_eq!(ZIGGURAT_NOR_R, 3.6541528853610087963519472518);
    assert_eq!(ZIGGURAT_NOR_INV_R, 0.27366123732975827203338247596);
}
