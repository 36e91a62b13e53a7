//! The paper's CNN baseline actor and critic (§III-A, Tables I and II), with exactly the tables'
//! layer shapes and parameter counts (23,410 and 103,873).
//!
//! Inputs, where the paper is silent:
//! - Frames are the 84×96×3 crop of the 96×96 observation (the tables' input height is 84:
//!   gym's bottom 12-row dashboard is cut off), passed as `u8` and mapped to [0, 1] inside the
//!   first convolution, so replay buffers store bytes, never f32 images.
//! - The actor sees only the current frame.
//! - The critic's 6 input channels are two consecutive frames, previous then current, stacked
//!   per pixel (channels 0–2 previous, 3–5 current). Its 4 action inputs are the previous action
//!   and the action being evaluated (steer, gas/brake each), in that order, so `∂Q/∂a` for the
//!   actor update is columns 2–3 of [`CnnCritic::action_grad`].
//!
//! Every convolution and hidden dense layer is followed by a ReLU; the actor ends in tanh, the
//! critic is linear. Initialisation follows DDPG (Lillicrap et al.): hidden layers (including the
//! convolutions, whose fan-in is `k·k·in_c`) draw from U(±1/√fan_in), the final layer from
//! U(±3·10⁻³).
//!
//! All parameters of a network live in one flat vector with a gradient vector of the same
//! layout, layer after layer (a conv kernel `[k][k][in][out]`, a dense kernel `[in][out]` then
//! its bias), so an Adam step, a soft target update or a finiteness check is one loop.

mod arch;
mod net;

pub use self::arch::{
    CnnLayerWeights, CnnWeights, LayerInfo, ACTION_DIM, CRITIC_ACTION_INPUTS, FRAME_C, FRAME_H,
    FRAME_LEN, FRAME_W,
};
use self::arch::{ACTOR_ARCH, CRITIC_ARCH};
use self::net::{batch_of, Backprop, CnnNet};
use super::{check_len, NnError};
use crate::json::{At, FromJson, ReadError, ToJson, Writer};
use crate::rng::Rng;

/// The methods both nets share, delegated to their [`CnnNet`].
macro_rules! shared_net_methods {
    () => {
        /// Total number of parameters (weights and biases of every layer).
        pub fn param_count(&self) -> usize {
            self.net.params.len()
        }

        /// The parametrised layers with their output shapes and parameter counts, as in the
        /// paper's table.
        pub fn layers(&self) -> Vec<LayerInfo> {
            self.net.layers()
        }

        /// All parameters, layer after layer.
        pub fn params(&self) -> &[f32] {
            &self.net.params
        }

        /// All parameters, mutable (initialisation experiments, tests).
        pub fn params_mut(&mut self) -> &mut [f32] {
            &mut self.net.params
        }

        /// The accumulated gradients, aligned with [`Self::params`].
        pub fn grads(&self) -> &[f32] {
            &self.net.grads
        }

        /// Parameters and gradients together, for an optimiser step (`Adam::step`).
        pub fn params_and_grads(&mut self) -> (&mut [f32], &[f32]) {
            (&mut self.net.params, &self.net.grads)
        }

        /// Sets every accumulated gradient to zero (before each update's backward pass).
        pub fn zero_grad(&mut self) {
            self.net.grads.fill(0.0);
        }

        /// Soft target update `θ ← τ·θ_other + (1 − τ)·θ` (DDPG's target tracking, τ ≪ 1).
        pub fn soft_update_from(&mut self, other: &Self, tau: f32) {
            self.net.soft_update_from(&other.net, tau);
        }

        /// True if no parameter is NaN or infinite (a diverged update makes this false).
        pub fn all_finite(&self) -> bool {
            self.net.params.iter().all(|v| v.is_finite())
        }

        /// The weights layer by layer, for an agent file.
        pub fn weights(&self) -> CnnWeights {
            self.net.to_weights()
        }

        /// Copies `w` into the parameters after checking the net's name and every layer's
        /// name and shapes; on error the parameters are unchanged.
        pub fn load_weights(&mut self, w: &CnnWeights) -> Result<(), NnError> {
            self.net.load_weights(w)
        }
    };
}

/// The CNN actor of Table I: one 84×96×3 frame → (steer, gas/brake) in [−1, 1]².
#[derive(Clone, Debug)]
pub struct CnnActor {
    net: CnnNet,
    /// The final layer's pre-tanh outputs of the last forward pass, `[batch × 2]`.
    pre: Vec<f32>,
    /// `tanh(pre)`: the actions of the last forward pass.
    out: Vec<f32>,
    /// `dL/d(pre)` being assembled by the backward pass.
    grad_pre: Vec<f32>,
}

impl CnnActor {
    /// A freshly initialised actor; the whole initialisation is fixed by `rng`'s state.
    pub fn new(rng: &mut Rng) -> Self {
        CnnActor {
            net: CnnNet::new(&ACTOR_ARCH, rng),
            pre: Vec::new(),
            out: Vec::new(),
            grad_pre: Vec::new(),
        }
    }

