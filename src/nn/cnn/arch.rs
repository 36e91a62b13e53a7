//! The two nets' fixed shapes (Tables I and II), the frame they read and the layout of their
//! weights in agent files.

use crate::json::{FromJson, ToJson};

use crate::nn::conv::ConvShape;
use crate::nn::dense::Activation;

/// Height of a frame fed to the nets (the 96-row observation without its 12-row dashboard).
pub const FRAME_H: usize = 84;
/// Width of a frame.
pub const FRAME_W: usize = 96;
/// Colour channels of one frame (RGB).
pub const FRAME_C: usize = 3;
/// Bytes in one frame, `FRAME_H·FRAME_W·FRAME_C`.
pub const FRAME_LEN: usize = FRAME_H * FRAME_W * FRAME_C;
/// Width of one action: steer and gas/brake.
pub const ACTION_DIM: usize = 2;
/// Width of the critic's action input: the previous action, then the evaluated one.
pub const CRITIC_ACTION_INPUTS: usize = 2 * ACTION_DIM;

/// Half-width of the uniform range of the final layer's weights and biases.
pub(super) const FINAL_LAYER_RANGE: f32 = 3e-3;

/// A conv geometry known to be valid; used only in `const` items, so an invalid one is a
/// compile-time error rather than a run-time panic.
const fn conv(
    in_h: usize,
    in_w: usize,
    in_c: usize,
    out_c: usize,
    k: usize,
    s: usize,
) -> ConvShape {
    match ConvShape::new(in_h, in_w, in_c, out_c, k, s) {
        Some(shape) => shape,
        None => panic!("invalid convolution geometry"),
    }
}

/// The fixed architecture of one of the two nets.
pub(super) struct Arch {
    /// Name used in error messages and agent files.
    pub(super) name: &'static str,
    pub(super) convs: [ConvShape; 3],
    /// Width of the vector concatenated to the flattened features (the critic's actions).
    pub(super) extra: usize,
    /// Width and activation of each dense layer, first to last.
    pub(super) dense: &'static [(usize, Activation)],
}

/// Table I.
pub(super) const ACTOR_ARCH: Arch = Arch {
    name: "CnnActor",
    convs: [
        conv(FRAME_H, FRAME_W, FRAME_C, 16, 5, 4),
        conv(20, 23, 16, 32, 3, 3),
        conv(6, 7, 32, 32, 3, 3),
    ],
    extra: 0,
    // The final tanh is applied by [`CnnActor`] itself, which keeps the pre-activations for the
    // pre-tanh penalty of [`CnnActor::backward`].
    dense: &[(64, Activation::Relu), (ACTION_DIM, Activation::Identity)],
};

/// Table II.
pub(super) const CRITIC_ARCH: Arch = Arch {
    name: "CnnCritic",
    convs: [
        conv(FRAME_H, FRAME_W, 2 * FRAME_C, 32, 5, 4),
        conv(20, 23, 32, 64, 3, 3),
        conv(6, 7, 64, 64, 3, 3),
    ],
    extra: CRITIC_ACTION_INPUTS,
    dense: &[
        (128, Activation::Relu),
        (64, Activation::Relu),
        (32, Activation::Relu),
        (1, Activation::Identity),
    ],
};

/// One parametrised layer as the paper's tables list it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LayerInfo {
    /// Layer name, also used in agent files (`conv1`…, `dense1`…).
    pub name: String,
    /// Output shape of one sample (`[h, w, c]` for a convolution, `[units]` for a dense layer).
    pub output_shape: Vec<usize>,
    /// Number of parameters (weights and biases).
    pub param_count: usize,
}

/// The weights of one layer as stored in agent files.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct CnnLayerWeights {
    /// Layer name as in [`LayerInfo::name`].
    pub name: String,
    /// `[k, k, in, out]` for a convolution, `[in, out]` for a dense layer.
    pub kernel_shape: Vec<usize>,
    /// The kernel, row-major in `kernel_shape`.
    pub kernel: Vec<f32>,
    /// Empty for a convolution (they have no bias).
    pub bias: Vec<f32>,
}

/// A network's weights as stored in agent files, validated against the architecture on load
/// ([`CnnActor::load_weights`], [`CnnCritic::load_weights`]).
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct CnnWeights {
    /// `"CnnActor"` or `"CnnCritic"`.
    pub net: String,
    /// Every parametrised layer, first to last.
    pub layers: Vec<CnnLayerWeights>,
}
