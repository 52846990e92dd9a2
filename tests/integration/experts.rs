//! The expert bridge: CS285's experts load and perform, their inference matches numpy
//! (tests/expert_numpy.py), crafted pickles are refused without running, data round-trips.

use mjil::env::{EnvOptions, make};
use mjil::il::ExpertPolicy;
use mjil::run::{Roller, RolloutActor, check_widths, load_paths, return_stats, save_paths};
use mjil_bindings::python::load_npz;

use crate::common::{expert, run_python, tempdir};

const ENVS: [(&str, f64); 4] = [
    ("Ant", 4700.0),
    ("HalfCheetah", 4100.0),
    ("Hopper", 3720.0),
    ("Walker2d", 5400.0),
];

#[test]
fn experts_reach_the_reference_returns_on_v4() {
    for (name, reference) in ENVS {
        let Some(file) = expert(&format!("{name}.pkl")) else {
            continue; // this env is skipped (recorded); the others still run
        };
        let policy = ExpertPolicy::load(&file).unwrap();
        let mut roller = Roller::new(&format!("{name}-v4"), &EnvOptions::default(), 2).unwrap();
        let actor = RolloutActor {
            learner: &policy,
            expert: None,
            beta: 0.0,
            action_noise: 0.0,
            stop: None,
        };
        let paths = roller.sample_n_trajectories(&actor, 5, 1000, 0, 0).unwrap();
        let s = return_stats(&paths);
        eprintln!(
            "{name}-v4 expert: mean {:.1} ± {:.1} over {}",
            s.mean, s.std, s.episodes
        );
        assert_eq!(s.episodes, 5);
        assert!(
            (s.mean / reference - 1.0).abs() < 0.05,
            "{name}: mean return {} vs reference {reference}",
            s.mean
        );
    }
}

#[test]
fn expert_actions_match_numpy_on_the_expert_data() {
    let dir = tempdir();
    for (name, _) in ENVS {
        let (Some(pol), Some(data)) = (
            expert(&format!("{name}.pkl")),
            expert(&format!("expert_data_{name}-v4.pkl")),
        ) else {
            continue; // this env is skipped (recorded); the others still run
        };
        let out = dir.path().join(format!("{name}.npz"));
        let script = crate::common::root().join("tests/expert_numpy.py");
        run_python(&[
            script.to_str().unwrap(),
            pol.to_str().unwrap(),
            data.to_str().unwrap(),
            out.to_str().unwrap(),
        ]);
        let arrays = load_npz(&out).unwrap();
        let (obs, want) = (&arrays[0].1, &arrays[1].1);
        assert_eq!(obs.shape[0], 2000, "{name}: 2000 observations");
        let policy = ExpertPolicy::load(&pol).unwrap();
        let mut got = Vec::new();
        policy.act_batch(&obs.data, obs.shape[1], &mut got);
        assert_eq!(got.len(), want.data.len());
        let worst = got
            .iter()
            .zip(&want.data)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        eprintln!("{name}: max |rust - numpy| = {worst:e}");
        assert!(worst < 1e-5, "{name}: worst difference {worst}");
    }
}

#[test]
fn ant_v4_observations_are_zero_padded_to_the_experts_width() {
    let Some(file) = expert("Ant.pkl") else {
        return;
    };
    let policy = ExpertPolicy::load(&file).unwrap();
    assert_eq!((policy.obs_dim(), policy.act_dim()), (111, 8));
    let obs27: Vec<f64> = (0..27).map(|i| i as f64 * 0.01).collect();
    let mut obs111 = obs27.clone();
    obs111.resize(111, 0.0);
    assert_eq!(policy.act(&obs27), policy.act(&obs111));
    let mut wide = obs111.clone();
    wide.extend([5.0; 10]);
    assert_eq!(policy.act(&wide), policy.act(&obs111));
}

#[test]
fn expert_data_round_trips_exactly_and_loads_in_plain_python() {
    let Some(file) = expert("expert_data_Hopper-v4.pkl") else {
        return;
    };
    let paths = load_paths(&file).unwrap();
    assert_eq!(paths.len(), 2);
    assert_eq!(
        (paths[0].len(), paths[0].ob_dim, paths[0].ac_dim),
        (1000, 11, 3)
    );
    let dir = tempdir();
    for name in ["again.pkl", "again.npz"] {
        let out = dir.path().join(name);
        save_paths(&out, &paths).unwrap();
        let back = load_paths(&out).unwrap();
        assert_eq!(back, paths, "{name}");
    }
    let check = format!(
        "import pickle, numpy as np\na = pickle.load(open({:?}, 'rb'))\nb = pickle.load(open({:?}, 'rb'))\n\
         assert len(a) == len(b)\nfor x, y in zip(a, b):\n    assert list(x) == list(y)\n    for k in x:\n        \
         assert x[k].dtype == y[k].dtype and np.array_equal(x[k], y[k]), k\nprint('same')",
        file.display().to_string(),
        dir.path().join("again.pkl").display().to_string()
    );
    assert_eq!(run_python(&["-c", &check]).trim(), "same");
    // CS285's own environment pins numpy 1.x, which has no numpy._core: the file names
    // numpy.core, which both resolve.
    let np1 = crate::common::numpy1_python();
    let check1 = format!(
        "import pickle, pickletools, numpy as np\nraw = open({0:?}, 'rb').read()\n\
         mods = [a for op, a, _ in pickletools.genops(raw) if isinstance(a, str) and 'numpy' in a]\n\
         assert 'numpy.core.multiarray' in mods and not any('numpy._core' in m for m in mods), mods\n\
         a = pickle.loads(raw)\n\
         print(np.__version__, len(a), a[0]['observation'].shape, a[0]['action'].dtype, \
         float(a[1]['reward'][-1]))",
        dir.path().join("again.pkl").display().to_string()
    );
    let out = std::process::Command::new(&np1)
        .args(["-c", &check1])
        .current_dir(crate::common::python_cwd())
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "numpy 1.x: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want = format!("1.26.4 2 (1000, 11) float32 {:?}", paths[1].reward[999]);
    assert_eq!(said.trim(), want);
}

