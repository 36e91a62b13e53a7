//! The matrix products a dense layer needs, written so LLVM vectorises them: a 4-row × 16-column
//! tile of the output is kept in registers while the shared dimension is walked.
//!
//! Every output element is accumulated in the same order (shared index ascending, starting from
//! the value already in `c`) whatever the tiling or vector width, and no fused multiply-add is
//! used, so results are bit-identical between the scalar, SSE, AVX2 and wasm builds. On x86_64
//! the same code is compiled a second time with AVX2 enabled and picked at run time
//! ([`multiversion`]).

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
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU was just checked to support AVX-512F.
            unsafe { gemm_avx512::<TA>(m, k, n, a, b, c) };
            return;
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU was just checked to support AVX2.
            unsafe { gemm_avx2::<TA>(m, k, n, a, b, c) };
            return;
        }
    }
    gemm_generic::<TA, 4>(m, k, n, a, b, c)
}

/// With 16 vector registers, 4 rows × 2 ymm of accumulators leave room for operands.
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
    gemm_generic::<TA, 4>(m, k, n, a, b, c)
}

/// A 16-column tile row is one zmm; 8 rows keep 8 independent additions in flight.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn gemm_avx512<const TA: bool>(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    gemm_generic::<TA, 8>(m, k, n, a, b, c)
}

/// Defines `fn $name(args)` whose body is compiled twice, plain and with AVX2 (x86_64 only),
/// the AVX2 copy being picked at run time. AVX2 without FMA only widens vectors; each lane
/// rounds exactly as the scalar code, so results do not change.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$m])* $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn inner($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            unsafe fn avx2($($arg: $ty),*) {
                inner($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU was just checked to support AVX2.
                    return unsafe { avx2($($arg),*) };
                }
            }
            inner($($arg),*)
        }
    };
}
pub(crate) use multiversion;

multiversion! {
    /// `dst[cols×rows] = srcᵀ` for `src` stored `[rows×cols]`: the backward pass transposes
    /// weights so `δ·Wᵀ` runs through the tiled product. Works in 8×8 blocks, which LLVM turns
    /// into register shuffles instead of one strided scalar store per element.
    pub fn transpose(rows: usize, cols: usize, src: &[f32], dst: &mut [f32]) {
        const B: usize = 8;
        let (src, dst) = (&src[..rows * cols], &mut dst[..rows * cols]);
        let mut i0 = 0;
        while i0 + B <= rows {
            let mut j0 = 0;
            while j0 + B <= cols {
                let mut blk = [[0f32; B]; B];
                for (ii, row) in blk.iter_mut().enumerate() {
                    row.copy_from_slice(&src[(i0 + ii) * cols + j0..][..B]);
                }
                for jj in 0..B {
                    let d = &mut dst[(j0 + jj) * rows + i0..][..B];
                    for (ii, v) in d.iter_mut().enumerate() {
                        *v = blk[ii][jj];
                    }
                }
                j0 += B;
            }
            for j in j0..cols {
                for ii in 0..B {
                    dst[j * rows + i0 + ii] = src[(i0 + ii) * cols + j];
                }
            }
            i0 += B;
        }
        for i in i0..rows {
            for j in 0..cols {
                dst[j * rows + i] = src[i * cols + j];
            }
        }
    }
}

/// Row blocks of `R` rows by 16-column tiles; leftover columns (fewer than 16, e.g. the 1- and
/// 2-wide output layers) go through [`narrow`], which vectorises along rows instead.
#[inline(always)]
fn gemm_generic<const TA: bool, const R: usize>(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    // Columns 0..full16 in 16-wide tiles, then at most one 8-wide tile (the ensemble critic's
    // 10 action inputs), then the rest narrow.
    let full16 = n - n % COLS;
    let full = if n - full16 >= COLS / 2 {
        full16 + COLS / 2
    } else {
        full16
    };
    let mut i0 = 0;
    while i0 + R <= m {
        tiles::<TA, R, COLS>(i0, 0, full16, m, k, n, a, b, c);
        tiles::<TA, R, { COLS / 2 }>(i0, full16, full, m, k, n, a, b, c);
        i0 += R;
    }
    while i0 < m {
        tiles::<TA, 1, COLS>(i0, 0, full16, m, k, n, a, b, c);
        tiles::<TA, 1, { COLS / 2 }>(i0, full16, full, m, k, n, a, b, c);
        i0 += 1;
    }
    let mut j0 = full;
    while j0 + 2 <= n {
        narrow::<TA, 2>(j0, m, k, n, a, b, c);
        j0 += 2;
    }
    if j0 < n {
        narrow::<TA, 1>(j0, m, k, n, a, b, c);
    }
}

