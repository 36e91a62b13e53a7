//! The matrix products a dense layer needs, written so LLVM vectorises them: a 4-row × 16-column
//! tile of the output is kept in registers while the shared dimension is walked.
//!
//! Every output element is accumulated in the same order (shared index ascending, starting from
//! the value already in `c`) whatever the tiling or vector width, and no fused multiply-add is
//! used, so results are bit-identical between the scalar, SSE, AVX2 and wasm builds. On x86_64
//! the same code is compiled a second time with AVX2 enabled and picked at run time.

const ROWS: usize = 4;
const COLS: usize = 16;

/// `c[m×n] += a[m×k] · b[k×n]`, all row-major. Slices must be at least the stated sizes.
pub fn gemm_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    dispatch::<false>(m, k, n, a, b, c)
}

/// `c[m×n] += aᵀ · b` where `a` is stored row-major as `[k×m]` (so `aᵀ` is `[m×k]`) and `b` is
/// `[k×n]`. This is the weight-gradient product `dW += xᵀ · δ` without transposing `x`.
pub fn gemm_tn_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    dispatch::<true>(m, k, n, a, b, c)
}

fn dispatch<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU was just checked to support AVX2.
            unsafe { gemm_avx2::<TA>(m, k, n, a, b, c) };
            return;
        }
    }
    gemm_generic::<TA>(m, k, n, a, b, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn gemm_avx2<const TA: bool>(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    gemm_generic::<TA>(m, k, n, a, b, c)
}

#[inline(always)]
fn gemm_generic<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    // Element (i, p) of the left operand.
    let a_at = |i: usize, p: usize| if TA { a[p * m + i] } else { a[i * k + p] };
    let mut i0 = 0;
    while i0 + ROWS <= m {
        let mut j0 = 0;
        while j0 + COLS <= n {
            let mut acc = [[0f32; COLS]; ROWS];
            for (r, row) in acc.iter_mut().enumerate() {
                row.copy_from_slice(&c[(i0 + r) * n + j0..][..COLS]);
            }
            for p in 0..k {
                let brow = &b[p * n + j0..][..COLS];
                let av = [
                    a_at(i0, p),
                    a_at(i0 + 1, p),
                    a_at(i0 + 2, p),
                    a_at(i0 + 3, p),
                ];
                for (row, &ar) in acc.iter_mut().zip(av.iter()) {
                    for (cq, &bq) in row.iter_mut().zip(brow.iter()) {
                        *cq += ar * bq;
                    }
                }
            }
            for (r, row) in acc.iter().enumerate() {
                c[(i0 + r) * n + j0..][..COLS].copy_from_slice(row);
            }
            j0 += COLS;
        }
        for i in i0..i0 + ROWS {
            scalar_cols(i, j0, k, n, &a_at, b, c);
        }
        i0 += ROWS;
    }
    for i in i0..m {
        scalar_cols(i, 0, k, n, &a_at, b, c);
    }
}

/// The leftover columns `j0..n` of row `i`, in the same accumulation order as the tiles.
#[inline(always)]
fn scalar_cols(
    i: usize,
    j0: usize,
    k: usize,
    n: usize,
    a_at: &impl Fn(usize, usize) -> f32,
    b: &[f32],
    c: &mut [f32],
) {
    for j in j0..n {
        let mut s = c[i * n + j];
        for p in 0..k {
            s += a_at(i, p) * b[p * n + j];
        }
        c[i * n + j] = s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn naive(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        for i in 0..m {
            for j in 0..n {
                let mut s = c[i * n + j];
                for p in 0..k {
                    s += a[i * k + p] * b[p * n + j];
                }
                c[i * n + j] = s;
            }
        }
    }

    #[test]
    fn tiled_products_are_bit_identical_to_the_naive_loop() {
        let mut rng = Rng::new(5);
        for &(m, k, n) in &[
            (64, 7, 64),
            (5, 66, 33),
            (3, 2, 1),
            (64, 64, 32),
            (9, 17, 66),
        ] {
            let a: Vec<f32> = (0..m * k).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let b: Vec<f32> = (0..k * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let c0: Vec<f32> = (0..m * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let mut want = c0.clone();
            naive(m, k, n, &a, &b, &mut want);
            let mut got = c0.clone();
            gemm_acc(m, k, n, &a, &b, &mut got);
            assert_eq!(got, want, "gemm_acc {m}×{k}×{n}");
            let mut generic = c0.clone();
            gemm_generic::<false>(m, k, n, &a, &b, &mut generic);
            assert_eq!(generic, want, "generic {m}×{k}×{n}");
            // aᵀ stored as [k×m]
            let mut at = vec![0.0; m * k];
            for i in 0..m {
                for p in 0..k {
                    at[p * m + i] = a[i * k + p];
                }
            }
            let mut got_t = c0.clone();
            gemm_tn_acc(m, k, n, &at, &b, &mut got_t);
            assert_eq!(got_t, want, "gemm_tn_acc {m}×{k}×{n}");
        }
    }
}
