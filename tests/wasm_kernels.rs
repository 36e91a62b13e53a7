//! The simd128 matrix kernels against the semantics they implement (every term in order, a
//! term whose `A` is exactly zero skipped), run as wasm on node. The native tests hold the
//! x86 kernels to the same loop, so native and wasm products are bit-identical.
#![cfg(target_arch = "wasm32")]

use ensemble_racer::nn::matmul::{gemm_acc, gemm_tn_acc, transpose};
use ensemble_racer::rng::Rng;
use wasm_bindgen_test::wasm_bindgen_test;

/// `c += A·b` term by term; `A(i, p)` is `a[i·k + p]`, or `a[p·m + i]` when `ta`.
fn naive(ta: bool, m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    for i in 0..m {
        for j in 0..n {
            let mut s = c[i * n + j];
            for p in 0..k {
                let av = a[if ta { p * m + i } else { i * k + p }];
                if av != 0.0 {
                    s += av * b[p * n + j];
                }
            }
            c[i * n + j] = s;
        }
    }
}

#[wasm_bindgen_test]
fn simd128_products_are_bit_identical_to_the_term_by_term_loop() {
    let mut rng = Rng::new(21);
    let shapes = [
        (64, 7, 64),
        (64, 64, 64),
        (64, 64, 32),
        (64, 64, 2),
        (64, 32, 1),
        (74, 64, 64),
        (9, 17, 66),
        (13, 9, 10),
        (7, 130, 150),
        (5, 3, 3),
        (3, 70, 27),
        (70, 130, 4),
        (66, 70, 1),
        (37, 21, 3),
        (40, 9, 2),
        (11, 20, 5),
        (20, 33, 9),
    ];
    for &(m, k, n) in &shapes {
        for zeros in [0.0f32, 0.5, 1.0] {
            let a: Vec<f32> = (0..m * k)
                .map(|_| {
                    if rng.uniform_f32(0.0, 1.0) < zeros {
                        0.0
                    } else {
                        rng.uniform_f32(-1.0, 1.0)
                    }
                })
                .collect();
            // With every `A` zero, `b` is all NaN: a term not skipped would show as a NaN.
            let b: Vec<f32> = (0..k * n)
                .map(|_| {
                    if zeros == 1.0 {
                        f32::NAN
                    } else {
                        rng.uniform_f32(-1.0, 1.0)
                    }
                })
                .collect();
            let c0: Vec<f32> = (0..m * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            for ta in [false, true] {
                let mut want = c0.clone();
                naive(ta, m, k, n, &a, &b, &mut want);
                let mut got = c0.clone();
                if ta {
                    gemm_tn_acc(m, k, n, &a, &b, &mut got);
                } else {
                    gemm_acc(m, k, n, &a, &b, &mut got);
                }
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "ta={ta} {m}×{k}×{n} zeros={zeros}");
            }
        }
    }
}

#[wasm_bindgen_test]
fn simd128_transpose_swaps_the_indices() {
    let mut rng = Rng::new(22);
    for &(rows, cols) in &[
        (64, 64),
        (64, 32),
        (10, 64),
        (64, 2),
        (32, 1),
        (7, 9),
        (1, 5),
    ] {
        let src: Vec<f32> = (0..rows * cols)
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        let mut got = vec![f32::NAN; rows * cols];
        transpose(rows, cols, &src, &mut got);
        for i in 0..rows {
            for j in 0..cols {
                assert_eq!(
                    got[j * rows + i].to_bits(),
                    src[i * cols + j].to_bits(),
                    "{rows}×{cols} at ({i}, {j})"
                );
            }
        }
    }
}

