//! The matrix products a dense layer needs, `c += A·b` with `A` either `a` or `aᵀ`.
//!
//! Semantics, identical in every build: each output element is accumulated in one fixed order —
//! shared index `p` ascending, starting from the value already in `c`, one rounded multiply and
//! one rounded add per term, no fused multiply-add — and **a term whose `A(i, p)` is exactly zero
//! is skipped**. Skipping changes no value (`x + 0·b = x` for finite `b`; the nets' weights are
//! checked finite after every update) except that an accumulator holding exactly −0 keeps its
//! sign. It is what makes these products fast: the inputs of most layers are ReLU outputs, and the
//! gradients flowing back through a ReLU are zero wherever it was off, so about half of all terms
//! vanish. Results are therefore bit-identical between the reference loop, AVX2, AVX-512 and
//! wasm simd128, natively and in the browser (the tests compare them on every path the CPU has).
//!
//! The vector kernels take one output row at a time: the row's nonzero shared indices become a
//! bit mask, and the row's columns (up to 64 at once) stay in vector registers while the set bits
//! are walked. Products with at most `NARROW` (4) columns (the 1- and 2-wide output layers) put
//! rows in the vector lanes instead (16 per zmm, 8 per ymm, 4 per v128), with a lane mask doing
//! the skipping.
//!
//! Which kernels run is chosen once per process ([`KernelPath::active`]): AVX-512 if the CPU
//! has it, else AVX2, else the reference loop; simd128 in wasm. `RACER_KERNELS` forces a path.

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

mod path;
pub use path::{KernelPath, KERNELS_VAR};

use super::profile::span;
use std::cell::Cell;

thread_local! {
    /// Multiply-adds this thread's products were asked for so far (see [`requested_macs`]).
    static REQUESTED_MACS: Cell<u64> = const { Cell::new(0) };
}

/// The multiply-adds every product of this thread so far was asked for, `m·k·n` each: dense,
/// the zero terms the kernels skip included. A benchmark divides it by the updates run to get
/// the work one update stands for against the machine's ceiling ([`mul_add_peak`]).
pub fn requested_macs() -> u64 {
    REQUESTED_MACS.with(Cell::get)
}

/// Counts a product `m×k·k×n` in [`requested_macs`].
fn count(m: usize, k: usize, n: usize) {
    REQUESTED_MACS.with(|c| c.set(c.get().wrapping_add((m * k * n) as u64)));
}

/// `rounds` of multiply-then-add (one rounded multiply, one rounded add: no fused multiply-add,
/// as the products) on twelve independent vectors of the kernel path's width, in registers:
/// the most multiply-adds a second this core can do with the products' instructions. Returns
/// the multiply-adds done and a value that depends on every one (so none is optimised away).
pub fn mul_add_peak(rounds: u64) -> (u64, f32) {
    match KernelPath::active() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the path is AVX-512 only on a CPU found to support AVX-512F.
        KernelPath::Avx512 => (rounds * 12 * 16, unsafe { avx512::mul_add_peak(rounds) }),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the path is AVX2 only on a CPU found to support AVX2.
        KernelPath::Avx2 => (rounds * 12 * 8, unsafe { avx2::mul_add_peak(rounds) }),
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        KernelPath::Simd128 => (rounds * 12 * 4, simd128::mul_add_peak(rounds)),
        _ => {
            let mut acc = [0f32; 12];
            for _ in 0..rounds {
                for (q, v) in acc.iter_mut().enumerate() {
                    *v = *v * 0.999 + 1e-3 * q as f32;
                }
            }
            (rounds * 12, acc.iter().sum())
        }
    }
}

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

/// Panics unless the operands hold the sizes a product `m×k·k×n` states. The vector kernels
/// index through raw pointers: this check is what makes that sound.
fn check_operands(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &[f32]) {
    assert!(
        a.len() >= m * k && b.len() >= k * n && c.len() >= m * n,
        "gemm {m}×{k}×{n}: operands of {}, {} and {} values",
        a.len(),
        b.len(),
        c.len()
    );
}

