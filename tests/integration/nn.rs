//! The faer MLP: gradients against finite differences, training against PyTorch's losses
//! (tests/golden/nn_adam.npz, written by scripts/make_golden_nn.py with torch 2.15.0),
//! initialization, files, and no allocation in a steady-state train step.
use std::collections::BTreeMap;

use mjil::nn::{Adam, Dropout, Linear, Loss, Mlp, Workspace, load_policy, save_policy};
use mjil::run::Policy;
use mjil_bindings::python::{NdArray, load_npz};
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::alloc::count_allocations;
use crate::common::{root, tempdir};

fn small_batch(ob: usize, ac: usize, n: usize) -> (Vec<f32>, Vec<f32>) {
    let obs = (0..n * ob)
        .map(|i| ((i * 7919 % 101) as f32 / 50.0) - 1.0)
        .collect();
    let act = (0..n * ac)
        .map(|i| ((i * 104729 % 97) as f32 / 48.0) - 1.0)
        .collect();
    (obs, act)
}

/// Central finite differences in f64-free f32 arithmetic on a tiny net, against backprop.
#[test]
fn gradients_match_finite_differences_for_every_loss() {
    for loss in [Loss::L1, Loss::Mse, Loss::Nll] {
        let mut rng = Pcg64::seed_from_u64(3);
        let mut mlp = Mlp::new(4, 3, 2, 5, &mut rng);
        mlp.logstd = vec![0.2, -0.3, 0.1];
        let (obs, act) = small_batch(4, 3, 6);
        let mut ws = Workspace::default();
        mlp.loss_and_backward(loss, &obs, &act, &mut ws);
        let analytic = mlp.clone();
        let eps = 1e-2f32;
        let check = |get: &dyn Fn(&mut Mlp) -> &mut f32, grad: f32, what: &str| {
            let mut plus = analytic.clone();
            *get(&mut plus) += eps;
            let lp = plus.loss_and_backward(loss, &obs, &act, &mut Workspace::default());
            let mut minus = analytic.clone();
            *get(&mut minus) -= eps;
            let lm = minus.loss_and_backward(loss, &obs, &act, &mut Workspace::default());
            let fd = (lp - lm) / (2.0 * eps);
            assert!(
                (fd - grad).abs() <= 2e-3 + 2e-2 * grad.abs(),
                "{loss:?} {what}: finite difference {fd} vs backprop {grad}"
            );
        };
        for l in 0..analytic.layers.len() {
            for k in [0, 3, analytic.layers[l].weight.len() - 1] {
                let g = analytic.layers[l].grad_weight[k];
                check(
                    &move |m: &mut Mlp| &mut m.layers[l].weight[k],
                    g,
                    &format!("layer {l} weight {k}"),
                );
            }
            let g = analytic.layers[l].grad_bias[1];
            check(
                &move |m: &mut Mlp| &mut m.layers[l].bias[1],
                g,
                &format!("layer {l} bias 1"),
            );
        }
        if loss == Loss::Nll {
            for j in 0..3 {
                let g = analytic.grad_logstd[j];
                check(
                    &move |m: &mut Mlp| &mut m.logstd[j],
                    g,
                    &format!("logstd {j}"),
                );
            }
        }
    }
}

fn golden() -> BTreeMap<String, NdArray> {
    load_npz(&root().join("tests/golden/nn_adam.npz"))
        .unwrap()
        .into_iter()
        .collect()
}

fn f32s(a: &NdArray) -> Vec<f32> {
    a.data.iter().map(|&x| x as f32).collect()
}

/// CS285's policy at the golden file's initial weights (27 -> 2x64 tanh -> 8).
fn golden_mlp(g: &BTreeMap<String, NdArray>) -> Mlp {
    let layer = |i: usize| {
        let w = &g[&format!("init_{i}_weight")];
        Linear::from_parts(
            w.shape[1],
            w.shape[0],
            f32s(w),
            f32s(&g[&format!("init_{i}_bias")]),
        )
    };
    Mlp {
        ob_dim: 27,
        ac_dim: 8,
        n_layers: 2,
        size: 64,
        layers: vec![layer(0), layer(2), layer(4)],
        logstd: vec![0.0; 8],
        grad_logstd: vec![0.0; 8],
    }
}

