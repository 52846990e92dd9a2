//! Parity of the Rust envs with Gymnasium 1.4.0's Python envs (tests/gym_replay.py drives
//! `gymnasium.make(id)` in .venv): same start state, same actions, every value to 1e-9.
use std::collections::BTreeMap;
use std::path::Path;

use crate::common::save_npz;
use mjil::env::{CpuFeatures, ENV_IDS, Env, EnvOptions, OpenBlasKernel, make};
use mjil_bindings::python::{NdArray, load_npz};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use crate::common::{ran_under_kernel, run_python, tempdir};

// Exact: the same libmujoco, the same operations in the same order (costs summed as numpy sums).
const TOL: f64 = 0.0;
const MAX_STEPS: usize = 250;

/// The time limit the parity episodes run under: `MAX_STEPS`, or the env's own where shorter
/// (Reacher's 50, Pusher's 100), so the truncations are Gymnasium's.
fn max_steps(id: &str) -> usize {
    mjil::env::facts(id)
        .unwrap()
        .max_episode_steps
        .min(MAX_STEPS)
}

/// One episode as the Rust env ran it.
struct Episode {
    qpos: Vec<f64>,
    qvel: Vec<f64>,
    actions: Vec<f64>,
    obs: Vec<f64>,
    reward: Vec<f64>,
    terminated: Vec<f64>,
    truncated: Vec<f64>,
    info: Vec<(&'static str, Vec<f64>)>,
}

/// Action kinds: uniform within bounds, far outside them (MuJoCo clamps, Gymnasium does not
/// clip, the control cost sees the raw action), and an external policy's actions.
fn run_episode(env: &mut dyn Env, seed: u64, mut act: impl FnMut(&[f64], &mut [f64])) -> Episode {
    env.reset(Some(seed));
    let spec = env.spec().clone();
    let mut ep = Episode {
        qpos: env.qpos().to_vec(),
        qvel: env.qvel().to_vec(),
        actions: vec![],
        obs: env.obs().to_vec(),
        reward: vec![],
        terminated: vec![],
        truncated: vec![],
        info: vec![],
    };
    let mut a = vec![0.0; spec.act_dim];
    for _ in 0..300 {
        act(env.obs(), &mut a);
        ep.actions.extend_from_slice(&a);
        let step = env.step(&a).expect("step");
        ep.obs.extend_from_slice(step.obs);
        ep.reward.push(step.reward);
        ep.terminated.push(step.terminated as u8 as f64);
        ep.truncated.push(step.truncated as u8 as f64);
        // An array value (Humanoid-v5's tendons) goes in whole, its numbers in order.
        for (k, v) in step.info.iter() {
            match ep.info.iter_mut().find(|(n, _)| *n == k) {
                Some((_, col)) => col.extend_from_slice(&v.values()),
                None => ep.info.push((k, v.values().into_owned())),
            }
        }
        if step.terminated || step.truncated {
            break;
        }
    }
    ep
}

fn get<'a>(arrays: &'a BTreeMap<String, NdArray>, key: &str) -> &'a NdArray {
    arrays
        .get(key)
        .unwrap_or_else(|| panic!("python output lacks {key}"))
}

fn assert_close(id: &str, what: &str, rust: &[f64], py: &[f64]) {
    assert_eq!(
        rust.len(),
        py.len(),
        "{id} {what}: lengths {} (rust) vs {} (gymnasium)",
        rust.len(),
        py.len()
    );
    for (i, (r, p)) in rust.iter().zip(py).enumerate() {
        assert!(
            (r - p).abs() <= TOL || (r.is_nan() && p.is_nan()),
            "{id} {what}[{i}]: rust {r} vs gymnasium {p} (diff {:e})",
            (r - p).abs()
        );
    }
}

