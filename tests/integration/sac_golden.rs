//! SAC's update against CleanRL's in PyTorch: tests/golden/sac_update.npz holds four global
//! steps of `sac_continuous_action.py`'s update from fixed weights, batches and draws, and
//! mjil's update, fed the same, matches every parameter, α and the losses; and a short run at
//! CleanRL's sizes trains to tests/golden/sac_run.json's bits on AVX2 and AVX-512 CPUs alike.

use crate::golden::{Recorded, f32s};

/// The golden file's arrays (tests/golden/sac_update.npz, written by
/// scripts/make_golden_sac.py with torch 2.15.0: CleanRL's update in PyTorch).
fn golden() -> std::collections::BTreeMap<String, mjil_bindings::python::NdArray> {
    crate::golden::load("sac_update.npz")
}

/// Every parameter tensor of the agent by the golden file's names.
fn named(agent: &mjil::rl::update::Agent) -> Vec<(String, Vec<f32>)> {
    let mut out = Vec::new();
    let a = &agent.actor;
    let actor = [
        ("fc1", &a.trunk.layers[0]),
        ("fc2", &a.trunk.layers[1]),
        ("fc_mean", &a.mean),
        ("fc_logstd", &a.log_std),
    ];
    for (n, l) in actor {
        out.push((format!("actor.{n}.weight"), l.weight.clone()));
        out.push((format!("actor.{n}.bias"), l.bias.clone()));
    }
    for (q, net) in [
        ("qf1", &agent.qf1),
        ("qf2", &agent.qf2),
        ("qf1_target", &agent.qf1_target),
        ("qf2_target", &agent.qf2_target),
    ] {
        for (i, l) in net.net.layers.iter().enumerate() {
            out.push((format!("{q}.fc{}.weight", i + 1), l.weight.clone()));
            out.push((format!("{q}.fc{}.bias", i + 1), l.bias.clone()));
        }
    }
    out
}

#[test]
fn sac_updates_match_cleanrls_pytorch_update() {
    use mjil::rl::SacConfig;
    use mjil::rl::update::{Agent, Minibatch};
    let g = golden();
    let (ob, ac, b, steps) = (8, 3, 16, 4);
    let given =
        serde_json::json!({"env_name": "HalfCheetah-v4", "hidden_size": 32, "batch_size": 16});
    let cfg: SacConfig =
        mjil::exp::setting::from_given(SacConfig::SETTINGS, given.as_object().unwrap()).unwrap();
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(0);
    let mut agent = Agent::new(&cfg, ob, &[-1.0; 3], &[1.0; 3], &mut rng);
    // CleanRL's initial weights, from the golden file.
    let set = |l: &mut mjil::nn::Linear, key: &str| {
        l.weight = f32s(&g[&format!("init.{key}.weight")]);
        l.bias = f32s(&g[&format!("init.{key}.bias")]);
    };
    set(&mut agent.actor.trunk.layers[0], "actor.fc1");
    set(&mut agent.actor.trunk.layers[1], "actor.fc2");
    set(&mut agent.actor.mean, "actor.fc_mean");
    set(&mut agent.actor.log_std, "actor.fc_logstd");
    agent.actor.action_scale = vec![2.0, 0.5, 1.0];
    agent.actor.action_bias = vec![0.0, 0.1, -0.25];
    for (q, net) in [("qf1", &mut agent.qf1), ("qf2", &mut agent.qf2)] {
        for (i, l) in net.net.layers.iter_mut().enumerate() {
            set(l, &format!("{q}.fc{}", i + 1));
        }
    }
    agent.qf1_target = agent.qf1.clone();
    agent.qf2_target = agent.qf2.clone();
    let rows = |k: &str, t: usize, width: usize| -> Vec<f32> {
        f32s(&g[k])[t * b * width..(t + 1) * b * width].to_vec()
    };
    let mut worst = 0.0f64;
    for t in 0..steps {
        let mut draws = std::collections::VecDeque::new();
        draws.push_back(rows("noise.eps_next", t, ac));
        if t % 2 == 0 {
            let (pi, al) = (f32s(&g["noise.eps_pi"]), f32s(&g["noise.eps_alpha"]));
            for k in 0..2 {
                let at = (t * 2 + k) * b * ac;
                draws.push_back(pi[at..at + b * ac].to_vec());
                draws.push_back(al[at..at + b * ac].to_vec());
            }
        }
        let (obs, next_obs, actions) = (
            rows("batch.obs", t, ob),
            rows("batch.next_obs", t, ob),
            rows("batch.actions", t, ac),
        );
        let (rewards, terminations) = (
            rows("batch.rewards", t, 1),
            rows("batch.terminations", t, 1),
        );
        let batch = Minibatch {
            rows: b,
            obs: &obs,
            next_obs: &next_obs,
            actions: &actions,
            rewards: &rewards,
            terminations: &terminations,
        };
        let mut noise = Recorded(draws);
        let losses = agent.update(&cfg, t, &batch, &mut noise);
        assert!(noise.0.is_empty(), "every recorded draw used");
        let close = |what: String, got: f64, want: f64, worst: &mut f64| {
            let rel = (got - want).abs() / want.abs().max(1e-3);
            *worst = worst.max(rel);
            assert!(rel < 1e-5, "step {t} {what}: mjil {got}, PyTorch {want}");
        };
        close(
            "qf1_loss".into(),
            losses.qf1_loss,
            g[&format!("step{t}.qf1_loss")].data[0],
            &mut worst,
        );
        close(
            "qf2_loss".into(),
            losses.qf2_loss,
            g[&format!("step{t}.qf2_loss")].data[0],
            &mut worst,
        );
        close(
            "alpha".into(),
            agent.alpha as f64,
            g[&format!("step{t}.alpha")].data[0],
            &mut worst,
        );
        if t % 2 == 0 {
            let want = g[&format!("step{t}.actor_loss")].data[1];
            close(
                "actor_loss".into(),
                losses.actor_loss.unwrap(),
                want,
                &mut worst,
            );
        }
        for (name, got) in named(&agent) {
            let want = &g[&format!("step{t}.{name}")].data;
            assert_eq!(got.len(), want.len(), "{name}");
            for (i, (&x, &y)) in got.iter().zip(want).enumerate() {
                close(format!("{name}[{i}]"), x as f64, y, &mut worst);
            }
        }
    }
    eprintln!("worst relative difference from PyTorch over {steps} updates: {worst:.2e}");
}

