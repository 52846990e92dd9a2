//! mjil sweep and mjil plot: the CSV's rows and columns, resuming, and figures that are the
//! stated size, not blank, titled, with one line per run.
use std::path::{Path, PathBuf};
use std::process::Command;

use mjil::il::COLUMNS;

use crate::common::{expert, mjil_bin, tempdir};

fn sweep(out: &Path) -> String {
    let (epf, ed) = (
        expert("Hopper.pkl").unwrap(),
        expert("expert_data_Hopper-v4.pkl").unwrap(),
    );
    let o = Command::new(mjil_bin())
        .args([
            "sweep",
            "--param",
            "learning_rate",
            "--values",
            "1e-3,1e-2",
            "--seeds",
            "1,2",
            "--jobs",
            "2",
            "--",
        ])
        .args([
            "-epf",
            epf.to_str().unwrap(),
            "-ed",
            ed.to_str().unwrap(),
            "-env",
            "Hopper-v4",
            "-exp",
            "sw",
        ])
        .args([
            "--num_agent_train_steps_per_iter",
            "100",
            "--eval_batch_size",
            "300",
            "--video_log_freq",
            "-1",
        ])
        .args(["--output_dir", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn sweep_dir(out: &Path) -> PathBuf {
    let dirs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    assert!(
        dirs[0]
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("sweep_learning_rate_Hopper-v4_")
    );
    dirs[0].clone()
}

/// Width, height and the variance of the grey levels of a PNG.
fn png_stats(path: &Path) -> (u32, u32, f64) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let grey: Vec<f64> = buf[..info.buffer_size()]
        .chunks(px)
        .map(|p| p.iter().take(3).map(|&c| c as f64).sum::<f64>() / 3.0)
        .collect();
    let m = grey.iter().sum::<f64>() / grey.len() as f64;
    (
        info.width,
        info.height,
        grey.iter().map(|g| (g - m).powi(2)).sum::<f64>() / grey.len() as f64,
    )
}

#[test]
fn a_sweep_writes_its_csv_and_figures_and_resumes() {
    if expert("Hopper.pkl").is_none() {
        return;
    }
    let out = tempdir();
    let first = sweep(out.path());
    assert!(
        first.contains("4 runs, 0 already done, 4 to run"),
        "{first}"
    );
    let dir = sweep_dir(out.path());
    let csv = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        format!("learning_rate,seed,{}", COLUMNS.join(","))
    );
    assert_eq!(lines.len(), 5, "{csv}");
    let keys: Vec<String> = lines[1..]
        .iter()
        .map(|l| l.split(',').take(2).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(keys, ["1e-3,1", "1e-3,2", "1e-2,1", "1e-2,2"]);
    for l in &lines[1..] {
        let ret: f64 = l.split(',').nth(2).unwrap().parse().unwrap();
        assert!(ret.is_finite() && ret > 0.0, "{l}");
    }
    let (w, h, var) = png_stats(&dir.join("sweep.png"));
    // matplotlib's default figsize (6.4 x 4.8 in) at its default 100 dpi.
    assert_eq!((w, h), (640, 480));
    assert!(var > 100.0, "the PNG looks blank (grey variance {var})");
    let svg = std::fs::read_to_string(dir.join("sweep.svg")).unwrap();
    assert!(svg.contains("BC on Hopper-v4: final Eval_AverageReturn vs learning_rate"));
    // The swept values label the log axis; the default (5e-3) is outside [1e-3, 1e-2] here,
    // so not marked; two seeds: sample std, n stated.
    let texts = crate::figures::svg_texts(&svg);
    assert!(
        texts.iter().any(|t| t == "1e-3") && texts.iter().any(|t| t == "1e-2"),
        "swept values as ticks: {texts:?}"
    );
    assert!(
        texts.iter().any(|t| t == "error bars: sample std"),
        "{texts:?}"
    );
    assert!(texts.iter().any(|t| t == "over n=2 seeds"), "{texts:?}");
    crate::figures::assert_legend_clear_of_data(&svg);
    // The rerun finds the same sweep and runs nothing.
    let before = std::fs::metadata(dir.join("q1_sw_Hopper-v4_learning_rate1e-3_seed1/metrics.csv"))
        .unwrap()
        .modified()
        .unwrap();
    let second = sweep(out.path());
    assert!(
        second.contains("4 runs, 4 already done, 0 to run"),
        "{second}"
    );
    assert_eq!(sweep_dir(out.path()), dir);
    let after = std::fs::metadata(dir.join("q1_sw_Hopper-v4_learning_rate1e-3_seed1/metrics.csv"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after);

    // mjil plot over two runs: SVG with the title and one line per run, PNG of the stated size.
    let runs: Vec<PathBuf> = [
        "q1_sw_Hopper-v4_learning_rate1e-3_seed1",
        "q1_sw_Hopper-v4_learning_rate1e-2_seed1",
    ]
    .iter()
    .map(|r| dir.join(r))
    .collect();
    for file in ["curves.svg", "curves.png"] {
        let o = Command::new(mjil_bin())
            .arg("plot")
            .args(&runs)
            .args([
                "--title",
                "Hopper BC",
                "--output_file",
                out.path().join(file).to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let svg = std::fs::read_to_string(out.path().join("curves.svg")).unwrap();
    assert!(svg.contains("Hopper BC"));
    // One drawn line per run, in matplotlib's first two colours (C0, C1).
    for colour in ["#1F77B4", "#FF7F0E"] {
        let lines = svg
            .matches(&format!(
                "<polyline fill=\"none\" opacity=\"1\" stroke=\"{colour}\""
            ))
            .count();
        assert!(lines >= 1, "{colour}: {lines} polylines");
    }
    // Readable legend names, never the raw folder names; the same method and env twice gets
    // the exp name, then a number.
    for r in &runs {
        assert!(
            !svg.contains(r.file_name().unwrap().to_str().unwrap()),
            "raw folder name in the legend for {r:?}"
        );
    }
    assert!(svg.contains("BC sw (Hopper-v4) #1") && svg.contains("BC sw (Hopper-v4) #2"));
    assert!(svg.contains("Expert (Hopper-v4)"));
    crate::figures::assert_legend_clear_of_data(&svg);
    let (w, h, var) = png_stats(&out.path().join("curves.png"));
    assert_eq!((w, h), (640, 480));
    // The sweep redrawn from its folder, with the homework's options, as a PDF.
    let pdf = out.path().join("sweep.pdf");
    let o = Command::new(mjil_bin())
        .arg("plot")
        .arg(&dir)
        .args([
            "-t",
            "Hopper BC: learning rate",
            "-x",
            "learning rate",
            "-o",
        ])
        .arg(&pdf)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&pdf).unwrap();
    assert!(
        bytes.starts_with(b"%PDF-") && bytes.len() > 2000,
        "{} bytes",
        bytes.len()
    );
    // A PDF's page is the figure's size in points: matplotlib's 6.4 x 4.8 in, 460.8 x 345.6.
    let text = String::from_utf8_lossy(&bytes);
    assert!(text.contains("MediaBox [0 0 460.8 345.6]"), "the page size");
    // Its text is set in the reader's own Helvetica (no font file embedded or looked up).
    assert!(text.contains("/BaseFont /Helvetica"), "the font");
    assert!(!text.contains("FontFile"), "no embedded font");
    let page = pdf_contents(&bytes);
    for label in ["(Hopper BC: learning rate) Tj", "(learning rate) Tj"] {
        assert!(page.contains(label), "{label} in the page: {page}");
    }
    // --figsize and --dpi as matplotlib's: a 3.5 x 2.5 in figure, 200 dpi as PNG, 252 x 180 pt
    // as PDF.
    let (small_png, small_pdf) = (out.path().join("small.png"), out.path().join("small.pdf"));
    for (file, dpi) in [(&small_png, "200"), (&small_pdf, "100")] {
        let o = Command::new(mjil_bin())
            .arg("plot")
            .arg(&dir)
            .args(["--figsize", "3.5", "2.5", "--dpi", dpi, "-o"])
            .arg(file)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(png_stats(&small_png).0, 700);
    assert_eq!(png_stats(&small_png).1, 500);
    let small = std::fs::read(&small_pdf).unwrap();
    assert!(String::from_utf8_lossy(&small).contains("MediaBox [0 0 252 180]"));
    let o = Command::new(mjil_bin())
        .arg("plot")
        .arg(&dir)
        .args(["--figsize", "0", "2", "-o"])
        .arg(out.path().join("bad.png"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("figsize"));
    assert!(var > 100.0);
    // Without metrics.csv, plot reads the TensorBoard event file.
    std::fs::remove_file(runs[0].join("metrics.csv")).unwrap();
    let o = Command::new(mjil_bin())
        .arg("plot")
        .arg(&runs[0])
        .args(["--output_file", out.path().join("tb.svg").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_sweep_and_plot_input_are_clear_errors() {
    let dir = tempdir();
    let run = |args: &[&str]| {
        let o = Command::new(mjil_bin()).args(args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&[
        "sweep",
        "--param",
        "colour",
        "--values",
        "1",
        "--",
        "-env",
        "Hopper-v4",
    ]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("unknown sweep parameter 'colour'") && err.contains("learning_rate"),
        "{err}"
    );
    let (code, err) = run(&[
        "sweep",
        "--param",
        "size",
        "--values",
        "64,big",
        "--",
        "-env",
        "Hopper-v4",
    ]);
    assert_eq!(code, Some(2));
    assert!(err.contains("'big' is not a number"), "{err}");
    let (code, err) = run(&[
        "sweep",
        "--param",
        "size",
        "--values",
        "6.5",
        "--",
        "-env",
        "Hopper-v4",
    ]);
    assert_eq!(code, Some(2));
    assert!(err.contains("whole number"), "{err}");
    // A negative value parses as a value and reaches run_hw1's own check.
    let (code, err) = run(&[
        "sweep",
        "--param",
        "learning_rate",
        "--values",
        "1e-3,-1",
        "--",
        "-epf",
        "x.pkl",
        "-ed",
        "y.pkl",
        "-exp",
        "neg",
        "-env",
        "Hopper-v4",
    ]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("--learning_rate -1") && err.contains("must be a positive number (got -1)"),
        "{err}"
    );
    let (code, err) = run(&["plot", dir.path().to_str().unwrap()]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no metrics.csv"), "{err}");
    let (code, err) = run(&["plot", dir.path().to_str().unwrap(), "-o", "figure.jpg"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("'jpg' is not one of png, svg, pdf"), "{err}");
    let (code, err) = run(&["plot", "-i", "x", "-c", "chartreuse-ish"]);
    assert_eq!(code, Some(2));
    assert!(
        err.contains("is not a colour") || err.contains("reading x"),
        "{err}"
    );
}

/// The page's drawing operators: the PDF's one Flate-compressed content stream, inflated.
fn pdf_contents(pdf: &[u8]) -> String {
    use std::io::Read;
    let at = |needle: &[u8], from: usize| {
        pdf[from..]
            .windows(needle.len())
            .position(|w| w == needle)
            .map(|i| i + from)
    };
    let filter = at(b"/FlateDecode", 0).expect("a compressed content stream");
    let start = at(b"stream\n", filter).expect("its data") + b"stream\n".len();
    let end = at(b"\nendstream", start).expect("its end");
    let mut out = String::new();
    flate2::read::ZlibDecoder::new(&pdf[start..end])
        .read_to_string(&mut out)
        .unwrap();
    out
}

/// `mjil sweep --help` and `mjil tune --help` name every algorithm of the registry.
#[test]
fn sweep_and_tune_name_every_algorithm() {
    for command in ["sweep", "tune"] {
        let o = std::process::Command::new(crate::common::mjil_bin())
            .args([command, "--help"])
            .output()
            .unwrap();
        let help = String::from_utf8_lossy(&o.stdout);
        let line = help
            .lines()
            .find(|l| l.contains("--algorithm"))
            .expect("an --algorithm flag");
        for name in mjil::algorithms::ALGORITHMS {
            assert!(
                line.contains(name),
                "mjil {command} --help: {name} missing: {line}"
            );
        }
    }
}