    /// Actions for a batch of frames (`[batch × FRAME_LEN]` bytes, NHWC): `[batch × 2]`.
    pub fn forward(&mut self, frames: &[u8]) -> Result<&[f32], NnError> {
        let batch = batch_of("CnnActor frames", frames.len(), FRAME_LEN)?;
        let pre = self.net.forward(frames, &[], batch)?;
        self.pre.clear();
        self.pre.extend_from_slice(pre);
        self.out.clear();
        self.out.extend_from_slice(pre);
        crate::nn::tanh::tanh_in_place(&mut self.out);
        Ok(&self.out)
    }

    /// The pre-tanh outputs of the last forward pass (`[batch × 2]`): how far into tanh's
    /// flat tails the actor has pushed its actions.
    pub fn pre_activations(&self) -> &[f32] {
        &self.pre
    }

    /// Backward pass for the last forward pass of the loss `L + pre_l2 · Σ pre²`, where
    /// `grad_actions` is `dL/d(action)` (`[batch × 2]`) and `pre` the pre-tanh outputs; the
    /// parameter gradients are added to [`CnnActor::grads`].
    ///
    /// The penalty is why tanh lives here rather than in the last dense layer: at a saturated
    /// output `1 − tanh²` is ~0, so `dL/d(action)` alone can no longer move the action, while
    /// Adam, which divides by the gradient's own scale, keeps stepping outward for as long as
    /// the sign holds. The penalty's gradient `2·pre_l2·pre` does not vanish there and pulls
    /// the pre-activation back to where the critic's gradient acts.
    pub fn backward(&mut self, grad_actions: &[f32], pre_l2: f32) -> Result<(), NnError> {
        check_len("CnnActor action gradient", grad_actions, self.out.len())?;
        self.grad_pre.clear();
        let rows = grad_actions.iter().zip(&self.out).zip(&self.pre);
        self.grad_pre
            .extend(rows.map(|((&g, &y), &p)| g * (1.0 - y * y) + 2.0 * pre_l2 * p));
        self.net
            .backward(&self.grad_pre, Backprop::Full)
            .map(|_| ())
    }

    shared_net_methods!();
}

/// The CNN critic of Table II: (previous frame, current frame, previous action, action) → Q.
#[derive(Clone, Debug)]
pub struct CnnCritic {
    net: CnnNet,
    /// The two frames interleaved per pixel into the 6-channel input.
    stacked: Vec<u8>,
}

impl CnnCritic {
    /// A freshly initialised critic; the whole initialisation is fixed by `rng`'s state.
    pub fn new(rng: &mut Rng) -> Self {
        CnnCritic {
            net: CnnNet::new(&CRITIC_ARCH, rng),
            stacked: Vec::new(),
        }
    }

    /// Q values `[batch × 1]` for `prev_frames` and `frames` (each `[batch × FRAME_LEN]` bytes)
    /// and `actions` (`[batch × 4]`: previous action, then the evaluated action).
    pub fn forward(
        &mut self,
        prev_frames: &[u8],
        frames: &[u8],
        actions: &[f32],
    ) -> Result<&[f32], NnError> {
        let batch = batch_of("CnnCritic actions", actions.len(), CRITIC_ACTION_INPUTS)?;
        check_len("CnnCritic previous frames", prev_frames, batch * FRAME_LEN)?;
        check_len("CnnCritic frames", frames, batch * FRAME_LEN)?;
        self.stacked.resize(2 * batch * FRAME_LEN, 0);
        let pixels = prev_frames
            .chunks_exact(FRAME_C)
            .zip(frames.chunks_exact(FRAME_C));
        for (dst, (p, c)) in self.stacked.chunks_exact_mut(2 * FRAME_C).zip(pixels) {
            dst[..FRAME_C].copy_from_slice(p);
            dst[FRAME_C..].copy_from_slice(c);
        }
        self.net.forward(&self.stacked, actions, batch)
    }

    /// Backward pass for the last forward pass: `grad_q` is `dL/dQ` (`[batch × 1]`). Adds every
    /// parameter gradient to [`CnnCritic::grads`] and returns `dL/d(actions)` (`[batch × 4]`).
    pub fn backward(&mut self, grad_q: &[f32]) -> Result<&[f32], NnError> {
        self.net.backward(grad_q, Backprop::Full)
    }

    /// `dL/d(actions)` (`[batch × 4]`) for the last forward pass, through the dense head only and
    /// leaving the parameter gradients untouched: the actor update's `∂Q/∂a` (columns 2–3).
    pub fn action_grad(&mut self, grad_q: &[f32]) -> Result<&[f32], NnError> {
        self.net.backward(grad_q, Backprop::ExtraOnly)
    }

    shared_net_methods!();
}

/// Serde for both nets through [`CnnWeights`], validated on load.
macro_rules! json_through_weights {
    ($net:ident) => {
        impl ToJson for $net {
            fn write(&self, w: &mut Writer) {
                self.weights().write(w);
            }
        }

        impl FromJson for $net {
            fn read(at: At<'_>) -> Result<Self, ReadError> {
                let w = CnnWeights::read(at)?;
                let mut net = $net::new(&mut Rng::new(0));
                net.load_weights(&w).map_err(|e| at.fail(e.to_string()))?;
                Ok(net)
            }
        }
    };
}

json_through_weights!(CnnActor);
json_through_weights!(CnnCritic);

#[cfg(test)]
mod tests;
