//! A fully connected layer `y = act(x·W + b)` over a batch, its backward pass, the activations
//! the paper's nets use and the MSE loss of the critic.
//!
//! Parameters are not owned by the layer: an [`crate::nn::Mlp`] keeps every layer's parameters
//! in one flat vector (so Adam, soft target updates and finiteness checks are one loop), and
//! hands each layer its slice laid out as `W` (`[in×out]`, row-major) followed by `b` (`[out]`).

use super::matmul::{gemm_acc, gemm_tn_acc, multiversion, transpose};
use super::profile::span;
use super::{check_len, NnError};
use crate::json::{FromJson, ToJson};
use std::ops::Range;

/// The non-linearity applied after a layer's affine map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson, FromJson)]
pub enum Activation {
    /// No non-linearity (the critic's Q output).
    Identity,
    /// `max(0, x)` (hidden layers).
    Relu,
    /// `tanh(x)` through `libm::tanhf` (the actor's bounded action output).
    Tanh,
}

impl Activation {
    fn apply(self, y: &mut [f32]) {
        match self {
            Activation::Identity => {}
            // A compare-and-select, not `f32::max`: wasm has no instruction with max's NaN
            // rule and calls libm's fmaxf per element (a sixth of a wasm update). Both give 0
            // for NaN and for −0 (as +0 here); a zero input is skipped by the next product
            // whatever its sign, so results do not change.
            Activation::Relu => relu(y),
            Activation::Tanh => super::tanh::tanh_in_place(y),
        }
    }

    /// `delta = grad_out · act'(pre)` written from the layer's *output* `y`, which is all the
    /// three activations need (ReLU: y > 0; tanh: 1 − y²).
    fn backprop(self, y: &[f32], grad_out: &[f32], delta: &mut [f32]) {
        let it = delta.iter_mut().zip(y.iter().zip(grad_out));
        match self {
            Activation::Identity => it.for_each(|(d, (_, &g))| *d = g),
            Activation::Relu => relu_backprop(y, grad_out, delta),
            Activation::Tanh => it.for_each(|(d, (&y, &g))| *d = g * (1.0 - y * y)),
        }
    }
}

multiversion! {
    /// `y ← max(0, y)` in place. Every value is stored, kept or cleared by a mask: written as a
    /// select, LLVM stores only the zeros, with AVX2's masked stores (`vmaskmovps`), which AMD's
    /// cores run about twenty times slower than plain stores (18 % of a native DDPG update).
    pub(super) fn relu(y: &mut [f32]) {
        y.iter_mut().for_each(|v| {
            let keep = if *v > 0.0 { u32::MAX } else { 0 };
            *v = f32::from_bits(v.to_bits() & keep);
        });
    }
}

multiversion! {
    /// `delta = grad_out` where the ReLU was on (`y > 0`), 0 elsewhere.
    pub(super) fn relu_backprop(y: &[f32], grad_out: &[f32], delta: &mut [f32]) {
        let it = delta.iter_mut().zip(y.iter().zip(grad_out));
        it.for_each(|(d, (&y, &g))| *d = if y > 0.0 { g } else { 0.0 });
    }
}

multiversion! {
    /// `db += Σ_rows delta[row]`, rows of width `db.len()` (the bias gradient).
    #[cfg_attr(all(target_arch = "wasm32", target_feature = "simd128"), allow(dead_code))]
    fn add_row_sums(delta: &[f32], db: &mut [f32]) {
        let w = db.len();
        for row in delta.chunks_exact(w) {
            db.iter_mut().zip(row).for_each(|(d, &v)| *d += v);
        }
    }
}

