//! `mjil bench sac_update`: one SAC update at CleanRL's sizes on HalfCheetah-v4 (17
//! observations, 6 actions), timed whole on the current thread pool, and each of its matrix
//! products (`rl::products`) timed alone through faer on one thread, the layouts the update
//! gives them: what the update's arithmetic costs against what the rest of it costs.
use std::time::Instant;

use anyhow::Result;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use super::bench::BenchArgs;
use crate::rl::SacConfig;
use crate::rl::products::{Layout, Product, update_macs, update_products};
use crate::rl::update::{Agent, Minibatch, RngNoise};

const OBS: usize = 17;
const ACT: usize = 6;

fn uniform(n: usize, rng: &mut Pcg64) -> Vec<f32> {
    (0..n).map(|_| rng.random::<f32>() * 2.0 - 1.0).collect()
}

/// The best of 7 rounds of `f`'s seconds per call, each round long enough (about 20 ms) that
/// the clock's resolution does not count.
fn best_seconds(mut f: impl FnMut()) -> f64 {
    let start = Instant::now();
    f();
    let once = start.elapsed().as_secs_f64().max(1e-7);
    let reps = ((0.02 / once) as usize).clamp(1, 100_000);
    (0..7)
        .map(|_| {
            let start = Instant::now();
            (0..reps).for_each(|_| f());
            start.elapsed().as_secs_f64() / reps as f64
        })
        .fold(f64::INFINITY, f64::min)
}

/// Seconds for one of `p`, laid out as `nn/linear.rs` lays it out, on this thread.
fn time_product(p: &Product, rng: &mut Pcg64) -> f64 {
    let (m, n, k) = (p.m, p.n, p.k);
    let mut dst = vec![0.0f32; m * n];
    let (a, b) = (uniform(m * k, rng), uniform(k * n, rng));
    best_seconds(|| {
        let d = MatMut::from_row_major_slice_mut(&mut dst, m, n);
        match p.layout {
            // y[batch × out] += x[batch × in] · Wᵀ, W row-major [out × in].
            Layout::Forward => {
                let x = MatRef::from_row_major_slice(&a, m, k);
                let w = MatRef::from_row_major_slice(&b, n, k);
                matmul(d, Accum::Add, x, w.transpose(), 1.0, Par::Seq);
            }
            // dW[out × in] = dyᵀ · x, dy row-major [batch × out].
            Layout::GradWeight => {
                let dy = MatRef::from_row_major_slice(&a, k, m);
                let x = MatRef::from_row_major_slice(&b, k, n);
                matmul(d, Accum::Replace, dy.transpose(), x, 1.0, Par::Seq);
            }
            // dx[batch × in] = dy · W.
            Layout::GradInput => {
                let dy = MatRef::from_row_major_slice(&a, m, k);
                let w = MatRef::from_row_major_slice(&b, k, n);
                matmul(d, Accum::Replace, dy, w, 1.0, Par::Seq);
            }
        }
    })
}

/// Seconds per update of an agent at CleanRL's defaults on a fixed random batch, on the
/// current rayon pool (`RAYON_NUM_THREADS`), over `updates` updates after 20 of warm-up.
fn time_update(cfg: &SacConfig, updates: usize, rng: &mut Pcg64) -> Result<f64> {
    let rows = cfg.batch_size;
    let mut agent = Agent::new(cfg, OBS, &[-1.0; ACT], &[1.0; ACT], rng);
    let (obs, next_obs) = (uniform(rows * OBS, rng), uniform(rows * OBS, rng));
    let actions = uniform(rows * ACT, rng);
    let rewards = uniform(rows, rng);
    let terminations = vec![0.0; rows];
    let batch = Minibatch {
        rows,
        obs: &obs,
        next_obs: &next_obs,
        actions: &actions,
        rewards: &rewards,
        terminations: &terminations,
    };
    let mut noise_rng = Pcg64::seed_from_u64(1);
    let step0 = cfg.learning_starts + 1;
    for step in step0..step0 + 20 {
        agent.update(cfg, step, &batch, &mut RngNoise(&mut noise_rng));
    }
    let start = Instant::now();
    for step in step0 + 20..step0 + 20 + updates {
        agent.update(cfg, step, &batch, &mut RngNoise(&mut noise_rng));
    }
    Ok(start.elapsed().as_secs_f64() / updates as f64)
}

pub fn sac_update(args: &BenchArgs) -> Result<()> {
    let given = serde_json::json!({"env_name": "HalfCheetah-v4"});
    let cfg: SacConfig = crate::exp::setting::from_given(
        SacConfig::SETTINGS,
        given.as_object().expect("an object"),
    )?;
    let (h, b) = (cfg.hidden_size, cfg.batch_size);
    let mut rng = Pcg64::seed_from_u64(0);
    let products = update_products(OBS, ACT, h, b);
    let mut rows = Vec::new();
    let mut products_s = 0.0;
    for p in &products {
        let s = time_product(p, &mut rng);
        products_s += s * p.count as f64;
        let gflops = 2.0 * (p.m * p.n * p.k) as f64 / s / 1e9;
        rows.push(serde_json::json!({"product": p, "faer_us": s * 1e6, "faer_gflops": gflops}));
    }
    let update_s = time_update(&cfg, args.updates.next_multiple_of(2), &mut rng)?;
    let flop = 2.0 * update_macs(OBS, ACT, h, b) as f64;
    let threads = rayon::current_num_threads();
    if args.json {
        let out = serde_json::json!({
            "obs": OBS, "act": ACT, "hidden": h, "batch": b, "threads": threads,
            "gflop_per_step": flop / 1e9, "products": rows,
            "faer_products_us": products_s * 1e6, "update_us": update_s * 1e6,
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "{:<12} {:>5} {:>5} {:>5} {:>6} {:>10} {:>8}",
        "layout", "m", "n", "k", "count", "faer us", "GFLOP/s"
    );
    for (p, r) in products.iter().zip(&rows) {
        let layout = serde_json::to_value(p.layout)?;
        println!(
            "{:<12} {:>5} {:>5} {:>5} {:>6} {:>10.2} {:>8.1}",
            layout.as_str().unwrap_or("?"),
            p.m,
            p.n,
            p.k,
            p.count,
            r["faer_us"].as_f64().unwrap_or(0.0),
            r["faer_gflops"].as_f64().unwrap_or(0.0)
        );
    }
    println!(
        "products of one step on one thread: {:.0} us, {:.1} GFLOP/s; the whole update ({threads} \
         threads): {:.0} us, {:.1} GFLOP/s",
        products_s * 1e6,
        flop / products_s / 1e9,
        update_s * 1e6,
        flop / update_s / 1e9
    );
    Ok(())
}
