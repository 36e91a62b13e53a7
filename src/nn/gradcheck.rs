//! Finite-difference gradient checking shared by the tests of every network built on
//! [`crate::nn::Mlp`] (layers, the MLP, the full actor and critic, the ensemble critic).

use super::mlp::Mlp;
use super::Activation;
use crate::rng::Rng;

fn loss_and_pattern(
    net: &mut Mlp,
    x: &[f32],
    e: &[f32],
    c: &[f32],
    batch: usize,
) -> (f64, Vec<bool>) {
    let out = net.forward(x, e, batch).unwrap();
    let l = out.iter().zip(c).map(|(&a, &b)| a as f64 * b as f64).sum();
    let mut pattern = Vec::new();
    for layer in (0..net.layer_count()).map(|l| net.layer(l)) {
        if layer.activation() == Activation::Relu {
            pattern.extend(layer.output(batch).iter().map(|&v| v > 0.0));
        }
    }
    (l, pattern)
}

/// Checks `net`'s parameter gradients (every `stride`-th parameter) and extra-input
/// gradients against central differences (step `h`) of L = Σ c ⊙ output. Coordinates whose ±h
/// perturbation flips a ReLU are skipped (the loss is not differentiable across the kink);
/// at most 5% may be skipped.
pub(crate) fn check(net: &mut Mlp, batch: usize, stride: usize, seed: u64, h: f32) {
    let mut rng = Rng::new(seed);
    let x: Vec<f32> = (0..batch * net.input_dim())
        .map(|_| rng.uniform_f32(-1.0, 1.0))
        .collect();
    let mut e: Vec<f32> = (0..batch * net.extra_dim())
        .map(|_| rng.uniform_f32(-1.0, 1.0))
        .collect();
    let c: Vec<f32> = (0..batch * net.output_dim())
        .map(|_| rng.uniform_f32(-1.0, 1.0))
        .collect();
    let (_, base) = loss_and_pattern(net, &x, &e, &c, batch);
    net.zero_grads();
    net.backward_params(&c, batch).unwrap();
    let g = net.grads().to_vec();
    let mut ge = Vec::new();
    if net.extra_dim() > 0 {
        ge = net.backward_extra(&c, batch).unwrap().to_vec();
        assert_eq!(
            net.grads(),
            &g[..],
            "extra-only pass touched parameter gradients"
        );
    }
    let (mut checked, mut skipped) = (0usize, 0usize);
    let mut compare =
        |what: &str, i: usize, lp: (f64, Vec<bool>), lm: (f64, Vec<bool>), analytic: f32| {
            if lp.1 != base || lm.1 != base {
                skipped += 1;
                return;
            }
            checked += 1;
            let num = (lp.0 - lm.0) / (2.0 * h as f64);
            let a = analytic as f64;
            assert!(
                (num - a).abs() < 1e-3 + 2e-2 * num.abs().max(a.abs()),
                "{what} {i}: numeric {num} vs analytic {a}"
            );
        };
    for i in (0..net.param_count()).step_by(stride) {
        let orig = net.params_mut()[i];
        net.params_mut()[i] = orig + h;
        let lp = loss_and_pattern(net, &x, &e, &c, batch);
        net.params_mut()[i] = orig - h;
        let lm = loss_and_pattern(net, &x, &e, &c, batch);
        net.params_mut()[i] = orig;
        compare("param", i, lp, lm, g[i]);
    }
    for i in 0..e.len() {
        let orig = e[i];
        e[i] = orig + h;
        let lp = loss_and_pattern(net, &x, &e, &c, batch);
        e[i] = orig - h;
        let lm = loss_and_pattern(net, &x, &e, &c, batch);
        e[i] = orig;
        compare("extra input", i, lp, lm, ge[i]);
    }
    assert!(checked > 0);
    assert!(
        skipped * 20 <= checked + skipped,
        "{skipped} of {} coordinates skipped",
        checked + skipped
    );
}