/// wasm: the bias gradient with the column sums in registers across all rows. LLVM's
/// vectorised loop loads, adds and stores `db` for every row (V8: about three times the
/// instructions). Each column still adds its rows in order, so results are the same.
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128 {
    use std::arch::wasm32::{f32x4_add, v128, v128_load, v128_store};

    /// As the scalar `add_row_sums`.
    pub(super) fn add_row_sums(delta: &[f32], db: &mut [f32]) {
        let w = db.len();
        if w == 0 {
            return;
        }
        let rows = delta.len() / w;
        let vec_cols = w - w % 4;
        let mut j0 = 0;
        // Six v128 sums and six loads stay within the 15 xmm registers V8 hands out.
        while j0 + 24 <= vec_cols {
            sum_block::<6>(delta, rows, w, j0, db);
            j0 += 24;
        }
        for (width, cols) in [(4, 16), (2, 8), (1, 4)] {
            if j0 + cols <= vec_cols {
                match width {
                    4 => sum_block::<4>(delta, rows, w, j0, db),
                    2 => sum_block::<2>(delta, rows, w, j0, db),
                    _ => sum_block::<1>(delta, rows, w, j0, db),
                }
                j0 += cols;
            }
        }
        for j in vec_cols..w {
            let mut s = db[j];
            for r in 0..rows {
                s += delta[r * w + j];
            }
            db[j] = s;
        }
    }

    /// Columns `j0..j0 + 4·W` of `db` plus those columns of each of `rows` rows of `delta`.
    #[inline(always)]
    fn sum_block<const W: usize>(delta: &[f32], rows: usize, w: usize, j0: usize, db: &mut [f32]) {
        assert!(j0 + 4 * W <= w && rows * w <= delta.len() && w <= db.len());
        let (d, b) = (delta.as_ptr(), db.as_mut_ptr());
        // SAFETY: the assert keeps every block inside `db` and inside each row of `delta`;
        // v128 loads and stores need no alignment.
        unsafe {
            let mut acc: [v128; W] =
                std::array::from_fn(|g| v128_load(b.add(j0 + 4 * g) as *const v128));
            for r in 0..rows {
                let row = d.add(r * w + j0);
                for (g, acc) in acc.iter_mut().enumerate() {
                    *acc = f32x4_add(*acc, v128_load(row.add(4 * g) as *const v128));
                }
            }
            for (g, acc) in acc.iter().enumerate() {
                v128_store(b.add(j0 + 4 * g) as *mut v128, *acc);
            }
        }
    }
}

/// One dense layer's shape and activation plus the scratch buffers its forward and backward
/// passes use. Buffers grow to the largest batch seen and are then reused.
///
/// The layer does not keep its input: [`Dense::backward`] is given the same `x` again (in an
/// [`crate::nn::Mlp`] it is the previous layer's output, still in that layer's buffer), which
/// saves a copy per layer and pass.
#[derive(Clone, Debug)]
pub struct Dense {
    in_dim: usize,
    out_dim: usize,
    activation: Activation,
    /// Last forward output after the activation, `[batch×out]`.
    y: Vec<f32>,
    /// Gradient with respect to the pre-activation, `[batch×out]`.
    delta: Vec<f32>,
    /// Gradient with respect to the requested input columns, `[batch×cols]`.
    grad_in: Vec<f32>,
    /// Width of `grad_in` rows (the number of requested input columns).
    grad_in_cols: usize,
    /// The requested rows of `W`, transposed (`[out×cols]`), so `δ·Wᵀ` is a plain product.
    wt: Vec<f32>,
}

impl Dense {
    /// A layer mapping `in_dim` inputs to `out_dim` outputs through `activation`.
    pub fn new(in_dim: usize, out_dim: usize, activation: Activation) -> Self {
        Dense {
            in_dim,
            out_dim,
            activation,
            y: Vec::new(),
            delta: Vec::new(),
            grad_in: Vec::new(),
            grad_in_cols: 0,
            wt: vec![0.0; in_dim * out_dim],
        }
    }

    /// Number of inputs.
    pub fn in_dim(&self) -> usize {
        self.in_dim
    }

    /// Number of outputs.
    pub fn out_dim(&self) -> usize {
        self.out_dim
    }

    /// The layer's activation.
    pub fn activation(&self) -> Activation {
        self.activation
    }

    /// Number of parameters: `in·out` weights plus `out` biases.
    pub fn param_len(&self) -> usize {
        self.in_dim * self.out_dim + self.out_dim
    }

    /// Widths of the two parts of the input, `x` then `extra`, from their lengths.
    fn split(&self, x: &[f32], extra: &[f32], batch: usize) -> Result<(usize, usize), NnError> {
        let e = extra.len().checked_div(batch).unwrap_or(0);
        let main = self.in_dim.saturating_sub(e);
        check_len("dense extra input", extra, batch * e)?;
        check_len("dense input", x, batch * main)?;
        Ok((main, e))
    }

    /// Forward pass of `batch` rows. The input is `[x, extra]` concatenated column-wise: `x`
    /// is `[batch×main]` and `extra` (empty for most layers) `[batch×(in − main)]`; passing the
    /// two parts saves building the concatenation (the critic's action layer). `params` is
    /// this layer's `W` then `b`. Returns the output `[batch×out]`, which stays readable
    /// through [`Dense::output`].
    pub fn forward(
        &mut self,
        params: &[f32],
        x: &[f32],
        extra: &[f32],
        batch: usize,
    ) -> Result<&[f32], NnError> {
        check_len("dense params", params, self.param_len())?;
        let (main, e) = self.split(x, extra, batch)?;
        let n_out = batch * self.out_dim;
        if self.y.len() < n_out {
            self.y.resize(n_out, 0.0);
            self.delta.resize(n_out, 0.0);
        }
        let (w, b) = params.split_at(self.in_dim * self.out_dim);
        let (w_main, w_extra) = w.split_at(main * self.out_dim);
        let y = &mut self.y[..n_out];
        // Every row starts as the bias; doubling the filled prefix takes log2(batch) copies
        // instead of one (out-of-line) memcpy per row.
        let mut filled = self.out_dim.min(n_out);
        y[..filled].copy_from_slice(&b[..filled]);
        while filled < n_out {
            let len = filled.min(n_out - filled);
            y.copy_within(..len, filled);
            filled += len;
        }
        // Summing the main inputs first and the extra ones after is exactly the order one
        // product over the concatenated input would use.
        gemm_acc(batch, main, self.out_dim, x, w_main, y);
        if e > 0 {
            gemm_acc(batch, e, self.out_dim, extra, w_extra, y);
        }
        span("activations", || self.activation.apply(y));
        Ok(&self.y[..n_out])
    }

