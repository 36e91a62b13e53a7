//! The products against the term-by-term loop, on every kernel path this CPU has, and the
//! choice of path.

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

/// Asserts that every kernel of [`all_kernels`] gives `want`'s bits from `c0`.
#[allow(clippy::too_many_arguments)]
fn assert_every_kernel_gives<const TA: bool>(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    b: &[f32],
    c0: &[f32],
    want: &[f32],
    case: &str,
) {
    let want_bits: Vec<u32> = want.iter().map(|v| v.to_bits()).collect();
    for (name, got) in all_kernels::<TA>(m, k, n, a, b, c0) {
        let got_bits: Vec<u32> = got.iter().map(|v| v.to_bits()).collect();
        assert_eq!(got_bits, want_bits, "{name} ta={TA} {m}×{k}×{n} {case}");
    }
}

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
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        let mut c = c0.to_vec();
        // SAFETY: AVX2 is supported and the slices hold the stated sizes.
        unsafe { avx2::gemm::<TA>(m, k, n, a, b, &mut c) };
        out.push(("avx2", c));
    }
    out
}

/// `len` values in [−1, 1], each exactly 0 with probability `zeros`.
fn with_zeros(len: usize, zeros: f32, rng: &mut Rng) -> Vec<f32> {
    (0..len)
        .map(|_| {
            if rng.uniform_f32(0.0, 1.0) < zeros {
                0.0
            } else {
                rng.uniform_f32(-1.0, 1.0)
            }
        })
        .collect()
}

