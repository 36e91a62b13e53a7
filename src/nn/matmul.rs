//! The matrix products a dense layer needs, `c += A·b` with `A` either `a` or `aᵀ`.
//!
//! Semantics, identical in every build: each output element is accumulated in one fixed order —
//! shared index `p` ascending, starting from the value already in `c`, one rounded multiply and
//! one rounded add per term, no fused multiply-add — and **a term whose `A(i, p)` is exactly zero
//! is skipped**. Skipping changes no value (`x + 0·b = x` for finite `b`; the nets' weights are
//! checked finite after every update) except that an accumulator holding exactly −0 keeps its
//! sign. It is what makes these products fast: the inputs of most layers are ReLU outputs, and the
//! gradients flowing back through a ReLU are zero wherever it was off, so about half of all terms
//! vanish. Results are therefore bit-identical between the reference loop, AVX-512 and wasm
//! simd128, natively and in the browser (the tests compare them).
//!
//! The vector kernels take one output row at a time: the row's nonzero shared indices become a
//! bit mask, and the row's columns (up to 64 at once) stay in vector registers while the set bits
//! are walked. Products with at most `NARROW` (4) columns (the 1- and 2-wide output layers) put 16
//! rows in the vector lanes instead, with a lane mask doing the skipping.

/// Defines `fn $name(args)` whose body is compiled twice, plain and with AVX2 (x86_64 only),
/// the AVX2 copy being picked at run time. AVX2 without FMA only widens vectors; each lane
/// rounds exactly as the scalar code, so results do not change.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        multiversion! { $(#[$m])* $vis fn $name($($arg: $ty),*) -> () $body }
    };
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty $body:block) => {
        $(#[$m])* $vis fn $name($($arg: $ty),*) -> $ret {
            #[inline(always)]
            fn inner($($arg: $ty),*) -> $ret $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            unsafe fn avx2($($arg: $ty),*) -> $ret {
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

/// Products with at most this many output columns use the rows-in-lanes kernel.
const NARROW: usize = 4;

/// Shared indices handled per bit mask.
const CHUNK: usize = 64;

/// `c[m×n] += a[m×k] · b[k×n]`, all row-major; terms with `a[i][p] == 0` are skipped.
///
/// # Panics
/// If a slice is shorter than its stated size (the callers check shapes first).
pub fn gemm_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    dispatch::<false>(m, k, n, a, b, c)
}

/// `c[m×n] += aᵀ · b` where `a` is stored row-major as `[k×m]` (so `aᵀ` is `[m×k]`) and `b` is
/// `[k×n]`; terms with `a[p][i] == 0` are skipped. This is the weight-gradient product
/// `dW += xᵀ · δ` without transposing `x`.
///
/// # Panics
/// If a slice is shorter than its stated size (the callers check shapes first).
pub fn gemm_tn_acc(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    dispatch::<true>(m, k, n, a, b, c)
}

fn dispatch<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    // The vector kernels index through raw pointers: these checks are what makes that sound.
    assert!(
        a.len() >= m * k && b.len() >= k * n && c.len() >= m * n,
        "gemm {m}×{k}×{n}: operands of {}, {} and {} values",
        a.len(),
        b.len(),
        c.len()
    );
    if m == 0 || n == 0 || k == 0 {
        return;
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F and the slices hold the stated sizes.
            unsafe { avx512::gemm::<TA>(m, k, n, a, b, c) };
            return;
        }
    }
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    {
        // SAFETY: the slices hold the stated sizes.
        unsafe { simd128::gemm::<TA>(m, k, n, a, b, c) };
        return;
    }
    #[allow(unreachable_code)]
    reference::<TA>(m, k, n, a, b, c)
}

/// `A(i, p)`: `a[i][p]`, or `a[p][i]` when `a` is stored transposed.
#[inline(always)]
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
fn a_index<const TA: bool>(i: usize, p: usize, m: usize, k: usize) -> usize {
    if TA {
        p * m + i
    } else {
        i * k + p
    }
}

