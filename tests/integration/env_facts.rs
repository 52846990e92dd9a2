//! Each env's declared facts (`mjil::env::EnvFacts`) against the env `make` builds and against
//! Gymnasium's own registration and constructor signatures: info keys and types, options and
//! their defaults, the excluded positions the data check restores around, XML and time limit.
use mjil::env::{ENV_IDS, EnvFacts, EnvOptions, InfoKind, ObsLayout, Version, make, registered};
use mjil::error::Error;

use crate::common::run_python;

fn opts(args: &[(&str, &str)]) -> EnvOptions {
    EnvOptions {
        args: args
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        max_episode_steps: None,
    }
}

#[test]
fn the_registry_lists_each_declared_id_once() {
    let ids: Vec<&str> = registered().map(|f| f.id).collect();
    assert_eq!(ids, ENV_IDS);
    assert_eq!(
        ids,
        [
            "Ant-v4",
            "Ant-v5",
            "HalfCheetah-v4",
            "HalfCheetah-v5",
            "Hopper-v4",
            "Hopper-v5",
            "Walker2d-v4",
            "Walker2d-v5",
            "InvertedPendulum-v4",
            "InvertedPendulum-v5",
            "InvertedDoublePendulum-v4",
            "InvertedDoublePendulum-v5",
            "Swimmer-v4",
            "Swimmer-v5",
            "Reacher-v4",
            "Reacher-v5",
            "Pusher-v5",
            "Humanoid-v4",
            "Humanoid-v5",
            "HumanoidStandup-v4",
            "HumanoidStandup-v5"
        ]
    );
    for f in registered() {
        let suffix = match f.version {
            Version::V4 => "-v4",
            Version::V5 => "-v5",
        };
        assert!(f.id.ends_with(suffix), "{} declares {:?}", f.id, f.version);
        assert_eq!(mjil::env::facts(f.id).unwrap().id, f.id);
    }
    let err = mjil::env::facts("Pusher-v4").unwrap_err();
    assert!(
        matches!(&err, Error::UnknownEnv { known, .. } if *known == ENV_IDS.join(", ")),
        "{err}"
    );
}

/// Step info keys in order and their types as the env reports them, for `options`.
fn step_info(f: &EnvFacts, options: &EnvOptions) -> (Vec<&'static str>, Vec<InfoKind>) {
    let mut env = make(f.id, options).unwrap();
    env.reset(Some(0));
    let reset_keys: Vec<&str> = env.reset_info().iter().map(|e| e.0).collect();
    let declared: Vec<&str> = f.info_keys().collect();
    // Gymnasium's reset info is a subset of the step info (empty for v4).
    assert!(
        reset_keys.iter().all(|k| declared.contains(k)),
        "{}: reset info {reset_keys:?} beyond {declared:?}",
        f.id
    );
    let zeros = vec![0.0; env.spec().act_dim];
    let keys: Vec<&'static str> = env.step(&zeros).unwrap().info.iter().map(|e| e.0).collect();
    let kinds = keys.iter().map(|k| env.info_kind(k)).collect();
    (keys, kinds)
}

#[test]
fn declared_info_keys_and_types_are_what_each_env_steps() {
    for f in registered() {
        let (keys, kinds) = step_info(f, &EnvOptions::default());
        let declared: Vec<&str> = f.info_keys().collect();
        assert_eq!(keys, declared, "{}", f.id);
        let declared_kinds: Vec<InfoKind> = f.info.iter().map(|e| e.1).collect();
        assert_eq!(kinds, declared_kinds, "{}", f.id);
        // The control cost is in the action's dtype wherever it is reported (v4's Hopper and
        // Walker2d report none), but Humanoid's, which is of `data.ctrl` (float64).
        if declared.contains(&"reward_ctrl") && !f.id.starts_with("Humanoid") {
            assert_eq!(
                f.info_kind("reward_ctrl"),
                InfoKind::ActionDtype,
                "{}",
                f.id
            );
        }
    }
    // The one option that changes a type: Ant-v4 reports its contact cost under reward_ctrl.
    let ant = mjil::env::facts("Ant-v4").unwrap();
    let (keys, kinds) = step_info(ant, &opts(&[("use_contact_forces", "true")]));
    assert_eq!(keys, ant.info_keys().collect::<Vec<_>>());
    assert_eq!(kinds[1], InfoKind::F64);
    assert_eq!(kinds[2], InfoKind::PyFloat);
}

