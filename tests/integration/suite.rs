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
    Lab(String),
    /// A course file, found through `MJIL_EXPERTS` (the test records a skip without it).
    Course(String),
}
use Expert::{Course, Lab};

/// Every id with its expert, as experts/ids.tsv gives them.
fn experts() -> Vec<(String, Expert)> {
    let path = root().join("experts/ids.tsv");
    let text = std::fs::read_to_string(&path).expect("experts/ids.tsv is committed");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| match l.split('\t').collect::<Vec<_>>()[..] {
            [id, "lab", file] => (id.to_string(), Lab(file.to_string())),
            [id, "course", file] => (id.to_string(), Course(file.to_string())),
            _ => panic!(
                "{}: not 'id<TAB>lab|course<TAB>file': {l:?}",
                path.display()
            ),
        })
        .collect()
}

fn expert_file(e: &Expert) -> Option<PathBuf> {
    match e {
        Lab(file) => Some(root().join("experts").join(file)),
        Course(file) => expert(file),
    }
}

#[test]
fn bc_and_dagger_run_on_every_id_from_collected_expert_data() {
    let experts = experts();
    let ids: Vec<&str> = experts.iter().map(|e| e.0.as_str()).collect();
    assert_eq!(ids, ENV_IDS, "each registered id has an expert here");
    let dir = tempdir();
    let mut ran = 0;
    for (id, source) in &experts {
        let id = id.as_str();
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
