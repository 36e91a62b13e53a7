//! `tanh` over a slice, bit-identical to `libm::tanhf` element by element.
//!
//! Used by the sensor nets' tanh layers and the CNN actor's output. Natively this is
//! `libm::tanhf` per element. In wasm, V8 runs libm's scalar `tanhf` and the `expm1f` it calls
//! at ~20 ns a value (the actor's output layer: 2% of a DDPG update), so four
//! values at a time go through the same algorithm written with v128 lanes: every branch of
//! `tanhf` and of `expm1f` (for the arguments `tanhf` gives it) is computed in every lane and the
//! lane's own branch selected, each with the same f32 operations in the same order. The wasm
//! tests compare it with `libm::tanhf` over a sweep of every 4099th bit pattern and around each
//! threshold of both functions.

/// `y[i] ← tanh(y[i])` exactly as `libm::tanhf`.
pub fn tanh_in_place(y: &mut [f32]) {
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    let y = simd128::tanh_quads(y);
    y.iter_mut().for_each(|v| *v = libm::tanhf(*v));
}

#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128 {
    use std::arch::wasm32::{
        f32x4_add, f32x4_convert_i32x4, f32x4_div, f32x4_lt, f32x4_mul, f32x4_neg, f32x4_splat,
        f32x4_sub, i32x4_add, i32x4_eq, i32x4_lt, i32x4_shl, i32x4_splat, i32x4_sub,
        i32x4_trunc_sat_f32x4, u32x4_gt, u32x4_lt, u32x4_splat, v128, v128_and, v128_bitselect,
        v128_load, v128_store, v128_xor,
    };

    // expm1f's constants, written as in libm 0.2 (from FreeBSD's s_expm1f.c) so they parse to
    // the same f32 values.
    #[allow(clippy::excessive_precision)]
    const LN2_HI: f32 = 6.9313812256e-01;
    #[allow(clippy::excessive_precision)]
    const LN2_LO: f32 = 9.0580006145e-06;
    #[allow(clippy::excessive_precision)]
    const INV_LN2: f32 = 1.4426950216e+00;
    #[allow(clippy::excessive_precision)]
    const Q1: f32 = -3.3333212137e-2;
    #[allow(clippy::excessive_precision)]
    const Q2: f32 = 1.5807170421e-3;

    fn f(x: f32) -> v128 {
        f32x4_splat(x)
    }

    fn u(x: u32) -> v128 {
        u32x4_splat(x)
    }

    /// `if m { a } else { b }` per lane (`m` all ones or all zeros).
    fn pick(m: v128, a: v128, b: v128) -> v128 {
        v128_bitselect(a, b, m)
    }

    /// Applies tanh to every full group of four values; returns the 0–3 values left over.
    pub(super) fn tanh_quads(y: &mut [f32]) -> &mut [f32] {
        let mut quads = y.chunks_exact_mut(4);
        for q in quads.by_ref() {
            let p = q.as_mut_ptr() as *mut v128;
            // SAFETY: `q` holds 4 values; v128 loads and stores need no alignment.
            unsafe { v128_store(p, tanh4(v128_load(p))) };
        }
        quads.into_remainder()
    }

    /// libm's `tanhf` in each lane.
    fn tanh4(v: v128) -> v128 {
        let sign = v128_and(v, u(0x8000_0000));
        let w = v128_and(v, u(0x7fff_ffff));
        let ax = w; // |x| as f32 bits
                    // |x| > 10 or NaN: 1 + 0/|x|.
        let big = f32x4_add(f(1.0), f32x4_div(f(0.0), ax));
        // |x| > log(3)/2 and |x| > log(5/3)/2 use expm1f(2|x|); smaller normal |x| expm1f(−2|x|).
        let upper = u32x4_gt(w, u(0x3e82_c578));
        let z = pick(upper, f32x4_mul(f(2.0), ax), f32x4_mul(f(-2.0), ax));
        let t = expm1_for_tanh(z);
        let t2 = f32x4_add(t, f(2.0));
        let outer = f32x4_sub(f(1.0), f32x4_div(f(2.0), t2));
        let middle = f32x4_div(t, t2);
        let inner = f32x4_div(f32x4_neg(t), t2);
        let mut tt = pick(u32x4_gt(w, u(0x3f0c_9f54)), outer, middle);
        tt = pick(upper, tt, inner);
        tt = pick(u32x4_gt(w, u(0x4120_0000)), big, tt);
        tt = pick(u32x4_lt(w, u(0x0080_0000)), ax, tt); // subnormal (and zero): |x| itself
        v128_xor(tt, sign)
    }

    /// libm's `expm1f(z)` for the arguments `tanhf` passes: z in (0.51, 20.1] or in
    /// [−0.52, −2^-125]. Other lanes compute garbage that [`tanh4`] does not select.
    fn expm1_for_tanh(z: v128) -> v128 {
        let hz = v128_and(z, u(0x7fff_ffff));
        let neg = i32x4_lt(z, i32x4_splat(0)); // sign bit set
                                               // Argument reduction for |z| > ln2/2: k = ±1 below 1.5·ln2, else the rounded z/ln2.
        let reduce = u32x4_gt(hz, u(0x3eb1_7218));
        let near = u32x4_lt(hz, u(0x3f85_1592));
        let half = pick(neg, f(-0.5), f(0.5));
        let k_far = i32x4_trunc_sat_f32x4(f32x4_add(f32x4_mul(f(INV_LN2), z), half));
        let k_near = pick(neg, i32x4_splat(-1), i32x4_splat(1));
        let k = pick(reduce, pick(near, k_near, k_far), i32x4_splat(0));
        // With t = k as f32, z − t·LN2_HI and t·LN2_LO equal the k = ±1 branch's z ∓ LN2_HI and
        // ±LN2_LO exactly (t·LN2_HI is exact for t = ±1).
        let t = f32x4_convert_i32x4(k);
        let hi = f32x4_sub(z, f32x4_mul(t, f(LN2_HI)));
        let lo = f32x4_mul(t, f(LN2_LO));
        let xr = f32x4_sub(hi, lo);
        let c = f32x4_sub(f32x4_sub(hi, xr), lo);
        let x = pick(reduce, xr, z);
        // The primary range.
        let hfx = f32x4_mul(f(0.5), x);
        let hxs = f32x4_mul(x, hfx);
        let r1 = f32x4_add(
            f(1.0),
            f32x4_mul(hxs, f32x4_add(f(Q1), f32x4_mul(hxs, f(Q2)))),
        );
        let t3 = f32x4_sub(f(3.0), f32x4_mul(r1, hfx));
        let e0 = f32x4_mul(
            hxs,
            f32x4_div(f32x4_sub(r1, t3), f32x4_sub(f(6.0), f32x4_mul(x, t3))),
        );
        let k0 = f32x4_sub(x, f32x4_sub(f32x4_mul(x, e0), hxs));
        let e = f32x4_sub(f32x4_sub(f32x4_mul(x, f32x4_sub(e0, c)), c), hxs);
        let km1 = f32x4_sub(f32x4_mul(f(0.5), f32x4_sub(x, e)), f(0.5));
        // (For tanh's arguments k = 1 means z in (0.51, 1.04), so x > −0.18 and the first
        // formula never wins; it is kept so the function stays libm's.)
        let k1 = pick(
            f32x4_lt(x, f(-0.25)),
            f32x4_mul(f(-2.0), f32x4_sub(e, f32x4_add(x, f(0.5)))),
            f32x4_add(f(1.0), f32x4_mul(f(2.0), f32x4_sub(x, e))),
        );
        let twopk = i32x4_shl(i32x4_add(k, i32x4_splat(0x7f)), 23);
        let uf = i32x4_shl(i32x4_sub(i32x4_splat(0x7f), k), 23);
        let lt23 = f32x4_mul(f32x4_add(f32x4_sub(x, e), f32x4_sub(f(1.0), uf)), twopk);
        let ge23 = f32x4_mul(f32x4_add(f32x4_sub(x, f32x4_add(e, uf)), f(1.0)), twopk);
        let mut r = pick(i32x4_lt(k, i32x4_splat(23)), lt23, ge23);
        r = pick(i32x4_eq(k, i32x4_splat(1)), k1, r);
        r = pick(i32x4_eq(k, i32x4_splat(-1)), km1, r);
        r = pick(i32x4_eq(k, i32x4_splat(0)), k0, r);
        // |z| < 2^-25: z itself.
        pick(u32x4_lt(hz, u(0x3300_0000)), z, r)
    }
}
