//! DAC's update against a PyTorch one: tests/golden/dac_update.npz holds four global steps of
//! each of DAC's rewards (airl, gail) — the discriminator's step with its gradient penalty,
//! then SAC's update with the absorbing-state rules on the updated discriminator's reward —
//! from fixed weights, batches and draws, and mjil's, fed the same, matches every parameter,
//! α, the rewards and the losses.
use crate::golden::{Recorded, f32s};
use mjil::lfd::dac::GailLoss;
use mjil::lfd::discriminator::Discriminator;
use mjil::rl::SacConfig;
use mjil::rl::update::{Agent, Minibatch};

/// The golden file's arrays (tests/golden/dac_update.npz, written by scripts/make_golden_dac.py
/// with torch 2.15.0: gail.py's discriminator step and ddpg_td3.py's absorbing rules on
/// CleanRL's SAC update).
fn golden() -> std::collections::BTreeMap<String, mjil_bindings::python::NdArray> {
    crate::golden::load("dac_update.npz")
}

/// Every parameter tensor by the golden file's names.
fn named(agent: &Agent, disc: &Discriminator) -> Vec<(String, Vec<f32>)> {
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
    for (i, l) in disc.layers.iter().enumerate() {
        out.push((format!("disc.fc{}.weight", i + 1), l.weight.clone()));
        out.push((format!("disc.fc{}.bias", i + 1), l.bias.clone()));
    }
    out
}

/// Agent and discriminator at the golden file's initial weights.
fn start(
    g: &std::collections::BTreeMap<String, mjil_bindings::python::NdArray>,
    kind: &str,
) -> (SacConfig, Agent, Discriminator) {
    let (ob, h, dh) = (8, 32, 16);
    let given = serde_json::json!({"env_name": "Hopper-v4", "hidden_size": h, "batch_size": 16});
    let cfg: SacConfig =
        mjil::exp::setting::from_given(SacConfig::SETTINGS, given.as_object().unwrap()).unwrap();
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(0);
    let mut agent = Agent::new_absorbing(&cfg, ob, &[-1.0; 3], &[1.0; 3], &mut rng);
    let mut disc = Discriminator::new(ob + 1 + 3, dh, 1e-3, &mut rng);
    let set = |l: &mut mjil::nn::Linear, name: &str| {
        l.weight = f32s(&g[&format!("{kind}.init.{name}.weight")]);
        l.bias = f32s(&g[&format!("{kind}.init.{name}.bias")]);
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
    for (i, l) in disc.layers.iter_mut().enumerate() {
        set(l, &format!("disc.fc{}", i + 1));
    }
    (cfg, agent, disc)
}

fn check(kind: &str, loss: GailLoss) {
    let g = golden();
    let (ob, ac, b, steps) = (8, 3, 16, 4);
    let (cfg, mut agent, mut disc) = start(&g, kind);
    let mut worst = 0.0f64;
    let mut absorbing_rows = 0;
    for t in 0..steps {
        let key = |k: &str| format!("{kind}.step{t}.{k}");
        let arr = |k: &str| f32s(&g[&key(k)]);
        let one = |k: &str| g[&key(k)].data[0];
        let mut close = |what: String, got: f64, want: f64| {
            // Relative to the value, or to 1e-3 where it is smaller; a reward is a logit, a
            // sum of O(1) terms, so near zero its rounding is theirs: relative to 1.
            let floor = if what.starts_with("rewards") {
                1.0
            } else {
                1e-3
            };
            let rel = (got - want).abs() / want.abs().max(floor);
            worst = worst.max(rel);
            assert!(
                rel < 1e-5,
                "{kind} step {t} {what}: mjil {got}, PyTorch {want}"
            );
        };

        let d = disc.update(
            &arr("batch.disc_expert"),
            &arr("batch.disc_policy"),
            b,
            &arr("batch.mix"),
            10.0,
        );
        close("gan_loss".into(), d.gan_loss, one("gan_loss"));
        close("grad_penalty".into(), d.grad_penalty, one("grad_penalty"));
        close(
            "expert_output".into(),
            d.expert_output,
            one("expert_output"),
        );
        close(
            "policy_output".into(),
            d.policy_output,
            one("policy_output"),
        );
        let (obs, next_obs, actions) = (
            arr("batch.obs"),
            arr("batch.next_obs"),
            arr("batch.actions"),
        );
        let x: Vec<f32> = (0..b)
            .flat_map(|i| {
                let o = &obs[i * (ob + 1)..(i + 1) * (ob + 1)];
                o.iter()
                    .chain(&actions[i * ac..(i + 1) * ac])
                    .copied()
                    .collect::<Vec<_>>()
            })
            .collect();
        let mut logits = Vec::new();
        disc.logits(&x, b, &mut logits);
        let rewards: Vec<f32> = logits.iter().map(|&z| loss.reward(z)).collect();
        for (i, (&r, &want)) in rewards.iter().zip(&g[&key("rewards")].data).enumerate() {
            close(format!("rewards[{i}]"), r as f64, want);
        }
        let n_valid = one("n_valid") as usize;
        absorbing_rows += b - n_valid;
        let mut draws = std::collections::VecDeque::new();
        draws.push_back(arr("noise.eps_next"));
        if t % 2 == 0 {
            let (pi, al) = (arr("noise.eps_pi"), arr("noise.eps_alpha"));
            for k in 0..2 {
                let at = k * b * ac;
                draws.push_back(pi[at..at + n_valid * ac].to_vec());
                draws.push_back(al[at..at + n_valid * ac].to_vec());
            }
        }
        let terminations = vec![0.0; b];
        let batch = Minibatch {
            rows: b,
            obs: &obs,
            next_obs: &next_obs,
            actions: &actions,
            rewards: &rewards,
            terminations: &terminations,
        };
        let mut noise = Recorded(draws);
        let l = agent.update(&cfg, t, &batch, &mut noise);
        assert!(noise.0.is_empty(), "every recorded draw used");
        close("qf1_loss".into(), l.qf1_loss, one("qf1_loss"));
        close("qf2_loss".into(), l.qf2_loss, one("qf2_loss"));
        if t % 2 == 0 {
            close(
                "actor_loss".into(),
                l.actor_loss.unwrap(),
                one("actor_loss"),
            );
            close(
                "alpha_loss".into(),
                l.alpha_loss.unwrap(),
                one("alpha_loss"),
            );
        }
        close("alpha".into(), agent.alpha as f64, one("alpha"));
        for (name, got) in named(&agent, &disc) {
            let want = &g[&key(&name)].data;
            assert_eq!(got.len(), want.len(), "{name}");
            for (i, (&x, &y)) in got.iter().zip(want).enumerate() {
                close(format!("{name}[{i}]"), x as f64, y);
            }
        }
    }
    // The batches exercised the absorbing rules: rows the actor skipped.
    assert!(
        absorbing_rows > 0,
        "no absorbing rows in the golden batches"
    );
    eprintln!("{kind}: worst relative difference from PyTorch over {steps} updates: {worst:.2e}");
}

#[test]
fn dac_airl_updates_match_the_pytorch_update() {
    check("airl", GailLoss::Airl);
}

#[test]
fn dac_gail_updates_match_the_pytorch_update() {
    check("gail", GailLoss::Gail);
}