/// Rows `i0..i0 + R`, columns `j_begin..j_end` (a multiple of `C` wide) of `c`, in tiles of
/// `R × C` held in registers.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn tiles<const TA: bool, const R: usize, const C: usize>(
    i0: usize,
    j_begin: usize,
    j_end: usize,
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    let mut j0 = j_begin;
    while j0 < j_end {
        let mut acc = [[0f32; C]; R];
        for (r, row) in acc.iter_mut().enumerate() {
            row.copy_from_slice(&c[(i0 + r) * n + j0..][..C]);
        }
        if TA {
            for p in 0..k {
                let brow = &b[p * n + j0..][..C];
                for (r, row) in acc.iter_mut().enumerate() {
                    let ar = a[p * m + i0 + r];
                    for (cq, &bq) in row.iter_mut().zip(brow.iter()) {
                        *cq += ar * bq;
                    }
                }
            }
        } else {
            // One slice per row, each known to hold k values, so the loop over p needs no
            // bounds checks (eight per step otherwise).
            let rows: [&[f32]; R] = std::array::from_fn(|r| &a[(i0 + r) * k..][..k]);
            for p in 0..k {
                let brow = &b[p * n + j0..][..C];
                for (row, ar) in acc.iter_mut().zip(rows.iter()) {
                    let ar = ar[p];
                    for (cq, &bq) in row.iter_mut().zip(brow.iter()) {
                        *cq += ar * bq;
                    }
                }
            }
        }
        for (r, row) in acc.iter().enumerate() {
            c[(i0 + r) * n + j0..][..C].copy_from_slice(row);
        }
        j0 += C;
    }
}

/// Columns `j0..j0 + W` of `c`, 16 rows at a time held as one vector per column.
#[inline(always)]
fn narrow<const TA: bool, const W: usize>(
    j0: usize,
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    const RB: usize = 16;
    let mut i0 = 0;
    while i0 < m {
        let rows = RB.min(m - i0);
        let mut acc = [[0f32; RB]; W];
        for (q, col) in acc.iter_mut().enumerate() {
            for (r, v) in col[..rows].iter_mut().enumerate() {
                *v = c[(i0 + r) * n + j0 + q];
            }
        }
        // Rows past the end repeat the last row; their results are never stored.
        let row_slices: [&[f32]; RB] = std::array::from_fn(|r| {
            let i = i0 + r.min(rows - 1);
            if TA {
                &a[..0]
            } else {
                &a[i * k..][..k]
            }
        });
        for p in 0..k {
            let bp = &b[p * n + j0..][..W];
            let mut av = [0f32; RB];
            if TA {
                for (r, v) in av[..rows].iter_mut().enumerate() {
                    *v = a[p * m + i0 + r];
                }
            } else {
                for (v, row) in av.iter_mut().zip(row_slices.iter()) {
                    *v = row[p];
                }
            }
            for (col, &bq) in acc.iter_mut().zip(bp.iter()) {
                for (cv, &ar) in col.iter_mut().zip(av.iter()) {
                    *cv += ar * bq;
                }
            }
        }
        for (q, col) in acc.iter().enumerate() {
            for (r, &v) in col[..rows].iter().enumerate() {
                c[(i0 + r) * n + j0 + q] = v;
            }
        }
        i0 += RB;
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
            (13, 9, 10),
            (6, 5, 26),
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
            gemm_generic::<false, 4>(m, k, n, &a, &b, &mut generic);
            assert_eq!(generic, want, "generic {m}×{k}×{n}");
            // aᵀ stored as [k×m]
            let mut at = vec![0.0; m * k];
            for i in 0..m {
                for p in 0..k {
                    at[p * m + i] = a[i * k + p];
                }
            }
            let mut at2 = vec![0.0; m * k];
            transpose(m, k, &a, &mut at2);
            assert_eq!(at2, at, "transpose {m}×{k}");
            let mut got_t = c0.clone();
            gemm_tn_acc(m, k, n, &at, &b, &mut got_t);
            assert_eq!(got_t, want, "gemm_tn_acc {m}×{k}×{n}");
        }
    }
}

#[cfg(test)]
mod speed {
    use super::*;

    fn cpu() -> f64 {
        std::fs::read_to_string("/proc/thread-self/schedstat")
            .ok()
            .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
            .map_or(f64::NAN, |ns| ns * 1e-9)
    }

    /// `cargo test --release --lib nn::matmul::speed -- --ignored --nocapture`: GMAC/s per shape.
    #[test]
    #[ignore]
    fn print_gemm_throughput() {
        for &(m, k, n, ta) in &[
            (64, 64, 64, false),
            (64, 7, 64, false),
            (64, 66, 64, false),
            (64, 64, 66, false),
            (64, 64, 2, false),
            (64, 64, 64, true),
            (7, 64, 64, true),
            (66, 64, 64, true),
        ] {
            let a = vec![0.5f32; m * k];
            let b = vec![0.25f32; k * n];
            let mut c = vec![0.0f32; m * n];
            let reps = 20_000;
            let t = cpu();
            for _ in 0..reps {
                if ta {
                    gemm_tn_acc(m, k, n, &a, &b, &mut c);
                } else {
                    gemm_acc(m, k, n, &a, &b, &mut c);
                }
                std::hint::black_box(&mut c);
            }
            let dt = cpu() - t;
            println!(
                "{m}×{k}×{n} ta={ta}: {:.1} GMAC/s",
                (m * k * n * reps) as f64 / dt * 1e-9
            );
        }
    }
}