multiversion! {
    /// The semantics written plainly (compiled with AVX2 where available, which only widens the
    /// loop over columns): the build for CPUs without AVX-512 and the tests' reference.
    fn reference_mv(ta: bool, m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        for i in 0..m {
            let row = &mut c[i * n..][..n];
            for p in 0..k {
                let av = a[if ta { p * m + i } else { i * k + p }];
                if av != 0.0 {
                    for (cq, &bq) in row.iter_mut().zip(&b[p * n..][..n]) {
                        *cq += av * bq;
                    }
                }
            }
        }
    }
}

fn reference<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    reference_mv(TA, m, k, n, a, b, c)
}

/// Bit `p − p0` of `masks[r]` is set where `A(i0 + r, p) ≠ 0`, for `p0 ≤ p < p1` (at most
/// [`CHUNK`] indices) and `r < rows`. Written as plain loops over contiguous memory so each
/// kernel's target features vectorise them, except wasm's non-transposed rows ([`row_bits`]).
///
/// # Safety
/// `a` holds the `A` operand of a product with `m` rows and shared dimension `k`;
/// `i0 + rows ≤ m`, `p1 ≤ k`, `rows ≤ masks.len()`.
#[allow(clippy::too_many_arguments, dead_code)]
#[inline(always)]
unsafe fn nonzero_masks<const TA: bool>(
    a: *const f32,
    i0: usize,
    rows: usize,
    p0: usize,
    p1: usize,
    m: usize,
    k: usize,
    masks: &mut [u64],
) {
    let masks = &mut masks[..rows];
    masks.fill(0);
    // SAFETY: the slices built here lie inside `a` by the caller's contract.
    unsafe {
        if TA {
            for p in p0..p1 {
                let row = std::slice::from_raw_parts(a.add(p * m + i0), rows);
                let bit = 1u64 << (p - p0);
                for (mask, &v) in masks.iter_mut().zip(row) {
                    *mask |= if v != 0.0 { bit } else { 0 };
                }
            }
        } else {
            for (r, mask) in masks.iter_mut().enumerate() {
                let row = std::slice::from_raw_parts(a.add((i0 + r) * k + p0), p1 - p0);
                *mask = row_bits(row);
            }
        }
    }
}

/// Bit `q` is set where `row[q] ≠ 0` (`row.len() ≤ 64`).
#[inline(always)]
fn row_bits(row: &[f32]) -> u64 {
    let mut bits = 0u64;
    #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
    for (q, &v) in row.iter().enumerate() {
        bits |= ((v != 0.0) as u64) << q;
    }
    // For wasm, LLVM vectorises the loop above two values at a time through i64 lanes and lane
    // extracts; a compare and a `bitmask` take four at once (the products whose `A` is not
    // transposed: 12–25% faster on node), and narrowing four compares to bytes takes sixteen
    // (14 instructions per 16 values instead of 20: 64×64×64 about 5% faster).
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    {
        use std::arch::wasm32::{
            f32x4_ne, f32x4_splat, i16x8_narrow_i32x4, i32x4_bitmask, i8x16_bitmask,
            i8x16_narrow_i16x8, v128, v128_load,
        };
        let zero = f32x4_splat(0.0);
        // Sixteen values per bitmask: the four compares' lanes (all ones or zero) narrowed to
        // bytes keep their value, so the byte mask is the 16 nonzero bits in order.
        let mut sixteens = row.chunks_exact(16);
        let mut base = 0;
        for block in sixteens.by_ref() {
            let p = block.as_ptr() as *const v128;
            // SAFETY: `block` holds 16 values; v128 loads need no alignment.
            let [n0, n1, n2, n3] =
                std::array::from_fn(|q| f32x4_ne(unsafe { v128_load(p.add(q)) }, zero));
            let bytes = i8x16_narrow_i16x8(i16x8_narrow_i32x4(n0, n1), i16x8_narrow_i32x4(n2, n3));
            bits |= u64::from(i8x16_bitmask(bytes)) << base;
            base += 16;
        }
        let row = sixteens.remainder();
        let mut quads = row.chunks_exact(4);
        for (g, quad) in quads.by_ref().enumerate() {
            // SAFETY: `quad` holds 4 values; v128 loads need no alignment.
            let v = unsafe { v128_load(quad.as_ptr() as *const v128) };
            bits |= u64::from(i32x4_bitmask(f32x4_ne(v, zero))) << (base + 4 * g);
        }
        let done = base + row.len() - quads.remainder().len();
        for (q, &v) in quads.remainder().iter().enumerate() {
            bits |= ((v != 0.0) as u64) << (done + q);
        }
    }
    bits
}

