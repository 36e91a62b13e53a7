//! Adam (Kingma & Ba) over a flat parameter vector, with the paper's defaults β1 = 0.9,
//! β2 = 0.999, ε = 1e-8. Flat vectors make one optimiser serve a whole network.

use super::matmul::multiversion;
use super::NnError;

/// Adam state for one parameter vector.
#[derive(Clone, Debug)]
pub struct Adam {
    /// Step size.
    lr: f32,
    beta1: f32,
    beta2: f32,
    eps: f32,
    /// β1ᵗ and β2ᵗ, kept as running products (no `powf`, so every platform agrees).
    beta1_t: f32,
    beta2_t: f32,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Adam {
    /// Adam for `len` parameters with learning rate `lr` (finite and > 0).
    pub fn new(len: usize, lr: f32) -> Result<Self, NnError> {
        if !(lr.is_finite() && lr > 0.0) {
            return Err(NnError(format!(
                "Adam learning rate must be finite and > 0, got {lr}"
            )));
        }
        Ok(Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            beta1_t: 1.0,
            beta2_t: 1.0,
            m: vec![0.0; len],
            v: vec![0.0; len],
        })
    }

    /// The learning rate.
    pub fn lr(&self) -> f32 {
        self.lr
    }

    /// The first and second moment estimates `m` and `v`, one per parameter.
    pub fn moments(&self) -> (&[f32], &[f32]) {
        (&self.m, &self.v)
    }

    /// One descent step `params -= lr · m̂ / (√v̂ + ε)` for the gradients `grads`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<(), NnError> {
        if params.len() != self.m.len() || grads.len() != self.m.len() {
            return Err(NnError(format!(
                "Adam was built for {} parameters, got {} parameters and {} gradients",
                self.m.len(),
                params.len(),
                grads.len()
            )));
        }
        self.beta1_t *= self.beta1;
        self.beta2_t *= self.beta2;
        let n = self.m.len();
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let c1 = 1.0 / (1.0 - self.beta1_t);
        let c2 = 1.0 / (1.0 - self.beta2_t);
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        let adam_kernel = simd128::adam_kernel;
        adam_kernel(
            &mut params[..n],
            &grads[..n],
            &mut self.m[..n],
            &mut self.v[..n],
            [b1, b2, eps, c1, c2, self.lr],
        );
        Ok(())
    }
}

multiversion! {
    /// The element-wise Adam update; `k` = [β1, β2, ε, 1/(1 − β1ᵗ), 1/(1 − β2ᵗ), lr]. Indexing
    /// equal-length slices (rather than a four-way zip) lets LLVM vectorise it.
    ///
    /// Subnormal numbers are flushed to zero *in software*: once a unit's gradient stops (a dead
    /// ReLU), m decays by β1 per step into the subnormal range, where x86 arithmetic is ~50×
    /// slower (measured: 0.5 → 22 ns per parameter). Hardware flush-to-zero would make native
    /// results differ from wasm; this explicit flush is the same everywhere. Gradients below
    /// 1e-18 (whose square would underflow) and moments below the smallest normal f32 become
    /// 0, which changes a step by far less than ε does.
    fn adam_kernel(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: [f32; 6]) {
        let [b1, b2, eps, c1, c2, lr] = k;
        let flush = |x: f32, tiny: f32| if x.abs() < tiny { 0.0 } else { x };
        let n = p.len().min(g.len()).min(m.len()).min(v.len());
        let (p, g, m, v) = (&mut p[..n], &g[..n], &mut m[..n], &mut v[..n]);
        for i in 0..n {
            let gi = flush(g[i], 1e-18);
            m[i] = flush(b1 * m[i] + (1.0 - b1) * gi, f32::MIN_POSITIVE);
            v[i] = flush(b2 * v[i] + (1.0 - b2) * gi * gi, f32::MIN_POSITIVE);
            p[i] -= lr * (m[i] * c1) / ((v[i] * c2).sqrt() + eps);
        }
    }
}

