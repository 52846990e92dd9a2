//! The report's figures: the DAgger figure of two envs (one expert and one BC line per env in
//! its curve's colour, readable names, one panel per env with --subplots), -std as a band or
//! over BC runs a point, the legend clear of the data, axes that fit a small loss, one tick format
//! per axis, parse_tensorboard.py's flags, and a categorical sweep (`--loss`).
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{expert, mjil_bin, run_hw1_bin, tempdir};

/// The numbers in `points="x,y x,y"` or `cx="x"` attributes.
fn numbers_after(tag: &str, key: &str) -> Vec<f64> {
    tag.split(key)
        .nth(1)
        .and_then(|r| r.split('"').next())
        .map(|v| v.split([' ', ',']).filter_map(|n| n.parse().ok()).collect())
        .unwrap_or_default()
}

/// The plotted data (markers, and lines of three or more points) lies left of every legend
/// text: the legend never covers data.
pub fn assert_legend_clear_of_data(svg: &str) {
    let mut data_right = 0.0f64;
    for tag in svg.split('<') {
        if tag.starts_with("circle") {
            data_right = data_right.max(numbers_after(tag, "cx=\"")[0]);
        } else if tag.starts_with("polyline") {
            let pts = numbers_after(tag, "points=\"");
            if pts.len() >= 6 {
                for x in pts.iter().step_by(2) {
                    data_right = data_right.max(*x);
                }
            }
        }
    }
    assert!(data_right > 0.0, "no data drawn");
    let legend_left = svg
        .split('<')
        .filter(|t| t.starts_with("text"))
        .filter(|t| {
            let body = t.split('>').nth(1).unwrap_or("");
            body.contains('(') || body.contains("error bars") || body.contains("band")
        })
        .map(|t| numbers_after(t, "x=\"")[0])
        .fold(f64::INFINITY, f64::min);
    assert!(
        legend_left > data_right,
        "legend text starts at x={legend_left}, data reaches x={data_right}"
    );
}

fn hw1(out: &Path, epf: &Path, ed: &Path, env: &str, exp: &str, extra: &[&str]) -> PathBuf {
    let o = Command::new(run_hw1_bin())
        .args(["-epf", epf.to_str().unwrap(), "-ed", ed.to_str().unwrap()])
        .args(["-env", env, "-exp", exp, "--video_log_freq", "-1"])
        .args([
            "--num_agent_train_steps_per_iter",
            "100",
            "--eval_batch_size",
            "300",
        ])
        .args(["--batch_size", "300", "--output_dir", out.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .find(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            n.contains(&format!("_{exp}_"))
        })
        .unwrap()
}

fn plot(args: &[&str]) -> String {
    let o = Command::new(mjil_bin())
        .arg("plot")
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every text of an SVG figure, trimmed (plotters writes each on its own line).
pub fn svg_texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split('>').nth(1))
        .map(|body| body.split('<').next().unwrap_or("").trim().to_string())
        .collect()
}

/// The y tick labels of an SVG figure: the texts that parse as numbers, left of x=100.
fn y_ticks(svg: &str) -> Vec<String> {
    svg.split('<')
        .filter(|t| t.starts_with("text"))
        // The y axis's labels end at the axis (the x axis's are centred on their ticks).
        .filter(|t| t.contains("text-anchor=\"end\""))
        .filter_map(|t| t.split('>').nth(1).map(|s| s.trim().to_string()))
        .filter(|s| s.parse::<f64>().is_ok())
        .collect()
}

