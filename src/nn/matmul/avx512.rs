//! AVX-512: a row's columns in up to four zmm (64 columns) per walk over its nonzero terms;
//! the last zmm of a row is masked. Narrow products put 16 rows in the lanes, and transposes go
//! 16×16 blocks at a time through registers.

use super::{a_index, for_nonzero_rows, row_bits, NARROW};
use std::arch::x86_64::{
    __m512, __mmask16, _mm512_add_ps, _mm512_castpd_ps, _mm512_castps_pd, _mm512_cmp_ps_mask,
    _mm512_loadu_ps, _mm512_mask_add_ps, _mm512_mask_storeu_ps, _mm512_maskz_loadu_ps,
    _mm512_mul_ps, _mm512_set1_ps, _mm512_setzero_ps, _mm512_shuffle_f32x4, _mm512_unpackhi_pd,
    _mm512_unpackhi_ps, _mm512_unpacklo_pd, _mm512_unpacklo_ps, _CMP_NEQ_UQ,
};

/// The lanes of a zmm that hold columns `< width` (of 16).
fn lanes(width: usize) -> __mmask16 {
    if width >= 16 {
        0xffff
    } else {
        (1u16 << width) - 1
    }
}

/// # Safety
/// The CPU supports AVX-512F; `a`, `b`, `c` hold at least `m·k`, `k·n`, `m·n` values.
#[target_feature(enable = "avx512f")]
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
            return;
        }
        for_nonzero_rows::<TA>(a, m, k, row_bits, |i, bits, p0| {
            let mut j0 = 0;
            while j0 < n {
                let w = (n - j0).min(64);
                match w.div_ceil(16) {
                    4 => row::<TA, 4>(i, j0, w, bits, p0, m, k, n, a, b, c),
                    3 => row::<TA, 3>(i, j0, w, bits, p0, m, k, n, a, b, c),
                    2 => row::<TA, 2>(i, j0, w, bits, p0, m, k, n, a, b, c),
                    _ => row::<TA, 1>(i, j0, w, bits, p0, m, k, n, a, b, c),
                }
                j0 += 64;
            }
        });
    }
}

/// `dst[cols×rows] = srcᵀ`, in blocks of 16×16 transposed in registers ([`transpose16`]).
///
/// # Safety
/// The CPU supports AVX-512F; both slices hold `rows·cols` values.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn transpose(rows: usize, cols: usize, src: &[f32], dst: &mut [f32]) {
    let (s, d) = (src.as_ptr(), dst.as_mut_ptr());
    // SAFETY (whole body): every load and store is masked to rows < `rows`, columns < `cols`.
    unsafe {
        let mut i0 = 0;
        while i0 < rows {
            let live_rows = (rows - i0).min(16);
            let mut j0 = 0;
            while j0 < cols {
                let live_cols = (cols - j0).min(16);
                let block = transpose16(s.add(i0 * cols + j0), cols, live_rows, live_cols);
                for (j, v) in block.iter().enumerate().take(live_cols) {
                    _mm512_mask_storeu_ps(d.add((j0 + j) * rows + i0), lanes(live_rows), *v);
                }
                j0 += 16;
            }
            i0 += 16;
        }
    }
}

/// The transpose of the `rows × cols` block (each at most 16) at `src`, whose rows are
/// `stride` values apart: vector `j` holds column `j`, rows in the lanes (zero past `rows`, and
/// every vector past `cols` zero). Three rounds of in-register shuffles: pairs of rows, pairs
/// of pairs, then 128-bit lanes (48 shuffles instead of 16 gathers).
///
/// # Safety
/// The CPU supports AVX-512F; the block's values lie inside the operand.
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn transpose16(src: *const f32, stride: usize, rows: usize, cols: usize) -> [__m512; 16] {
    // SAFETY (whole body): loads are masked to the block's columns, and rows past `rows` are
    // not read.
    unsafe {
        let live = lanes(cols);
        let r: [__m512; 16] = std::array::from_fn(|i| {
            if i < rows {
                _mm512_maskz_loadu_ps(live, src.add(i * stride))
            } else {
                _mm512_setzero_ps()
            }
        });
        // Within each 128-bit lane: [a0 b0 a1 b1] and [a2 b2 a3 b3] for rows a, b.
        let t: [__m512; 16] = std::array::from_fn(|q| {
            let (a, b) = (r[q & !1], r[q | 1]);
            if q % 2 == 0 {
                _mm512_unpacklo_ps(a, b)
            } else {
                _mm512_unpackhi_ps(a, b)
            }
        });
        // [a0 b0 c0 d0] … : u[4g + c] holds column c of each lane's 4 columns, rows 4g..4g+4.
        let u: [__m512; 16] = std::array::from_fn(|q| {
            let (g, c) = (q / 4, q % 4);
            let (lo, hi) = (t[4 * g + c / 2], t[4 * g + 2 + c / 2]);
            let (lo, hi) = (_mm512_castps_pd(lo), _mm512_castps_pd(hi));
            _mm512_castpd_ps(if c % 2 == 0 {
                _mm512_unpacklo_pd(lo, hi)
            } else {
                _mm512_unpackhi_pd(lo, hi)
            })
        });
        // Lanes 0 and 2 (or 1 and 3) of row groups 0 and 1 (or 2 and 3).
        let v: [__m512; 16] = std::array::from_fn(|q| {
            let (half, c) = (q / 8, q % 8);
            let (a, b) = (u[8 * half + c % 4], u[8 * half + 4 + c % 4]);
            if c < 4 {
                _mm512_shuffle_f32x4::<0x88>(a, b)
            } else {
                _mm512_shuffle_f32x4::<0xdd>(a, b)
            }
        });
        std::array::from_fn(|j| {
            let (a, b) = (v[j % 8], v[8 + j % 8]);
            if j < 8 {
                _mm512_shuffle_f32x4::<0x88>(a, b)
            } else {
                _mm512_shuffle_f32x4::<0xdd>(a, b)
            }
        })
    }
}

