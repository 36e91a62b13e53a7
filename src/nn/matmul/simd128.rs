//! wasm simd128: a row's columns in up to six v128 (24 columns) per walk over its nonzero
//! terms, the last 1–3 columns in one zero-padded v128; narrow products put 4 rows per v128, 8
//! or 16 rows at a time.
//! Engines map v128 to the host's 16 xmm registers and keep some for themselves: with eight
//! accumulators V8 spilled two to the stack, six stay in registers (64³: 56 → 36 µs on node).
//! The exception is the 32- and 64-column rows, compiled with `n` a constant: there eight
//! accumulators (two walks for 64 columns instead of three) measured 1–9% faster despite the
//! spills. `aᵀ` is transposed block by block into a stack tile first.

use super::{for_nonzero_rows, row_bits, CHUNK, NARROW};
use std::arch::wasm32::{
    f32x4, f32x4_add, f32x4_mul, f32x4_ne, f32x4_splat, i32x4_shuffle, v128, v128_bitselect,
    v128_load, v128_load32_lane, v128_load32_zero, v128_load64_zero, v128_store, v128_store32_lane,
    v128_store64_lane,
};

/// Rows of `A` transposed into one stack tile at a time.
const TILE_ROWS: usize = 64;

/// # Safety
/// `a`, `b`, `c` hold at least `m·k`, `k·n`, `m·n` values.
pub(super) unsafe fn gemm<const TA: bool>(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    let (a, b, c) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
    // SAFETY (whole body): every block below stays inside the operands.
    unsafe {
        if n <= NARROW {
            match n {
                1 => narrow::<TA, 1>(m, k, a, b, c),
                2 => narrow::<TA, 2>(m, k, a, b, c),
                3 => narrow::<TA, 3>(m, k, a, b, c),
                _ => narrow::<TA, 4>(m, k, a, b, c),
            }
        } else if TA {
            gemm_ta_rows(m, k, n, a, b, c);
        } else {
            for_nonzero_rows::<false>(a, m, k, row_bits, |i, bits, p0| {
                row_all(bits, a.add(i * k + p0), n, b.add(p0 * n), c.add(i * n));
            });
        }
    }
}

/// The row kernels for `aᵀ`: each block of `A` (`TILE_ROWS` rows × `CHUNK` shared
/// indices) is first transposed into a stack tile with v128 shuffles. Reading the masks and
/// values of `aᵀ` with a stride instead made these products ~1.5× slower than the others.
///
/// # Safety
/// As [`gemm`]; `a` is `[k×m]`.
#[inline(never)]
unsafe fn gemm_ta_rows(m: usize, k: usize, n: usize, a: *const f32, b: *const f32, c: *mut f32) {
    // Uninitialised: zeroing 16 KiB would cost more than a small product; only values just
    // written are read.
    let mut tile = std::mem::MaybeUninit::<[f32; TILE_ROWS * CHUNK]>::uninit();
    let t = tile.as_mut_ptr() as *mut f32;
    // SAFETY (whole body): every block below stays inside the operands and the tile.
    unsafe {
        // Shared indices in chunks (ascending), rows in blocks: each output element still
        // takes its terms in ascending order.
        let mut p0 = 0;
        while p0 < k {
            let kk = (k - p0).min(CHUNK);
            let mut i0 = 0;
            while i0 < m {
                let rows = (m - i0).min(TILE_ROWS);
                transpose_strided(a.add(p0 * m + i0), m, kk, rows, t, kk);
                for r in 0..rows {
                    let arow = t.add(r * kk);
                    let bits = row_bits(std::slice::from_raw_parts(arow, kk));
                    if bits != 0 {
                        row_all(bits, arow, n, b.add(p0 * n), c.add((i0 + r) * n));
                    }
                }
                i0 += rows;
            }
            p0 += kk;
        }
    }
}

/// One output row `c[..n] += Σ A(p)·b[p][..n]` over the set bits `p` of `bits`, where
/// `arow[p]` is `A(p)` and `b` row `p` starts at `b + p·n`.
///
/// # Safety
/// `arow` holds a value at every set bit, `b` those rows, `c` `n` values.
#[inline(always)]
unsafe fn row_all(bits: u64, arow: *const f32, n: usize, b: *const f32, c: *mut f32) {
    // SAFETY: by the caller's contract.
    unsafe {
        // The nets' common widths get their own copy with `n` a constant, so the engine
        // addresses `b` rows with shifts and fixed offsets.
        match n {
            64 => row_n::<64>(bits, arow, n, b, c),
            32 => row_n::<32>(bits, arow, n, b, c),
            // The ensemble's action gradient: 8 columns and a 2-column tail in one walk.
            // Merging the tail into the last block for every width instead (row_n choosing
            // `row::<W, T>`) measured 5–11% slower on this product, so only 10 gets it.
            10 => row::<2, 2>(bits, arow, n, b, c),
            _ => row_n::<0>(bits, arow, n, b, c),
        }
    }
}

