//! An env's saved state (`Env::state`, what copies, pickles and SAC checkpoints hold) carries
//! on the same trajectory bit for bit in a fresh env, for every registered id: steps, infos,
//! and the reset noise of the episodes after it.
use mjil::env::{ENV_IDS, Env, EnvOptions, make};
use rand::{RngExt, SeedableRng};

/// Steps `actions`, then a `reset(None)`: everything each returned, as bits.
fn continue_with(env: &mut dyn Env, actions: &[Vec<f64>]) -> Vec<u64> {
    let mut out = Vec::new();
    for a in actions {
        let s = env.step(a).unwrap();
        out.extend(s.obs.iter().map(|v| v.to_bits()));
        out.push(s.reward.to_bits());
        out.push(s.terminated as u64);
        out.push(s.truncated as u64);
        for (_, v) in s.info.iter() {
            out.extend(v.values().iter().map(|x| x.to_bits()));
        }
    }
    out.extend(env.reset(None).iter().map(|v| v.to_bits()));
    out
}

#[test]
fn a_restored_state_continues_the_same_trajectory_for_every_id() {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let mut failed = Vec::new();
    for id in ENV_IDS {
        let mut env = make(id, &EnvOptions::default()).unwrap();
        env.reset(Some(3));
        let spec = env.spec().clone();
        let mut random = |n: usize| -> Vec<Vec<f64>> {
            (0..n)
                .map(|_| {
                    (0..spec.act_dim)
                        .map(|j| {
                            let (lo, hi) = (spec.action_low[j], spec.action_high[j]);
                            lo + (hi - lo) * rng.random::<f64>()
                        })
                        .collect()
                })
                .collect()
        };
        let before = random(25);
        for a in &before {
            env.step(a).unwrap();
        }
        let state = env.state();
        // Through JSON and back, as a checkpoint or a pickle carries it.
        let text = serde_json::to_string(&state).unwrap();
        let back: mjil::env::EnvState = serde_json::from_str(&text).unwrap();
        assert_eq!(back, state, "{id}: the state survives JSON");
        let mut copy = make(id, &EnvOptions::default()).unwrap();
        copy.reset(Some(99));
        copy.restore(&back).unwrap();
        assert_eq!(copy.obs(), env.obs(), "{id}: obs");
        assert_eq!(copy.elapsed_steps(), 25, "{id}: step counter");
        assert_eq!(copy.last_info(), env.last_info(), "{id}: info");
        let after = random(40);
        let want = continue_with(env.as_mut(), &after);
        let got = continue_with(copy.as_mut(), &after);
        let first = want.iter().zip(&got).position(|(a, b)| a != b);
        if first.is_some() || want.len() != got.len() {
            failed.push(format!(
                "{id}: continued differs from value {first:?} of {} (each step {} values)",
                want.len(),
                spec.obs_dim + 3 + env.last_info().len()
            ));
        }
    }
    assert!(failed.is_empty(), "{failed:#?}");
}

#[test]
fn a_state_restores_only_into_an_env_of_its_id() {
    let hopper = make("Hopper-v4", &EnvOptions::default()).unwrap();
    let mut walker = make("Walker2d-v4", &EnvOptions::default()).unwrap();
    let err = walker.restore(&hopper.state()).unwrap_err().to_string();
    assert!(
        err.contains("Walker2d-v4") && err.contains("'Hopper-v4'") && err.contains("id"),
        "{err}"
    );
    let mut state = hopper.state();
    state.physics.pop();
    let mut other = make("Hopper-v4", &EnvOptions::default()).unwrap();
    let err = other.restore(&state).unwrap_err().to_string();
    assert!(
        err.contains("mjSTATE_INTEGRATION") && err.contains("got"),
        "{err}"
    );
    let mut state = hopper.state();
    state.info.push((
        "no_such_key".into(),
        mjil::env::InfoBits::Number(1f64.to_bits()),
    ));
    let err = other.restore(&state).unwrap_err().to_string();
    assert!(
        err.contains("no_such_key") && err.contains("x_velocity"),
        "{err}"
    );
}

#[test]
fn frame_skip_0_is_refused_naming_it() {
    let opts = EnvOptions {
        args: vec![("frame_skip".into(), "0".into())],
        max_episode_steps: None,
    };
    let err = make("Hopper-v5", &opts).err().expect("refused").to_string();
    assert!(err.contains("frame_skip") && err.contains("'0'"), "{err}");
}
