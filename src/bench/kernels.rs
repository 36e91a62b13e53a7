//! The kernels under the learners, one at a time: Adam's step (while gradients flow, and once
//! they have stopped and its moments decay into subnormal numbers) and the matrix products in the
//! shapes of the paper's nets at batch 64.

use serde_json::{json, Map, Value};

use super::{per_second, round3, warm_up};
use crate::nn::adam::Adam;
use crate::nn::matmul::{gemm_acc, gemm_tn_acc, mul_add_peak};
use crate::nn::NnError;

/// Parameters of the Adam benchmark: the paper's sensor actor and critic together.
const ADAM_PARAMS: usize = 11_073;

/// (m, k, n, whether A is read transposed) of the products timed: the 64-unit layers at batch
/// 64, the 7-sensor input, odd widths around 64, the 2-output head, and the gradients' Aᵀ·B.
const SHAPES: [(usize, usize, usize, bool); 8] = [
    (64, 64, 64, false),
    (64, 7, 64, false),
    (64, 66, 64, false),
    (64, 64, 66, false),
    (64, 64, 2, false),
    (64, 64, 64, true),
    (7, 64, 64, true),
    (66, 64, 64, true),
];

/// Nanoseconds per parameter of one Adam step over [`ADAM_PARAMS`] parameters, with gradients
/// that flow, or (`stopped`) with zero gradients after 700 steps of them, as a dead ReLU unit's.
pub fn adam_ns_per_param(
    seconds: f64,
    now: &dyn Fn() -> f64,
    stopped: bool,
) -> Result<f64, NnError> {
    let mut opt = Adam::new(ADAM_PARAMS, 1e-3)?;
    let mut params = vec![0.1f32; ADAM_PARAMS];
    let flowing: Vec<f32> = (0..ADAM_PARAMS)
        .map(|i| ((i as f32) * 0.37).sin() * 1e-2)
        .collect();
    let zero = vec![0.0f32; ADAM_PARAMS];
    let grads = if stopped {
        for _ in 0..700 {
            opt.step(&mut params, &flowing)?;
        }
        &zero
    } else {
        &flowing
    };
    warm_up(now, 20, || opt.step(&mut params, grads))?;
    let steps = per_second(seconds, now, || opt.step(&mut params, grads).map(|()| 1))?;
    Ok(1e9 / (steps * ADAM_PARAMS as f64))
}

/// Multiply-adds per second (in billions) of `C += A·B` (or `Aᵀ·B`) with A m×k and B k×n.
pub fn gemm_gmac_per_s(
    shape: (usize, usize, usize, bool),
    seconds: f64,
    now: &dyn Fn() -> f64,
) -> f64 {
    let (m, k, n, transposed) = shape;
    let a = vec![0.5f32; m * k];
    let b = vec![0.25f32; k * n];
    let mut c = vec![0.0f32; m * n];
    let mut product = || -> Result<u64, std::convert::Infallible> {
        if transposed {
            gemm_tn_acc(m, k, n, &a, &b, &mut c);
        } else {
            gemm_acc(m, k, n, &a, &b, &mut c);
        }
        std::hint::black_box(&mut c);
        Ok(1)
    };
    let Ok(()) = warm_up(now, 100, || product().map(drop));
    let Ok(products_per_s) = per_second(seconds, now, product);
    products_per_s * (m * k * n) as f64 * 1e-9
}

/// Rounds of [`mul_add_peak`] between two readings of the clock: short, so that a wasm engine
/// that compiles it first with its baseline compiler runs its optimised code soon after.
const PEAK_ROUNDS: u64 = 20_000;

/// This core's most multiply-adds per second (in billions) with the products' instructions on
/// the kernel path taken: separate multiplies and adds on twelve independent vectors in
/// registers ([`mul_add_peak`]).
pub fn peak_gmac_per_s(seconds: f64, now: &dyn Fn() -> f64) -> f64 {
    let mut sink = 0f32;
    let mut round = || -> Result<u64, std::convert::Infallible> {
        let (_, v) = mul_add_peak(std::hint::black_box(PEAK_ROUNDS));
        sink += v;
        Ok(PEAK_ROUNDS)
    };
    let Ok(()) = warm_up(now, 10, || round().map(drop));
    let Ok(rounds_per_s) = per_second(seconds, now, round);
    std::hint::black_box(sink);
    let (macs_per_round, _) = mul_add_peak(1);
    rounds_per_s * macs_per_round as f64 * 1e-9
}

/// `racer bench kernels`: Adam's ns per parameter and every shape's GMAC/s.
pub fn bench_kernels(seconds: f64, now: &dyn Fn() -> f64) -> Result<Value, NnError> {
    let slice = seconds / (3 + SHAPES.len()) as f64;
    let mut out = Map::new();
    out.insert(
        "peak_gmac_per_s".into(),
        json!(round3(peak_gmac_per_s(slice, now))),
    );
    out.insert(
        "adam_ns_per_param".into(),
        json!(round3(adam_ns_per_param(slice, now, false)?)),
    );
    out.insert(
        "adam_stopped_ns_per_param".into(),
        json!(round3(adam_ns_per_param(slice, now, true)?)),
    );
    for shape in SHAPES {
        let (m, k, n, t) = shape;
        let name = format!("gemm{}_{m}x{k}x{n}_gmac_per_s", if t { "_tn" } else { "" });
        out.insert(name, json!(round3(gemm_gmac_per_s(shape, slice, now))));
    }
    Ok(Value::Object(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kernel_reports_a_positive_finite_rate() {
        // A counting clock: every reading is 1 ms later, so each measurement takes a few rounds.
        let t = std::cell::Cell::new(0.0);
        let now = || {
            t.set(t.get() + 1e-3);
            t.get()
        };
        let report = bench_kernels(0.05, &now).unwrap();
        let fields = report.as_object().unwrap();
        assert_eq!(fields.len(), 3 + SHAPES.len());
        for (name, v) in fields {
            let v = v.as_f64().unwrap();
            assert!(v.is_finite() && v > 0.0, "{name} = {v}");
        }
    }
}
