//! `mjil bench iq_update` and `dac_update`: one update of an imitation learner on Hopper-v4's
//! sizes (11 observations, 3 actions, 256-256 networks), timed on the current thread pool on a
//! fixed random batch with fresh draws each update: the figures `./scripts/bench il` sets
//! beside the PyTorch ports of the same updates. IQ-Learn's at the authors' MuJoCo sizes (256
//! policy and 256 expert rows), for each loss; DAC's the discriminator's step (256 policy and
//! 256 expert rows, its 256-256 tanh net) and SAC's update under the absorbing rules (256 rows,
//! CleanRL's settings).
use std::time::Instant;

use anyhow::Result;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::bench::BenchArgs;
use crate::lfd::discriminator::Discriminator;
use crate::lfd::iq_update::{IqAgent, IqLoss, IqSettings};
use crate::rl::SacConfig;
use crate::rl::update::{Agent, Minibatch, RngNoise};

const OBS: usize = 11;
const ACT: usize = 3;
const HIDDEN: usize = 256;
const BATCH: usize = 256;

fn uniform(n: usize, rng: &mut Pcg64) -> Vec<f32> {
    (0..n).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect()
}

/// Seconds per update with `loss`, over `updates` updates after 20 of warm-up.
fn time_update(loss: IqLoss, updates: usize) -> f64 {
    let mut rng = Pcg64::seed_from_u64(0);
    let (low, high) = ([-1.0; ACT], [1.0; ACT]);
    let mut agent = IqAgent::new(OBS, &low, &high, HIDDEN, 1e-2, 3e-5, 3e-4, &mut rng);
    let rows = 2 * BATCH;
    let (obs, next_obs) = (uniform(rows * OBS, &mut rng), uniform(rows * OBS, &mut rng));
    let actions = uniform(rows * ACT, &mut rng);
    let (rewards, terminations) = (vec![0.0; rows], vec![0.0; rows]);
    let batch = Minibatch {
        rows,
        obs: &obs,
        next_obs: &next_obs,
        actions: &actions,
        rewards: &rewards,
        terminations: &terminations,
    };
    let settings = IqSettings {
        gamma: 0.99,
        tau: 0.005,
        loss,
        method_alpha: 0.5,
        regularize: true,
    };
    let mut noise_rng = Pcg64::seed_from_u64(1);
    for _ in 0..20 {
        agent.update(&settings, &batch, BATCH, &mut RngNoise(&mut noise_rng));
    }
    let start = Instant::now();
    for _ in 0..updates {
        agent.update(&settings, &batch, BATCH, &mut RngNoise(&mut noise_rng));
    }
    start.elapsed().as_secs_f64() / updates as f64
}

pub fn iq_update(args: &BenchArgs) -> Result<()> {
    let v0 = time_update(IqLoss::V0, args.updates);
    let value = time_update(IqLoss::Value, args.updates);
    let threads = rayon::current_num_threads();
    if args.json {
        let out = serde_json::json!({"v0": v0, "value": value, "threads": threads});
        println!("{out}");
    } else {
        println!(
            "one IQ-Learn update on {threads} threads: loss v0 {:.2} ms, loss value {:.2} ms",
            v0 * 1e3,
            value * 1e3
        );
    }
    Ok(())
}

/// Seconds per DAC update (the discriminator's step, the batch's rewards, SAC's update), over
/// `updates` after 20 of warm-up; a tenth of the SAC batch's rows are absorbing.
fn time_dac(updates: usize) -> f64 {
    let mut rng = Pcg64::seed_from_u64(0);
    let given = serde_json::json!({"env_name": "Hopper-v4"});
    let cfg: SacConfig =
        crate::exp::setting::from_given(SacConfig::SETTINGS, given.as_object().expect("an object"))
            .expect("SAC's defaults");
    let (low, high) = ([-1.0; ACT], [1.0; ACT]);
    let mut agent = Agent::new_absorbing(&cfg, OBS, &low, &high, &mut rng);
    let width = OBS + 1 + ACT;
    let mut disc = Discriminator::new(width, HIDDEN, 1e-3, &mut rng);
    let rows = BATCH;
    let mut obs = uniform(rows * (OBS + 1), &mut rng);
    for (i, row) in obs.chunks_exact_mut(OBS + 1).enumerate() {
        let absorbing = i % 10 == 0;
        if absorbing {
            row.fill(0.0);
        }
        row[OBS] = absorbing as u8 as f32;
    }
    let next_obs = obs.clone();
    let actions = uniform(rows * ACT, &mut rng);
    let x: Vec<f32> = (0..rows)
        .flat_map(|i| {
            let o = &obs[i * (OBS + 1)..(i + 1) * (OBS + 1)];
            o.iter()
                .chain(&actions[i * ACT..(i + 1) * ACT])
                .copied()
                .collect::<Vec<_>>()
        })
        .collect();
    let (expert, mix) = (uniform(rows * width, &mut rng), uniform(rows, &mut rng));
    let terminations = vec![0.0; rows];
    let mut noise_rng = Pcg64::seed_from_u64(1);
    let mut logits = Vec::new();
    let mut step = |t: usize| {
        disc.update(&expert, &x, rows, &mix, 10.0);
        disc.logits(&x, rows, &mut logits);
        let batch = Minibatch {
            rows,
            obs: &obs,
            next_obs: &next_obs,
            actions: &actions,
            rewards: &logits,
            terminations: &terminations,
        };
        agent.update(&cfg, t, &batch, &mut RngNoise(&mut noise_rng));
    };
    for t in 0..20 {
        step(t);
    }
    let start = Instant::now();
    for t in 20..20 + updates {
        step(t);
    }
    start.elapsed().as_secs_f64() / updates as f64
}

pub fn dac_update(args: &BenchArgs) -> Result<()> {
    let dac = time_dac(args.updates);
    let threads = rayon::current_num_threads();
    if args.json {
        println!("{}", serde_json::json!({"dac": dac, "threads": threads}));
    } else {
        println!("one DAC update on {threads} threads: {:.2} ms", dac * 1e3);
    }
    Ok(())
}
