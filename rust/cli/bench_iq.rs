//! `mjil bench iq_update`: one IQ-Learn update at the authors' MuJoCo sizes on Hopper-v4 (11
//! observations, 3 actions, 256-256 networks, 256 policy and 256 expert rows), timed on the
//! current thread pool for each loss, on a fixed random batch with fresh draws each update:
//! the figure `./scripts/bench il` sets beside the PyTorch port of the same update.
use std::time::Instant;

use anyhow::Result;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::bench::BenchArgs;
use crate::lfd::iq_update::{IqAgent, IqLoss, IqSettings};
use crate::rl::update::{Minibatch, RngNoise};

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
