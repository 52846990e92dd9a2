//! The lab's flags as one typed config: bad values exit 2 naming the flag, sweeps and reports
//! take them as columns, and every face (CLI, JSON, Python) reads the same settings.
use std::process::Command;

use crate::common::{mjil_bin, only_logdir, tempdir};
use crate::lab::{hopper, hw1, ok};

#[test]
fn bad_lab_values_exit_2_naming_the_flag() {
    let Some((_, _)) = hopper() else { return };
    let dir = tempdir();
    for (flags, names) in [
        (vec!["--validation_fraction", "1"], "validation_fraction"),
        (vec!["--validation_fraction", "-0.1"], "validation_fraction"),
        (vec!["--history_len", "0"], "history_len"),
        (vec!["--history_len", "1000"], "history_len"),
        (
            vec!["--dagger_beta_schedule", "cosine:3"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "linear:0"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "exponential:2,0.5"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "exponential:1"],
            "dagger_beta_schedule",
        ),
        (
            vec!["--dagger_beta_schedule", "linear:3", "--dagger_beta", "0.5"],
            "dagger_beta",
        ),
        // β settings on behaviour cloning would be ignored: refused.
        (
            vec!["--dagger_beta", "0.5"],
            "dagger_beta: only DAgger reads it",
        ),
        (
            vec!["--dagger_beta_schedule", "constant:0.3"],
            "dagger_beta_schedule: only DAgger reads it",
        ),
        (
            vec!["--dagger_beta_decay", "0.9"],
            "add --do_dagger, or drop it",
        ),
        (vec!["--num_expert_trajs", "5"], "num_expert_trajs"),
        (vec!["--num_expert_trajs", "0"], "num_expert_trajs"),
        (vec!["--dropout", "1"], "dropout"),
        (vec!["--weight_decay", "-1"], "weight_decay"),
        (
            vec!["--init_policy", "/nonexistent/p.safetensors"],
            "p.safetensors",
        ),
        (vec!["--resume", "/nonexistent/run"], "resume"),
    ] {
        let o = hw1(dir.path(), &flags);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{flags:?}: {err}");
        assert!(err.contains(names), "{flags:?}: {err}");
    }
    assert!(
        std::fs::read_dir(dir.path()).unwrap().next().is_none(),
        "bad flags leave no log folder"
    );
}

