//! IQ-Learn's update against the authors' in PyTorch: tests/golden/iq_update.npz holds three
//! steps of each of its MuJoCo losses (`v0`, `value`, both with the χ² regularizer) from fixed
//! weights, batches and draws, and mjil's update, fed the same, matches every parameter, the
//! losses and the recovered reward.
use crate::golden::{Recorded, f32s};
use mjil::lfd::iq_update::{IqAgent, IqLoss, IqSettings};
use mjil::rl::update::Minibatch;

/// The golden file's arrays (tests/golden/iq_update.npz, written by scripts/make_golden_iq.py
/// with torch 2.15.0: train_iq.py's `iq_update` with iq.py's `iq_loss`).
fn golden() -> std::collections::BTreeMap<String, mjil_bindings::python::NdArray> {
    crate::golden::load("iq_update.npz")
}

fn named(agent: &IqAgent) -> Vec<(String, Vec<f32>)> {
    let a = &agent.actor;
    let mut out = Vec::new();
    for (n, l) in [
        ("fc1", &a.trunk.layers[0]),
        ("fc2", &a.trunk.layers[1]),
        ("fc_mean", &a.mean),
        ("fc_logstd", &a.log_std),
    ] {
        out.push((format!("actor.{n}.weight"), l.weight.clone()));
        out.push((format!("actor.{n}.bias"), l.bias.clone()));
    }
    for (q, net) in [
        ("critic", &agent.critic),
        ("critic_target", &agent.critic_target),
    ] {
        for (i, l) in net.net.layers.iter().enumerate() {
            out.push((format!("{q}.fc{}.weight", i + 1), l.weight.clone()));
            out.push((format!("{q}.fc{}.bias", i + 1), l.bias.clone()));
        }
    }
    out
}

fn check_loss(kind: &str, loss: IqLoss) {
    let g = golden();
    let (ob, ac, h, b, steps) = (8, 3, 32, 8, 3);
    let n = 2 * b;
    let key = |k: &str| format!("{kind}.{k}");
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(0);
    let mut agent = IqAgent::new(ob, &[-1.0; 3], &[1.0; 3], h, 1e-2, 3e-5, 3e-4, &mut rng);
    let set = |l: &mut mjil::nn::Linear, name: &str| {
        l.weight = f32s(&g[&key(&format!("init.{name}.weight"))]);
        l.bias = f32s(&g[&key(&format!("init.{name}.bias"))]);
    };
    set(&mut agent.actor.trunk.layers[0], "actor.fc1");
    set(&mut agent.actor.trunk.layers[1], "actor.fc2");
    set(&mut agent.actor.mean, "actor.fc_mean");
    set(&mut agent.actor.log_std, "actor.fc_logstd");
    agent.actor.action_scale = vec![2.0, 0.5, 1.0];
    agent.actor.action_bias = vec![0.0, 0.1, -0.25];
    for (i, l) in agent.critic.net.layers.iter_mut().enumerate() {
        set(l, &format!("critic.fc{}", i + 1));
    }
    agent.critic_target = agent.critic.clone();
    let settings = IqSettings {
        gamma: 0.99,
        tau: 0.005,
        loss,
        method_alpha: 0.5,
        regularize: true,
    };
    let rows = |k: &str, t: usize, r: usize, width: usize| -> Vec<f32> {
        f32s(&g[&key(k)])[t * r * width..(t + 1) * r * width].to_vec()
    };
    let mut worst = 0.0f64;
    for t in 0..steps {
        let mut draws = std::collections::VecDeque::new();
        if loss == IqLoss::Value {
            draws.push_back(rows("noise.eps_v", t, n, ac));
        }
        draws.push_back(rows("noise.eps_next", t, n, ac));
        if loss == IqLoss::V0 {
            draws.push_back(rows("noise.eps_v0", t, b, ac));
        }
        draws.push_back(rows("noise.eps_pi", t, n, ac));
        let (obs, next_obs, actions) = (
            rows("batch.obs", t, n, ob),
            rows("batch.next_obs", t, n, ob),
            rows("batch.actions", t, n, ac),
        );
        let terminations = rows("batch.terminations", t, n, 1);
        let rewards = vec![0.0; n];
        let batch = Minibatch {
            rows: n,
            obs: &obs,
            next_obs: &next_obs,
            actions: &actions,
            rewards: &rewards,
            terminations: &terminations,
        };
        let mut noise = Recorded(draws);
        let l = agent.update(&settings, &batch, b, &mut noise);
        assert!(noise.0.is_empty(), "every recorded draw used");
        let mut close = |what: String, got: f64, want: f64| {
            let rel = (got - want).abs() / want.abs().max(1e-3);
            worst = worst.max(rel);
            assert!(
                rel < 1e-5,
                "{kind} step {t} {what}: mjil {got}, PyTorch {want}"
            );
        };
        let one = |k: &str| g[&key(&format!("step{t}.{k}"))].data[0];
        close("softq_loss".into(), l.softq_loss, one("softq_loss"));
        let second = l.value_loss.or(l.v0_loss).expect("the second term");
        close("second_loss".into(), second, one("second_loss"));
        close(
            "regularize_loss".into(),
            l.regularize_loss.unwrap(),
            one("regularize_loss"),
        );
        close("total_loss".into(), l.total_loss, one("total_loss"));
        close("actor_loss".into(), l.actor_loss, one("actor_loss"));
        let want = &g[&key(&format!("step{t}.recovered_reward"))].data;
        for (i, (&x, &y)) in l.recovered_reward.iter().zip(want).enumerate() {
            close(format!("recovered_reward[{i}]"), x as f64, y);
        }
        for (name, got) in named(&agent) {
            let want = &g[&key(&format!("step{t}.{name}"))].data;
            assert_eq!(got.len(), want.len(), "{name}");
            for (i, (&x, &y)) in got.iter().zip(want).enumerate() {
                close(format!("{name}[{i}]"), x as f64, y);
            }
        }
    }
    eprintln!("{kind}: worst relative difference from PyTorch over {steps} updates: {worst:.2e}");
}

#[test]
fn iq_learn_v0_updates_match_the_authors_pytorch_update() {
    check_loss("v0", IqLoss::V0);
}

#[test]
fn iq_learn_value_updates_match_the_authors_pytorch_update() {
    check_loss("value", IqLoss::Value);
}