#[wasm_bindgen_test]
fn simd128_finiteness_check_finds_every_nan_and_infinity() {
    use ensemble_racer::nn::{Activation, Mlp, MlpSpec};
    // 7·5 + 5 = 40 parameters, then 5·3 + 3 = 18: 58 in all, so two values sit past the
    // last group of four.
    let spec = MlpSpec {
        input_dim: 7,
        layers: vec![(5, Activation::Relu), (3, Activation::Identity)],
        extra: None,
    };
    let mut net = Mlp::new(&spec).unwrap();
    let len = net.params().len();
    assert_eq!(len, 58);
    net.params_mut().fill(f32::MAX);
    net.params_mut()[0] = -f32::MAX;
    net.params_mut()[1] = f32::MIN_POSITIVE / 2.0; // subnormal
    assert!(net.all_finite(), "the largest finite values are finite");
    for bad in [f32::NAN, -f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for at in [0, 3, 4, 29, len - 3, len - 2, len - 1] {
            let keep = net.params()[at];
            net.params_mut()[at] = bad;
            assert!(!net.all_finite(), "{bad} at {at} of {len} not found");
            net.params_mut()[at] = keep;
        }
    }
    assert!(net.all_finite());
}

#[wasm_bindgen_test]
fn simd128_adam_follows_the_scalar_rule_bit_for_bit() {
    use ensemble_racer::nn::Adam;
    // 23 parameters: five groups of four and a 3-value tail. The gradients sit on both sides of
    // the 1e-18 flush threshold, include subnormals, zeros of both signs, NaN and infinities, and
    // then stop, so the moments decay through the smallest-normal flush.
    let n = 23;
    let special = [
        1e-18,
        -1e-18,
        1.0000001e-18,
        9.999999e-19,
        f32::MIN_POSITIVE / 3.0,
        -0.0,
        0.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        3e-3,
        -7.5,
    ];
    let mut rng = Rng::new(23);
    // Every other parameter starts at 0, where steps far below a weight's rounding still show.
    let mut params: Vec<f32> = (0..n)
        .map(|i| {
            if i % 2 == 0 {
                0.0
            } else {
                rng.uniform_f32(-1.0, 1.0)
            }
        })
        .collect();
    let mut want = params.clone();
    let (mut m, mut v) = (vec![0.0f32; n], vec![0.0f32; n]);
    let (b1, b2, eps, lr) = (0.9f32, 0.999f32, 1e-8f32, 1e-3f32);
    let (mut b1t, mut b2t) = (1.0f32, 1.0f32);
    let mut opt = Adam::new(n, lr).unwrap();
    for step in 0..900 {
        let g: Vec<f32> = (0..n)
            .map(|i| match step {
                0..=2 => special[(i + step) % special.len()],
                // Odd parameters: ordinary gradients; even ones: tiny ones whose moments
                // later decay through the smallest normal number.
                3..=40 if i % 2 == 1 => rng.uniform_f32(-1.0, 1.0) * 1e-3,
                3..=40 => rng.uniform_f32(-1.0, 1.0) * 1e-17,
                _ => 0.0,
            })
            .collect();
        opt.step(&mut params, &g).unwrap();
        b1t *= b1;
        b2t *= b2;
        let (c1, c2) = (1.0 / (1.0 - b1t), 1.0 / (1.0 - b2t));
        let flush = |x: f32, tiny: f32| if x.abs() < tiny { 0.0 } else { x };
        for i in 0..n {
            let gi = flush(g[i], 1e-18);
            m[i] = flush(b1 * m[i] + (1.0 - b1) * gi, f32::MIN_POSITIVE);
            v[i] = flush(b2 * v[i] + (1.0 - b2) * gi * gi, f32::MIN_POSITIVE);
            want[i] -= lr * (m[i] * c1) / ((v[i] * c2).sqrt() + eps);
        }
        let (got_m, got_v) = opt.moments();
        for (what, got, exp) in [
            ("parameter", &params[..], &want[..]),
            ("m", got_m, &m[..]),
            ("v", got_v, &v[..]),
        ] {
            for i in 0..n {
                let (got, exp) = (got[i], exp[i]);
                assert!(
                    got.to_bits() == exp.to_bits() || (got.is_nan() && exp.is_nan()),
                    "step {step}, {what} {i}: {got} against {exp}"
                );
            }
        }
    }
    // Parameters that never met a NaN or an infinity are still finite numbers.
    assert!(want.iter().any(|w| w.is_finite()));
}

