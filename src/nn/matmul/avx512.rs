//! AVX-512: a row's columns in up to four zmm (64 columns) per walk over its nonzero terms;
//! the last zmm of a row is masked. Narrow products put 16 rows in the lanes.

use super::{a_index, for_nonzero_rows, row_bits, NARROW};
use std::arch::x86_64::{
    __m512, __mmask16, _mm512_add_ps, _mm512_cmp_ps_mask, _mm512_loadu_ps, _mm512_mask_add_ps,
    _mm512_mask_i32gather_ps, _mm512_mask_storeu_ps, _mm512_maskz_loadu_ps, _mm512_mul_ps,
    _mm512_mullo_epi32, _mm512_set1_epi32, _mm512_set1_ps, _mm512_setr_epi32, _mm512_setzero_ps,
    _CMP_NEQ_UQ,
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

/// `dst[cols×rows] = srcᵀ`: destination row j is source column j, gathered 16 rows at a time.
///
/// # Safety
/// The CPU supports AVX-512F; both slices hold `rows·cols < 2^31` values.
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn transpose(rows: usize, cols: usize, src: &[f32], dst: &mut [f32]) {
    let (s, d) = (src.as_ptr(), dst.as_mut_ptr());
    // SAFETY (whole body): gathered and stored lanes are masked to rows < `rows`.
    unsafe {
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let stride = _mm512_mullo_epi32(lane, _mm512_set1_epi32(cols as i32));
        let mut i0 = 0;
        while i0 < rows {
            let live = lanes(rows - i0);
            for j in 0..cols {
                let v = _mm512_mask_i32gather_ps::<4>(
                    _mm512_setzero_ps(),
                    live,
                    stride,
                    s.add(i0 * cols + j),
                );
                _mm512_mask_storeu_ps(d.add(j * rows + i0), live, v);
            }
            i0 += 16;
        }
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
    // SAFETY (whole body): lanes past `m` are masked off in every load, gather and store.
    unsafe {
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        // Offsets of rows i0..i0+16 within a column of non-transposed `a` (row stride k).
        // k·15 fits i32: the dispatcher only runs products whose operands exist in memory,
        // and a row stride of 2^27 floats would be half a gigabyte per row.
        let stride = _mm512_mullo_epi32(lane, _mm512_set1_epi32(k as i32));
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
            for p in 0..k {
                let av = if TA {
                    _mm512_maskz_loadu_ps(live, a.add(p * m + i0))
                } else {
                    _mm512_mask_i32gather_ps::<4>(
                        _mm512_setzero_ps(),
                        live,
                        stride,
                        a.add(i0 * k + p),
                    )
                };
                let nz = _mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(av, _mm512_setzero_ps());
                for (q, acc) in acc.iter_mut().enumerate() {
                    let prod = _mm512_mul_ps(av, _mm512_set1_ps(*b.add(p * N + q)));
                    *acc = _mm512_mask_add_ps(*acc, nz, *acc, prod);
                }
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
