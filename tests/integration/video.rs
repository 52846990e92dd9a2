//! Rollout videos: `mjil render` gives an MP4 of the asked frames and size whose pixels move,
//! run_hw1 logs MP4s and a TensorBoard GIF without changing its numbers, and a missing GL
//! backend is a clear error that `--video_log_freq -1` never meets.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mjil::il::TIMING_COLUMNS;
use mjil::log::{decode_rgb, read_metrics_csv};
use rand::SeedableRng;

use crate::common::{expert, gl, mjil_bin, run_hw1_bin, run_python, tempdir};

/// A seeded, untrained HalfCheetah policy: it moves the joints, so frames differ, and
/// HalfCheetah never terminates, so an episode runs all its steps.
fn random_policy(dir: &Path) -> PathBuf {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    let mlp = mjil::nn::Mlp::new(17, 6, 2, 64, &mut rng);
    let path = dir.join("policy.safetensors");
    mjil::nn::save_policy(&path, &mlp, mjil::nn::Loss::L1, 1).unwrap();
    path
}

/// `mjil render` of the random HalfCheetah policy into `out`, `MUJOCO_GL` set when given.
fn render(policy: &Path, out: &Path, args: &[&str], gl_env: Option<&str>) -> Output {
    let mut cmd = Command::new(mjil_bin());
    cmd.args(["render", "--env", "HalfCheetah-v4", "--policy"])
        .arg(policy)
        .arg("--out")
        .arg(out)
        .args(args);
    if let Some(b) = gl_env {
        cmd.env("MUJOCO_GL", b);
    }
    cmd.output().unwrap()
}

#[test]
fn render_50_steps_decodes_to_50_moving_frames_of_the_asked_size() {
    if !gl() {
        return;
    }
    let dir = tempdir();
    let policy = random_policy(dir.path());
    let out = dir.path().join("cheetah.mp4");
    let o = render(
        &policy,
        &out,
        &[
            "--steps", "50", "--width", "160", "--height", "120", "--seed", "4",
        ],
        None,
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("50 frames of 160x120 at 20 fps"),
        "{stdout}"
    );
    let ffmpeg = mjil_bindings::render::ffmpeg_exe().unwrap();
    let frames = decode_rgb(&ffmpeg, &out, 160, 120).unwrap();
    assert_eq!(frames.len(), 50);
    for f in &frames {
        let (lo, hi) = (f.iter().min().unwrap(), f.iter().max().unwrap());
        assert!(hi - lo > 100, "a near-constant frame ({lo}..{hi})");
    }
    let changed = |a: &[u8], b: &[u8]| {
        a.iter()
            .zip(b)
            .filter(|(x, y)| x.abs_diff(**y) > 16)
            .count()
    };
    for (i, pair) in frames.windows(2).enumerate() {
        let n = changed(&pair[0], &pair[1]);
        assert!(n > 0, "frames {i} and {} are the same", i + 1);
    }
    let n = changed(&frames[0], &frames[49]);
    assert!(
        n > 1000,
        "the first and last frames differ in only {n} pixels"
    );
}

#[test]
fn a_missing_gl_backend_names_what_to_install() {
    let dir = tempdir();
    let policy = random_policy(dir.path());
    let out = dir.path().join("x.mp4");
    let o = render(&policy, &out, &["--steps", "5"], Some("no_such_backend"));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("no OpenGL backend")
            && stderr.contains("no_such_backend")
            && stderr.contains("apt-get install libosmesa6")
            && stderr.contains("--video_log_freq -1"),
        "{stderr}"
    );
    assert!(!out.exists());
}

fn hw1(out: &Path, video: &[&str], gl_env: Option<&str>) -> Option<Output> {
    let (epf, ed) = (expert("Hopper.pkl")?, expert("expert_data_Hopper-v4.pkl")?);
    let mut cmd = Command::new(run_hw1_bin());
    cmd.args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args(["-env", "Hopper-v4", "-exp", "vid", "--do_dagger", "-n", "2"])
        .args(["--num_agent_train_steps_per_iter", "100", "--ep_len", "40"])
        .args(["--batch_size", "200", "--eval_batch_size", "200"])
        .args(["--output_dir", out.to_str().unwrap()])
        .args(video);
    if let Some(b) = gl_env {
        cmd.env("MUJOCO_GL", b);
    }
    Some(cmd.output().unwrap())
}

fn logdir(out: &Path) -> PathBuf {
    std::fs::read_dir(out)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path()
}

fn metrics_without_timing(dir: &Path) -> Vec<Vec<u64>> {
    let (header, rows) = read_metrics_csv(&dir.join("metrics.csv")).unwrap();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !TIMING_COLUMNS.contains(&header[i].as_str()))
        .collect();
    rows.iter()
        .map(|r| keep.iter().map(|&i| r[i].to_bits()).collect())
        .collect()
}