#[wasm_bindgen_test]
fn simd128_bias_gradient_adds_each_columns_rows_in_order() {
    use ensemble_racer::nn::{Activation, Dense};
    let mut rng = Rng::new(24);
    // Widths through every block size (6, 4, 2 and 1 vectors) and the 1–3-column tail.
    for &(in_dim, out_dim, batch) in &[
        (3, 64, 64),
        (2, 32, 64),
        (4, 10, 17),
        (1, 27, 5),
        (2, 3, 9),
        (5, 1, 64),
        (2, 41, 1),
    ] {
        let mut layer = Dense::new(in_dim, out_dim, Activation::Identity);
        let params: Vec<f32> = (0..layer.param_len())
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        let x: Vec<f32> = (0..batch * in_dim)
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        layer.forward(&params, &x, &[], batch).unwrap();
        // Gradients of mixed magnitude, so the sum's value depends on the order of its terms.
        let grad_out: Vec<f32> = (0..batch * out_dim)
            .map(|i| rng.uniform_f32(-1.0, 1.0) * if i % 3 == 0 { 1e7 } else { 1.0 })
            .collect();
        let mut grads: Vec<f32> = (0..layer.param_len())
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        let db_start = grads[in_dim * out_dim..].to_vec();
        layer
            .backward(&params, Some(&mut grads), &x, &[], &grad_out, batch, None)
            .unwrap();
        for j in 0..out_dim {
            let mut s = db_start[j];
            for r in 0..batch {
                s += grad_out[r * out_dim + j];
            }
            assert_eq!(
                grads[in_dim * out_dim + j].to_bits(),
                s.to_bits(),
                "{in_dim}×{out_dim}, batch {batch}: bias column {j}"
            );
        }
    }
}

/// The bit patterns `tanh_in_place` is checked on: a sweep of every 4099th pattern (both signs,
/// NaNs and infinities included) and every pattern within 300 of each threshold of libm's
/// `tanhf` and of the `expm1f` arguments it produces.
fn tanh_test_values() -> Vec<f32> {
    let mut bits: Vec<u32> = (0..=u32::MAX).step_by(4099).collect();
    let mut edges: Vec<u32> = vec![
        0x4120_0000,
        0x3f0c_9f54,
        0x3e82_c578,
        0x0080_0000,
        0x7f80_0000,
    ];
    // expm1f(±2|x|) thresholds, as |x|: |z| > ln2/2, |z| < 1.5·ln2, |z| < 2^-25.
    for z in [0x3eb1_7218u32, 0x3f85_1592, 0x3300_0000] {
        edges.push(z - 0x0080_0000);
    }
    // Where k = round(2|x| / ln2) steps from n − 1 to n (k = 23 changes expm1f's formula).
    for n in 2..30 {
        edges.push(((n as f32 - 0.5) * std::f32::consts::LN_2 / 2.0).to_bits());
    }
    for e in edges {
        for d in 0..600u32 {
            let b = (e + d).wrapping_sub(300);
            bits.push(b);
            bits.push(b | 0x8000_0000);
        }
    }
    bits.extend([
        0,
        0x8000_0000,
        1,
        0x8000_0001,
        0x7f7f_ffff,
        0xff7f_ffff,
        0x7fc0_0000,
    ]);
    // A length of 4n + 3, so the scalar tail runs too.
    while bits.len() % 4 != 3 {
        bits.push(0x3f00_0000);
    }
    bits.into_iter().map(f32::from_bits).collect()
}

#[wasm_bindgen_test]
fn simd128_tanh_is_libm_tanhf_bit_for_bit() {
    use ensemble_racer::nn::tanh::tanh_in_place;
    let values = tanh_test_values();
    assert_eq!(values.len() % 4, 3);
    let mut got = values.clone();
    tanh_in_place(&mut got);
    for (&x, &y) in values.iter().zip(&got) {
        let want = libm::tanhf(x);
        assert!(
            y.to_bits() == want.to_bits() || (y.is_nan() && want.is_nan()),
            "tanh({x:e} = {:#010x}) = {y:e}, libm says {want:e}",
            x.to_bits()
        );
    }
}
