//! A render worker that crashes (one was seen to abort on a corrupted heap under load) is
//! replaced by a new one that draws the same frames, its free
//! camera aimed where the first one's was; a worker stopped any other way is an error.
use std::time::{Duration, Instant};

use mjil::env::{EnvOptions, make};
use mjil_bindings::render::Renderer;
use rand::{RngExt, SeedableRng};

use crate::common::gl;

/// `n` states of `env` from its current one on random actions: (qpos, qvel, ctrl) rows.
fn states(env: &mut dyn mjil::env::Env, n: usize, seed: u64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let spec = env.spec().clone();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let (mut qpos, mut qvel, mut ctrl) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let a: Vec<f64> = (0..spec.act_dim)
            .map(|j| rng.random_range(spec.action_low[j]..spec.action_high[j]))
            .collect();
        qpos.extend_from_slice(env.qpos());
        qvel.extend_from_slice(env.qvel());
        ctrl.extend_from_slice(&a);
        env.step(&a).unwrap();
    }
    (qpos, qvel, ctrl)
}

/// Sends `signal` to the worker and waits until it has died (a zombie until reaped), so the
/// next request meets a dead worker, not one that might still answer.
fn kill_and_wait(pid: u32, signal: i32) {
    // SAFETY: kill(2) with a pid this test's Renderer spawned and has not reaped.
    assert_eq!(unsafe { libc::kill(pid as i32, signal) }, 0);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
        // The state is the field after the parenthesised command name.
        if stat
            .rsplit(')')
            .next()
            .unwrap()
            .trim_start()
            .starts_with('Z')
        {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "worker {pid} still alive: {stat}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Where core dumps go to the working folder, the killed worker would leave one there.
fn no_core_files() {
    // SAFETY: getrlimit/setrlimit(2) on a zeroed, then filled, rlimit struct of this target.
    unsafe {
        let mut limit: libc::rlimit = std::mem::zeroed();
        assert_eq!(libc::getrlimit(libc::RLIMIT_CORE, &mut limit), 0);
        limit.rlim_cur = 0;
        assert_eq!(libc::setrlimit(libc::RLIMIT_CORE, &limit), 0);
    }
}

#[test]
fn a_crashed_render_worker_is_replaced_and_draws_the_same_frames() {
    if !gl() {
        return;
    }
    no_core_files();
    let id = "Ant-v4";
    let mut env = make(id, &EnvOptions::default()).unwrap();
    let frame_skip = env.spec().frame_skip;
    env.reset(Some(7));
    let (reset_qpos, reset_qvel) = (env.qpos().to_vec(), env.qvel().to_vec());
    // Ant's free camera is aimed at the first frame drawn (the reset state here); the states
    // drawn after it are 30 steps away, so a camera aimed anew would show them elsewhere.
    states(env.as_mut(), 30, 1);
    let (qpos, qvel, ctrl) = states(env.as_mut(), 4, 2);
    let mut renderer = Renderer::new(id, &[], (64, 48), 0, frame_skip, 0).unwrap();
    renderer.render(&reset_qpos, &reset_qvel, None).unwrap();
    let before = renderer.render(&qpos, &qvel, Some(&ctrl)).unwrap();

    let pid = renderer.pid();
    kill_and_wait(pid, libc::SIGABRT);
    let after = renderer.render(&qpos, &qvel, Some(&ctrl)).unwrap();
    assert_eq!(renderer.restarts(), 1);
    assert_ne!(renderer.pid(), pid);
    let differ = after.iter().zip(&before).filter(|(a, b)| a != b).count();
    assert!(
        differ == 0,
        "{differ} of {} channel values differ after the restart",
        after.len()
    );

    // Stopped, not crashed: an error that says how, and no new worker.
    kill_and_wait(renderer.pid(), libc::SIGTERM);
    let err = renderer
        .render(&qpos, &qvel, Some(&ctrl))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("the renderer of Ant-v4 stopped") && err.contains("SIGTERM"),
        "{err}"
    );
    assert_eq!(renderer.restarts(), 1);
}