/// A worker that fails after its GL check (here Gymnasium refuses an option) is the
/// renderer's own error, naming the env and why, never "no OpenGL backend" (a worker that
/// probes its backend reads its env's answer the same way).
#[test]
fn a_render_workers_own_failure_is_not_a_missing_gl_backend() {
    if !gl() {
        return;
    }
    let kwargs = [("no_such_option".to_string(), "1".to_string())];
    let err = match mjil_bindings::render::Renderer::new("Hopper-v4", &kwargs, (16, 16), 0, 4, 0) {
        Ok(_) => panic!("Gymnasium took an option it does not have"),
        Err(e) => e.to_string(),
    };
    assert!(
        err.contains("the renderer of Hopper-v4") && err.contains("no_such_option"),
        "{err}"
    );
    assert!(!err.contains("no OpenGL backend"), "{err}");
}

#[test]
fn hw1_logs_eval_videos_and_a_tensorboard_gif_without_changing_its_numbers() {
    if !gl() {
        return;
    }
    let with = tempdir();
    let Some(o) = hw1(with.path(), &["--video_log_freq", "1"], None) else {
        return;
    };
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = logdir(with.path());
    let ffmpeg = mjil_bindings::render::ffmpeg_exe().unwrap();
    for itr in 0..2 {
        for k in 0..2 {
            let mp4 = dir.join(format!("eval_rollouts_itr{itr}_{k}.mp4"));
            let frames = decode_rgb(&ffmpeg, &mp4, 250, 250).unwrap();
            // --ep_len 40 caps the episodes; a falling Hopper may end sooner.
            assert!(
                (1..=40).contains(&frames.len()),
                "{}: {}",
                mp4.display(),
                frames.len()
            );
        }
    }
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("videos: 2 video iteration(s), up to 160 frames (timed at the first"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The estimate comes from a frame timed on this machine, at the first video iteration.
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("videos: a 250x250 frame takes "))
        .unwrap_or_else(|| panic!("no measured estimate in\n{out}"));
    let ms: f64 = line["videos: a 250x250 frame takes ".len()..]
        .split(' ')
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(ms > 0.0 && ms < 10_000.0, "{line}");
    assert!(
        line.contains(" ms here, 2 drawn side by side: up to 160 frames, about "),
        "{line}"
    );
    let script = crate::common::root().join("tests/read_events.py");
    let tb = run_python(&[script.to_str().unwrap(), dir.to_str().unwrap()]);
    let line = tb
        .lines()
        .find(|l| l.starts_with("image:eval_rollouts\t"))
        .unwrap_or_else(|| panic!("no eval_rollouts image summary in\n{tb}"));
    assert_eq!(
        line,
        "image:eval_rollouts\t0:250x125:GIF89a,1:250x125:GIF89a"
    );

    // The same run without videos: the same numbers.
    let without = tempdir();
    let o = hw1(
        without.path(),
        &["--video_log_freq", "-1"],
        Some("no_such_backend"),
    )
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let plain = logdir(without.path());
    assert_eq!(metrics_without_timing(&dir), metrics_without_timing(&plain));
    assert!(
        !std::fs::read_dir(&plain)
            .unwrap()
            .flatten()
            .any(|e| e.path().extension().is_some_and(|x| x == "mp4"))
    );
}

#[test]
fn hw1_with_videos_and_no_gl_stops_before_training() {
    let out = tempdir();
    let Some(o) = hw1(out.path(), &[], Some("no_such_backend")) else {
        return;
    };
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("libosmesa6"), "{stderr}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.contains("Training agent"), "{stdout}");
    // The run failed before its first iteration: no folder of it is left (it held only
    // params.json and an empty event file before).
    let left: Vec<_> = std::fs::read_dir(out.path())
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "the failed run left {left:?}");
}

