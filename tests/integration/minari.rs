//! Minari datasets (`minari:<dataset_id>` inputs, `mjil collect --format minari`): a written
//! dataset is never overwritten, and a dataset of another env, one with a field missing,
//! lengths that disagree, a flag set mid-episode, a truncated file, counts its metadata
//! contradicts, a link out of the file, another storage format or none at all is refused with
//! exit 2, naming the episode and the field. (Minari's own loader and DataCollector against
//! these: tests/python_bench/test_minari.py.)
use std::path::Path;
use std::process::Command;

use crate::common::{mjil_bin, root, run_python, tempdir};

fn with_root<'a>(c: &'a mut Command, minari: &Path) -> &'a mut Command {
    c.env("MINARI_DATASETS_PATH", minari)
}

fn collect(minari: &Path, id: &str) -> std::process::Output {
    let mut c = Command::new(mjil_bin());
    c.args(["collect", "--expert_policy_file"])
        .arg(root().join("experts/Hopper-v4.safetensors"))
        .args([
            "--env_name",
            "Hopper-v4",
            "--num_trajs",
            "2",
            "--ep_len",
            "100",
        ])
        .args(["--format", "minari", "--dataset_id", id])
        .args(["--num_episodes_average_score", "2"]);
    with_root(&mut c, minari).output().unwrap()
}

/// Each broken copy of `t/hopper/good-v0` (made by h5py and json in .venv) and what the
/// refusal must say.
const BROKEN: &[(&str, &str, &str)] = &[
    (
        "missing",
        "del f['episode_1/actions']",
        "episode_1/actions: missing",
    ),
    (
        "short",
        "r = f['episode_0/rewards'][:-3]; del f['episode_0/rewards']; f['episode_0/rewards'] = r",
        "field 'episode_0/observations': has shape [101, 11], expected 98 rows",
    ),
    (
        "midway",
        "t = f['episode_1/terminations'][()]; t[5] = True; f['episode_1/terminations'][...] = t",
        "field 'episode_1/terminations': is set at step 5 of 100",
    ),
    (
        "linked",
        "del f['episode_0/actions']; f['episode_0/actions'] = h5py.ExternalLink('/etc/x.h5', '/a')",
        "episode_0/actions: is an external link; only data inside the file is read",
    ),
    ("truncated", "TRUNCATE", "not a readable HDF5 file"),
    (
        "counted",
        "META total_episodes 3",
        "holds 2 episodes, its metadata.json says total_episodes 3",
    ),
    (
        "arrow",
        "META data_format \"arrow\"",
        "field 'data_format': is \"arrow\"",
    ),
];