#[test]
fn lab_flags_sweep_and_report_as_columns() {
    let Some((epf, ed)) = hopper() else { return };
    let dir = tempdir();
    let o = Command::new(mjil_bin())
        .args(["sweep", "--param", "dagger_beta_schedule"])
        .args([
            "--values",
            "constant:0.5;exponential:1,0.5",
            "--seeds",
            "1",
            "--",
        ])
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args([
            "-env",
            "Hopper-v4",
            "-exp",
            "beta",
            "--do_dagger",
            "--n_iter",
            "2",
        ])
        .args([
            "--ep_len",
            "200",
            "--batch_size",
            "400",
            "--eval_batch_size",
            "400",
        ])
        .args([
            "--num_agent_train_steps_per_iter",
            "50",
            "--video_log_freq",
            "-1",
        ])
        .arg("--output_dir")
        .arg(dir.path())
        .output()
        .unwrap();
    ok(&o);
    let sweep = only_logdir(dir.path());
    let csv = std::fs::read_to_string(sweep.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let beta = header.iter().position(|h| *h == "DAgger_Beta").unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows[0].starts_with("constant:0.5,1,"), "{csv}");
    assert!(
        rows[1].starts_with("\"exponential:1,0.5\",1,"),
        "a quoted value: {csv}"
    );
    // After the quoted value, the cells line up with the header again.
    let cells = |r: &str| -> Vec<String> {
        let rest = r.rsplit_once("\",").map_or(r, |(_, b)| b);
        let mut v: Vec<String> = rest.split(',').map(String::from).collect();
        if r.starts_with('"') {
            v.insert(0, "value".into());
        }
        v
    };
    assert_eq!(cells(rows[0])[beta], "0.5");
    assert_eq!(cells(rows[1])[beta], "1.0");
    for name in ["sweep.png", "sweep.svg"] {
        assert!(sweep.join(name).metadata().unwrap().len() > 1000, "{name}");
    }
    let out = dir.path().join("beta.png");
    let o = Command::new(mjil_bin())
        .arg("plot")
        .arg(&sweep)
        .args(["-d", "DAgger_Beta", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    ok(&o);
    assert!(out.metadata().unwrap().len() > 1000);
    let o = Command::new(mjil_bin())
        .arg("report")
        .arg(&sweep)
        .output()
        .unwrap();
    ok(&o);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("| dagger_beta_schedule |") && table.contains("| exponential:1,0.5 |"),
        "{table}"
    );
}

#[test]
fn run_hw1_flags_are_one_typed_config_from_every_face() {
    use mjil::exp::setting::{from_given, from_record, given_from_argv};
    use mjil::il::BcDaggerConfig;
    let base = [
        "-epf", "E.pkl", "-ed", "D.pkl", "-env", "Ant-v4", "-exp", "x",
    ];
    for extra in [
        vec![],
        vec!["--do_dagger", "-n", "5", "--dagger_beta", "0.5"],
        vec![
            "--dagger_beta_schedule",
            "linear:3",
            "--history_len",
            "2",
            "--ep_len",
            "300",
        ],
        vec![
            "--loss",
            "nll",
            "-lr",
            "1e-4",
            "--dropout",
            "0.25",
            "--save_params",
        ],
        vec![
            "--num_expert_trajs",
            "3",
            "--init_policy",
            "p.safetensors",
            "--video_free_camera",
        ],
    ] {
        let argv: Vec<String> = base.iter().chain(&extra).map(|s| s.to_string()).collect();
        // The command line (clap, from the declaration).
        let given =
            mjil::cli::hw1::parse(std::iter::once("run_hw1".to_string()).chain(argv.clone()))
                .unwrap_or_else(|e| panic!("{extra:?}: {e}"));
        let cli: BcDaggerConfig = from_given(BcDaggerConfig::SETTINGS, &given).unwrap();
        // Python's list of words, without clap.
        let words: BcDaggerConfig = from_given(
            BcDaggerConfig::SETTINGS,
            &given_from_argv(BcDaggerConfig::SETTINGS, &argv).unwrap(),
        )
        .unwrap();
        assert_eq!(words, cli, "{extra:?}");
        // Ray and Python's keyword arguments: the config as JSON data, by name.
        let json = serde_json::to_value(&cli).unwrap();
        let data: BcDaggerConfig =
            from_given(BcDaggerConfig::SETTINGS, json.as_object().unwrap()).unwrap();
        assert_eq!(data, cli, "{extra:?}");
        // params.json's record, read back for a resume.
        let record = cli.recorded();
        let again: BcDaggerConfig =
            from_record(BcDaggerConfig::SETTINGS, record.as_object().unwrap()).unwrap();
        assert_eq!(again.beta_schedule(), cli.beta_schedule(), "{extra:?}");
        assert_eq!(again.recorded(), record, "{extra:?}");
    }
    // The values are typed: what a flag said is what the config holds.
    let given = mjil::cli::hw1::parse(
        [
            "run_hw1", "-epf", "E.pkl", "-ed", "D.pkl", "-env", "Ant-v4", "-exp", "x",
        ]
        .into_iter()
        .chain(["--do_dagger", "-n", "5", "-lr", "1e-4", "--loss", "mse"])
        .map(String::from),
    )
    .unwrap();
    let cfg: BcDaggerConfig = from_given(BcDaggerConfig::SETTINGS, &given).unwrap();
    assert!(cfg.do_dagger);
    assert_eq!((cfg.n_iter, cfg.learning_rate), (5, 1e-4));
    assert_eq!(cfg.loss, mjil::nn::Loss::Mse);
    assert_eq!(
        (cfg.batch_size, cfg.size, cfg.seed),
        (1000, 64, 1),
        "CS285's defaults"
    );
    assert_eq!(cfg.expert_policy_file, std::path::PathBuf::from("E.pkl"));
}

#[test]
fn settings_from_data_are_checked_by_name_and_type() {
    use mjil::exp::setting::from_given;
    use mjil::il::BcDaggerConfig;
    let with = |extra: serde_json::Value| {
        let mut m = serde_json::json!({
            "expert_policy_file": "E.pkl", "expert_data": "D.pkl", "env_name": "Ant-v4",
            "exp_name": "x",
        });
        m.as_object_mut()
            .unwrap()
            .extend(extra.as_object().unwrap().clone());
        from_given::<BcDaggerConfig>(BcDaggerConfig::SETTINGS, m.as_object().unwrap())
    };
    let err = with(serde_json::json!({"n_itr": 5})).unwrap_err();
    assert!(
        matches!(err, mjil::Error::UnknownSetting { ref name, .. } if name == "n_itr"),
        "{err}"
    );
    let err = with(serde_json::json!({"n_iter": -5}))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("n_iter") && err.contains("must be positive (got -5)"),
        "{err}"
    );
    let err = with(serde_json::json!({"learning_rate": "fast"}))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("learning_rate") && err.contains("'fast' is not a number"),
        "{err}"
    );
    let err = with(serde_json::json!({"dagger_beta": 0.5, "dagger_beta_schedule": "linear:3"}))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("dagger_beta_schedule") && err.contains("dagger_beta"),
        "{err}"
    );
    // Text where a number is due reads as the command line reads it; None is the default.
    let cfg = with(serde_json::json!({"n_iter": "3", "ep_len": null, "seed": 7})).unwrap();
    assert_eq!((cfg.n_iter, cfg.ep_len, cfg.seed), (3, None, 7));
    let err = from_given::<BcDaggerConfig>(BcDaggerConfig::SETTINGS, &serde_json::Map::new())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("expert_policy_file") && err.contains("required"),
        "{err}"
    );
}