#[test]
fn the_dagger_figure_of_two_envs_names_every_line() {
    let files = [
        "Hopper.pkl",
        "expert_data_Hopper-v4.pkl",
        "Ant.pkl",
        "expert_data_Ant-v4.pkl",
    ]
    .map(expert);
    let [Some(hp), Some(hd), Some(ap), Some(ad)] = files else {
        return;
    };
    let dir = tempdir();
    let data = dir.path().join("data");
    let dagger = ["--do_dagger", "-n", "3"];
    let runs = [
        hw1(&data, &hp, &hd, "Hopper-v4", "bc_hopper", &[]),
        hw1(&data, &hp, &hd, "Hopper-v4", "dagger_hopper", &dagger),
        hw1(&data, &ap, &ad, "Ant-v4", "bc_ant", &[]),
        hw1(&data, &ap, &ad, "Ant-v4", "dagger_ant", &dagger),
    ];
    let svg_path = dir.path().join("dagger.svg");
    let mut args: Vec<&str> = vec!["-i"];
    args.extend(runs.iter().map(|r| r.to_str().unwrap()));
    args.extend(["-t", "DAgger against BC", "-o", svg_path.to_str().unwrap()]);
    plot(&args);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    for name in [
        "DAgger (Hopper-v4)",
        "DAgger (Ant-v4)",
        "Expert (Hopper-v4)",
        "Expert (Ant-v4)",
        "BC (Hopper-v4)",
        "BC (Ant-v4)",
        "error bars: std over each",
    ] {
        assert!(svg.contains(name), "legend lacks {name}");
    }
    for r in &runs {
        let folder = r.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            !svg.contains(&folder),
            "raw folder name {folder} in the figure"
        );
    }
    assert_legend_clear_of_data(&svg);
    // Integers on the return axis: 4500, never 4500.0.
    let ticks = y_ticks(&svg);
    assert!(ticks.len() >= 4, "{ticks:?}");
    assert!(ticks.iter().all(|t| !t.contains('.')), "{ticks:?}");
    // Iterations are whole numbers.
    let texts = svg_texts(&svg);
    assert!(
        ["0", "1", "2"].iter().all(|t| texts.iter().any(|x| x == t)),
        "{texts:?}"
    );
    assert!(!texts.iter().any(|t| t == "0.5"), "{texts:?}");
    // Each env's expert (dashed) and BC (dotted) lines take its DAgger curve's colour (C0 for
    // Hopper, C1 for Ant), not colours of their own from the palette's far end.
    for (colour, name) in [("#1F77B4", "C0"), ("#FF7F0E", "C1")] {
        let dashes = svg
            .split('<')
            .filter(|t| t.starts_with("polyline") && t.contains(&format!("stroke=\"{colour}\"")))
            .filter(|t| numbers_after(t, "points=\"").len() == 4)
            .count();
        assert!(dashes > 20, "{name}: {dashes} dash segments");
    }
    for far in ["#17BECF", "#BCBD22", "#7F7F7F", "#E377C2"] {
        assert!(
            !svg.contains(far),
            "a reference line in its own colour {far}"
        );
    }

    // --subplots: one panel per env, each with its own axes, in one figure of --figsize.
    let panels_path = dir.path().join("panels.svg");
    let mut panel_args = args.clone();
    panel_args.pop();
    panel_args.extend([panels_path.to_str().unwrap(), "--subplots"]);
    plot(&panel_args);
    let svg = std::fs::read_to_string(&panels_path).unwrap();
    let texts = svg_texts(&svg);
    for title in ["DAgger against BC: Hopper-v4", "DAgger against BC: Ant-v4"] {
        assert!(texts.iter().any(|t| t == title), "{title} in {texts:?}");
    }
    assert!(svg.contains("width=\"460.8pt\" height=\"345.6pt\""));
    assert!(
        y_ticks(&svg).len() >= 8,
        "two panels' y axes: {:?}",
        y_ticks(&svg)
    );
    // The panels' legends leave the env to the title.
    for name in ["Expert", "DAgger", "BC"] {
        let n = texts.iter().filter(|t| *t == name).count();
        assert_eq!(n, 2, "{name} once per panel: {texts:?}");
    }

    // A small metric: the axis fits it (no [-1, 1] padding) and all its ticks share decimals.
    let loss_path = dir.path().join("loss.svg");
    plot(&[
        runs[1].to_str().unwrap(),
        "-d",
        "Training Loss",
        "-n",
        "DAgger",
        "-c",
        "tab:green",
        "-o",
        loss_path.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(&loss_path).unwrap();
    let ticks = y_ticks(&svg);
    let values: Vec<f64> = ticks.iter().map(|t| t.parse().unwrap()).collect();
    assert!(values.iter().all(|v| *v > 0.0 && *v < 1.0), "{ticks:?}");
    let decimals: Vec<usize> = ticks
        .iter()
        .map(|t| t.split('.').nth(1).map_or(0, str::len))
        .collect();
    assert!(decimals.windows(2).all(|w| w[0] == w[1]), "{ticks:?}");
    assert!(svg.contains("#2CA02C"), "-c tab:green");
    assert!(svg_texts(&svg).iter().any(|t| t == "DAgger"), "-n");

    // --plot_mean_std (-std): one mean curve with a band over the runs.
    let band_path = dir.path().join("band.svg");
    let h2 = hw1(
        &data,
        &hp,
        &hd,
        "Hopper-v4",
        "dagger_hopper2",
        &["--do_dagger", "-n", "3", "--seed", "2"],
    );
    plot(&[
        "-i",
        runs[1].to_str().unwrap(),
        h2.to_str().unwrap(),
        "-std",
        "-n",
        "DAgger, 2 seeds",
        "-o",
        band_path.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(&band_path).unwrap();
    let texts = svg_texts(&svg);
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("band: mean ± std over 2")),
        "{texts:?}"
    );
    assert!(svg.contains("<polygon"));

    // -std over BC runs (one iteration each): their mean as a point with its error bar at
    // iteration 0, not a band of no width over fractional ticks.
    let bc2 = hw1(&data, &hp, &hd, "Hopper-v4", "bc_hopper2", &["--seed", "2"]);
    let point_path = dir.path().join("point.svg");
    plot(&[
        "-i",
        runs[0].to_str().unwrap(),
        bc2.to_str().unwrap(),
        "-std",
        "-o",
        point_path.to_str().unwrap(),
    ]);
    let svg = std::fs::read_to_string(&point_path).unwrap();
    let texts = svg_texts(&svg);
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("error bar: mean ± std over")),
        "{texts:?}"
    );
    assert!(svg.contains("<circle"), "no point drawn");
    assert!(!svg.contains("<polygon"), "a band of no width");
    let x_labels: Vec<&String> = texts.iter().filter(|t| t.parse::<f64>().is_ok()).collect();
    assert!(texts.iter().any(|t| t == "0"), "{texts:?}");
    assert!(
        !x_labels.iter().any(|t| t.contains('.')),
        "fractional ticks: {x_labels:?}"
    );

    // Unknown data keys list what exists.
    let o = Command::new(mjil_bin())
        .args(["plot", runs[0].to_str().unwrap(), "-d", "Eval_Avg"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr.contains("no metric 'Eval_Avg'; it has: Eval_AverageReturn, Eval_StdReturn"),
        "{stderr}"
    );
}

#[test]
fn a_sweep_of_the_loss_draws_categories_with_the_default_marked() {
    if expert("Hopper.pkl").is_none() {
        return;
    }
    let dir = tempdir();
    let sweep = crate::common::hopper_sweep(dir.path(), "loss", "l1,mse,nll", "1", "loss");
    let svg = std::fs::read_to_string(sweep.join("sweep.svg")).unwrap();
    let texts = svg_texts(&svg);
    for label in [
        "l1",
        "mse",
        "nll",
        "default --loss l1",
        "one seed: no error bars",
    ] {
        assert!(texts.iter().any(|t| t == label), "{label} in {texts:?}");
    }
    assert_legend_clear_of_data(&svg);
    // run_hw1's short alias names the flag to sweep.
    let o = Command::new(mjil_bin())
        .args([
            "sweep",
            "--param",
            "lr",
            "--values",
            "1e-3,1e-3",
            "--",
            "-env",
            "Hopper-v4",
        ])
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("'1e-3' and '1e-3' are the same value"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
