//! AVX2 (without FMA): a row's columns in up to eight ymm (64 columns) per walk over its
//! nonzero terms, the last ymm of a row masked (`vmaskmovps`) when the width is not a multiple
//! of 8. Narrow products put 8 rows per ymm, 16 or 32 rows at a time. Every lane takes one
//! rounded multiply and one rounded add per term, as the reference loop does.

use super::{a_index, for_nonzero_rows, NARROW};
use std::arch::x86_64::{
    __m256, __m256i, _mm256_add_ps, _mm256_blendv_ps, _mm256_cmp_ps, _mm256_loadu_ps,
    _mm256_loadu_si256, _mm256_maskload_ps, _mm256_maskstore_ps, _mm256_movemask_ps, _mm256_mul_ps,
    _mm256_permute2f128_ps, _mm256_set1_ps, _mm256_setr_ps, _mm256_setzero_ps, _mm256_shuffle_ps,
    _mm256_storeu_ps, _mm256_unpackhi_ps, _mm256_unpacklo_ps, _mm_cmp_ps, _mm_loadu_ps,
    _mm_movemask_ps, _mm_setzero_ps, _CMP_NEQ_UQ,
};

/// Eight lanes on, then eight off: a window of 8 from offset `8 − w` turns the first `w` on.
static LANE_WINDOW: [i32; 16] = [-1, -1, -1, -1, -1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0];

/// The `vmaskmovps` mask of the lanes that hold columns `< width` (of 8).
///
/// # Safety
/// The CPU supports AVX2.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn lanes(width: usize) -> __m256i {
    let w = width.min(8);
    // SAFETY: offsets 0..=8 leave 8 values of the 16 to load; loadu needs no alignment.
    unsafe { _mm256_loadu_si256(LANE_WINDOW.as_ptr().add(8 - w) as *const __m256i) }
}

/// Bit `q` is set where `row[q] ≠ 0` (`row.len() ≤ 64`): eight values per compare and
/// `movemask`, four, then one at a time.
///
/// # Safety
/// The CPU supports AVX2.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn row_bits(row: &[f32]) -> u64 {
    let mut bits = 0u64;
    let mut eights = row.chunks_exact(8);
    let mut base = 0;
    // SAFETY (whole body): each load covers one chunk of `row`; loadu needs no alignment.
    unsafe {
        for block in eights.by_ref() {
            let v = _mm256_loadu_ps(block.as_ptr());
            let nz = _mm256_cmp_ps::<_CMP_NEQ_UQ>(v, _mm256_setzero_ps());
            bits |= (_mm256_movemask_ps(nz) as u32 as u64) << base;
            base += 8;
        }
        let rest = eights.remainder();
        let mut fours = rest.chunks_exact(4);
        for quad in fours.by_ref() {
            let v = _mm_loadu_ps(quad.as_ptr());
            let nz = _mm_cmp_ps::<_CMP_NEQ_UQ>(v, _mm_setzero_ps());
            bits |= (_mm_movemask_ps(nz) as u32 as u64) << base;
            base += 4;
        }
        for (q, &v) in fours.remainder().iter().enumerate() {
            bits |= ((v != 0.0) as u64) << (base + q);
        }
    }
    bits
}