#[test]
fn a_sweep_with_videos_renders_every_run() {
    if !gl() {
        return;
    }
    let Some((epf, ed)) = expert("Hopper.pkl").zip(expert("expert_data_Hopper-v4.pkl")) else {
        return;
    };
    let out = tempdir();
    // Two runs at once on two threads, each with its own renderer and GL context.
    let o = Command::new(mjil_bin())
        .args(["sweep", "--param", "learning_rate", "--values", "1e-3,1e-2"])
        .args(["--seeds", "1", "--jobs", "2", "--"])
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args(["-env", "Hopper-v4", "-exp", "sv", "--ep_len", "15"])
        .args([
            "--num_agent_train_steps_per_iter",
            "50",
            "--eval_batch_size",
            "30",
        ])
        .args([
            "--video_log_freq",
            "1",
            "--no_tb_video",
            "--output_dir",
            out.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sweep = logdir(out.path());
    // --no_tb_video: the MP4s below, but no GIF in the event files.
    let script = crate::common::root().join("tests/read_events.py");
    for run in std::fs::read_dir(&sweep).unwrap().flatten() {
        if run.path().is_dir() {
            let tb = run_python(&[script.to_str().unwrap(), run.path().to_str().unwrap()]);
            assert!(!tb.contains("image:"), "{tb}");
        }
    }
    let ffmpeg = mjil_bindings::render::ffmpeg_exe().unwrap();
    let mut runs = 0;
    for run in std::fs::read_dir(&sweep).unwrap().flatten() {
        if !run.path().is_dir() {
            continue;
        }
        runs += 1;
        for k in 0..2 {
            let mp4 = run.path().join(format!("eval_rollouts_itr0_{k}.mp4"));
            let frames = decode_rgb(&ffmpeg, &mp4, 250, 250).unwrap();
            assert!((1..=15).contains(&frames.len()), "{}", mp4.display());
            let f = &frames[0];
            assert!(f.iter().max().unwrap() - f.iter().min().unwrap() > 100);
        }
    }
    assert_eq!(runs, 2);
}

#[test]
fn frames_equal_gymnasiums_own_loop_rendering_its_own_states() {
    if !gl() {
        return;
    }
    use crate::common::save_npz;
    use mjil::env::{EnvOptions, make};
    use mjil_bindings::python::{NdArray, load_npz};
    use rand::RngExt;
    let dir = tempdir();
    let (w, h, steps, seed) = (64usize, 48usize, 16usize, 5u64);
    // Gymnasium's default free camera is aimed at the first frame's geoms; the model's
    // `track` camera (camera_name="track") follows the body.
    for (id, track) in [("Ant-v4", false), ("Hopper-v4", false), ("Hopper-v4", true)] {
        let kwargs: Vec<(String, String)> = if track {
            vec![("camera_name".into(), "track".into())]
        } else {
            vec![]
        };
        let mut env = make(id, &EnvOptions::default()).unwrap();
        let spec = env.spec().clone();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let actions: Vec<f64> = (0..steps * spec.act_dim)
            .map(|i| {
                let j = i % spec.act_dim;
                rng.random_range(spec.action_low[j]..spec.action_high[j])
            })
            .collect();
        // Our side, as VideoRecorder draws: the reset state, then a redone step per frame;
        // shadowsize 0 keeps the model's own, as Gymnasium renders.
        env.reset(Some(seed));
        let mut renderer =
            mjil_bindings::render::Renderer::new(id, &kwargs, (w, h), 0, spec.frame_skip, 0)
                .unwrap();
        let mut ours = renderer.render(env.qpos(), env.qvel(), None).unwrap();
        let (mut prev_qpos, mut prev_qvel) = (Vec::new(), Vec::new());
        for a in actions.chunks(spec.act_dim).take(steps - 1) {
            prev_qpos.extend_from_slice(env.qpos());
            prev_qvel.extend_from_slice(env.qvel());
            // Past a termination both sides keep stepping, as Gymnasium's env allows.
            env.step(a).unwrap();
        }
        let n = (steps - 1) * spec.act_dim;
        ours.extend(
            renderer
                .render(&prev_qpos, &prev_qvel, Some(&actions[..n]))
                .unwrap(),
        );
        let act_path = dir.path().join(format!("{id}_actions.npz"));
        let shape = vec![steps, spec.act_dim];
        save_npz(
            &act_path,
            &[("a".into(), NdArray::new("<f8", shape, actions))],
        );
        let out = dir.path().join(format!("{id}_frames.npz"));
        let backend = mjil_bindings::render::gl_backend().unwrap();
        let o = crate::common::python_command(&[])
            .arg(crate::common::root().join("tests/gym_render_frames.py"))
            .args([id, &seed.to_string(), &w.to_string(), &h.to_string()])
            .arg(&act_path)
            .arg(&out)
            .args(kwargs.iter().map(|(k, v)| format!("--{k}={v}")))
            .env("MUJOCO_GL", &backend)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let theirs = &load_npz(&out).unwrap()[0].1;
        assert_eq!(theirs.shape, vec![steps, h, w, 3]);
        assert_eq!(ours.len(), theirs.data.len());
        let differ = ours
            .iter()
            .zip(&theirs.data)
            .filter(|(a, b)| **a as f64 != **b)
            .count();
        // Same libmujoco, same GL, the same states bit for bit: the same pixels.
        assert!(
            differ == 0,
            "{id} (track {track}): {differ} of {} channel values differ from Gymnasium's",
            ours.len()
        );
    }
}

#[test]
fn ctrl_c_while_rendering_stops_with_valid_logs() {
    if !gl() {
        return;
    }
    let Some((epf, ed)) = expert("Ant.pkl").zip(expert("expert_data_Ant-v4.pkl")) else {
        return;
    };
    use std::os::unix::process::CommandExt;
    let out = tempdir();
    // Its own process group, signalled as a whole, as a terminal's Ctrl-C is.
    let child = Command::new(run_hw1_bin())
        .process_group(0)
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args([
            "-env",
            "Ant-v4",
            "-exp",
            "sig",
            "--num_agent_train_steps_per_iter",
            "50",
        ])
        .args(["--output_dir", out.path().to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let dir = loop {
        let run = std::fs::read_dir(out.path())
            .ok()
            .and_then(|mut d| d.next())
            .and_then(|e| e.ok())
            .map(|e| e.path());
        // Videos are encoded into a temporary file that is renamed when complete.
        let encoding = |r: &std::path::PathBuf| {
            std::fs::read_dir(r).is_ok_and(|d| {
                d.flatten().any(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    n.starts_with(".eval_rollouts_itr0_0.tmp") && n.ends_with(".mp4")
                })
            })
        };
        if let Some(run) = run.filter(encoding) {
            break run;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no video started within 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    std::thread::sleep(std::time::Duration::from_millis(500));
    Command::new("kill")
        .args(["-INT", "--", &format!("-{}", child.id())])
        .status()
        .unwrap();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("stopped by Ctrl-C after 0 complete iteration"),
        "{stderr}"
    );
    let (header, rows) = read_metrics_csv(&dir.join("metrics.csv")).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].len(), header.len());
    // The half-made video is gone, not left as a truncated file.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !names.iter().any(|n| n.contains(".tmp")),
        "temporary files left: {names:?}"
    );
    assert!(
        !names.iter().any(|n| n == "eval_rollouts_itr0_0.mp4"),
        "{names:?}"
    );
}

fn sac_run(out: &Path, video: &[&str], gl_env: Option<&str>) -> Output {
    let mut cmd = Command::new(mjil_bin());
    cmd.args(["sac", "--env_name", "InvertedPendulum-v4"])
        .args(["--total_timesteps", "600", "--learning_starts", "500"])
        .args(["--eval_freq", "200", "--eval_episodes", "1"])
        .args(["--batch_size", "64", "--hidden_size", "32"])
        .args(["--output_dir", out.to_str().unwrap()])
        .args(video);
    if let Some(b) = gl_env {
        cmd.env("MUJOCO_GL", b);
    }
    cmd.output().unwrap()
}

#[test]
fn sac_logs_videos_every_n_evaluations_without_changing_its_numbers() {
    if !gl() {
        return;
    }
    let with = tempdir();
    let o = sac_run(with.path(), &["--video_log_freq", "2"], None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = logdir(with.path());
    let ffmpeg = mjil_bindings::render::ffmpeg_exe().unwrap();
    // Evaluations 0, 1, 2 (after 200, 400, 600 steps): videos at 0 and 2.
    for itr in [0, 2] {
        for k in 0..2 {
            let mp4 = dir.join(format!("eval_rollouts_itr{itr}_{k}.mp4"));
            let frames = decode_rgb(&ffmpeg, &mp4, 250, 250).unwrap();
            assert!((1..=1000).contains(&frames.len()), "{}", mp4.display());
        }
    }
    assert!(!dir.join("eval_rollouts_itr1_0.mp4").exists());
    let script = crate::common::root().join("tests/read_events.py");
    let tb = run_python(&[script.to_str().unwrap(), dir.to_str().unwrap()]);
    let line = tb
        .lines()
        .find(|l| l.starts_with("image:eval_rollouts\t"))
        .unwrap_or_else(|| panic!("no eval_rollouts image summary in\n{tb}"));
    // At the env steps of the scalars.
    assert_eq!(
        line,
        "image:eval_rollouts\t200:250x125:GIF89a,600:250x125:GIF89a"
    );
    let without = tempdir();
    let o = sac_run(without.path(), &[], Some("no_such_backend"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (with_rows, without_rows) = (sac_metrics(&dir), sac_metrics(&logdir(without.path())));
    assert_eq!(with_rows.len(), 3);
    assert_eq!(with_rows, without_rows);
}

/// A SAC run's metrics.csv as bits, without its clock.
fn sac_metrics(dir: &Path) -> Vec<Vec<u64>> {
    let (header, rows) = read_metrics_csv(&dir.join("metrics.csv")).unwrap();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| header[i] != "TimeSinceStart")
        .collect();
    rows.iter()
        .map(|r| keep.iter().map(|&i| r[i].to_bits()).collect())
        .collect()
}