#[test]
fn every_declared_option_is_accepted_with_its_default_and_unknown_ones_refused() {
    for f in registered() {
        let options = f.options();
        let names: Vec<&str> = options.iter().map(|o| o.0).collect();
        // The locomotion envs share these (the others' are checked against Gymnasium's
        // signatures in `declared_defaults_are_gymnasiums`).
        if names.contains(&"exclude_current_positions_from_observation") {
            for common in [
                "ctrl_cost_weight",
                "reset_noise_scale",
                "exclude_current_positions_from_observation",
            ] {
                assert!(names.contains(&common), "{}: {names:?}", f.id);
            }
        }
        if f.version == Version::V5 {
            assert!(
                options.contains(&("xml_file", f.xml_file.to_string())),
                "{}",
                f.id
            );
            assert!(names.contains(&"frame_skip"), "{}", f.id);
        }
        // Every default given explicitly builds the very env the defaults do.
        let given: Vec<(&str, &str)> = options.iter().map(|(n, v)| (*n, v.as_str())).collect();
        let mut explicit = make(f.id, &opts(&given)).unwrap();
        let mut default = make(f.id, &EnvOptions::default()).unwrap();
        assert_eq!(explicit.spec(), default.spec(), "{}", f.id);
        assert_eq!(explicit.reset(Some(3)), default.reset(Some(3)), "{}", f.id);
        let a = vec![0.3; default.spec().act_dim];
        let (e, d) = (explicit.step(&a).unwrap(), default.step(&a).unwrap());
        assert_eq!(
            (e.obs, e.reward, e.info),
            (d.obs, d.reward, d.info),
            "{}",
            f.id
        );
        // An unknown name is refused, listing exactly the declared ones.
        let err = make(f.id, &opts(&[("no_such_option", "1")])).err().unwrap();
        assert!(
            matches!(&err, Error::UnknownOption { env, name, known }
                if env == f.id && name == "no_such_option" && *known == names.join(", ")),
            "{}: {err}",
            f.id
        );
    }
}

#[test]
fn excluded_positions_are_the_leading_qpos_the_observation_leaves_out() {
    let mut states = 0;
    for f in registered() {
        let k = f.excluded_positions;
        let mut env = make(f.id, &EnvOptions::default()).unwrap();
        let obs = env.reset(Some(1)).to_vec();
        let (nq, qpos) = (env.spec().nq, env.qpos().to_vec());
        if f.obs_layout == ObsLayout::Features {
            // No position is left out of a features observation, and it is not qpos then qvel.
            assert_eq!(k, 0, "{}", f.id);
            let mut state = qpos.clone();
            state.extend_from_slice(env.qvel());
            assert_ne!(obs.get(..nq + env.spec().nv), Some(&state[..]), "{}", f.id);
            continue;
        }
        states += 1;
        assert_eq!(obs[..nq - k], qpos[k..], "{}", f.id);
        assert_eq!(obs[nq - k..nq - k + env.spec().nv], *env.qvel(), "{}", f.id);
        let names: Vec<&str> = f.options().iter().map(|o| o.0).collect();
        if !names.contains(&"exclude_current_positions_from_observation") {
            // Nothing to exclude (the pendulum), or v4's fixed choice (HumanoidStandup-v4).
            assert!(k == 0 || f.options().is_empty(), "{}", f.id);
            continue;
        }
        let full = make(
            f.id,
            &opts(&[("exclude_current_positions_from_observation", "false")]),
        )
        .unwrap();
        assert_eq!(full.spec().obs_dim, env.spec().obs_dim + k, "{}", f.id);
    }
    assert_eq!(states, 16, "the envs observing qpos then qvel");
}

#[test]
fn the_data_check_restores_states_around_the_declared_exclusion() {
    use mjil::run::Trajectory;
    use mjil::run::data_check::physics_mismatch;
    for f in registered() {
        let mut env = make(f.id, &EnvOptions::default()).unwrap();
        let spec = env.spec().clone();
        let restorable = f.obs_layout == ObsLayout::State;
        let mut path = Trajectory::new(spec.obs_dim, spec.act_dim);
        let mut obs = env.reset(Some(2)).to_vec();
        // 15 steps: InvertedPendulum's pole falls at the 20th under these actions.
        for t in 0..15 {
            let a: Vec<f64> = (0..spec.act_dim)
                .map(|j| 0.05 * ((t * 7 + j * 3) as f64).sin())
                .collect();
            let step = env.step(&a).unwrap();
            if step.terminated && !restorable {
                break; // InvertedDoublePendulum falls at once: its path is only declined
            }
            assert!(!step.terminated, "{}: terminated at {t}", f.id);
            path.observation.extend_from_slice(&obs);
            path.action.extend_from_slice(&a);
            path.reward.push(step.reward);
            path.next_observation.extend_from_slice(step.obs);
            path.terminal.push(0.0);
            obs = step.obs.to_vec();
            // Precondition: the observation holds the whole velocity (Walker2d's and Hopper's
            // clip qvel to ±10, which no restore could undo).
            let npos = spec.nq - f.excluded_positions;
            if restorable {
                assert_eq!(obs[npos..npos + spec.nv], *env.qvel(), "{} at {t}", f.id);
            }
        }
        if !restorable {
            // Nothing to restore a state from: the check declines rather than guesses.
            assert_eq!(physics_mismatch(f.id, &[path]).unwrap(), None, "{}", f.id);
            continue;
        }
        // The env's own transitions: restored around the right positions they replay to
        // rounding (Ant restored around one position instead of two would miss by far more).
        let m = physics_mismatch(f.id, &[path])
            .unwrap()
            .expect("restorable");
        assert!(m < 1e-9, "{}: {m}", f.id);
    }
}

