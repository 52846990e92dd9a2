//! A run whose training diverges (its actions no longer numbers) ends with exit 2 naming the
//! rates and weights it changed from their defaults, not only the env's refusal of a NaN.
use std::process::Stdio;

use crate::common::tempdir;
use crate::run_folder::small_sac;

#[test]
fn a_diverged_run_names_the_rates_it_changed() {
    let out = tempdir();
    let o = small_sac(out.path(), "1")
        .args(["--policy_lr", "1e30", "--q_lr", "1e30"])
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    for said in ["diverged", "is NaN", "--policy_lr 1e+30", "--q_lr 1e+30"] {
        assert!(stderr.contains(said), "{said:?} in {stderr}");
    }
    assert!(
        !stderr.contains("--total_timesteps"),
        "counts are not named: {stderr}"
    );
}