/// Rows whose masks are built at once.
const MASK_ROWS: usize = 64;

/// The kernels' common walk: for each chunk of [`CHUNK`] shared indices (ascending) and each row
/// of `A`, calls `row(i, bits, p0)` where bit `p − p0` of `bits` marks a nonzero `A(i, p)`; rows
/// with no nonzero term in the chunk are not called.
///
/// # Safety
/// `a` holds the `A` operand of a product with `m` rows and shared dimension `k`.
#[allow(dead_code)]
#[inline(always)]
unsafe fn for_nonzero_rows<const TA: bool>(
    a: *const f32,
    m: usize,
    k: usize,
    mut row: impl FnMut(usize, u64, usize),
) {
    let mut masks = [0u64; MASK_ROWS];
    let mut p0 = 0;
    while p0 < k {
        let p1 = (p0 + CHUNK).min(k);
        let mut i0 = 0;
        while i0 < m {
            let rows = (m - i0).min(MASK_ROWS);
            // SAFETY: rows i0..i0+rows and indices p0..p1 are inside `a`.
            unsafe { nonzero_masks::<TA>(a, i0, rows, p0, p1, m, k, &mut masks) };
            for (r, &bits) in masks[..rows].iter().enumerate() {
                if bits != 0 {
                    row(i0 + r, bits, p0);
                }
            }
            i0 += rows;
        }
        p0 = p1;
    }
}

