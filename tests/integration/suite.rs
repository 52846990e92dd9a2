//! The lab on every registered id: expert data from `mjil collect`, then BC and DAgger through
//! `run_hw1`, each id with the expert that fits it (the lab's own where there is one).
use std::path::PathBuf;
use std::process::Command;

use mjil::env::ENV_IDS;
use mjil::log::read_metrics_csv;

use crate::common::{expert, mjil_bin, root, run_hw1_bin, tempdir};

/// Where an id's expert comes from.
enum Expert {
    /// `experts/<file>`, trained by `mjil sac` (experts/README.md).
    Lab(&'static str),
    /// A course file, found through `MJIL_EXPERTS` (the test records a skip without it).
    Course(&'static str),
}
use Expert::{Course, Lab};

/// Every id in `ENV_IDS` order with its expert. A v5 id whose observation is its v4's takes
/// the v4 expert; the course's Humanoid.pkl fits Humanoid-v4's widths (and falls: README).
const EXPERTS: &[(&str, Expert)] = &[
    ("Ant-v4", Course("Ant.pkl")),
    ("Ant-v5", Course("Ant.pkl")),
    ("HalfCheetah-v4", Lab("HalfCheetah-v4.safetensors")),
    ("HalfCheetah-v5", Lab("HalfCheetah-v4.safetensors")),
    ("Hopper-v4", Lab("Hopper-v4.safetensors")),
    ("Hopper-v5", Lab("Hopper-v4.safetensors")),
    ("Walker2d-v4", Course("Walker2d.pkl")),
    ("Walker2d-v5", Course("Walker2d.pkl")),
    (
        "InvertedPendulum-v4",
        Lab("InvertedPendulum-v4.safetensors"),
    ),
    (
        "InvertedPendulum-v5",
        Lab("InvertedPendulum-v4.safetensors"),
    ),
    (
        "InvertedDoublePendulum-v4",
        Lab("InvertedDoublePendulum-v4.safetensors"),
    ),
    (
        "InvertedDoublePendulum-v5",
        Lab("InvertedDoublePendulum-v5.safetensors"),
    ),
    ("Swimmer-v4", Lab("Swimmer-v4.safetensors")),
    ("Swimmer-v5", Lab("Swimmer-v4.safetensors")),
    ("Reacher-v4", Lab("Reacher-v4.safetensors")),
    ("Reacher-v5", Lab("Reacher-v5.safetensors")),
    ("Pusher-v5", Lab("Pusher-v5.safetensors")),
    ("Humanoid-v4", Course("Humanoid.pkl")),
    ("Humanoid-v5", Lab("Humanoid-v5.safetensors")),
    ("HumanoidStandup-v4", Lab("HumanoidStandup-v4.safetensors")),
    ("HumanoidStandup-v5", Lab("HumanoidStandup-v5.safetensors")),
];

fn expert_file(e: &Expert) -> Option<PathBuf> {
    match e {
        Lab(file) => Some(root().join("experts").join(file)),
        Course(file) => expert(file),
    }
}

#[test]
fn bc_and_dagger_run_on_every_id_from_collected_expert_data() {
    let ids: Vec<&str> = EXPERTS.iter().map(|e| e.0).collect();
    assert_eq!(ids, ENV_IDS, "each registered id has an expert here");
    let dir = tempdir();
    let mut ran = 0;
    for (id, source) in EXPERTS {
        let Some(policy) = expert_file(source) else {
            continue; // a course file is missing: recorded as a skip, the others still run
        };
        assert!(policy.is_file(), "{id}: {} is committed", policy.display());
        // Two 100-step episodes of expert data (short episodes keep 21 ids quick).
        let data = dir.path().join(format!("expert_data_{id}.pkl"));
        let o = &mut Command::new(mjil_bin());
        o.args([
            "collect",
            "--env_name",
            id,
            "--num_trajs",
            "2",
            "--ep_len",
            "100",
        ])
        .arg("--expert_policy_file")
        .arg(&policy)
        .arg("--output")
        .arg(&data);
        succeeds(id, o);
        // DAgger's iteration 0 is BC on that data; iteration 1 relabels the agent's own rollout.
        let out = dir.path().join(id);
        let o = &mut Command::new(run_hw1_bin());
        o.arg("-epf")
            .arg(&policy)
            .arg("-ed")
            .arg(&data)
            .args(["-env", id, "-exp", "suite", "--do_dagger", "-n", "2"])
            .args([
                "--ep_len",
                "100",
                "--batch_size",
                "100",
                "--eval_batch_size",
                "100",
            ])
            .args([
                "--num_agent_train_steps_per_iter",
                "50",
                "--video_log_freq",
                "-1",
            ])
            .arg("--output_dir")
            .arg(&out);
        succeeds(id, o);
        let run = std::fs::read_dir(&out).unwrap().flatten().next().unwrap();
        let (header, rows) = read_metrics_csv(&run.path().join("metrics.csv")).unwrap();
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        assert_eq!(rows.len(), 2, "{id}: BC's and DAgger's rows");
        // The data's return column is the collected episodes' (finite, the same each row);
        // DAgger's iteration adds at least its batch of env steps.
        let data_return = col("Initial_DataCollection_AverageReturn");
        assert!(rows[0][data_return].is_finite(), "{id}");
        assert_eq!(rows[0][data_return], rows[1][data_return], "{id}");
        let steps = col("Train_EnvstepsSoFar");
        assert!(rows[1][steps] >= rows[0][steps] + 100.0, "{id}: {rows:?}");
        assert!(rows[1][col("Eval_AverageReturn")].is_finite(), "{id}");
        ran += 1;
    }
    eprintln!(
        "run_hw1 ran BC and DAgger on {ran} of {} ids",
        ENV_IDS.len()
    );
}

fn succeeds(id: &str, cmd: &mut Command) {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{id}: {err}");
}