/// wasm: the same update four parameters at a time, each lane rounding exactly as the scalar
/// kernel. LLVM vectorises the scalar loop, but its `|x|` becomes `f32x4.abs`, which V8 builds
/// from a fresh constant mask three times per vector, and the loop counter spills: about 55 x86
/// instructions per four parameters. Here the mask is computed once and hidden from LLVM, and the
/// flush compares magnitudes as integers (equal to the float comparison for every input,
/// NaN included: a NaN's magnitude bits exceed any finite threshold's, so it is kept).
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128 {
    use std::arch::wasm32::{
        f32x4_add, f32x4_div, f32x4_mul, f32x4_splat, f32x4_sqrt, f32x4_sub, i32x4_lt, u32x4_splat,
        v128, v128_and, v128_andnot, v128_load, v128_store,
    };

    /// As the scalar `adam_kernel`.
    pub(super) fn adam_kernel(p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], k: [f32; 6]) {
        let [b1, b2, eps, c1, c2, lr] = k;
        let n = p.len().min(g.len()).min(m.len()).min(v.len());
        let quads = n / 4;
        // Not a constant to LLVM, so it stays an integer `and` instead of becoming `f32x4.abs`.
        let magnitude = std::hint::black_box(u32x4_splat(0x7fff_ffff));
        let tiny_g = u32x4_splat(1e-18f32.to_bits());
        let tiny_m = u32x4_splat(f32::MIN_POSITIVE.to_bits());
        // `x`, or 0 where |x| < the threshold whose bits are `tiny`.
        let flush = |x: v128, tiny: v128| v128_andnot(x, i32x4_lt(v128_and(x, magnitude), tiny));
        let (b1v, nb1) = (f32x4_splat(b1), f32x4_splat(1.0 - b1));
        let (b2v, nb2) = (f32x4_splat(b2), f32x4_splat(1.0 - b2));
        let (epsv, c1v, c2v, lrv) = (
            f32x4_splat(eps),
            f32x4_splat(c1),
            f32x4_splat(c2),
            f32x4_splat(lr),
        );
        let (pp, gp, mp, vp) = (p.as_mut_ptr(), g.as_ptr(), m.as_mut_ptr(), v.as_mut_ptr());
        for q in 0..quads {
            // SAFETY: 4·q + 3 < n, the length of every slice; v128 loads and stores need no
            // alignment.
            unsafe {
                let at = 4 * q;
                let gi = flush(v128_load(gp.add(at) as *const v128), tiny_g);
                let mi = v128_load(mp.add(at) as *const v128);
                let mi = flush(f32x4_add(f32x4_mul(b1v, mi), f32x4_mul(nb1, gi)), tiny_m);
                v128_store(mp.add(at) as *mut v128, mi);
                let vi = v128_load(vp.add(at) as *const v128);
                let g2 = f32x4_mul(f32x4_mul(nb2, gi), gi);
                let vi = flush(f32x4_add(f32x4_mul(b2v, vi), g2), tiny_m);
                v128_store(vp.add(at) as *mut v128, vi);
                let step = f32x4_div(
                    f32x4_mul(lrv, f32x4_mul(mi, c1v)),
                    f32x4_add(f32x4_sqrt(f32x4_mul(vi, c2v)), epsv),
                );
                let pi = v128_load(pp.add(at) as *const v128);
                v128_store(pp.add(at) as *mut v128, f32x4_sub(pi, step));
            }
        }
        let done = 4 * quads;
        super::adam_kernel(
            &mut p[done..n],
            &g[done..n],
            &mut m[done..n],
            &mut v[done..n],
            k,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_about_lr_against_its_gradient() {
        let mut opt = Adam::new(2, 0.1).unwrap();
        let mut p = [1.0f32, -1.0];
        opt.step(&mut p, &[3.0, -0.5]).unwrap();
        assert!((p[0] - 0.9).abs() < 1e-5, "{p:?}");
        assert!((p[1] + 0.9).abs() < 1e-5, "{p:?}");
    }

    #[test]
    fn minimises_a_quadratic() {
        let mut opt = Adam::new(1, 0.05).unwrap();
        let mut p = [5.0f32];
        for _ in 0..2000 {
            let g = [2.0 * (p[0] - 2.0)];
            opt.step(&mut p, &g).unwrap();
        }
        assert!((p[0] - 2.0).abs() < 1e-2, "{p:?}");
    }

    #[test]
    fn bad_learning_rates_and_lengths_are_errors() {
        assert!(Adam::new(3, f32::NAN).is_err());
        assert!(Adam::new(3, 0.0).is_err());
        let mut opt = Adam::new(3, 1e-3).unwrap();
        assert!(opt.step(&mut [0.0; 2], &[0.0; 2]).is_err());
    }
}