/// # Safety
/// The CPU supports AVX2; `a`, `b`, `c` hold at least `m·k`, `k·n`, `m·n` values.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn gemm<const TA: bool>(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c: &mut [f32],
) {
    let (a, b, c) = (a.as_ptr(), b.as_ptr(), c.as_mut_ptr());
    // SAFETY (whole body): every block below stays inside the operands, and the CPU supports
    // AVX2.
    unsafe {
        if n <= NARROW {
            match n {
                1 => narrow::<TA, 1>(m, k, a, b, c),
                2 => narrow::<TA, 2>(m, k, a, b, c),
                3 => narrow::<TA, 3>(m, k, a, b, c),
                _ => narrow::<TA, 4>(m, k, a, b, c),
            }
            return;
        }
        let bits_of = |row: &[f32]| row_bits(row);
        for_nonzero_rows::<TA>(a, m, k, bits_of, |i, bits, p0| {
            let mut j0 = 0;
            while j0 < n {
                let w = (n - j0).min(64);
                let at = Row {
                    i,
                    width: w,
                    bits,
                    p0,
                    m,
                    k,
                    n,
                };
                let (bj, cj) = (b.add(j0), c.add(i * n + j0));
                match (w.div_ceil(8), w.is_multiple_of(8)) {
                    (8, true) => row::<TA, 8, false>(at, a, bj, cj),
                    (8, false) => row::<TA, 8, true>(at, a, bj, cj),
                    (7, true) => row::<TA, 7, false>(at, a, bj, cj),
                    (7, false) => row::<TA, 7, true>(at, a, bj, cj),
                    (6, true) => row::<TA, 6, false>(at, a, bj, cj),
                    (6, false) => row::<TA, 6, true>(at, a, bj, cj),
                    (5, true) => row::<TA, 5, false>(at, a, bj, cj),
                    (5, false) => row::<TA, 5, true>(at, a, bj, cj),
                    (4, true) => row::<TA, 4, false>(at, a, bj, cj),
                    (4, false) => row::<TA, 4, true>(at, a, bj, cj),
                    (3, true) => row::<TA, 3, false>(at, a, bj, cj),
                    (3, false) => row::<TA, 3, true>(at, a, bj, cj),
                    (2, true) => row::<TA, 2, false>(at, a, bj, cj),
                    (2, false) => row::<TA, 2, true>(at, a, bj, cj),
                    (_, true) => row::<TA, 1, false>(at, a, bj, cj),
                    (_, false) => row::<TA, 1, true>(at, a, bj, cj),
                }
                j0 += 64;
            }
        });
    }
}

/// Where [`row`] works: row `i` of a product `m×k·k×n`, `width` columns, the terms `p0 + q`
/// for the set bits `q` of `bits`.
#[derive(Clone, Copy)]
struct Row {
    i: usize,
    width: usize,
    bits: u64,
    p0: usize,
    m: usize,
    k: usize,
    n: usize,
}

/// `width` columns of one output row (`c`, and `b` row 0, start at its first column) in `W`
/// ymm; with `PART` the last holds fewer than 8 columns and is loaded and stored masked.
///
/// # Safety
/// As [`gemm`], with the row's `width ≤ 8·W` columns inside `c` and every `b` row.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn row<const TA: bool, const W: usize, const PART: bool>(
    at: Row,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    let Row {
        i,
        width,
        mut bits,
        p0,
        m,
        k,
        n,
    } = at;
    // SAFETY (whole body): offsets stay inside the operands by the caller's contract;
    // masked-off lanes are neither read nor written; loadu and storeu need no alignment.
    unsafe {
        let tail = lanes(width - 8 * (W - 1));
        let load = |g: usize, at: *const f32| {
            if PART && g == W - 1 {
                _mm256_maskload_ps(at, tail)
            } else {
                _mm256_loadu_ps(at)
            }
        };
        let mut acc: [__m256; W] = std::array::from_fn(|g| load(g, c.add(8 * g)));
        while bits != 0 {
            let p = p0 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let av = _mm256_set1_ps(*a.add(a_index::<TA>(i, p, m, k)));
            let bp = b.add(p * n);
            for (g, acc) in acc.iter_mut().enumerate() {
                *acc = _mm256_add_ps(*acc, _mm256_mul_ps(av, load(g, bp.add(8 * g))));
            }
        }
        for (g, acc) in acc.iter().enumerate() {
            if PART && g == W - 1 {
                _mm256_maskstore_ps(c.add(8 * g), tail, *acc);
            } else {
                _mm256_storeu_ps(c.add(8 * g), *acc);
            }
        }
    }
}

/// `N ≤ 4` output columns: 8 rows in the lanes, one ymm per column and group of 8 rows; a lane
/// whose `A` is zero keeps its accumulator (a blend). Full groups go through
/// [`narrow_groups`], 32 or 16 rows at a time, the last 1–7 rows through [`narrow_tail`].
///
/// # Safety
/// As [`gemm`] with `n == N`.
#[target_feature(enable = "avx2")]
unsafe fn narrow<const TA: bool, const N: usize>(
    m: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): each call covers rows inside `m`.
    unsafe {
        let mut i0 = 0;
        // Each accumulator waits on its own add and blend every term, so one group of 8 rows
        // is latency-bound: several groups keep several chains in flight.
        if N <= 2 {
            while i0 + 32 <= m {
                narrow_groups::<TA, N, 4>(i0, m, k, a, b, c);
                i0 += 32;
            }
        }
        while i0 + 16 <= m {
            narrow_groups::<TA, N, 2>(i0, m, k, a, b, c);
            i0 += 16;
        }
        while i0 + 8 <= m {
            narrow_groups::<TA, N, 1>(i0, m, k, a, b, c);
            i0 += 8;
        }
        if i0 < m {
            narrow_tail::<TA, N>(i0, m, k, a, b, c);
        }
    }
}