fn dispatch<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    span("products", || product::<TA>(m, k, n, a, b, c));
}

fn product<const TA: bool>(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    check_operands(m, k, n, a, b, c);
    count(m, k, n);
    if m == 0 || n == 0 || k == 0 {
        return;
    }
    match KernelPath::active() {
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx512 => {
            // SAFETY: the path is AVX-512 only on a CPU found to support AVX-512F
            // (`KernelPath::supported`), and the slices hold the stated sizes.
            unsafe { avx512::gemm::<TA>(m, k, n, a, b, c) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx2 => {
            // SAFETY: the path is AVX2 only on a CPU found to support AVX2
            // (`KernelPath::supported`), and the slices hold the stated sizes.
            unsafe { avx2::gemm::<TA>(m, k, n, a, b, c) }
        }
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        KernelPath::Simd128 => {
            // SAFETY: the slices hold the stated sizes.
            unsafe { simd128::gemm::<TA>(m, k, n, a, b, c) }
        }
        _ => reference::<TA>(m, k, n, a, b, c),
    }
}

/// `c[m×n] += a[m×k] · b[k×n]` for a `c` that holds no −0 on entry: the convolutions'
/// product, whose `c` starts as +0 and whose `a` (the im2col matrix of frames, or a layer's
/// gradient) is long and narrow.
///
/// It gives [`gemm_acc`]'s bits, with whichever loop is faster for these shapes: AVX-512 and
/// wasm simd128 take [`gemm_acc`]'s kernels; the AVX2 and reference paths take [`tiled`], which
/// adds every term (zero or not) with a block of `c` in registers instead of reloading an
/// output row per term. Adding a zero term changes `x + 0·b = x` only when `x` is −0 (`b`
/// finite), and an accumulator that starts at +0 never becomes −0, since a sum is −0 only when
/// both of its terms are.
///
/// # Panics
/// If a slice is shorter than its stated size (the callers check shapes first).
pub fn gemm_acc_dense(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    match KernelPath::active() {
        KernelPath::Avx512 | KernelPath::Simd128 => gemm_acc(m, k, n, a, b, c),
        KernelPath::Avx2 | KernelPath::Reference => {
            check_operands(m, k, n, a, b, c);
            count(m, k, n);
            span("products", || tiled(m, k, n, a, b, c));
        }
    }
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

/// Rows and columns of the output block [`tiled`] keeps in registers.
const TILE_ROWS: usize = 4;
const TILE_COLS: usize = 16;

multiversion! {
    #[cfg_attr(target_arch = "wasm32", allow(dead_code))]
    /// [`gemm_acc_dense`]'s loop on CPUs without AVX-512: `TILE_ROWS × TILE_COLS` blocks of `c` in registers while `p`
    /// walks ascending; the leftover rows and columns take the same order.
    fn tiled(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
        let mut i0 = 0;
        while i0 + TILE_ROWS <= m {
            let (a01, a23) = a[i0 * k..(i0 + TILE_ROWS) * k].split_at(2 * k);
            let (a0, a1) = a01.split_at(k);
            let (a2, a3) = a23.split_at(k);
            let mut j0 = 0;
            while j0 + TILE_COLS <= n {
                let mut acc = [[0f32; TILE_COLS]; TILE_ROWS];
                for (r, row) in acc.iter_mut().enumerate() {
                    row.copy_from_slice(&c[(i0 + r) * n + j0..][..TILE_COLS]);
                }
                let a_cols = a0.iter().zip(a1).zip(a2.iter().zip(a3));
                for (brow, ((&x0, &x1), (&x2, &x3))) in b.chunks_exact(n).zip(a_cols) {
                    // A fixed-size view lets LLVM drop the bounds checks and keep `acc` in
                    // registers.
                    let Ok(brow) = <&[f32; TILE_COLS]>::try_from(&brow[j0..j0 + TILE_COLS]) else {
                        continue;
                    };
                    for (row, x) in acc.iter_mut().zip([x0, x1, x2, x3]) {
                        for (cq, &bq) in row.iter_mut().zip(brow) {
                            *cq += x * bq;
                        }
                    }
                }
                for (r, row) in acc.iter().enumerate() {
                    c[(i0 + r) * n + j0..][..TILE_COLS].copy_from_slice(row);
                }
                j0 += TILE_COLS;
            }
            for i in i0..i0 + TILE_ROWS {
                row_tail(i, j0, k, n, a, b, c);
            }
            i0 += TILE_ROWS;
        }
        for i in i0..m {
            row_tail(i, 0, k, n, a, b, c);
        }
    }
}

/// Columns `j0..n` of row `i` of [`tiled`], in the same order.
#[inline(always)]
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
fn row_tail(i: usize, j0: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    // No columns left (n a multiple of the tile): without this the walk over `p` below
    // still ran, an empty inner loop per term (over half of the CNN's product instructions).
    if j0 >= n {
        return;
    }
    let row = &mut c[i * n + j0..(i + 1) * n];
    for (p, &av) in a[i * k..(i + 1) * k].iter().enumerate() {
        for (cq, &bq) in row.iter_mut().zip(&b[p * n + j0..(p + 1) * n]) {
            *cq += av * bq;
        }
    }
}

/// Bit `p − p0` of `masks[r]` is set where `A(i0 + r, p) ≠ 0`, for `p0 ≤ p < p1` (at most
/// [`CHUNK`] indices) and `r < rows`. Written as plain loops over contiguous memory so each
/// kernel's target features vectorise them, except non-transposed rows, whose bits come from
/// `bits_of` (a kernel's own [`row_bits`]).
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
    bits_of: &impl Fn(&[f32]) -> u64,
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
                *mask = bits_of(row);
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
/// with no nonzero term in the chunk are not called. `bits_of` gives the bits of a row of
/// non-transposed `A` ([`row_bits`], or a kernel's own).
///
/// # Safety
/// `a` holds the `A` operand of a product with `m` rows and shared dimension `k`.
#[allow(dead_code)]
#[inline(always)]
unsafe fn for_nonzero_rows<const TA: bool>(
    a: *const f32,
    m: usize,
    k: usize,
    bits_of: impl Fn(&[f32]) -> u64,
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
            unsafe { nonzero_masks::<TA>(a, i0, rows, p0, p1, m, k, &bits_of, &mut masks) };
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

/// The AVX-512 kernels (x86_64, picked at run time).
#[cfg(target_arch = "x86_64")]
mod avx512;

/// The AVX2 kernels (x86_64, picked at run time).
#[cfg(target_arch = "x86_64")]
mod avx2;

/// The wasm simd128 kernels.
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
mod simd128;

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
/// so `δ·Wᵀ` runs through the row kernels. With AVX-512 16×16 blocks are transposed in registers
/// (three rounds of shuffles); with AVX2 8×8 blocks of ymm shuffles; in wasm 4×4 blocks of
/// v128 shuffles; elsewhere 8×8 blocks of plain loops.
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
    span("transposes", || match KernelPath::active() {
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx512 => {
            // SAFETY: the path is AVX-512 only on a CPU found to support AVX-512F, and both
            // slices hold rows·cols values.
            unsafe { avx512::transpose(rows, cols, src, dst) }
        }
        #[cfg(target_arch = "x86_64")]
        KernelPath::Avx2 => {
            // SAFETY: the path is AVX2 only on a CPU found to support AVX2, and both slices
            // hold rows·cols values.
            unsafe { avx2::transpose(rows, cols, src, dst) }
        }
        #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
        KernelPath::Simd128 => {
            // SAFETY: both slices hold rows·cols values.
            unsafe {
                simd128::transpose_strided(src.as_ptr(), cols, rows, cols, dst.as_mut_ptr(), rows)
            }
        }
        _ => transpose_blocks(rows, cols, src, dst),
    })
}

#[cfg(test)]
mod tests;