/// [`row_all`] with `n` fixed to `N` (0: as passed).
///
/// # Safety
/// As [`row_all`].
#[inline(always)]
unsafe fn row_n<const N: usize>(bits: u64, arow: *const f32, n: usize, b: *const f32, c: *mut f32) {
    let n = if N == 0 { n } else { N };
    // SAFETY (whole body): by the caller's contract.
    unsafe {
        let vec_cols = n - n % 4;
        let mut j0 = 0;
        if N != 0 {
            while j0 + 32 <= vec_cols {
                row::<8, 0>(bits, arow, n, b.add(j0), c.add(j0));
                j0 += 32;
            }
        }
        while j0 + 24 <= vec_cols {
            row::<6, 0>(bits, arow, n, b.add(j0), c.add(j0));
            j0 += 24;
        }
        for (w, cols) in [(4, 16), (2, 8), (1, 4)] {
            if j0 + cols <= vec_cols {
                match w {
                    4 => row::<4, 0>(bits, arow, n, b.add(j0), c.add(j0)),
                    2 => row::<2, 0>(bits, arow, n, b.add(j0), c.add(j0)),
                    _ => row::<1, 0>(bits, arow, n, b.add(j0), c.add(j0)),
                }
                j0 += cols;
            }
        }
        let (bt, ct) = (b.add(vec_cols), c.add(vec_cols));
        match n - vec_cols {
            0 => {}
            1 => row::<0, 1>(bits, arow, n, bt, ct),
            2 => row::<0, 2>(bits, arow, n, bt, ct),
            _ => row::<0, 3>(bits, arow, n, bt, ct),
        }
    }
}

/// `width` (1–3) values from `at` in the low lanes of a v128, the others zero: loads touch
/// only those values.
///
/// # Safety
/// `at` holds `width` values.
#[inline(always)]
unsafe fn load_partial(width: usize, at: *const f32) -> v128 {
    // SAFETY: each load covers `width` values at most.
    unsafe {
        match width {
            1 => v128_load32_zero(at as *const u32),
            2 => v128_load64_zero(at as *const u64),
            _ => v128_load32_lane::<2>(v128_load64_zero(at as *const u64), at.add(2) as *const u32),
        }
    }
}

/// Stores the low `width` (1–3) lanes of `v` at `at`.
///
/// # Safety
/// `at` has room for `width` values.
#[inline(always)]
unsafe fn store_partial(width: usize, v: v128, at: *mut f32) {
    // SAFETY: each store covers `width` values at most.
    unsafe {
        match width {
            1 => v128_store32_lane::<0>(v, at as *mut u32),
            2 => v128_store64_lane::<0>(v, at as *mut u64),
            _ => {
                v128_store64_lane::<0>(v, at as *mut u64);
                v128_store32_lane::<2>(v, at.add(2) as *mut u32);
            }
        }
    }
}

/// `4·W` columns of one output row (`c`, and `b` row 0, start at its first column), and
/// with `T` > 0 a last partial vector of `T` more columns (zero-padded, see
/// [`load_partial`]): the terms for the set bits of `bits`, in ascending order.
///
/// # Safety
/// As [`row_all`], with the `4·W + T` columns inside `c` and every `b` row.
#[inline(always)]
unsafe fn row<const W: usize, const T: usize>(
    mut bits: u64,
    arow: *const f32,
    n: usize,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): offsets stay inside the operands by the caller's contract;
    // v128 loads and stores need no alignment.
    unsafe {
        let mut acc: [v128; W] = std::array::from_fn(|g| v128_load(c.add(4 * g) as *const v128));
        let ct = c.add(4 * W);
        let mut tail = if T > 0 {
            load_partial(T, ct)
        } else {
            f32x4_splat(0.0)
        };
        while bits != 0 {
            let p = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let av = f32x4_splat(*arow.add(p));
            let bp = b.add(p * n);
            for (g, acc) in acc.iter_mut().enumerate() {
                let bv = v128_load(bp.add(4 * g) as *const v128);
                *acc = f32x4_add(*acc, f32x4_mul(av, bv));
            }
            if T > 0 {
                tail = f32x4_add(tail, f32x4_mul(av, load_partial(T, bp.add(4 * W))));
            }
        }
        for (g, acc) in acc.iter().enumerate() {
            v128_store(c.add(4 * g) as *mut v128, *acc);
        }
        if T > 0 {
            store_partial(T, tail, ct);
        }
    }
}