    /// The output of the last forward pass of `batch` rows.
    pub fn output(&self, batch: usize) -> &[f32] {
        &self.y[..(batch * self.out_dim).min(self.y.len())]
    }

    /// Backward pass for the last forward pass, whose input parts `x` and `extra` are passed
    /// again. `grad_out` is `dL/dy` (`[batch×out]`). If `grads` is given (this layer's `dW`
    /// then `db`), the parameter gradients are *added* to it. If `grad_in_cols` is given,
    /// `dL/dx` for those input columns only is computed (`[batch×cols]`, through
    /// [`Dense::grad_in`]): the first layer needs none, the critic's action layer only the
    /// action columns for the actor step.
    // Each argument is one buffer or shape of the pass; bundling them would only rename them.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &mut self,
        params: &[f32],
        grads: Option<&mut [f32]>,
        x: &[f32],
        extra: &[f32],
        grad_out: &[f32],
        batch: usize,
        grad_in_cols: Option<Range<usize>>,
    ) -> Result<(), NnError> {
        check_len("dense params", params, self.param_len())?;
        let (main, e) = self.split(x, extra, batch)?;
        check_len("dense output gradient", grad_out, batch * self.out_dim)?;
        let n_out = batch * self.out_dim;
        if self.y.len() < n_out {
            return Err(NnError::new(
                "dense backward: no forward pass of this batch size was run",
            ));
        }
        let (in_dim, out_dim) = (self.in_dim, self.out_dim);
        let delta = &mut self.delta[..n_out];
        span("activation derivatives", || {
            self.activation.backprop(&self.y[..n_out], grad_out, delta)
        });
        if let Some(g) = grads {
            check_len("dense param gradients", g, in_dim * out_dim + out_dim)?;
            let (dw, db) = g.split_at_mut(in_dim * out_dim);
            let (dw_main, dw_extra) = dw.split_at_mut(main * out_dim);
            gemm_tn_acc(main, batch, out_dim, x, delta, dw_main);
            if e > 0 {
                gemm_tn_acc(e, batch, out_dim, extra, delta, dw_extra);
            }
            #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
            simd128::add_row_sums(delta, db);
            #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
            span("bias gradients", || add_row_sums(delta, db));
        }
        if let Some(cols) = grad_in_cols {
            if cols.start > cols.end || cols.end > in_dim {
                return Err(NnError(format!(
                    "dense backward: input columns {cols:?} outside 0..{in_dim}"
                )));
            }
            let w_cols = cols.len();
            let w = &params[cols.start * out_dim..cols.end * out_dim];
            transpose(w_cols, out_dim, w, &mut self.wt);
            if self.grad_in.len() < batch * w_cols {
                self.grad_in.resize(batch * w_cols, 0.0);
            }
            let gi = &mut self.grad_in[..batch * w_cols];
            gi.fill(0.0);
            gemm_acc(
                batch,
                out_dim,
                w_cols,
                delta,
                &self.wt[..out_dim * w_cols],
                gi,
            );
            self.grad_in_cols = w_cols;
        }
        Ok(())
    }

    /// `dL/dx` for the input columns requested by the last backward pass (`[batch×cols]`).
    pub fn grad_in(&self, batch: usize) -> &[f32] {
        &self.grad_in[..(batch * self.grad_in_cols).min(self.grad_in.len())]
    }
}

