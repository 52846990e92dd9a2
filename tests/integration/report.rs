//! `mjil report`: the homework's table in Markdown, LaTeX and CSV from run and sweep folders,
//! its caption; the submission's size; and the defaults that keep `data/` small (no DAgger
//! dataset unless asked for).
use std::path::Path;
use std::process::Command;

use crate::common::{expert, mjil_bin, run_hw1_bin, tempdir};

fn report(args: &[&str]) -> (Option<i32>, String, String) {
    let o = Command::new(mjil_bin())
        .arg("report")
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn hw1(out: &Path, exp: &str, extra: &[&str]) {
    let (epf, ed) = (
        expert("Hopper.pkl").unwrap(),
        expert("expert_data_Hopper-v4.pkl").unwrap(),
    );
    let o = Command::new(run_hw1_bin())
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args(["-env", "Hopper-v4", "-exp", exp, "--video_log_freq", "-1"])
        .args([
            "--num_agent_train_steps_per_iter",
            "100",
            "--eval_batch_size",
            "400",
        ])
        .args(["--batch_size", "300", "--output_dir", out.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_report_table_in_three_formats_with_its_caption() {
    if expert("Hopper.pkl").is_none() {
        return;
    }
    let dir = tempdir();
    let data = dir.path().join("data");
    hw1(&data, "bc", &[]);
    hw1(&data, "dagger", &["--do_dagger", "-n", "2"]);
    let mut runs: Vec<String> = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .map(|e| e.path().display().to_string())
        .collect();
    runs.sort();
    // By default the DAgger run keeps no dataset: it is most of a submission's size.
    assert!(
        runs.iter()
            .all(|r| !Path::new(r).join("dagger_data.pkl").exists()),
        "dagger_data.pkl written without --save_dagger_data"
    );
    let refs: Vec<&str> = runs.iter().map(String::as_str).collect();
    let (code, md, err) = report(&refs);
    assert_eq!(code, Some(0), "{err}");
    let lines: Vec<&str> = md.lines().collect();
    // n_iter differs (BC's 1, DAgger's 2): a column; text columns align left, numbers right.
    assert_eq!(
        lines[0],
        "| env | method | n_iter | Eval return | ± std | eval rollouts per run | expert return | % of expert |"
    );
    assert_eq!(
        lines[1],
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    assert!(lines[2].starts_with("| Hopper-v4 | BC | 1 | "), "{md}");
    assert!(lines[3].starts_with("| Hopper-v4 | DAgger | 2 | "), "{md}");
    // % of expert is the return over the expert data's return.
    let cells: Vec<&str> = lines[2].split(" | ").collect();
    let (ret, expert_ret, pct): (f64, f64, f64) = (
        cells[3].parse().unwrap(),
        cells[6].parse().unwrap(),
        cells[7].trim_end_matches(" |").parse().unwrap(),
    );
    assert!((pct - 100.0 * ret / expert_ret).abs() < 0.06, "{md}");
    assert!((expert_ret - 3717.5).abs() < 1.0, "{md}");
    for stated in [
        "n_layers 2",
        "size 64",
        "num_agent_train_steps_per_iter 100",
        "learning_rate 5e-3",
        "expert data 2000 transitions",
        "eval_batch_size 400",
        "ep_len 1000",
        "loss l1",
        "seed 1",
        "batch_size 300",
    ] {
        assert!(md.contains(stated), "caption lacks {stated}: {md}");
    }
    assert!(!md.contains("n_iter 1"), "a column, not the caption: {md}");
    let (_, tex, _) = report(&[refs[0], refs[1], "--format", "latex"]);
    assert!(
        tex.contains("\\begin{tabular}{llrrrrrr}") && tex.contains("\\caption{"),
        "{tex}"
    );
    assert!(
        tex.contains("n\\_layers 2") && tex.contains("$\\pm$ std"),
        "{tex}"
    );
    let (_, csv, _) = report(&[refs[0], refs[1], "--format", "csv"]);
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(rows[1].starts_with("Hopper-v4,BC,"), "{csv}");

    // The submission: a size estimate against the 15 MB rule, videos left out.
    let (code, said, err) = report(&["--submission", data.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        said.contains("the zip without videos would be about") && said.contains("within the limit"),
        "{said}"
    );
}

#[test]
fn a_sweep_report_has_a_row_per_value_with_the_sample_std_over_seeds() {
    if expert("Hopper.pkl").is_none() {
        return;
    }
    let dir = tempdir();
    let sweep = crate::common::hopper_sweep(dir.path(), "lr", "2e-3,1e-2", "1,2", "rep");
    let (code, md, err) = report(&[sweep.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    let lines: Vec<&str> = md.lines().collect();
    assert!(
        lines[0].starts_with("| env | method | learning_rate | seed | Eval return"),
        "{md}"
    );
    assert!(
        lines[2].starts_with("| Hopper-v4 | BC | 2e-3 | 1,2 | "),
        "{md}"
    );
    assert!(
        lines[3].starts_with("| Hopper-v4 | BC | 1e-2 | 1,2 | "),
        "{md}"
    );
    // The row's mean and sample std equal those of its two runs' final returns.
    let csv = std::fs::read_to_string(sweep.join("sweep.csv")).unwrap();
    let rets: Vec<f64> = csv
        .lines()
        .skip(1)
        .filter(|l| l.starts_with("2e-3,"))
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let mean = (rets[0] + rets[1]) / 2.0;
    let sd = ((rets[0] - mean).powi(2) + (rets[1] - mean).powi(2)).sqrt();
    let cells: Vec<&str> = lines[2].split(" | ").collect();
    assert_eq!(cells[4], format!("{mean:.1}"), "{md}");
    assert_eq!(cells[5], format!("{sd:.1}"), "{md}");
    assert!(md.contains("sample std over seeds"), "{md}");
}

#[test]
fn rows_of_other_expert_data_amounts_and_warm_starts_state_theirs() {
    if expert("Hopper.pkl").is_none() {
        return;
    }
    let dir = tempdir();
    let data = dir.path().join("data");
    hw1(&data, "one", &["--num_expert_trajs", "1", "--save_params"]);
    hw1(&data, "two", &["--num_expert_trajs", "2"]);
    let mut runs: Vec<String> = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .map(|e| e.path().display().to_string())
        .collect();
    runs.sort();
    let refs: Vec<&str> = runs.iter().map(String::as_str).collect();
    let (code, md, err) = report(&refs);
    assert_eq!(code, Some(0), "{err}");
    let lines: Vec<&str> = md.lines().collect();
    assert!(
        lines[0].starts_with("| env | method | num_expert_trajs | expert data | Eval return"),
        "{md}"
    );
    assert!(
        lines[2].starts_with("| Hopper-v4 | BC | 1 | 1000 | "),
        "{md}"
    );
    assert!(
        lines[3].starts_with("| Hopper-v4 | BC | 2 | 2000 | "),
        "{md}"
    );
    assert!(md.contains("expert data: transitions per row"), "{md}");
    // BC collects no data: batch_size is not stated; the shared n_iter is.
    assert!(
        md.contains("n_iter 1") && !md.contains(", batch_size"),
        "BC only: {md}"
    );
    // A warm start from the first run's policy: a column naming it.
    let policy = format!("{}/policy_itr_0.safetensors", refs[0]);
    hw1(
        &data,
        "warm",
        &["--num_expert_trajs", "2", "--init_policy", &policy],
    );
    let warm = std::fs::read_dir(&data)
        .unwrap()
        .flatten()
        .map(|e| e.path().display().to_string())
        .find(|p| p.contains("q1_warm_"))
        .unwrap();
    let (_, md, _) = report(&[refs[1], &warm]);
    let lines: Vec<&str> = md.lines().collect();
    assert!(lines[0].contains("| init_policy |"), "{md}");
    let name = Path::new(refs[0])
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(
        md.contains(&format!("| {name}/policy_itr_0.safetensors |")),
        "{md}"
    );
    assert!(md.contains("| none |"), "{md}");
}

/// A run folder as an off-policy run leaves it: params.json's algorithm and settings, and
/// metrics.csv's evaluation return (and the demonstrations') at each `(env step, return)`.
fn imitation_run(dir: &Path, algorithm: &str, seed: u64, rows: &[(f64, f64)]) {
    std::fs::create_dir_all(dir).unwrap();
    // params.json's args as the runner records them: every setting of the algorithm's config.
    let given = serde_json::json!({"env_name": "Hopper-v4", "expert_data": "d.pkl", "seed": seed});
    let given = given.as_object().unwrap();
    let args = match algorithm {
        "iqlearn" => {
            let cfg: mjil::lfd::IqLearnConfig =
                mjil::exp::setting::from_given(mjil::lfd::IqLearnConfig::SETTINGS, given).unwrap();
            serde_json::to_value(cfg).unwrap()
        }
        _ => {
            let cfg: mjil::lfd::SqilConfig =
                mjil::exp::setting::from_given(mjil::lfd::SqilConfig::SETTINGS, given).unwrap();
            serde_json::to_value(cfg).unwrap()
        }
    };
    let params = serde_json::json!({"algorithm": algorithm, "args": args});
    std::fs::write(dir.join("params.json"), params.to_string()).unwrap();
    let mut csv = String::from("itr,Train_EnvstepsSoFar,Eval_AverageReturn,Expert_AverageReturn\n");
    for (i, (step, ret)) in rows.iter().enumerate() {
        csv.push_str(&format!("{i},{step},{ret},3000.0\n"));
    }
    std::fs::write(dir.join("metrics.csv"), csv).unwrap();
}

/// `mjil report --imitation`: per env and method, the mean return and fraction of the
/// demonstrations' over the seeds that reached each column's step, the seeds in and how far,
/// and the published fraction beside it.
#[test]
fn the_imitation_table_averages_the_seeds_that_reached_each_step() {
    let dir = tempdir();
    let d = dir.path();
    imitation_run(
        &d.join("iq1"),
        "iqlearn",
        1,
        &[(100_000.0, 1500.0), (250_000.0, 2700.0)],
    );
    imitation_run(&d.join("iq2"), "iqlearn", 2, &[(100_000.0, 2100.0)]);
    // A seed just started: in, at 0k, with no evaluation to count.
    imitation_run(&d.join("iq3"), "iqlearn", 3, &[]);
    imitation_run(&d.join("sq1"), "sqil", 1, &[(50_000.0, 900.0)]);
    // The plan: IQ-Learn's 3 seeds on Hopper, SQIL's one (scripts/imitation writes it).
    let plan = "iqlearn Hopper-v4 1\niqlearn Hopper-v4 2\niqlearn Hopper-v4 3\nsqil Hopper-v4 1\n";
    std::fs::write(d.join("plan.txt"), plan).unwrap();
    let (code, table, err) = report(&["--imitation", d.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    // 100k: the mean of both seeds; 250k: seed 1 alone; 500k: nobody yet.
    // Each seed's first evaluation at 0.9 of the demonstrations' 3000: seed 1's 2700 at 250k.
    let iq = "| Hopper-v4 | IQ-Learn | 3 of 3: seed 1 at 250k, seed 2 at 100k, seed 3 at 0k | 1800 / 0.60 | \
              2700 / 0.90 | — | 2400 / 0.80 | 250k, —, — | 3546 / 1.00 |";
    assert!(table.contains(iq), "{table}");
    let sqil = "| Hopper-v4 | SQIL | 1 of 1: seed 1 at 50k | — | — | — | 900 / 0.30 | — | — |";
    assert!(table.contains(sqil), "{table}");
    // A plan line that is not ALGORITHM ENV SEED is refused, naming the file and the line.
    std::fs::write(d.join("plan.txt"), "iqlearn Hopper-v4 one\n").unwrap();
    let (code, _, err) = report(&["--imitation", d.to_str().unwrap()]);
    assert_ne!(code, Some(0));
    assert!(err.contains("plan.txt: line 1"), "{err}");
    // A plan line naming an algorithm mjil does not have is refused, naming the ones it has.
    std::fs::write(
        d.join("plan.txt"),
        "iqlearn Hopper-v4 1\ngail Hopper-v4 1\n",
    )
    .unwrap();
    let (code, _, err) = report(&["--imitation", d.to_str().unwrap()]);
    assert_ne!(code, Some(0));
    assert!(
        err.contains("plan.txt: line 2: field 'ALGORITHM'")
            && err.contains("\"gail\"")
            && err.contains("iqlearn"),
        "{err}"
    );
}

/// A run folder whose params.json is a FIFO, a link to a device or names no algorithm mjil has
/// is refused with exit 2 naming the file, at once: not read without end, not hung on, not
/// shown as another method's run.
#[test]
fn a_broken_params_json_is_refused_naming_it() {
    let dir = tempdir();
    let d = dir.path();
    imitation_run(&d.join("run"), "sqil", 1, &[(50_000.0, 900.0)]);
    let params = d.join("run/params.json");
    std::fs::remove_file(&params).unwrap();
    let fifo = std::process::Command::new("mkfifo")
        .arg(&params)
        .status()
        .unwrap();
    assert!(fifo.success());
    let cases: [(&str, &dyn Fn()); 3] = [
        ("FIFO", &|| {}),
        ("character device", &|| {
            std::fs::remove_file(&params).unwrap();
            std::os::unix::fs::symlink("/dev/zero", &params).unwrap();
        }),
        ("field algorithm", &|| {
            std::fs::remove_file(&params).unwrap();
            std::fs::write(&params, r#"{"algorithm": "foo"}"#).unwrap();
        }),
    ];
    for (said, make) in cases {
        make();
        let start = std::time::Instant::now();
        for args in [
            vec!["--imitation", d.to_str().unwrap()],
            vec![d.join("run").to_str().unwrap()],
        ] {
            let (code, _, err) = report(&args);
            assert_eq!(code, Some(2), "{said}: {err}");
            assert!(
                err.contains("params.json") && err.contains(said),
                "{said}: {err}"
            );
        }
        assert!(start.elapsed().as_secs() < 20, "{said}: too slow");
    }
}