#[test]
fn expert_data_of_another_env_names_both_widths() {
    let Some(file) = expert("expert_data_Hopper-v4.pkl") else {
        return;
    };
    let paths = load_paths(&file).unwrap();
    let env = make("Ant-v4", &EnvOptions::default()).unwrap();
    let err = check_widths(&file, &paths, env.spec())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("observation width is 11")
            && err.contains("Ant-v4 expects 27")
            && err.contains("Hopper"),
        "{err}"
    );
}

/// Each v4 data file follows its own env's physics and no other's: HalfCheetah's 17/6 data
/// restored into Walker2d-v4 (the same widths) lands far from its recorded next observations.
#[test]
fn expert_data_follows_its_own_envs_physics_only() {
    use mjil::run::data_check::{MISMATCH, physics_mismatch};
    for (name, _) in ENVS {
        let Some(file) = expert(&format!("expert_data_{name}-v4.pkl")) else {
            continue; // this env is skipped (recorded); the others still run
        };
        let paths = load_paths(&file).unwrap();
        for (other, _) in ENVS {
            let id = format!("{other}-v4");
            let spec = make(&id, &EnvOptions::default()).unwrap().spec().clone();
            if (spec.obs_dim, spec.act_dim) != (paths[0].ob_dim, paths[0].ac_dim) {
                continue;
            }
            let m = physics_mismatch(&id, &paths).unwrap().expect("restorable");
            eprintln!("{name} data on {id}: {m:.4}");
            if other == name {
                assert!(m < MISMATCH, "{name} data on its own env: {m}");
            } else {
                assert!(m >= MISMATCH, "{name} data on {id}: {m}");
            }
        }
    }
}

/// run_hw1 refuses HalfCheetah's data on Walker2d-v4 (same widths) with exit 2 naming both
/// envs and no log folder; --allow_env_mismatch overrules. A Walker2d expert on HalfCheetah-v4
/// (same widths again) is said to fall far below the data's return.
#[test]
fn run_hw1_refuses_another_envs_data_of_the_same_widths() {
    let files = ["Walker2d.pkl", "expert_data_HalfCheetah-v4.pkl"].map(expert);
    let [Some(walker), Some(cheetah_data)] = files else {
        return;
    };
    let dir = tempdir();
    let run = |env: &str, out: &str, extra: &[&str]| {
        std::process::Command::new(crate::common::run_hw1_bin())
            .args(["-epf", walker.to_str().unwrap(), "-ed"])
            .arg(&cheetah_data)
            .args(["-env", env, "-exp", "mismatch", "--video_log_freq", "-1"])
            .args([
                "--num_agent_train_steps_per_iter",
                "10",
                "--eval_batch_size",
                "100",
            ])
            .arg("--output_dir")
            .arg(dir.path().join(out))
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run("Walker2d-v4", "refused", &[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("expert_data_HalfCheetah-v4.pkl")
            && stderr.contains("does not follow Walker2d-v4's physics")
            && stderr.contains("it does follow HalfCheetah-v4's")
            && stderr.contains("--allow_env_mismatch"),
        "{stderr}"
    );
    assert!(!dir.path().join("refused").exists());
    let o = run("Walker2d-v4", "allowed", &["--allow_env_mismatch"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run("HalfCheetah-v4", "warned", &[]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains("Walker2d.pkl's rollout on HalfCheetah-v4 earns")
            && stderr.contains("far below the expert data's 4.03 per step"),
        "{stderr}"
    );
}

/// The course's Humanoid.pkl on today's Humanoid-v4 falls in 16 steps: `mjil expert` and
/// `mjil collect` say so, naming the likely cause; a standing expert gets no word.
#[test]
fn an_expert_that_falls_at_once_is_named_with_the_likely_cause() {
    let Some(humanoid) = expert("Humanoid.pkl") else {
        return;
    };
    let dir = tempdir();
    let run = |file: &std::path::Path, env: &str, cmd: &str| {
        let mut c = std::process::Command::new(crate::common::mjil_bin());
        c.arg(cmd).arg("--expert_policy_file").arg(file);
        if cmd == "expert" {
            c.args(["--env", env, "--episodes", "2"]);
        } else {
            c.args(["--env_name", env, "--num_trajs", "2", "--output"])
                .arg(dir.path().join(format!("{env}.pkl")));
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    for cmd in ["expert", "collect"] {
        let said = run(&humanoid, "Humanoid-v4", cmd);
        assert!(
            said.contains("ended within 16 of its 1000 steps")
                && said.contains("another version of it"),
            "{cmd}: {said}"
        );
    }
    let hopper = crate::common::root().join("experts/Hopper-v4.safetensors");
    assert!(!run(&hopper, "Hopper-v4", "expert").contains("warning"));
}