fn check<const TA: bool>(zeros: f32, seed: u64) {
    let mut rng = Rng::new(seed);
    for &(m, k, n) in &SHAPES {
        // A with a share of exact zeros (ReLU outputs and gradients have about half).
        let a = with_zeros(m * k, zeros, &mut rng);
        let b: Vec<f32> = (0..k * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
        let c0: Vec<f32> = (0..m * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
        let mut want = c0.clone();
        naive::<TA>(m, k, n, &a, &b, &mut want);
        assert_every_kernel_gives::<TA>(m, k, n, &a, &b, &c0, &want, &format!("zeros={zeros}"));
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
fn a_skipped_term_keeps_a_negative_zero() {
    // −0 + 0·b would be +0: every kernel must skip the zero terms, not add them.
    for &(m, k, n) in &SHAPES {
        let a = vec![0.0f32; m * k];
        let b = vec![1.0f32; k * n];
        for ta in [false, true] {
            let got = if ta {
                all_kernels::<true>(m, k, n, &a, &b, &vec![-0.0; m * n])
            } else {
                all_kernels::<false>(m, k, n, &a, &b, &vec![-0.0; m * n])
            };
            for (name, got) in got {
                assert!(
                    got.iter().all(|v| v.to_bits() == (-0.0f32).to_bits()),
                    "{name} ta={ta} {m}×{k}×{n}"
                );
            }
        }
    }
}

#[test]
fn the_dense_product_matches_gemm_acc_when_the_output_holds_no_negative_zero() {
    let mut rng = Rng::new(12);
    // The convolutions' shapes (positions × patch × channels, both directions) and the edges.
    let conv_shapes = [
        (92, 75, 16),
        (84, 144, 32),
        (16, 288, 32),
        (92, 16, 75),
        (84, 32, 144),
    ];
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for &(m, k, n) in SHAPES.iter().chain(&conv_shapes) {
        for zeros in [0.0, 0.5, 1.0] {
            let a = with_zeros(m * k, zeros, &mut rng);
            let b: Vec<f32> = (0..k * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            let random: Vec<f32> = (0..m * n).map(|_| rng.uniform_f32(-1.0, 1.0)).collect();
            for c0 in [vec![0.0; m * n], random] {
                let (mut want, mut got, mut tiles) = (c0.clone(), c0.clone(), c0);
                gemm_acc(m, k, n, &a, &b, &mut want);
                gemm_acc_dense(m, k, n, &a, &b, &mut got);
                tiled(m, k, n, &a, &b, &mut tiles);
                assert_eq!(bits(&got), bits(&want), "{m}×{k}×{n} zeros={zeros}");
                assert_eq!(bits(&tiles), bits(&want), "tiled {m}×{k}×{n} zeros={zeros}");
            }
        }
    }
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

/// The kernels [`all_kernels`] runs besides the dispatcher and the reference loop.
fn vector_kernels_run() -> Vec<&'static str> {
    let (a, b) = ([1.0f32; 4], [1.0f32; 4]);
    all_kernels::<false>(2, 2, 2, &a, &b, &[0.0; 4])
        .into_iter()
        .map(|(name, _)| name)
        .filter(|&name| name != "dispatch" && name != "reference")
        .collect()
}

#[test]
fn the_tests_run_every_vector_path_this_cpu_has() {
    let mut want: Vec<&str> = KernelPath::supported_paths()
        .into_iter()
        .filter(|&p| p != KernelPath::Reference && p != KernelPath::Simd128)
        .map(KernelPath::name)
        .collect();
    let mut got = vector_kernels_run();
    want.sort_unstable();
    got.sort_unstable();
    assert_eq!(got, want);
    #[cfg(target_arch = "x86_64")]
    assert_eq!(got.contains(&"avx2"), std::is_x86_feature_detected!("avx2"));
}

/// `len` values in [−1, 1]; a share `zeros` of them exactly zero, half of those −0.
fn with_signed_zeros(len: usize, zeros: f32, rng: &mut Rng) -> Vec<f32> {
    (0..len)
        .map(|_| {
            if rng.uniform_f32(0.0, 1.0) < zeros {
                if rng.next_u64() & 1 == 0 {
                    0.0
                } else {
                    -0.0
                }
            } else {
                rng.uniform_f32(-1.0, 1.0)
            }
        })
        .collect()
}

/// Compares every kernel with the naive loop, bit for bit, on one shape; `A` has a share
/// `zeros` of ±0, and the output starts with a share `zeros` of ±0 too.
fn check_shape<const TA: bool>(m: usize, k: usize, n: usize, zeros: f32, rng: &mut Rng) {
    let a = with_signed_zeros(m * k, zeros, rng);
    // Magnitudes spread over many binades, so that a different rounding order would show.
    let b: Vec<f32> = (0..k * n)
        .map(|_| rng.uniform_f32(-1.0, 1.0) * (1u32 << rng.below(20)) as f32)
        .collect();
    let c0 = with_signed_zeros(m * n, zeros, rng);
    let mut want = c0.clone();
    // The naive loop adds every term: it matches the skipping kernels wherever no −0
    // accumulator meets a zero term, so it is only the reference for outputs that start
    // nonzero; the reference loop (which skips) is checked against it on the rest below.
    naive::<TA>(m, k, n, &a, &b, &mut want);
    let mut reference_c = c0.clone();
    reference::<TA>(m, k, n, &a, &b, &mut reference_c);
    for (q, (&w, &r)) in want.iter().zip(&reference_c).enumerate() {
        if c0[q] != 0.0 {
            assert_eq!(
                w.to_bits(),
                r.to_bits(),
                "reference ta={TA} {m}×{k}×{n} at {q}"
            );
        }
    }
    assert_every_kernel_gives::<TA>(
        m,
        k,
        n,
        &a,
        &b,
        &c0,
        &reference_c,
        &format!("zeros={zeros}"),
    );
}

#[test]
fn every_kernel_matches_the_reference_bit_for_bit_at_every_edge_width() {
    let mut rng = Rng::new(13);
    // Every width up to 73 (each remainder of 4, 8 and 16 lanes, the narrow kernels' 1–4, the
    // row walk's 64 columns per pass and past it) and around 128.
    let widths: Vec<usize> = (1..=73).chain([127, 128, 129]).collect();
    let rows = [1, 2, 3, 7, 8, 9, 15, 16, 17, 24, 31, 32, 33, 40, 47, 64, 65];
    let depths = [1, 2, 7, 8, 9, 63, 64, 65, 130];
    for (t, &n) in widths.iter().enumerate() {
        // Every width meets four row counts and four depths; all-zero `A` shows whether the
        // −0 outputs keep their sign.
        for s in 0..4 {
            let m = rows[(t + 5 * s) % rows.len()];
            let k = depths[(t + 3 * s) % depths.len()];
            for zeros in [0.0, 0.5, 1.0] {
                check_shape::<false>(m, k, n, zeros, &mut rng);
                check_shape::<true>(m, k, n, zeros, &mut rng);
            }
        }
    }
}

#[test]
fn every_kernel_matches_the_reference_bit_for_bit_on_random_shapes() {
    let mut rng = Rng::new(14);
    for _ in 0..300 {
        let (m, k, n) = (1 + rng.below(70), 1 + rng.below(140), 1 + rng.below(140));
        let zeros = [0.0, 0.3, 0.7, 1.0][rng.below(4)];
        if rng.next_u64() & 1 == 0 {
            check_shape::<false>(m, k, n, zeros, &mut rng);
        } else {
            check_shape::<true>(m, k, n, zeros, &mut rng);
        }
    }
}

#[test]
fn the_transposes_match_the_index_swap_at_every_edge() {
    let mut rng = Rng::new(15);
    for rows in [1, 3, 7, 8, 9, 15, 16, 17, 33, 64, 66] {
        for cols in [1, 2, 7, 8, 9, 16, 17, 31, 64, 65] {
            let a: Vec<f32> = (0..rows * cols)
                .map(|_| rng.uniform_f32(-1.0, 1.0))
                .collect();
            let mut want = vec![0.0f32; rows * cols];
            for i in 0..rows {
                for j in 0..cols {
                    want[j * rows + i] = a[i * cols + j];
                }
            }
            let mut got = vec![f32::NAN; rows * cols];
            transpose(rows, cols, &a, &mut got);
            assert_eq!(got, want, "transpose {rows}×{cols}");
            let mut blocks = vec![f32::NAN; rows * cols];
            transpose_blocks(rows, cols, &a, &mut blocks);
            assert_eq!(blocks, want, "transpose_blocks {rows}×{cols}");
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                let mut got = vec![f32::NAN; rows * cols];
                // SAFETY: AVX2 is supported and both slices hold rows·cols values.
                unsafe { avx2::transpose(rows, cols, &a, &mut got) };
                assert_eq!(got, want, "avx2 transpose {rows}×{cols}");
            }
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx512f") {
                let mut got = vec![f32::NAN; rows * cols];
                // SAFETY: AVX-512F is supported and both slices hold rows·cols values.
                unsafe { avx512::transpose(rows, cols, &a, &mut got) };
                assert_eq!(got, want, "avx512 transpose {rows}×{cols}");
            }
        }
    }
}

#[test]
fn a_kernel_path_is_chosen_by_name_and_refused_when_this_machine_lacks_it() {
    let best = KernelPath::best();
    assert!(best.supported());
    assert_eq!(KernelPath::supported_paths()[0], best);
    assert_eq!(KernelPath::choose(None), Ok(best));
    assert_eq!(KernelPath::choose(Some("")), Ok(best));
    assert_eq!(
        KernelPath::choose(Some(" reference ")),
        Ok(KernelPath::Reference)
    );
    for p in KernelPath::ALL {
        assert_eq!(KernelPath::from_name(p.name()), Some(p));
        let chosen = KernelPath::choose(Some(p.name()));
        if p.supported() {
            assert_eq!(chosen, Ok(p));
        } else {
            let err = chosen.unwrap_err().0;
            assert!(
                err.contains("cannot run") && err.contains("reference"),
                "{err}"
            );
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        assert!(!KernelPath::Simd128.supported());
        assert_eq!(
            KernelPath::Avx2.supported(),
            std::is_x86_feature_detected!("avx2")
        );
        let want = if std::is_x86_feature_detected!("avx512f") {
            KernelPath::Avx512
        } else if std::is_x86_feature_detected!("avx2") {
            KernelPath::Avx2
        } else {
            KernelPath::Reference
        };
        assert_eq!(best, want);
    }
    for bad in ["AVX2", "sse", "avx2,avx512", "reference\nx"] {
        let err = KernelPath::choose(Some(bad)).unwrap_err().0;
        assert!(
            err.contains("not a kernel path") && !err.contains('\n'),
            "{bad}: {err}"
        );
    }
    // The active path is one this machine runs, and stays the same.
    let active = KernelPath::active();
    assert!(active.supported());
    assert_eq!(KernelPath::active(), active);
}