/// Replays each id's episodes in Gymnasium, all in one Python process, and checks every value.
fn check_against_gymnasium(runs: &[(&str, Vec<Episode>)], dir: &Path) {
    let script = crate::common::root().join("tests/gym_replay.py");
    let mut args = vec![script.to_str().unwrap().to_string()];
    for (id, episodes) in runs {
        let (inp, out) = (
            dir.join(format!("{id}_in.npz")),
            dir.join(format!("{id}_out.npz")),
        );
        save_npz(&inp, &replay_input(id, episodes));
        args.extend([id.to_string(), max_steps(id).to_string()]);
        args.extend([inp.display().to_string(), out.display().to_string()]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    run_python(&args);
    for (id, episodes) in runs {
        check_replay(id, episodes, &dir.join(format!("{id}_out.npz")));
    }
}

/// Each episode's start state and actions, as tests/gym_replay.py reads them.
fn replay_input(id: &str, episodes: &[Episode]) -> Vec<(String, NdArray)> {
    let spec = make(id, &EnvOptions::default()).unwrap().spec().clone();
    let mut input = Vec::new();
    for (i, ep) in episodes.iter().enumerate() {
        let t = ep.actions.len() / spec.act_dim;
        input.push((
            format!("ep{i}_qpos"),
            NdArray::new("<f8", vec![spec.nq], ep.qpos.clone()),
        ));
        input.push((
            format!("ep{i}_qvel"),
            NdArray::new("<f8", vec![spec.nv], ep.qvel.clone()),
        ));
        input.push((
            format!("ep{i}_actions"),
            NdArray::new("<f8", vec![t, spec.act_dim], ep.actions.clone()),
        ));
    }
    input
}

/// Checks `episodes` against Gymnasium's replay of them in `out`.
fn check_replay(id: &str, episodes: &[Episode], out: &Path) {
    let arrays: BTreeMap<String, NdArray> = load_npz(out).unwrap().into_iter().collect();
    let keys = std::fs::read_to_string(format!("{}.keys", out.display())).unwrap();
    // Both sides on one OpenBLAS kernel (Ant's distance_from_origin is a BLAS norm).
    let corename = std::fs::read_to_string(format!("{}.corename", out.display())).unwrap();
    assert_eq!(
        OpenBlasKernel::numpy().name(),
        corename.trim(),
        "{id}: mjil's kernel against the one numpy loaded"
    );
    for (i, (ep, py_keys)) in episodes.iter().zip(keys.lines()).enumerate() {
        let tag = format!("{id} episode {i}");
        assert_close(
            &tag,
            "obs",
            &ep.obs,
            &get(&arrays, &format!("ep{i}_obs")).data,
        );
        assert_close(
            &tag,
            "reward",
            &ep.reward,
            &get(&arrays, &format!("ep{i}_reward")).data,
        );
        assert_close(
            &tag,
            "terminated",
            &ep.terminated,
            &get(&arrays, &format!("ep{i}_terminated")).data,
        );
        assert_close(
            &tag,
            "truncated",
            &ep.truncated,
            &get(&arrays, &format!("ep{i}_truncated")).data,
        );
        let rust_keys: Vec<&str> = ep.info.iter().map(|(k, _)| *k).collect();
        assert_eq!(
            rust_keys.join(","),
            py_keys,
            "{tag}: info keys (and their order)"
        );
        for (k, col) in &ep.info {
            assert_close(&tag, k, col, &get(&arrays, &format!("ep{i}_info_{k}")).data);
        }
    }
}

/// Random episodes (half within bounds, half at 5× the bounds) until ≥ 1000 steps.
fn random_episodes(id: &str) -> Vec<Episode> {
    let mut env = make(id, &EnvOptions::with_max_episode_steps(Some(max_steps(id)))).unwrap();
    let spec = env.spec().clone();
    let mut rng = Pcg64::seed_from_u64(7);
    let mut episodes = Vec::new();
    let mut total = 0;
    let mut k = 0u64;
    while total < 1000 || episodes.len() < 4 {
        let scale = if k.is_multiple_of(2) { 1.0 } else { 5.0 };
        let ep = run_episode(env.as_mut(), k, |_, a| {
            for (j, x) in a.iter_mut().enumerate() {
                let (lo, hi) = (spec.action_low[j] * scale, spec.action_high[j] * scale);
                *x = lo + (hi - lo) * rng.random::<f64>();
            }
        });
        total += ep.reward.len();
        episodes.push(ep);
        k += 1;
    }
    episodes
}

/// The expert's actions (as a homework rollout has them), for 1000 steps (the expert data
/// episodes' length; 300 per episode here, so through several resets).
fn expert_episodes(id: &str, expert: &mjil::il::ExpertPolicy) -> Vec<Episode> {
    let mut env = make(id, &EnvOptions::with_max_episode_steps(Some(max_steps(id)))).unwrap();
    let mut episodes = Vec::new();
    let mut total = 0;
    let mut k = 100u64;
    while total < 1000 {
        let ep = run_episode(env.as_mut(), k, |obs, a| {
            a.copy_from_slice(&expert.act(obs))
        });
        total += ep.reward.len();
        episodes.push(ep);
        k += 1;
    }
    episodes
}

/// The envs CS285 ships an expert for (`experts/README.md`); the others have none to miss.
const COURSE_EXPERTS: [&str; 5] = ["Ant", "HalfCheetah", "Hopper", "Humanoid", "Walker2d"];

#[test]
fn expert_actions_match_gymnasium_for_every_id() {
    ran_under_kernel("env parity, expert actions", OpenBlasKernel::numpy());
    let dir = tempdir();
    let mut runs = Vec::new();
    for id in ENV_IDS {
        let name = id.split('-').next().unwrap();
        if !COURSE_EXPERTS.contains(&name) {
            continue;
        }
        let Some(file) = crate::common::expert(&format!("{name}.pkl")) else {
            continue; // this env is skipped (recorded); the others still run
        };
        let expert = mjil::il::ExpertPolicy::load(&file).unwrap();
        runs.push((*id, expert_episodes(id, &expert)));
    }
    if !runs.is_empty() {
        check_against_gymnasium(&runs, dir.path());
    }
    // Ant, HalfCheetah, Hopper, Walker2d and Humanoid v4 and v5, when the experts are found.
    eprintln!("expert parity ran on {} ids", runs.len());
}

#[test]
fn random_and_out_of_bounds_actions_match_gymnasium_for_every_id() {
    ran_under_kernel("env parity, random actions", OpenBlasKernel::numpy());
    let dir = tempdir();
    let mut runs = Vec::new();
    for id in ENV_IDS {
        let episodes = random_episodes(id);
        let count = |flags: fn(&Episode) -> &Vec<f64>| -> usize {
            episodes
                .iter()
                .map(|e| flags(e).iter().sum::<f64>() as usize)
                .sum()
        };
        let (ended, truncated) = (count(|e| &e.terminated), count(|e| &e.truncated));
        eprintln!(
            "{id}: {} episodes, {} steps, {ended} terminations, {truncated} truncations",
            episodes.len(),
            episodes.iter().map(|e| e.reward.len()).sum::<usize>()
        );
        // Each episode ends, terminated or at the time limit (under the 300 steps run).
        let ends =
            |e: &Episode| e.terminated.last() == Some(&1.0) || e.truncated.last() == Some(&1.0);
        assert!(episodes.iter().all(ends), "{id}: an episode did not end");
        runs.push((*id, episodes));
    }
    check_against_gymnasium(&runs, dir.path());
}

/// InvertedPendulum held up by a PD controller on its observation (x, angle, their rates) to
/// the time limit: random actions topple it within a few steps, so the tests above never see
/// it balanced nor truncated.
#[test]
fn a_balanced_pendulum_matches_gymnasium_to_its_time_limit() {
    let mut runs = Vec::new();
    for id in ["InvertedPendulum-v4", "InvertedPendulum-v5"] {
        let options = EnvOptions::with_max_episode_steps(Some(max_steps(id)));
        let mut env = make(id, &options).unwrap();
        let episodes: Vec<Episode> = (0..4)
            .map(|k| {
                run_episode(env.as_mut(), k, |o, a| {
                    a[0] = o[0] + o[2] + 10.0 * o[1] + 2.0 * o[3];
                })
            })
            .collect();
        for ep in &episodes {
            assert_eq!(ep.reward.len(), max_steps(id), "{id}: the pole fell");
            assert_eq!(ep.truncated.last(), Some(&1.0), "{id}");
        }
        runs.push((id, episodes));
    }
    check_against_gymnasium(&runs, tempdir().path());
}

/// The two parity tests above run in this process under its kernel (this CPU's, or the
/// `OPENBLAS_CORETYPE` it was started with); here they run again, in a child of this test
/// binary, under each other kernel of Haswell (AVX2) and SkylakeX (AVX-512, which fuses its
/// multiply-adds) that this CPU can execute, Rust and numpy both switched by the variable.
#[test]
fn parity_holds_under_the_other_openblas_kernels() {
    let cpu = CpuFeatures::detect();
    let here = OpenBlasKernel::numpy();
    let others: Vec<OpenBlasKernel> = [OpenBlasKernel::Haswell, OpenBlasKernel::SkylakeX]
        .into_iter()
        .filter(|k| *k != here && k.runs_on(&cpu))
        .collect();
    if others.is_empty() {
        crate::common::skipped(&format!(
            "this CPU runs no kernel of Haswell and SkylakeX but its own ({})",
            here.name()
        ));
    }
    for kernel in others {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "--nocapture", "--test-threads", "2"])
            .arg("env_parity::random_and_out_of_bounds_actions_match_gymnasium_for_every_id")
            .arg("env_parity::expert_actions_match_gymnasium_for_every_id")
            .env("OPENBLAS_CORETYPE", kernel.coretype())
            .output()
            .expect("run this test binary again");
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert!(
            out.status.success() && stdout.contains("2 passed"),
            "under {kernel:?}:\n{stdout}\n{stderr}"
        );
        let said = format!("OpenBLAS kernel {}", kernel.name());
        assert_eq!(stderr.matches(&said).count(), 2, "{stderr}");
    }
}