#[test]
fn adam_training_matches_pytorch_for_l1_mse_and_nll() {
    let g = golden();
    let base = golden_mlp(&g);
    let (obs_pool, act_pool) = (f32s(&g["obs_pool"]), f32s(&g["act_pool"]));
    for (name, loss, wd) in [
        ("l1", Loss::L1, 0.0),
        ("mse", Loss::Mse, 0.0),
        ("nll", Loss::Nll, 0.0),
        ("l1_wd", Loss::L1, 1e-4),
    ] {
        let want = &g[&format!("losses_{name}")].data;
        let mut mlp = base.clone();
        let mut adam = Adam::new(g["lr"].data[0]);
        adam.weight_decay = wd;
        let mut ws = Workspace::default();
        let (mut obs, mut act) = (Vec::new(), Vec::new());
        let mut worst = 0.0f64;
        for (t, &expected) in want.iter().enumerate() {
            obs.clear();
            act.clear();
            for i in 0..100 {
                let r = (37 * t + 13 * i) % 1000;
                obs.extend_from_slice(&obs_pool[r * 27..(r + 1) * 27]);
                act.extend_from_slice(&act_pool[r * 8..(r + 1) * 8]);
            }
            let got = mlp.train_step(loss, &obs, &act, &mut ws, &mut adam) as f64;
            let rel = ((got - expected) / expected).abs();
            worst = worst.max(rel);
            // The README's claim: within 2e-7 relative, under two float32 ulps (1.6e-7 measured).
            assert!(
                rel < 2e-7,
                "{name} step {t}: loss {got} vs torch {expected} (rel {rel:e})"
            );
        }
        eprintln!("{name}: 100 steps, worst relative loss difference to torch {worst:e}");
        let logstd: Vec<f64> = mlp.logstd.iter().map(|&x| x as f64).collect();
        for (a, b) in logstd.iter().zip(&g[&format!("final_logstd_{name}")].data) {
            assert!(
                (a - b).abs() <= 2e-7 * b.abs().max(1.0),
                "{name}: final logstd {a} vs torch {b}"
            );
        }
    }
}

