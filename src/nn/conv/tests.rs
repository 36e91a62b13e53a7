use super::*;
use crate::rng::Rng;

fn random(n: usize, rng: &mut Rng) -> Vec<f32> {
    (0..n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect()
}

/// A plain seven-loop convolution to compare the im2col path against.
fn naive(s: &ConvShape, w: &[f32], x: &[f32], batch: usize) -> Vec<f32> {
    let (oh, ow, oc) = s.output_dims();
    let (_, iw, ic) = s.input_dims();
    let mut y = vec![0.0; batch * s.output_len()];
    for b in 0..batch {
        for oy in 0..oh {
            for ox in 0..ow {
                for o in 0..oc {
                    let mut sum = 0.0f64;
                    for ky in 0..s.kernel() {
                        for kx in 0..s.kernel() {
                            for c in 0..ic {
                                let (iy, ix) = (oy * s.stride() + ky, ox * s.stride() + kx);
                                let xv = x[b * s.input_len() + (iy * iw + ix) * ic + c];
                                let wv = w[((ky * s.kernel() + kx) * ic + c) * oc + o];
                                sum += f64::from(xv) * f64::from(wv);
                            }
                        }
                    }
                    y[b * s.output_len() + (oy * ow + ox) * oc + o] = sum as f32;
                }
            }
        }
    }
    y
}

#[test]
fn shapes_match_the_paper_and_invalid_geometries_are_refused() {
    let s = ConvShape::new(84, 96, 3, 16, 5, 4).unwrap();
    assert_eq!(s.output_dims(), (20, 23, 16));
    assert_eq!(s.param_len(), 1200);
    assert!(ConvShape::new(4, 96, 3, 16, 5, 4).is_none());
    assert!(ConvShape::new(84, 96, 3, 16, 5, 0).is_none());
    assert!(ConvShape::new(84, 96, 0, 16, 5, 4).is_none());
}

#[test]
fn forward_matches_a_naive_convolution_across_strides_and_tile_edges() {
    let mut rng = Rng::new(11);
    // Odd channel counts and few positions: the products' narrow and leftover columns.
    for &(h, w, c, o, k, st) in &[
        (9, 11, 3, 19, 3, 1),
        (13, 10, 2, 32, 5, 4),
        (7, 7, 4, 16, 3, 3),
    ] {
        let s = ConvShape::new(h, w, c, o, k, st).unwrap();
        let wts = random(s.param_len(), &mut rng);
        let x = random(3 * s.input_len(), &mut rng);
        let mut conv = Conv2d::new(s, false);
        let y = conv.forward(&wts, &x, 3).unwrap().to_vec();
        let want = naive(&s, &wts, &x, 3);
        for (a, b) in y.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }
}

/// Central differences of `L = Σ r ⊙ y` against the analytic input and weight gradients,
/// for every `step`-th input and weight. Without a ReLU the loss is linear in each value, so
/// a large step is exact and keeps f32 rounding out of the quotient; with one the step is
/// small so that it rarely crosses a kink.
fn grad_check(s: ConvShape, relu: bool, seed: u64, step: usize) {
    let mut rng = Rng::new(seed);
    let batch = 2;
    let mut w = random(s.param_len(), &mut rng);
    let mut x = random(batch * s.input_len(), &mut rng);
    let r = random(batch * s.output_len(), &mut rng);
    let mut conv = Conv2d::new(s, relu);
    let loss = |conv: &mut Conv2d, w: &[f32], x: &[f32]| -> f64 {
        let y = conv.forward(w, x, batch).unwrap();
        y.iter()
            .zip(&r)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum()
    };
    loss(&mut conv, &w, &x);
    let mut gw = vec![0.0; s.param_len()];
    conv.backward(&w, Some(&mut gw), &r, batch, true).unwrap();
    let gx = conv.grad_in(batch).to_vec();
    let eps = if relu { 1e-3f32 } else { 0.5 };
    let close = |num: f64, ana: f32, what: &str, i: usize| {
        let ana = f64::from(ana);
        let tol = 2e-3 * num.abs().max(ana.abs()) + 2e-4;
        assert!(
            (num - ana).abs() <= tol,
            "{what}[{i}]: numeric {num} analytic {ana}"
        );
    };
    for i in (0..w.len()).step_by(step) {
        let w0 = w[i];
        w[i] = w0 + eps;
        let lp = loss(&mut conv, &w, &x);
        w[i] = w0 - eps;
        let lm = loss(&mut conv, &w, &x);
        w[i] = w0;
        close((lp - lm) / (2.0 * f64::from(eps)), gw[i], "dW", i);
    }
    for i in (0..x.len()).step_by(step) {
        let x0 = x[i];
        x[i] = x0 + eps;
        let lp = loss(&mut conv, &w, &x);
        x[i] = x0 - eps;
        let lm = loss(&mut conv, &w, &x);
        x[i] = x0;
        close((lp - lm) / (2.0 * f64::from(eps)), gx[i], "dx", i);
    }
}

#[test]
fn gradients_match_finite_differences_stride_1() {
    grad_check(ConvShape::new(6, 7, 2, 5, 3, 1).unwrap(), false, 1, 1);
}

#[test]
fn gradients_match_finite_differences_stride_2_overlapping() {
    grad_check(ConvShape::new(9, 8, 3, 4, 3, 2).unwrap(), false, 2, 1);
}

#[test]
fn gradients_match_finite_differences_stride_3_and_4() {
    grad_check(ConvShape::new(9, 10, 2, 17, 3, 3).unwrap(), false, 3, 1);
    grad_check(ConvShape::new(13, 14, 3, 4, 5, 4).unwrap(), false, 4, 1);
}

#[test]
fn gradients_match_finite_differences_across_im2col_chunks() {
    let s = ConvShape::new(9, 9, 64, 3, 5, 1).unwrap();
    // 2 samples × 25 positions = 50 rows in chunks of 20: two full chunks and a partial one.
    assert_eq!(chunk_rows(&s), 20);
    grad_check(s, false, 6, 37);
}

#[test]
fn gradients_match_finite_differences_with_relu() {
    grad_check(ConvShape::new(9, 10, 3, 6, 3, 2).unwrap(), true, 5, 1);
}

#[test]
fn weight_gradients_accumulate_and_pixels_are_scaled() {
    let s = ConvShape::new(6, 6, 3, 4, 3, 3).unwrap();
    let mut rng = Rng::new(9);
    let w = random(s.param_len(), &mut rng);
    let px: Vec<u8> = (0..s.input_len()).map(|i| (i * 37 % 256) as u8).collect();
    let xf: Vec<f32> = px.iter().map(|&v| f32::from(v) * (1.0 / 255.0)).collect();
    let mut conv = Conv2d::new(s, false);
    let yf = conv.forward(&w, &xf, 1).unwrap().to_vec();
    let yp = conv.forward_pixels(&w, &px, 1).unwrap().to_vec();
    assert_eq!(yf, yp);
    let g = random(s.output_len(), &mut rng);
    let mut once = vec![0.0; s.param_len()];
    conv.backward(&w, Some(&mut once), &g, 1, false).unwrap();
    let mut twice = once.clone();
    conv.backward(&w, Some(&mut twice), &g, 1, false).unwrap();
    for (a, b) in once.iter().zip(&twice) {
        assert!((2.0 * a - b).abs() <= 1e-6 * (1.0 + b.abs()));
    }
}

#[test]
fn wrong_lengths_are_errors_not_panics() {
    let s = ConvShape::new(6, 6, 3, 4, 3, 3).unwrap();
    let mut conv = Conv2d::new(s, true);
    let w = vec![0.0; s.param_len()];
    assert!(conv.forward(&w[1..], &vec![0.0; s.input_len()], 1).is_err());
    assert!(conv.forward(&w, &vec![0.0; s.input_len() + 1], 1).is_err());
    conv.forward(&w, &vec![0.0; 2 * s.input_len()], 2).unwrap();
    let g = vec![0.0; s.output_len()];
    let err = conv.backward(&w, None, &g, 1, true).unwrap_err();
    assert!(err.0.contains("batch"), "{err}");
    let mut short = vec![0.0; 3];
    let g2 = vec![0.0; 2 * s.output_len()];
    assert!(conv.backward(&w, Some(&mut short), &g2, 2, false).is_err());
}