/// Columns `j0..j0 + width` of row `i` (`width ≤ 16·W`): the terms `p0 + bit` for the set
/// bits of `bits`.
///
/// # Safety
/// As [`gemm`], with the row and columns inside `c`.
#[allow(clippy::too_many_arguments)]
#[inline]
#[target_feature(enable = "avx512f")]
unsafe fn row<const TA: bool, const W: usize>(
    i: usize,
    j0: usize,
    width: usize,
    mut bits: u64,
    p0: usize,
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): offsets stay inside the operands by the caller's contract;
    // masked-off lanes are neither read nor written.
    unsafe {
        let mask: [__mmask16; W] = std::array::from_fn(|g| lanes(width.saturating_sub(16 * g)));
        let cp = c.add(i * n + j0);
        let mut acc: [__m512; W] =
            std::array::from_fn(|g| _mm512_maskz_loadu_ps(mask[g], cp.add(16 * g)));
        while bits != 0 {
            let p = p0 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let av = _mm512_set1_ps(*a.add(a_index::<TA>(i, p, m, k)));
            let bp = b.add(p * n + j0);
            for (g, acc) in acc.iter_mut().enumerate() {
                let bv = _mm512_maskz_loadu_ps(mask[g], bp.add(16 * g));
                *acc = _mm512_add_ps(*acc, _mm512_mul_ps(av, bv));
            }
        }
        for (g, acc) in acc.iter().enumerate() {
            _mm512_mask_storeu_ps(cp.add(16 * g), mask[g], *acc);
        }
    }
}

/// `N ≤ 4` output columns: 16 rows in the lanes, one zmm per column; a lane whose `A` is
/// zero keeps its accumulator (a masked add).
///
/// # Safety
/// As [`gemm`] with `n == N`.
#[target_feature(enable = "avx512f")]
unsafe fn narrow<const TA: bool, const N: usize>(
    m: usize,
    k: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
) {
    // SAFETY (whole body): lanes past `m` are masked off in every load and store, and the
    // blocks transposed lie inside `a`.
    unsafe {
        let mut i0 = 0;
        while i0 < m {
            let live = super::avx512::lanes(m - i0);
            let mut acc = [_mm512_setzero_ps(); N];
            for (q, acc) in acc.iter_mut().enumerate() {
                let mut col = [0f32; 16];
                for (r, v) in col.iter_mut().enumerate().take(m - i0) {
                    *v = *c.add((i0 + r) * N + q);
                }
                *acc = _mm512_loadu_ps(col.as_ptr());
            }
            // Sixteen terms at a time: a non-transposed `a` gives them as the transpose of its
            // 16×16 block, so that each term's column of 16 rows is one vector.
            let mut p0 = 0;
            while p0 < k {
                let terms = (k - p0).min(16);
                let block = if TA {
                    [_mm512_setzero_ps(); 16]
                } else {
                    transpose16(a.add(i0 * k + p0), k, (m - i0).min(16), terms)
                };
                for (j, &column) in block.iter().enumerate().take(terms) {
                    let p = p0 + j;
                    let av = if TA {
                        _mm512_maskz_loadu_ps(live, a.add(p * m + i0))
                    } else {
                        column
                    };
                    let nz = _mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(av, _mm512_setzero_ps());
                    for (q, acc) in acc.iter_mut().enumerate() {
                        let prod = _mm512_mul_ps(av, _mm512_set1_ps(*b.add(p * N + q)));
                        *acc = _mm512_mask_add_ps(*acc, nz, *acc, prod);
                    }
                }
                p0 += 16;
            }
            for (q, acc) in acc.iter().enumerate() {
                let mut col = [0f32; 16];
                _mm512_mask_storeu_ps(col.as_mut_ptr(), 0xffff, *acc);
                for (r, &v) in col.iter().enumerate().take(m - i0) {
                    *c.add((i0 + r) * N + q) = v;
                }
            }
            i0 += 16;
        }
    }
}

/// [`super::mul_add_peak`] with zmm: twelve chains of `v ← v·y + x`.
///
/// # Safety
/// The CPU supports AVX-512F.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn mul_add_peak(rounds: u64) -> f32 {
    let (y, x) = (_mm512_set1_ps(0.999), _mm512_set1_ps(1e-3));
    let mut acc = [_mm512_setzero_ps(); 12];
    for _ in 0..rounds {
        for v in acc.iter_mut() {
            *v = _mm512_add_ps(_mm512_mul_ps(*v, y), x);
        }
    }
    let mut lanes = [0f32; 16];
    // SAFETY: `lanes` holds 16 values.
    unsafe {
        _mm512_mask_storeu_ps(
            lanes.as_mut_ptr(),
            0xffff,
            acc.iter().fold(x, |s, &v| _mm512_add_ps(s, v)),
        )
    };
    lanes.iter().sum()
}
