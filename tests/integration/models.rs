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
        data.step(1000);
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