/// Gymnasium's `max_episode_steps` and constructor defaults of each id, one `name=repr` a
/// line, from one Python process.
fn gymnasium_signatures(ids: &[&str]) -> Vec<Vec<(String, String)>> {
    let script = format!(
        "import inspect, gymnasium as g\n\
         from gymnasium.envs.registration import load_env_creator\n\
         for id in {ids:?}:\n\
         \x20   s = g.spec(id)\n\
         \x20   print('== ' + id)\n\
         \x20   print('max_episode_steps=' + repr(s.max_episode_steps))\n\
         \x20   for p in inspect.signature(load_env_creator(s.entry_point).__init__).parameters.values():\n\
         \x20       if p.default is not inspect.Parameter.empty:\n\
         \x20           print(p.name + '=' + repr(p.default))\n"
    );
    let out = run_python(&["-c", &script]);
    let blocks: Vec<&str> = out.split("== ").skip(1).collect();
    assert_eq!(blocks.len(), ids.len(), "{out}");
    ids.iter()
        .zip(blocks)
        .map(|(id, block)| {
            let (name, lines) = block.split_once('\n').unwrap_or((block, ""));
            assert_eq!(name, *id, "{out}");
            lines
                .lines()
                .filter_map(|l| l.split_once('='))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

/// Whether mjil's default (as `make` parses it) is Gymnasium's (a Python repr): the same
/// numbers, bool or string, a tuple as `low,high`.
fn same_default(ours: &str, python: &str) -> bool {
    let tokens = |s: &str| -> Vec<String> {
        s.trim_matches(|c| c == '(' || c == ')')
            .split(',')
            .map(|t| t.trim().trim_matches('\'').to_ascii_lowercase())
            .collect()
    };
    let (a, b) = (tokens(ours), tokens(python));
    a.len() == b.len()
        && a.iter()
            .zip(&b)
            .all(|(x, y)| match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(x), Ok(y)) => x == y,
                _ => x == y,
            })
}

#[test]
fn declared_defaults_are_gymnasiums() {
    let facts: Vec<&EnvFacts> = registered().collect();
    let ids: Vec<&str> = facts.iter().map(|f| f.id).collect();
    for (f, gym) in facts.iter().zip(gymnasium_signatures(&ids)) {
        let get = |name: &str| {
            gym.iter()
                .find(|(k, _)| k == name)
                .map(|(_, v)| v.as_str())
                .unwrap_or_else(|| panic!("{}: Gymnasium has no argument {name}: {gym:?}", f.id))
        };
        assert_eq!(get("max_episode_steps"), f.max_episode_steps.to_string());
        let options = f.options();
        // Every constructor argument Gymnasium's env has, but the camera's (a render setting).
        let mut ours: Vec<&str> = options.iter().map(|o| o.0).collect();
        let mut theirs: Vec<&str> = gym
            .iter()
            .map(|(k, _)| k.as_str())
            .filter(|k| !matches!(*k, "max_episode_steps" | "default_camera_config"))
            .collect();
        ours.sort();
        theirs.sort();
        assert_eq!(ours, theirs, "{}: constructor arguments", f.id);
        for (name, ours) in &options {
            let theirs = get(name);
            assert!(
                same_default(ours, theirs),
                "{} {name}: {ours} against Gymnasium's {theirs}",
                f.id
            );
        }
        if let Some(xml) = gym.iter().find(|(k, _)| k == "xml_file") {
            assert!(same_default(f.xml_file, &xml.1), "{}: {xml:?}", f.id);
        }
    }
}