/// The columns of the 8×8 matrix whose rows are `r`.
///
/// # Safety
/// The CPU supports AVX2.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn transpose8(r: [__m256; 8]) -> [__m256; 8] {
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    // Within each 128-bit half, columns 0–3 of rows 0–3 (u0..u3) and of rows 4–7 (u4..u7).
    let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let u1 = _mm256_shuffle_ps::<0xee>(t0, t2);
    let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let u3 = _mm256_shuffle_ps::<0xee>(t1, t3);
    let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let u5 = _mm256_shuffle_ps::<0xee>(t4, t6);
    let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let u7 = _mm256_shuffle_ps::<0xee>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(u0, u4),
        _mm256_permute2f128_ps::<0x20>(u1, u5),
        _mm256_permute2f128_ps::<0x20>(u2, u6),
        _mm256_permute2f128_ps::<0x20>(u3, u7),
        _mm256_permute2f128_ps::<0x31>(u0, u4),
        _mm256_permute2f128_ps::<0x31>(u1, u5),
        _mm256_permute2f128_ps::<0x31>(u2, u6),
        _mm256_permute2f128_ps::<0x31>(u3, u7),
    ]
}

/// Lane `r` of column `q` of output rows `r0..r0 + 8`, or 0 for `r ≥ live`.
///
/// # Safety
/// The CPU supports AVX2; rows `r0..r0 + live` of `c` (`N` values each) exist.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn load_rows<const N: usize>(c: *const f32, r0: usize, live: usize, q: usize) -> __m256 {
    let mut col = [0f32; 8];
    // SAFETY: rows below `live` exist; the stack array holds 8 values.
    unsafe {
        for (r, v) in col.iter_mut().enumerate().take(live) {
            *v = *c.add((r0 + r) * N + q);
        }
        _mm256_loadu_ps(col.as_ptr())
    }
}

/// Stores lanes `r < live` of `v` as column `q` of output rows `r0..r0 + live`.
///
/// # Safety
/// The CPU supports AVX2; rows `r0..r0 + live` of `c` (`N` values each) exist.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn store_rows<const N: usize>(v: __m256, c: *mut f32, r0: usize, live: usize, q: usize) {
    let mut col = [0f32; 8];
    // SAFETY: rows below `live` exist; the stack array holds 8 values.
    unsafe {
        _mm256_storeu_ps(col.as_mut_ptr(), v);
        for (r, &v) in col.iter().enumerate().take(live) {
            *c.add((r0 + r) * N + q) = v;
        }
    }
}

/// [`narrow`] for the `8·G` full rows from `i0`, `G` groups of 8 side by side. Non-transposed
/// `a` is read 8 shared indices at a time and transposed in registers.
///
/// # Safety
/// As [`narrow`], with `i0 + 8·G ≤ m`.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn narrow_groups<const TA: bool, const N: usize, const G: usize>(
    i0: usize,
    m: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): rows i0..i0 + 8·G are inside `a` and `c`; loadu needs no alignment.
    unsafe {
        let mut acc: [[__m256; N]; G] =
            std::array::from_fn(|g| std::array::from_fn(|q| load_rows::<N>(c, i0 + 8 * g, 8, q)));
        let mut step = |p: usize, av: [__m256; G]| {
            let bq: [__m256; N] = std::array::from_fn(|q| _mm256_set1_ps(*b.add(p * N + q)));
            for (acc, av) in acc.iter_mut().zip(av) {
                let nz = _mm256_cmp_ps::<_CMP_NEQ_UQ>(av, _mm256_setzero_ps());
                for (acc, bq) in acc.iter_mut().zip(bq) {
                    let sum = _mm256_add_ps(*acc, _mm256_mul_ps(av, bq));
                    *acc = _mm256_blendv_ps(*acc, sum, nz);
                }
            }
        };
        if TA {
            for p in 0..k {
                let col = a.add(p * m + i0);
                step(p, std::array::from_fn(|g| _mm256_loadu_ps(col.add(8 * g))));
            }
        } else {
            let row = |r: usize| a.add((i0 + r) * k);
            let k8 = k - k % 8;
            let mut p = 0;
            while p < k8 {
                let cols: [[__m256; 8]; G] = std::array::from_fn(|g| {
                    transpose8(std::array::from_fn(|r| {
                        _mm256_loadu_ps(row(8 * g + r).add(p))
                    }))
                });
                // `q` picks the same column out of every group's block.
                #[allow(clippy::needless_range_loop)]
                for q in 0..8 {
                    step(p + q, std::array::from_fn(|g| cols[g][q]));
                }
                p += 8;
            }
            for p in k8..k {
                step(
                    p,
                    std::array::from_fn(|g| {
                        let at = |r: usize| *row(8 * g + r).add(p);
                        _mm256_setr_ps(at(0), at(1), at(2), at(3), at(4), at(5), at(6), at(7))
                    }),
                );
            }
        }
        for (g, acc) in acc.iter().enumerate() {
            for (q, &v) in acc.iter().enumerate() {
                store_rows::<N>(v, c, i0 + 8 * g, 8, q);
            }
        }
    }
}