const MAKE_BROKEN: &str = r#"
import h5py, json, os, shutil, sys
root, cases = sys.argv[1], json.loads(sys.argv[2])
good = os.path.join(root, "t/hopper/good-v0")
for name, edit in cases:
    dst = os.path.join(root, f"t/hopper/{name}-v0")
    shutil.copytree(good, dst)
    data = os.path.join(dst, "data")
    if edit == "TRUNCATE":
        p = os.path.join(data, "main_data.hdf5")
        os.truncate(p, os.path.getsize(p) // 2)
    elif edit.startswith("META"):
        _, key, value = edit.split(" ", 2)
        p = os.path.join(data, "metadata.json")
        m = json.load(open(p)); m[key] = json.loads(value); json.dump(m, open(p, "w"))
    else:
        with h5py.File(os.path.join(data, "main_data.hdf5"), "a") as f:
            exec(edit)
"#;

#[test]
fn minari_datasets_are_written_once_and_broken_ones_are_refused_naming_the_field() {
    let dir = tempdir();
    let minari = dir.path().join("minari");
    let o = collect(&minari, "t/hopper/good-v0");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let data = minari.join("t/hopper/good-v0/data");
    let before = std::fs::read(data.join("main_data.hdf5")).unwrap();
    // Written once: a second collect of the same id is refused and leaves it as it was; an id
    // that is not Minari's form never gets as far.
    for (id, said) in [
        ("t/hopper/good-v0", "is never overwritten"),
        ("../escape-v0", "is not a Minari dataset id"),
        ("t/hopper/noversion", "is not a Minari dataset id"),
    ] {
        let o = collect(&minari, id);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{id}: {err}");
        assert!(err.contains(said), "{id}: {err}");
    }
    assert_eq!(std::fs::read(data.join("main_data.hdf5")).unwrap(), before);
    let hidden: Vec<_> = std::fs::read_dir(minari.join("t/hopper"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "a temporary folder was left: {hidden:?}");

    let cases: Vec<(&str, &str)> = BROKEN.iter().map(|(n, e, _)| (*n, *e)).collect();
    let cases = serde_json::to_string(&cases).unwrap();
    run_python(&["-c", MAKE_BROKEN, minari.to_str().unwrap(), &cases]);
    let run = |id: &str, env: &str| {
        let mut c = Command::new(mjil_bin());
        c.args(["iqlearn", "--env_name", env, "--expert_data"])
            .arg(format!("minari:{id}"))
            .args(["--total_timesteps", "100", "--learning_starts", "50"])
            .args(["--eval_freq", "100", "--eval_episodes", "1"])
            .arg("--output_dir")
            .arg(dir.path().join("runs"));
        with_root(&mut c, &minari).output().unwrap()
    };
    let mut cases: Vec<(String, &str, &str)> = BROKEN
        .iter()
        .map(|(n, _, said)| (format!("t/hopper/{n}-v0"), "Hopper-v4", *said))
        .collect();
    cases.push((
        "t/hopper/good-v0".into(),
        "HalfCheetah-v4",
        "the dataset was recorded on Hopper-v4, the run is on HalfCheetah-v4",
    ));
    cases.push((
        "t/hopper/absent-v0".into(),
        "Hopper-v4",
        "minari download t/hopper/absent-v0",
    ));
    for (id, env, said) in &cases {
        let o = run(id, env);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{id}: {err}");
        assert!(err.contains(said), "{id}: {err}");
    }
    // The good one runs, and its run's params.json names the dataset as given.
    let o = run("t/hopper/good-v0", "Hopper-v4");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run_dir = crate::common::only_logdir(&dir.path().join("runs"));
    let params = std::fs::read_to_string(run_dir.join("params.json")).unwrap();
    assert!(params.contains("\"minari:t/hopper/good-v0\""), "{params}");
}

/// `mjil collect --uniform_actions`: random datasets, float32 actions inside the bounds, the
/// same episodes whatever the thread count, and the random actions' return far below the
/// expert's.
#[test]
fn uniform_actions_collect_the_same_random_episodes_on_any_thread_count() {
    let dir = tempdir();
    let collect = |threads: &str| {
        let out = dir.path().join(format!("random_{threads}.pkl"));
        let o = Command::new(mjil_bin())
            .args(["collect", "--expert_policy_file"])
            .arg(root().join("experts/Hopper-v4.safetensors"))
            .args([
                "--env_name",
                "Hopper-v4",
                "--num_trajs",
                "6",
                "--uniform_actions",
            ])
            .args(["--num_threads", threads, "--output"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let (one, two) = (collect("1"), collect("2"));
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
    let paths = mjil::run::load_paths(&one).unwrap();
    assert_eq!(paths.len(), 6);
    let actions: Vec<f64> = paths.iter().flat_map(|p| p.action.clone()).collect();
    assert!(
        actions
            .iter()
            .all(|a| (-1.0..=1.0).contains(a) && *a == *a as f32 as f64)
    );
    // Spread over the box, not a constant: both signs, far from zero somewhere.
    assert!(actions.iter().any(|&a| a > 0.5) && actions.iter().any(|&a| a < -0.5));
    let mean = paths.iter().map(|p| p.total_reward()).sum::<f64>() / 6.0;
    assert!(
        mean < 200.0,
        "random Hopper falls at once: mean return {mean}"
    );
}

/// kill -9 while the dataset is written: its files are in a hidden folder Minari does not list
/// until the last rename, so a stop leaves no dataset at all, never one in part.
#[test]
fn a_collect_killed_while_it_writes_leaves_no_dataset_that_loads_in_part() {
    let dir = tempdir();
    let minari = dir.path().join("minari");
    let mut c = Command::new(mjil_bin());
    c.args(["collect", "--expert_policy_file"])
        .arg(root().join("experts/Hopper-v4.safetensors"))
        .args(["--env_name", "Hopper-v4", "--num_trajs", "20"])
        .args(["--format", "minari", "--dataset_id", "t/hopper/killed-v0"])
        .args(["--num_episodes_average_score", "0"])
        .stdout(std::process::Stdio::null());
    let mut child = with_root(&mut c, &minari).spawn().unwrap();
    let parent = minari.join("t/hopper");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    loop {
        let writing = std::fs::read_dir(&parent).is_ok_and(|d| {
            d.flatten().any(|e| {
                e.file_name()
                    .to_string_lossy()
                    .starts_with(".killed-v0.tmp")
            })
        });
        if writing {
            break;
        }
        assert!(std::time::Instant::now() < deadline, "no write began");
        std::thread::sleep(std::time::Duration::from_micros(200));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !parent.join("killed-v0").exists(),
        "the kill landed after the rename: no mid-write stop was tried"
    );
    // Nothing Minari lists is left in part: only the hidden folder, if anything.
    let listed: Vec<String> = std::fs::read_dir(&parent)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.') && n != "namespace_metadata.json")
        .collect();
    assert!(listed.is_empty(), "{listed:?}");
}
