//! Hand-written f32 neural nets for the sensor-net actor and critic (paper Tables III and IV):
//! dense layers with forward and backward passes over batches, Lillicrap initialisation and Adam.
//!
//! Everything works on row-major plain slices with explicit shapes; layers own scratch buffers
//! sized for the largest batch seen so far, so the training loop does not allocate.
//! `tanh` goes through `libm` and no fused multiply-add is used, so native and wasm builds give
//! bit-identical results.

pub mod adam;
pub mod cnn;
pub mod conv;
pub mod dense;
#[cfg(test)]
pub(crate) mod gradcheck;
pub mod init;
pub mod matmul;
pub mod mlp;
pub mod profile;
pub mod tanh;

pub use adam::Adam;
pub use dense::{mse_loss, Activation, Dense};
pub use mlp::{Mlp, MlpParams, MlpSpec};

/// The name of the kernel path the matrix products take in this process (`reference`,
/// `avx2`, `avx512` or `simd128`; see [`matmul::KernelPath`]).
pub fn kernel_path() -> &'static str {
    matmul::KernelPath::active().name()
}

/// The error type of the nets and of the RL code built on them: a message saying what was
/// wrong and, where possible, what was expected.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NnError(pub String);

impl NnError {
    /// An error with the given message.
    pub fn new(msg: impl Into<String>) -> Self {
        NnError(msg.into())
    }
}

impl std::fmt::Display for NnError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for NnError {}

/// Returns an error naming `what` unless `slice` holds exactly `expected` values (f32
/// activations or u8 pixels alike).
pub(crate) fn check_len<T>(what: &str, slice: &[T], expected: usize) -> Result<(), NnError> {
    if slice.len() == expected {
        Ok(())
    } else {
        Err(NnError(format!(
            "{what}: expected {expected} values, got {}",
            slice.len()
        )))
    }
}

/// `dst.copy_from_slice(src)` for a few values (one row of a batch). In wasm a
/// `copy_from_slice` of run-time length becomes `memory.copy`, which V8 runs as an out-of-line
/// call (three per sampled replay row were 3.7% of a wasm DDPG update, and the ensemble's
/// per-row action copies ~3% of its update); four-value vector moves avoid it.
#[inline(always)]
pub(crate) fn copy_row(dst: &mut [f32], src: &[f32]) {
    #[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
    dst.copy_from_slice(src);
    #[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
    {
        use std::arch::wasm32::{v128, v128_load, v128_store};
        debug_assert_eq!(dst.len(), src.len());
        let mut d = dst.chunks_exact_mut(4);
        let mut s = src.chunks_exact(4);
        for (dq, sq) in d.by_ref().zip(s.by_ref()) {
            // SAFETY: both chunks hold 4 values; v128 loads and stores need no alignment.
            unsafe {
                v128_store(
                    dq.as_mut_ptr() as *mut v128,
                    v128_load(sq.as_ptr() as *const v128),
                )
            };
        }
        // At most three values: unrolled, so LLVM does not turn it back into `memory.copy`.
        match (d.into_remainder(), s.remainder()) {
            ([d0], [s0]) => *d0 = *s0,
            ([d0, d1], [s0, s1]) => (*d0, *d1) = (*s0, *s1),
            ([d0, d1, d2], [s0, s1, s2]) => (*d0, *d1, *d2) = (*s0, *s1, *s2),
            _ => {}
        }
    }
}