/// `N ≤ 4` output columns: 4 rows in the lanes, one v128 per column; a lane whose `A` is
/// zero keeps its accumulator (a bit select). Full groups of 4 rows go through
/// [`narrow_groups`], the last 1–3 rows one value at a time.
///
/// # Safety
/// As [`gemm`] with `n == N`.
unsafe fn narrow<const TA: bool, const N: usize>(
    m: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): rows past `m` read and write nothing (their lanes hold 0).
    unsafe {
        let mut i0 = 0;
        // Each accumulator waits on its own add and select every term, so one group of 4
        // rows is latency-bound: groups of 16 rows keep several chains in flight.
        let g = if TA && N <= 2 { 4 } else { 2 };
        while i0 + 4 * g <= m {
            if g == 4 {
                narrow_groups::<TA, N, 4>(i0, m, k, a, b, c);
            } else {
                narrow_groups::<TA, N, 2>(i0, m, k, a, b, c);
            }
            i0 += 4 * g;
        }
        while i0 + 4 <= m {
            narrow_groups::<TA, N, 1>(i0, m, k, a, b, c);
            i0 += 4;
        }
        if i0 == m {
            return;
        }
        // The last 1–3 rows, one value at a time; the missing lanes hold 0.
        let live = m - i0;
        let lane = |r: usize, at: usize, v: *const f32| if r < live { *v.add(at) } else { 0.0 };
        let mut acc: [v128; N] = std::array::from_fn(|q| {
            let cv = |r: usize| lane(r, (i0 + r) * N + q, c);
            f32x4(cv(0), cv(1), cv(2), cv(3))
        });
        for p in 0..k {
            let ai = |r: usize| if TA { p * m + i0 + r } else { (i0 + r) * k + p };
            let av = f32x4(
                lane(0, ai(0), a),
                lane(1, ai(1), a),
                lane(2, ai(2), a),
                lane(3, ai(3), a),
            );
            let nz = f32x4_ne(av, f32x4_splat(0.0));
            for (q, acc) in acc.iter_mut().enumerate() {
                let prod = f32x4_mul(av, f32x4_splat(*b.add(p * N + q)));
                *acc = v128_bitselect(f32x4_add(*acc, prod), *acc, nz);
            }
        }
        for (q, acc) in acc.iter().enumerate() {
            let mut col = [0f32; 4];
            v128_store(col.as_mut_ptr() as *mut v128, *acc);
            for (r, &v) in col.iter().enumerate().take(live) {
                *c.add((i0 + r) * N + q) = v;
            }
        }
    }
}

/// [`narrow`] for the `4·G` full rows from `i0`, `G` groups of 4 side by side.
///
/// # Safety
/// As [`narrow`], with `i0 + 4·G ≤ m`.
#[inline(always)]
unsafe fn narrow_groups<const TA: bool, const N: usize, const G: usize>(
    i0: usize,
    m: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): rows i0..i0 + 4·G are inside `a` and `c`.
    unsafe {
        let mut acc: [[v128; N]; G] = std::array::from_fn(|g| {
            std::array::from_fn(|q| {
                let cv = |r: usize| *c.add((i0 + 4 * g + r) * N + q);
                f32x4(cv(0), cv(1), cv(2), cv(3))
            })
        });
        let mut step = |p: usize, av: [v128; G]| {
            let bq: [v128; N] = std::array::from_fn(|q| f32x4_splat(*b.add(p * N + q)));
            for (acc, av) in acc.iter_mut().zip(av) {
                let nz = f32x4_ne(av, f32x4_splat(0.0));
                for (acc, bq) in acc.iter_mut().zip(bq) {
                    *acc = v128_bitselect(f32x4_add(*acc, f32x4_mul(av, bq)), *acc, nz);
                }
            }
        };
        if TA {
            for p in 0..k {
                let col = a.add(p * m + i0);
                step(
                    p,
                    std::array::from_fn(|g| v128_load(col.add(4 * g) as *const v128)),
                );
            }
        } else {
            let row = |r: usize| a.add((i0 + r) * k);
            let k4 = k - k % 4;
            let mut p = 0;
            while p < k4 {
                let cols: [[v128; 4]; G] = std::array::from_fn(|g| {
                    let ld = |r: usize| v128_load(row(4 * g + r).add(p) as *const v128);
                    transpose4([ld(0), ld(1), ld(2), ld(3)])
                });
                // `q` picks the same column out of every group's block.
                #[allow(clippy::needless_range_loop)]
                for q in 0..4 {
                    step(p + q, std::array::from_fn(|g| cols[g][q]));
                }
                p += 4;
            }
            for p in k4..k {
                step(
                    p,
                    std::array::from_fn(|g| {
                        let at = |r: usize| *row(4 * g + r).add(p);
                        f32x4(at(0), at(1), at(2), at(3))
                    }),
                );
            }
        }
        for (g, acc) in acc.iter().enumerate() {
            for (q, acc) in acc.iter().enumerate() {
                let mut col = [0f32; 4];
                v128_store(col.as_mut_ptr() as *mut v128, *acc);
                for (r, &v) in col.iter().enumerate() {
                    *c.add((i0 + 4 * g + r) * N + q) = v;
                }
            }
        }
    }
}