/// AVX-512: a row's columns in up to four zmm (64 columns) per walk over its nonzero terms;
/// the last zmm of a row is masked. Narrow products put 16 rows in the lanes.
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{a_index, for_nonzero_rows, NARROW};
    use std::arch::x86_64::{
        __m512, __mmask16, _mm512_add_ps, _mm512_cmp_ps_mask, _mm512_loadu_ps, _mm512_mask_add_ps,
        _mm512_mask_i32gather_ps, _mm512_mask_storeu_ps, _mm512_maskz_loadu_ps, _mm512_mul_ps,
        _mm512_mullo_epi32, _mm512_set1_epi32, _mm512_set1_ps, _mm512_setr_epi32,
        _mm512_setzero_ps, _CMP_NEQ_UQ,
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
            for_nonzero_rows::<TA>(a, m, k, |i, bits, p0| {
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
}

/// wasm simd128: a row's columns in up to six v128 (24 columns) per walk over its nonzero
/// terms, the last 1–3 columns in one zero-padded v128; narrow products put 4 rows per v128, 8
/// or 16 rows at a time.
/// Engines map v128 to the host's 16 xmm registers and keep some for themselves: with eight
/// accumulators V8 spilled two to the stack, six stay in registers (64³: 56 → 36 µs on node).
/// The exception is the 32- and 64-column rows, compiled with `n` a constant: there eight
/// accumulators (two walks for 64 columns instead of three) measured 1–9% faster despite the
/// spills. `aᵀ` is transposed block by block into a stack tile first.
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128 {
    use super::{for_nonzero_rows, row_bits, CHUNK, NARROW};
    use std::arch::wasm32::{
        f32x4, f32x4_add, f32x4_mul, f32x4_ne, f32x4_splat, i32x4_shuffle, v128, v128_bitselect,
        v128_load, v128_load32_lane, v128_load32_zero, v128_load64_zero, v128_store,
        v128_store32_lane, v128_store64_lane,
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
                for_nonzero_rows::<false>(a, m, k, |i, bits, p0| {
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
    unsafe fn gemm_ta_rows(
        m: usize,
        k: usize,
        n: usize,
        a: *const f32,
        b: *const f32,
        c: *mut f32,
    ) {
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
    unsafe fn row_n<const N: usize>(
        bits: u64,
        arow: *const f32,
        n: usize,
        b: *const f32,
        c: *mut f32,
    ) {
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
                _ => v128_load32_lane::<2>(
                    v128_load64_zero(at as *const u64),
                    at.add(2) as *const u32,
                ),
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
            let mut acc: [v128; W] =
                std::array::from_fn(|g| v128_load(c.add(4 * g) as *const v128));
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
}

multiversion! {
    /// [`transpose`] without AVX-512 or wasm simd128: 8×8 blocks, which LLVM turns into register
    /// shuffles instead of one strided scalar store per element.
    fn transpose_blocks(rows: usize, cols: usize, src: &[f32], dst: &mut [f32]) {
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

/// `dst[cols×rows] = srcᵀ` for `src` stored `[rows×cols]`: the backward pass transposes weights
/// so `δ·Wᵀ` runs through the row kernels. With AVX-512 each destination row is gathered 16
/// values at a time (a 64×64 transpose: ~3 → under 1 µs); in wasm 4×4 blocks of v128 shuffles;
/// elsewhere 8×8 blocks.
///
/// # Panics
/// If a slice is shorter than `rows·cols`.
pub fn transpose(rows: usize, cols: usize, src: &[f32], dst: &mut [f32]) {
    assert!(
        src.len() >= rows * cols && dst.len() >= rows * cols,
        "transpose {rows}×{cols}: slices of {} and {} values",
        src.len(),
        dst.len()
    );
    #[cfg(target_arch = "x86_64")]
    {
        // Gather offsets are i32: only matrices below 2^31 values go this way (all of ours).
        if std::is_x86_feature_detected!("avx512f") && rows * cols < (1 << 31) {
            // SAFETY: AVX-512F is supported and both slices hold rows·cols values.
            unsafe { avx512::transpose(rows, cols, src, dst) };
            return;
        }
    }
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    {
        // SAFETY: both slices hold rows·cols values.
        unsafe {
            simd128::transpose_strided(src.as_ptr(), cols, rows, cols, dst.as_mut_ptr(), rows)
        };
        return;
    }
    #[allow(unreachable_code)]
    transpose_blocks(rows, cols, src, dst)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Every term, in order, no skipping.
    fn naive<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        for i in 0..m {
            for j in 0..n {
                let mut s = c[i * n + j];
                for p in 0..k {
                    s += a[a_index::<TA>(i, p, m, k)] * b[p * n + j];
                }
                c[i * n + j] = s;
            }
        }
    }

    /// Shapes of the paper's nets plus every edge of the kernels: narrow widths 1–4, widths
    /// that are not multiples of the vector width, more than 64 columns or shared indices, row
    /// counts that are not multiples of 16.
    const SHAPES: [(usize, usize, usize); 16] = [
        (64, 7, 64),
        (64, 64, 64),
        (64, 64, 2),
        (64, 32, 1),
        (74, 64, 64),
        (5, 66, 33),
        (3, 2, 1),
        (9, 17, 66),
        (13, 9, 10),
        (6, 5, 26),
        (17, 200, 19),
        (8, 129, 16),
        (1, 1, 1),
        (20, 70, 3),
        (19, 3, 4),
        (7, 130, 150),
    ];

    /// Runs every kernel this build has on `a` (as `A`, or stored transposed when `TA`) and
    /// returns their results with names.
    fn all_kernels<const TA: bool>(
        m: usize,
        k: usize,
        n: usize,
        a: &[f32],
        b: &[f32],
        c0: &[f32],
    ) -> Vec<(&'static str, Vec<f32>)> {
        let mut out = Vec::new();
        let mut c = c0.to_vec();
        dispatch::<TA>(m, k, n, a, b, &mut c);
        out.push(("dispatch", c));
        let mut c = c0.to_vec();
        reference::<TA>(m, k, n, a, b, &mut c);
        out.push(("reference", c));
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx512f") {
            let mut c = c0.to_vec();
            // SAFETY: AVX-512F is supported and the slices hold the stated sizes.
            unsafe { avx512::gemm::<TA>(m, k, n, a, b, &mut c) };
            out.push(("avx512", c));
        }
        out
    }

    fn check<const TA: bool>(zeros: f32, seed: u64) {
        let mut rng = Rng::new(seed);
        for &(m, k, n) in &SHAPES {
            // A with a share of exact zeros (ReLU outputs and gradients have about half).
            let a: Vec<f32> = (0..m * k)
                .map(|_| {
                    if rng.uniform_f32(0.0, 1.0) < zeros {
                        0.0
                    } else {
                        rng.uniform_f32(-1.0, 1.0)
                    }
                })
                .collect();
            let b: Vec<f32> = (0..k * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let c0: Vec<f32> = (0..m * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let mut want = c0.clone();
            naive::<TA>(m, k, n, &a, &b, &mut want);
            let want_bits: Vec<u32> = want.iter().map(|v| v.to_bits()).collect();
            for (name, got) in all_kernels::<TA>(m, k, n, &a, &b, &c0) {
                let got_bits: Vec<u32> = got.iter().map(|v| v.to_bits()).collect();
                assert_eq!(
                    got_bits, want_bits,
                    "{name} ta={TA} {m}×{k}×{n} zeros={zeros}"
                );
            }
        }
    }

    #[test]
    fn every_kernel_is_bit_identical_to_the_naive_loop() {
        check::<false>(0.0, 5);
        check::<true>(0.0, 6);
    }

    #[test]
    fn skipping_zero_terms_changes_no_result() {
        check::<false>(0.5, 7);
        check::<true>(0.5, 8);
        check::<false>(0.97, 9);
        check::<true>(1.0, 10);
    }

    #[test]
    fn a_nan_in_a_still_reaches_the_output() {
        for &(m, k, n) in &SHAPES {
            let mut a = vec![0.0f32; m * k];
            a[(m - 1) * k] = f32::NAN; // A(m − 1, 0), not transposed
            let b = vec![1.0f32; k * n];
            for (name, got) in all_kernels::<false>(m, k, n, &a, &b, &vec![0.0; m * n]) {
                assert!(
                    got[(m - 1) * n..].iter().all(|v| v.is_nan()),
                    "{name} {m}×{k}×{n}"
                );
                assert!(
                    got[..(m - 1) * n].iter().all(|&v| v == 0.0),
                    "{name} {m}×{k}×{n}"
                );
            }
        }
    }

    #[test]
    fn transpose_matches_the_index_swap() {
        let mut rng = Rng::new(11);
        for &(m, k, _) in &SHAPES {
            let a: Vec<f32> = (0..m * k).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let mut want = vec![0.0; m * k];
            for i in 0..m {
                for p in 0..k {
                    want[p * m + i] = a[i * k + p];
                }
            }
            let mut got = vec![0.0; m * k];
            transpose(m, k, &a, &mut got);
            assert_eq!(got, want, "transpose {m}×{k}");
            let mut blocks = vec![0.0; m * k];
            transpose_blocks(m, k, &a, &mut blocks);
            assert_eq!(blocks, want, "transpose_blocks {m}×{k}");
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
