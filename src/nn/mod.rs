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

pub use adam::Adam;
pub use dense::{mse_loss, Activation, Dense};
pub use mlp::{Mlp, MlpParams, MlpSpec};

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