/// A short run at CleanRL's sizes (tests/golden/sac_run.json's arguments: 200 updates of
/// 256-256 networks at batch 256) writes the golden's every metrics cell, as the CPU it names
/// wrote them (scripts/make_golden_sac_run). faer takes AVX-512 kernels for training's products
/// on AVX-512 CPUs and AVX2 ones elsewhere; this pins that they give the same bits, so a seed
/// trains to the same policy on either. Without AVX2 and FMA faer's scalar kernels round
/// otherwise: skipped there, said.
#[test]
fn a_short_run_trains_to_the_golden_bits_on_any_cpu_with_avx2() {
    #[cfg(target_arch = "x86_64")]
    let simd = is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    let simd = false;
    if !simd {
        crate::common::skipped("this CPU has no AVX2 and FMA: faer's scalar kernels");
        return;
    }
    let path = crate::common::root().join("tests/golden/sac_run.json");
    let golden: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let strings = |v: &serde_json::Value| -> Vec<String> {
        v.as_array()
            .expect("an array")
            .iter()
            .map(|s| s.as_str().expect("a string").to_string())
            .collect()
    };
    let out = crate::common::tempdir();
    let o = std::process::Command::new(crate::common::mjil_bin())
        .arg("sac")
        .args(strings(&golden["args"]))
        .arg("--output_dir")
        .arg(out.path())
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .expect("start mjil sac");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = crate::common::only_logdir(out.path());
    let mut reader = csv::Reader::from_path(run.join("metrics.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    let want_rows = golden["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), want_rows.len(), "rows");
    let made_on = golden["made_on"].as_str().unwrap_or("?");
    for (i, (row, want)) in rows.iter().zip(want_rows).enumerate() {
        for (name, want) in strings(&golden["columns"]).iter().zip(strings(want)) {
            let c = header.iter().position(|h| h == name).expect(name);
            assert_eq!(
                row[c], want,
                "row {i}, {name}: this CPU wrote {}, the golden (made on {made_on}) {want}",
                &row[c]
            );
        }
    }
}
