//! The four Gymnasium XMLs load through the bindings, step, and report the sizes that
//! Gymnasium's Python (`mujoco.MjModel.from_xml_path` in .venv) reports for the same file.
use mjil::env::assets_dir;
use mjil_bindings::mujoco::{Data, Model, check_version, library_version_string};

use crate::common::run_python;

#[test]
fn loaded_libmujoco_is_the_pinned_one() {
    check_version().expect("version check");
    assert_eq!(library_version_string(), "3.17.0");
}

#[test]
fn gymnasium_xmls_load_and_step_with_python_sizes() {
    let assets = assets_dir().expect("assets");
    for xml in [
        "ant.xml",
        "half_cheetah.xml",
        "hopper.xml",
        "walker2d.xml",
        "walker2d_v5.xml",
    ] {
        let path = assets.join(xml);
        let model = Model::from_xml(&path).expect("load");
        let mut data = Data::new(model.clone()).expect("data");
        data.step(1000).expect("step");
        assert!((data.time() - 1000.0 * model.timestep()).abs() < 1e-9);
        assert!(data.qpos().iter().all(|q| q.is_finite()));
        let py = run_python(&[
            "-c",
            &format!(
                "import mujoco; m = mujoco.MjModel.from_xml_path({:?}); print(m.nq, m.nv, m.nu, repr(m.opt.timestep))",
                path.display().to_string()
            ),
        ]);
        let f: Vec<&str> = py.split_whitespace().collect();
        assert_eq!(model.nq().to_string(), f[0], "{xml} nq");
        assert_eq!(model.nv().to_string(), f[1], "{xml} nv");
        assert_eq!(model.nu().to_string(), f[2], "{xml} nu");
        assert_eq!(
            model.timestep(),
            f[3].parse::<f64>().unwrap(),
            "{xml} timestep"
        );
    }
}

#[test]
fn missing_and_broken_xml_are_clear_errors() {
    let err = Model::from_xml(std::path::Path::new("/nonexistent/x.xml"))
        .err()
        .unwrap();
    assert!(err.to_string().contains("/nonexistent/x.xml"), "{err}");
    let dir = crate::common::tempdir();
    let bad = dir.path().join("bad.xml");
    std::fs::write(&bad, "<mujoco><worldbody><body></mujoco>").unwrap();
    let err = Model::from_xml(&bad).err().unwrap().to_string();
    assert!(
        err.contains("bad.xml") && err.contains("MuJoCo could not load"),
        "{err}"
    );
}

#[test]
fn doctor_reports_versions_and_how_to_fix_a_missing_venv() {
    let ok = std::process::Command::new(crate::common::mjil_bin())
        .arg("doctor")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(
        text.contains("mujoco       3.17.0") && text.contains("gymnasium    1.4.0"),
        "{text}"
    );
    assert!(text.contains("gymnasium/envs/mujoco/assets"), "{text}");
    // numpy's OpenBLAS in the binaries: one thread (its idle threads spin at start-up), or
    // the count the user set.
    let kernel = mjil::env::OpenBlasKernel::numpy().name();
    let blas = |vars: &[(&str, &str)]| {
        let mut c = std::process::Command::new(crate::common::mjil_bin());
        c.arg("doctor")
            .env_remove("OPENBLAS_NUM_THREADS")
            .env_remove("GOTO_NUM_THREADS")
            .env_remove("OMP_NUM_THREADS")
            .envs(vars.iter().copied());
        let o = c.output().unwrap();
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        let line = text.lines().find(|l| l.starts_with("openblas "));
        line.unwrap_or_else(|| panic!("no openblas line: {text}"))
            .to_string()
    };
    assert_eq!(blas(&[]), format!("openblas     {kernel} kernel, 1 thread"));
    // OpenBLAS takes at most one thread per core.
    let two = match std::thread::available_parallelism().map_or(1, |n| n.get()) {
        1 => "1 thread",
        _ => "2 threads",
    };
    for var in ["OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"] {
        let want = format!("openblas     {kernel} kernel, {two}");
        assert_eq!(blas(&[(var, "2")]), want, "{var}=2");
    }
    let missing = std::process::Command::new(crate::common::mjil_bin())
        .arg("doctor")
        .env("MJIL_VENV", "/nonexistent-venv")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&missing.stdout);
    assert_eq!(missing.status.code(), Some(1), "{text}");
    assert!(
        text.contains("venv         MISSING — /nonexistent-venv not found; run ./scripts/setup"),
        "{text}"
    );
}

/// Gymnasium's hopper.xml with an arena too small for its contacts: it compiles, and the
/// first mj_forward raises MuJoCo's "mj_stackAlloc: out of memory" through mju_error, which
/// without a handler ends the process (exit 1, MUJOCO_LOG.TXT in the working folder).
#[test]
fn a_mujoco_error_is_a_rust_error_and_the_data_refuses_further_use() {
    let src = std::fs::read_to_string(assets_dir().unwrap().join("hopper.xml")).unwrap();
    let dir = crate::common::tempdir();
    let xml = dir.path().join("hopper_small_arena.xml");
    std::fs::write(
        &xml,
        src.replacen("<option", "<size memory=\"8K\"/><option", 1),
    )
    .unwrap();
    let model = Model::from_xml(&xml).expect("compiles");
    let mut data = Data::new(model).expect("data");
    let err = data.forward().expect_err("the arena overflows").to_string();
    assert!(
        err.starts_with("MuJoCo error: mj_stackAlloc: out of memory"),
        "{err}"
    );
    let again = data
        .step(1)
        .expect_err("unusable after the error")
        .to_string();
    assert!(again.contains("unusable"), "{again}");
    // Through the CLI: exit 2 with MuJoCo's text, nothing written to the working folder.
    let actions = dir.path().join("a.npy");
    crate::common::run_python(&[
        "-c",
        &format!(
            "import numpy as np; np.save({:?}, np.zeros((5, 3)))",
            actions.display().to_string()
        ),
    ]);
    let out = std::process::Command::new(crate::common::mjil_bin())
        .current_dir(dir.path())
        .args(["replay", "--env", "Hopper-v5", "--env_arg"])
        .arg(format!("xml_file={}", xml.display()))
        .arg("--actions")
        .arg(&actions)
        .arg("--out")
        .arg(dir.path().join("r.npz"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("MuJoCo error: mj_stackAlloc"), "{stderr}");
    assert!(!dir.path().join("MUJOCO_LOG.TXT").exists());
    assert!(!dir.path().join("r.npz").exists());
}

/// A NaN state makes MuJoCo warn (and reset the data); the warning is kept once, with its
/// count, and nothing goes to MUJOCO_LOG.TXT.
#[test]
fn mujoco_warnings_are_kept_once_and_not_logged_to_the_working_folder() {
    let model = Model::from_xml(&assets_dir().unwrap().join("hopper.xml")).unwrap();
    // MuJoCo warns once per mjData: three of them, three warnings of one kind.
    for _ in 0..3 {
        let mut data = Data::new(model.clone()).unwrap();
        data.qpos_mut()[2] = f64::NAN;
        data.step(1).unwrap();
    }
    let warnings = mjil_bindings::mujoco::warnings();
    let nan: Vec<_> = warnings
        .iter()
        .filter(|w| w.message.contains("QPOS"))
        .collect();
    assert_eq!(nan.len(), 1, "{warnings:?}");
    assert!(nan[0].count >= 3, "{warnings:?}");
    assert!(!crate::common::root().join("MUJOCO_LOG.TXT").exists());
}