/// [`narrow`] for the last `m − i0 < 8` rows, whose missing lanes hold 0 and are not stored.
///
/// # Safety
/// As [`narrow`], with `m − 8 < i0 < m`.
#[target_feature(enable = "avx2")]
unsafe fn narrow_tail<const TA: bool, const N: usize>(
    i0: usize,
    m: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    let live = m - i0;
    // SAFETY (whole body): only rows below `m` are read or written.
    unsafe {
        let mut acc: [__m256; N] = std::array::from_fn(|q| load_rows::<N>(c, i0, live, q));
        let mut col = [0f32; 8];
        for p in 0..k {
            for (r, v) in col.iter_mut().enumerate().take(live) {
                *v = *a.add(a_index::<TA>(i0 + r, p, m, k));
            }
            let av = _mm256_loadu_ps(col.as_ptr());
            let nz = _mm256_cmp_ps::<_CMP_NEQ_UQ>(av, _mm256_setzero_ps());
            for (q, acc) in acc.iter_mut().enumerate() {
                let sum = _mm256_add_ps(*acc, _mm256_mul_ps(av, _mm256_set1_ps(*b.add(p * N + q))));
                *acc = _mm256_blendv_ps(*acc, sum, nz);
            }
        }
        for (q, &v) in acc.iter().enumerate() {
            store_rows::<N>(v, c, i0, live, q);
        }
    }
}

/// `dst[cols×rows] = srcᵀ`: 8×8 blocks transposed in registers, the edges one value at a
/// time.
///
/// # Safety
/// The CPU supports AVX2; both slices hold `rows·cols` values.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn transpose(rows: usize, cols: usize, src: &[f32], dst: &mut [f32]) {
    let (s, d) = (src.as_ptr(), dst.as_mut_ptr());
    // SAFETY (whole body): every index is below rows·cols; loadu and storeu need no alignment.
    unsafe {
        let (r8, c8) = (rows - rows % 8, cols - cols % 8);
        let mut i = 0;
        while i < r8 {
            let si = s.add(i * cols);
            let mut j = 0;
            while j < c8 {
                let block = transpose8(std::array::from_fn(|q| {
                    _mm256_loadu_ps(si.add(q * cols + j))
                }));
                for (q, v) in block.into_iter().enumerate() {
                    _mm256_storeu_ps(d.add((j + q) * rows + i), v);
                }
                j += 8;
            }
            for j in c8..cols {
                for q in 0..8 {
                    *d.add(j * rows + i + q) = *si.add(q * cols + j);
                }
            }
            i += 8;
        }
        for i in r8..rows {
            for j in 0..cols {
                *d.add(j * rows + i) = *s.add(i * cols + j);
            }
        }
    }
}

/// [`super::mul_add_peak`] with ymm: twelve chains of `v ← v·y + x`.
///
/// # Safety
/// The CPU supports AVX2.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn mul_add_peak(rounds: u64) -> f32 {
    let (y, x) = (_mm256_set1_ps(0.999), _mm256_set1_ps(1e-3));
    let mut acc = [_mm256_setzero_ps(); 12];
    for _ in 0..rounds {
        for v in acc.iter_mut() {
            *v = _mm256_add_ps(_mm256_mul_ps(*v, y), x);
        }
    }
    let mut lanes = [0f32; 8];
    // SAFETY: `lanes` holds 8 values.
    unsafe {
        _mm256_storeu_ps(
            lanes.as_mut_ptr(),
            acc.iter().fold(x, |s, &v| _mm256_add_ps(s, v)),
        )
    };
    lanes.iter().sum()
}