#[test]
fn observation_sizes_are_gymnasiums() {
    let dims: Vec<(&str, usize, usize)> = ENV_IDS
        .iter()
        .map(|id| {
            let env = make(id, &EnvOptions::default()).unwrap();
            (*id, env.spec().obs_dim, env.spec().act_dim)
        })
        .collect();
    let expected = [
        ("Ant-v4", 27, 8),
        ("Ant-v5", 105, 8),
        ("HalfCheetah-v4", 17, 6),
        ("HalfCheetah-v5", 17, 6),
        ("Hopper-v4", 11, 3),
        ("Hopper-v5", 11, 3),
        ("Walker2d-v4", 17, 6),
        ("Walker2d-v5", 17, 6),
        ("InvertedPendulum-v4", 4, 1),
        ("InvertedPendulum-v5", 4, 1),
        ("InvertedDoublePendulum-v4", 11, 1),
        ("InvertedDoublePendulum-v5", 9, 1),
        ("Swimmer-v4", 8, 2),
        ("Swimmer-v5", 8, 2),
        ("Reacher-v4", 11, 2),
        ("Reacher-v5", 10, 2),
        ("Pusher-v5", 23, 7),
        ("Humanoid-v4", 376, 17),
        ("Humanoid-v5", 348, 17),
        ("HumanoidStandup-v4", 376, 17),
        ("HumanoidStandup-v5", 348, 17),
    ];
    assert_eq!(dims, expected);
    let opts = EnvOptions {
        args: vec![("use_contact_forces".into(), "true".into())],
        max_episode_steps: None,
    };
    assert_eq!(make("Ant-v4", &opts).unwrap().spec().obs_dim, 111);
}