#[test]
fn dropout_training_matches_pytorch_on_the_same_masks() {
    // scripts/make_golden_nn.py checks that torch's training-mode dropout is
    // x * bernoulli(1 - p) / (1 - p), then trains CS285's policy with stored masks.
    let g = golden();
    let mut mlp = golden_mlp(&g);
    let dropout = Dropout {
        p: g["dropout_p"].data[0] as f32,
    };
    let keep = &g["dropout_keep"];
    let [steps, layers, rows, units] = keep.shape[..] else {
        panic!("dropout_keep shape {:?}", keep.shape)
    };
    let (obs_pool, act_pool) = (f32s(&g["obs_pool"]), f32s(&g["act_pool"]));
    let want = &g["losses_l1_dropout"].data;
    assert_eq!(want.len(), steps);
    let mut adam = Adam::new(g["lr"].data[0]);
    let mut ws = Workspace::default();
    let (mut obs, mut act) = (Vec::new(), Vec::new());
    let mut plain = mlp.clone();
    let mut plain_adam = Adam::new(g["lr"].data[0]);
    let mut plain_ws = Workspace::default();
    for (t, &expected) in want.iter().enumerate() {
        obs.clear();
        act.clear();
        for i in 0..rows {
            let r = (37 * t + 13 * i) % 1000;
            obs.extend_from_slice(&obs_pool[r * 27..(r + 1) * 27]);
            act.extend_from_slice(&act_pool[r * 8..(r + 1) * 8]);
        }
        let noise: Vec<Vec<f32>> = (0..layers)
            .map(|l| {
                let at = (t * layers + l) * rows * units;
                keep.data[at..at + rows * units]
                    .iter()
                    .map(|&k| k as f32 * dropout.scale())
                    .collect()
            })
            .collect();
        let got =
            mlp.train_step_with(Loss::L1, &obs, &act, Some(&noise), &mut ws, &mut adam) as f64;
        let rel = ((got - expected) / expected).abs();
        assert!(
            rel < 2e-7,
            "step {t}: loss {got} vs torch {expected} (rel {rel:e})"
        );
        let without = plain.train_step(Loss::L1, &obs, &act, &mut plain_ws, &mut plain_adam);
        if t > 0 {
            assert_ne!(without as f64, got, "step {t}: dropout changed nothing");
        }
    }
    let w = &g["final_weight_l1_dropout"].data;
    let ours = &mlp.layers[2].weight;
    let worst = ours
        .iter()
        .zip(w)
        .map(|(&a, &b)| (a as f64 - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-5,
        "final output weights differ from torch's by {worst:e}"
    );
    // The drawn masks keep about 1 − p of the values.
    let mut rng = <rand_pcg::Pcg64 as rand::SeedableRng>::seed_from_u64(1);
    let mut drawn = Vec::new();
    dropout.draw_noise(&mut rng, 2, 100_000, &mut drawn);
    for n in &drawn {
        let kept = n.iter().filter(|&&x| x != 0.0).count() as f64 / n.len() as f64;
        assert!((kept - 0.8).abs() < 0.01, "kept share {kept}");
        assert!(n.iter().all(|&x| x == 0.0 || x == dropout.scale()));
    }
}

#[test]
fn bias_gradient_sums_add_in_torchs_order() {
    // L1's ±1/n gradients make the summation order visible (see nn::linear::column_sums).
    let g = golden();
    for c in [2usize, 3, 4, 6, 8, 12, 17, 64, 80] {
        let input = f32s(&g[&format!("sum_in_{c}")]);
        let want = f32s(&g[&format!("sum_out_{c}")]);
        let rows = input.len() / c;
        let mut got = vec![0.0; c];
        mjil::nn::linear::column_sums(
            faer::MatRef::from_row_major_slice(&input, rows, c),
            &mut got,
        );
        assert_eq!(got, want, "{c} columns");
    }
}

#[test]
fn initialization_is_torchs_uniform_bound() {
    let mut rng = Pcg64::seed_from_u64(1);
    let mlp = Mlp::new(27, 8, 2, 64, &mut rng);
    for layer in &mlp.layers {
        let bound = 1.0 / (layer.in_dim as f32).sqrt();
        let all: Vec<f32> = layer.weight.iter().chain(&layer.bias).cloned().collect();
        assert!(all.iter().all(|w| w.abs() <= bound));
        let var = all.iter().map(|w| (w * w) as f64).sum::<f64>() / all.len() as f64;
        let want = (bound * bound) as f64 / 3.0;
        assert!((var / want - 1.0).abs() < 0.15, "variance {var} vs {want}");
    }
    assert_eq!(mlp.logstd, vec![0.0; 8]);
    assert_eq!(
        mlp.num_params(),
        27 * 64 + 64 + 64 * 64 + 64 + 64 * 8 + 8 + 8
    );
    let mut again = Pcg64::seed_from_u64(1);
    assert_eq!(
        Mlp::new(27, 8, 2, 64, &mut again),
        mlp,
        "same seed, same weights"
    );
}

#[test]
fn saved_policies_load_and_predict_identically() {
    let mut rng = Pcg64::seed_from_u64(5);
    let mut mlp = Mlp::new(11, 3, 2, 32, &mut rng);
    mlp.logstd = vec![0.5, -0.25, 0.125];
    let dir = tempdir();
    let path = dir.path().join("policy_itr_0.safetensors");
    save_policy(&path, &mlp, Loss::Nll, 1).unwrap();
    let back = load_policy(&path, Some((11, 3, "Hopper-v4"))).unwrap();
    assert_eq!(back.loss, Loss::Nll);
    assert_eq!(back.mlp, mlp);
    let obs: Vec<f64> = (0..11 * 4).map(|i| i as f64 / 10.0).collect();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    mlp.act_batch(&obs, 11, &mut a);
    back.mlp.act_batch(&obs, 11, &mut b);
    assert_eq!(a, b);
    let err = load_policy(&path, Some((27, 8, "Ant-v4")))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("observation width is 11") && err.contains("Ant-v4 expects 27"),
        "{err}"
    );
    // Identical tensors, identical bytes (the metadata's keys are sorted), and the file mode
    // of the other outputs (the umask's).
    let first = std::fs::read(&path).unwrap();
    for _ in 0..8 {
        save_policy(&path, &mlp, Loss::Nll, 1).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), first);
    }
    let other = dir.path().join("params.json");
    mjil::outputs::write_atomic(&other, b"{}").unwrap();
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode();
    assert_eq!(mode(&path), mode(&other));
    std::fs::write(dir.path().join("junk.safetensors"), b"junk").unwrap();
    let err = load_policy(&dir.path().join("junk.safetensors"), None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("junk.safetensors"), "{err}");
}

#[test]
fn a_steady_state_train_step_allocates_nothing() {
    let mut rng = Pcg64::seed_from_u64(2);
    let mut mlp = Mlp::new(27, 8, 2, 64, &mut rng);
    let (obs, act) = small_batch(27, 8, 100);
    let mut ws = Workspace::default();
    let mut adam = Adam::new(5e-3);
    for loss in [Loss::L1, Loss::Mse, Loss::Nll] {
        mlp.train_step(loss, &obs, &act, &mut ws, &mut adam); // warm-up sizes the workspace
        let (n, _) = count_allocations(|| {
            for _ in 0..10 {
                mlp.train_step(loss, &obs, &act, &mut ws, &mut adam);
            }
        });
        assert_eq!(n, 0, "{loss:?}: {n} allocations in 10 steady-state steps");
    }
}