/// The columns of the 4×4 matrix whose rows are `v`.
#[inline(always)]
fn transpose4(v: [v128; 4]) -> [v128; 4] {
    let t0 = i32x4_shuffle::<0, 4, 1, 5>(v[0], v[1]);
    let t1 = i32x4_shuffle::<2, 6, 3, 7>(v[0], v[1]);
    let t2 = i32x4_shuffle::<0, 4, 1, 5>(v[2], v[3]);
    let t3 = i32x4_shuffle::<2, 6, 3, 7>(v[2], v[3]);
    [
        i32x4_shuffle::<0, 1, 4, 5>(t0, t2),
        i32x4_shuffle::<2, 3, 6, 7>(t0, t2),
        i32x4_shuffle::<0, 1, 4, 5>(t1, t3),
        i32x4_shuffle::<2, 3, 6, 7>(t1, t3),
    ]
}

/// `dst[j·dst_stride + i] = src[i·src_stride + j]` for `i < rows`, `j < cols`: 4×4 blocks
/// through v128 shuffles, the edges one value at a time.
///
/// # Safety
/// Both strided regions lie inside their buffers.
pub(super) unsafe fn transpose_strided(
    src: *const f32,
    src_stride: usize,
    rows: usize,
    cols: usize,
    dst: *mut f32,
    dst_stride: usize,
) {
    // SAFETY (whole body): every index is inside the regions by the caller's contract;
    // v128 loads and stores need no alignment.
    unsafe {
        let (r4, c4) = (rows - rows % 4, cols - cols % 4);
        let mut i = 0;
        while i < r4 {
            let s = src.add(i * src_stride);
            let mut j = 0;
            while j < c4 {
                let ld = |q: usize| v128_load(s.add(q * src_stride + j) as *const v128);
                let d = dst.add(j * dst_stride + i);
                for (q, col) in transpose4([ld(0), ld(1), ld(2), ld(3)])
                    .into_iter()
                    .enumerate()
                {
                    v128_store(d.add(q * dst_stride) as *mut v128, col);
                }
                j += 4;
            }
            for j in c4..cols {
                for q in 0..4 {
                    *dst.add(j * dst_stride + i + q) = *s.add(q * src_stride + j);
                }
            }
            i += 4;
        }
        for i in r4..rows {
            for j in 0..cols {
                *dst.add(j * dst_stride + i) = *src.add(i * src_stride + j);
            }
        }
    }
}

/// [`super::mul_add_peak`] with v128: twelve chains of `v ← v·y + x`.
pub(super) fn mul_add_peak(rounds: u64) -> f32 {
    let (y, x) = (f32x4_splat(0.999), f32x4_splat(1e-3));
    let mut acc = [f32x4_splat(0.0); 12];
    for _ in 0..rounds {
        for v in acc.iter_mut() {
            *v = f32x4_add(f32x4_mul(*v, y), x);
        }
    }
    let mut lanes = [0f32; 4];
    // SAFETY: `lanes` holds 4 values; v128 stores need no alignment.
    unsafe {
        v128_store(
            lanes.as_mut_ptr() as *mut v128,
            acc.iter().fold(x, |s, &v| f32x4_add(s, v)),
        )
    };
    lanes.iter().sum()
}