#[test]
fn reset_noise_has_gymnasiums_distribution() {
    // Gymnasium's reset_model: qpos + U(-s, s) for all; qvel + U(-s, s) (Hopper, Walker2d) or
    // + s·N(0, 1) (Ant, HalfCheetah).
    for (id, s, normal_qvel) in [
        ("Hopper-v4", 5e-3, false),
        ("Walker2d-v5", 5e-3, false),
        ("HalfCheetah-v4", 0.1, true),
        ("Ant-v5", 0.1, true),
    ] {
        let mut env = make(id, &EnvOptions::default()).unwrap();
        let n = 4000;
        let (mut dq, mut dv) = (Vec::new(), Vec::new());
        let init_qpos = init_qpos(id);
        for seed in 0..n {
            env.reset(Some(seed));
            dq.extend(env.qpos().iter().zip(&init_qpos).map(|(q, q0)| q - q0));
            dv.extend_from_slice(env.qvel());
        }
        let stats = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
            let max = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            (m, sd, max)
        };
        let (m, sd, max) = stats(&dq);
        let uniform_sd = s / 3f64.sqrt();
        assert!(
            m.abs() < 4.0 * uniform_sd / (dq.len() as f64).sqrt(),
            "{id} qpos mean {m}"
        );
        assert!(
            (sd / uniform_sd - 1.0).abs() < 0.02,
            "{id} qpos sd {sd} vs {uniform_sd}"
        );
        assert!(max <= s, "{id} qpos noise {max} beyond ±{s}");
        let (m, sd, max) = stats(&dv);
        let want_sd = if normal_qvel { s } else { uniform_sd };
        assert!(
            m.abs() < 4.0 * want_sd / (dv.len() as f64).sqrt(),
            "{id} qvel mean {m}"
        );
        assert!(
            (sd / want_sd - 1.0).abs() < 0.02,
            "{id} qvel sd {sd} vs {want_sd}"
        );
        assert_eq!(
            max > s,
            normal_qvel,
            "{id} qvel support (max |noise| {max})"
        );
    }
}

/// Gymnasium's init_qpos (the model's qpos0), from Python.
fn init_qpos(id: &str) -> Vec<f64> {
    let out = run_python(&[
        "-c",
        &format!(
            "import gymnasium as g; e = g.make({id:?}); print(' '.join(repr(float(x)) for x in e.unwrapped.init_qpos))"
        ),
    ]);
    out.split_whitespace().map(|x| x.parse().unwrap()).collect()
}