/// Mean squared error `mean((pred − target)²)` and its gradient `2(pred − target)/n`, written
/// into `grad` (same length as `pred`).
pub fn mse_loss(pred: &[f32], target: &[f32], grad: &mut [f32]) -> Result<f32, NnError> {
    check_len("mse target", target, pred.len())?;
    check_len("mse gradient", grad, pred.len())?;
    if pred.is_empty() {
        return Err(NnError::new("mse of an empty batch"));
    }
    let n = pred.len() as f32;
    let mut sum = 0.0;
    for ((g, &p), &t) in grad.iter_mut().zip(pred).zip(target) {
        let e = p - t;
        sum += e * e;
        *g = 2.0 * e / n;
    }
    Ok(sum / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// L = Σ c ⊙ y for fixed random c, so dL/dy = c; compares analytic gradients of params and
    /// input with central differences in f64 built from the f32 forward.
    fn grad_check(act: Activation) {
        let (bi, bo, batch) = (5, 4, 3);
        let mut rng = Rng::new(11);
        let mut layer = Dense::new(bi, bo, act);
        let mut p: Vec<f32> = (0..layer.param_len())
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        let x: Vec<f32> = (0..batch * bi)
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        let c: Vec<f32> = (0..batch * bo)
            .map(|_| rng.uniform_f32(-1.0, 1.0))
            .collect();
        let loss = |layer: &mut Dense, p: &[f32], x: &[f32]| -> f64 {
            let y = layer.forward(p, x, &[], batch).unwrap();
            y.iter().zip(&c).map(|(&a, &b)| a as f64 * b as f64).sum()
        };
        loss(&mut layer, &p, &x);
        let mut g = vec![0.0; layer.param_len()];
        layer
            .backward(&p, Some(&mut g), &x, &[], &c, batch, Some(0..bi))
            .unwrap();
        let gin = layer.grad_in(batch).to_vec();
        // The input split into two parts and a column range give the same numbers.
        let (mut xm, mut xe) = (Vec::new(), Vec::new());
        for row in x.chunks_exact(bi) {
            xm.extend_from_slice(&row[..3]);
            xe.extend_from_slice(&row[3..]);
        }
        let y_cat = layer.forward(&p, &x, &[], batch).unwrap().to_vec();
        assert_eq!(layer.forward(&p, &xm, &xe, batch).unwrap(), &y_cat[..]);
        let mut g2 = vec![0.0; layer.param_len()];
        layer
            .backward(&p, Some(&mut g2), &xm, &xe, &c, batch, Some(2..4))
            .unwrap();
        assert_eq!(g2, g);
        for n in 0..batch {
            assert_eq!(
                &layer.grad_in(batch)[n * 2..n * 2 + 2],
                &gin[n * bi + 2..n * bi + 4]
            );
        }
        let h = 1e-2f32;
        for i in 0..p.len() {
            let orig = p[i];
            p[i] = orig + h;
            let lp = loss(&mut layer, &p, &x);
            p[i] = orig - h;
            let lm = loss(&mut layer, &p, &x);
            p[i] = orig;
            let num = (lp - lm) / (2.0 * h as f64);
            assert!(
                (num - g[i] as f64).abs() < 2e-3 + 1e-2 * num.abs(),
                "{act:?} param {i}: {num} vs {}",
                g[i]
            );
        }
        let mut x2 = x.clone();
        for i in 0..x.len() {
            x2[i] = x[i] + h;
            let lp = loss(&mut layer, &p, &x2);
            x2[i] = x[i] - h;
            let lm = loss(&mut layer, &p, &x2);
            x2[i] = x[i];
            let num = (lp - lm) / (2.0 * h as f64);
            assert!(
                (num - gin[i] as f64).abs() < 2e-3 + 1e-2 * num.abs(),
                "{act:?} input {i}: {num} vs {}",
                gin[i]
            );
        }
    }

    #[test]
    fn identity_layer_gradients_match_finite_differences() {
        grad_check(Activation::Identity);
    }

    #[test]
    fn relu_layer_gradients_match_finite_differences() {
        grad_check(Activation::Relu);
    }

    #[test]
    fn tanh_layer_gradients_match_finite_differences() {
        grad_check(Activation::Tanh);
    }

    #[test]
    fn mse_gradient_matches_finite_differences() {
        let pred = [0.5f32, -1.0, 2.0];
        let target = [0.0f32, 1.0, 2.5];
        let mut g = [0.0; 3];
        let l = mse_loss(&pred, &target, &mut g).unwrap();
        assert!((l - (0.25 + 4.0 + 0.25) / 3.0).abs() < 1e-6);
        let h = 1e-3;
        for i in 0..3 {
            let mut pp = pred;
            pp[i] += h;
            let mut pm = pred;
            pm[i] -= h;
            let mut tmp = [0.0; 3];
            let num = (mse_loss(&pp, &target, &mut tmp).unwrap()
                - mse_loss(&pm, &target, &mut tmp).unwrap())
                / (2.0 * h);
            assert!((num - g[i]).abs() < 1e-3, "{i}: {num} vs {}", g[i]);
        }
    }

    #[test]
    fn wrong_input_length_is_an_error_not_a_panic() {
        let mut layer = Dense::new(3, 2, Activation::Relu);
        let p = vec![0.0; layer.param_len()];
        let err = layer.forward(&p, &[1.0; 5], &[], 2).unwrap_err();
        assert!(err.0.contains("expected 6"), "{err}");
    }
}