#[test]
fn bad_actions_are_errors_and_the_env_stays_usable() {
    let mut env = make("Hopper-v4", &EnvOptions::default()).unwrap();
    env.reset(Some(3));
    let err = env.step(&[0.0, 0.0]).unwrap_err().to_string();
    assert!(
        err.contains("expected 3") && err.contains("length 2"),
        "{err}"
    );
    let err = env.step(&[0.0, f64::NAN, 0.0]).unwrap_err().to_string();
    assert!(err.contains("action[1]") && err.contains("NaN"), "{err}");
    let err = env
        .step(&[f64::INFINITY, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(err.contains("action[0]"), "{err}");
    assert_eq!(env.elapsed_steps(), 0);
    let step = env.step(&[0.1, 0.1, 0.1]).unwrap();
    assert!(step.reward.is_finite());
    assert_eq!(env.elapsed_steps(), 1);
    let err = env.set_state(&[0.0; 5], &[0.0; 6]).unwrap_err().to_string();
    assert!(
        err.contains("qpos") && err.contains("expects 6") && err.contains("length 5"),
        "{err}"
    );
}

#[test]
fn unknown_ids_and_options_list_the_known_ones() {
    let err = make("Pusher-v4", &EnvOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("Pusher-v4") && err.contains("Walker2d-v5"),
        "{err}"
    );
    let opts = EnvOptions {
        args: vec![("ctrl_cost".into(), "0.1".into())],
        max_episode_steps: None,
    };
    let err = make("Hopper-v4", &opts).err().unwrap().to_string();
    assert!(
        err.contains("ctrl_cost") && err.contains("ctrl_cost_weight"),
        "{err}"
    );
    let opts = EnvOptions {
        args: vec![("healthy_z_range".into(), "0.5".into())],
        max_episode_steps: None,
    };
    let err = make("Walker2d-v5", &opts).err().unwrap().to_string();
    assert!(err.contains("low,high"), "{err}");
}

#[test]
fn options_change_the_env_as_gymnasium_would() {
    // ctrl_cost_weight scales reward_ctrl; max_episode_steps truncates.
    let opts = EnvOptions {
        args: vec![("ctrl_cost_weight".into(), "0.2".into())],
        max_episode_steps: Some(3),
    };
    let mut env = make("HalfCheetah-v5", &opts).unwrap();
    env.reset(Some(0));
    let a = [0.5; 6];
    for t in 1..=3 {
        let step = env.step(&a).unwrap();
        assert!((step.info.get("reward_ctrl").unwrap() + 0.2 * 6.0 * 0.25).abs() < 1e-12);
        assert_eq!(step.truncated, t == 3);
    }
}

#[test]
fn vec_env_results_do_not_depend_on_threads() {
    use mjil::env::VecEnv;
    use mjil::env::vec_env::VecStep;
    let id = "Hopper-v5";
    let opts = EnvOptions::with_max_episode_steps(Some(50));
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut venv = VecEnv::new(id, &opts, 3, threads).unwrap();
        let spec = venv.spec().clone();
        let mut out = VecStep::default();
        venv.reset(10, &mut out).unwrap();
        // Env i starts where a lone env reset with seed 10 + i starts.
        for i in 0..3 {
            let mut lone = make(id, &opts).unwrap();
            assert_eq!(
                &out.obs[i * spec.obs_dim..(i + 1) * spec.obs_dim],
                lone.reset(Some(10 + i as u64))
            );
        }
        let mut rng = Pcg64::seed_from_u64(1);
        let mut trace = Vec::new();
        let mut ended = 0;
        for _ in 0..200 {
            let a: Vec<f64> = (0..3 * spec.act_dim)
                .map(|_| rng.random::<f64>() * 2.0 - 1.0)
                .collect();
            venv.step(&a, &mut out).unwrap();
            trace.extend(out.obs.iter().map(|x| x.to_bits()));
            trace.extend(out.reward.iter().map(|x| x.to_bits()));
            trace.extend(out.truncated.iter().map(|&t| t as u64));
            ended += out
                .terminated
                .iter()
                .zip(&out.truncated)
                .filter(|(a, b)| **a || **b)
                .count();
        }
        // Episodes end (random actions topple Hopper; 50 steps truncate) and autoreset.
        assert!(ended >= 3, "{ended} episode ends");
        runs.push(trace);
    }
    assert_eq!(runs[0], runs[1]);
}
