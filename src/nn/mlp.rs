//! A small sequential network of dense layers whose parameters live in one flat vector, with an
//! optional extra input concatenated onto the input of one later layer — the critic of
//! Table IV appends the actions after its second layer.

use super::dense::{Activation, Dense};
use super::matmul::multiversion;
use super::{check_len, NnError};
use crate::json::{FromJson, ToJson};

/// An input fed into a later layer: layer `layer` sees `[previous output, extra]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct ExtraInput {
    /// Index of the layer whose input gets the extra values appended (0 = the first layer).
    pub layer: usize,
    /// Number of extra values per row (e.g. the action dimension).
    pub dim: usize,
}

/// The architecture of an [`Mlp`].
#[derive(Clone, Debug, PartialEq, Eq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct MlpSpec {
    /// Number of inputs of the first layer (the state dimension).
    pub input_dim: usize,
    /// Output width and activation of each layer, first to last.
    pub layers: Vec<(usize, Activation)>,
    /// An optional extra input appended to one layer's input.
    pub extra: Option<ExtraInput>,
}

/// One layer's parameters as stored in agent files.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct DenseParams {
    /// Number of inputs.
    pub in_dim: usize,
    /// Number of outputs.
    pub out_dim: usize,
    /// Activation after the affine map.
    pub activation: Activation,
    /// `[in×out]` row-major.
    pub weights: Vec<f32>,
    /// `[out]`.
    pub bias: Vec<f32>,
}

/// A network's parameters as stored in agent files, validated on load against the network
/// they are loaded into.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct MlpParams {
    /// The layers, first to last.
    pub layers: Vec<DenseParams>,
}

/// A sequential multi-layer perceptron with flat parameter and gradient vectors.
#[derive(Clone, Debug)]
pub struct Mlp {
    input_dim: usize,
    extra: Option<ExtraInput>,
    layers: Vec<Dense>,
    /// `offsets[l]..offsets[l + 1]` is layer `l`'s slice of `params` / `grads`.
    offsets: Vec<usize>,
    params: Vec<f32>,
    grads: Vec<f32>,
    /// Copy of the last forward input, `[batch×input]` (layers keep no copy of their input;
    /// inner layers read the previous layer's output instead).
    x0: Vec<f32>,
    /// Copy of the last extra input, `[batch×extra]`, for the backward pass.
    extra_in: Vec<f32>,
}

impl Mlp {
    /// A network with all parameters zero (initialise with [`crate::nn::init::lillicrap`]).
    pub fn new(spec: &MlpSpec) -> Result<Self, NnError> {
        if spec.input_dim == 0 || spec.layers.is_empty() {
            return Err(NnError::new(
                "a network needs a non-zero input dimension and at least one layer",
            ));
        }
        if let Some(e) = spec.extra {
            if e.layer >= spec.layers.len() || e.dim == 0 {
                return Err(NnError(format!(
                    "extra input at layer {} of width {} does not fit a {}-layer network",
                    e.layer,
                    e.dim,
                    spec.layers.len()
                )));
            }
        }
        let mut layers = Vec::with_capacity(spec.layers.len());
        let mut offsets = vec![0];
        let mut width = spec.input_dim;
        for (l, &(out, act)) in spec.layers.iter().enumerate() {
            if out == 0 {
                return Err(NnError(format!("layer {l} has zero outputs")));
            }
            let extra = match spec.extra {
                Some(e) if e.layer == l => e.dim,
                _ => 0,
            };
            let layer = Dense::new(width + extra, out, act);
            offsets.push(offsets[l] + layer.param_len());
            layers.push(layer);
            width = out;
        }
        let n = offsets[layers.len()];
        Ok(Mlp {
            input_dim: spec.input_dim,
            extra: spec.extra,
            layers,
            offsets,
            params: vec![0.0; n],
            grads: vec![0.0; n],
            x0: Vec::new(),
            extra_in: Vec::new(),
        })
    }

    /// Number of inputs of the first layer.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Width of the extra input (0 if there is none).
    pub fn extra_dim(&self) -> usize {
        self.extra.map_or(0, |e| e.dim)
    }

    /// Width of the output.
    pub fn output_dim(&self) -> usize {
        self.layers.last().map_or(0, |l| l.out_dim())
    }

    /// Total number of parameters (weights and biases of every layer).
    pub fn param_count(&self) -> usize {
        self.params.len()
    }

    /// Number of layers.
    pub fn layer_count(&self) -> usize {
        self.layers.len()
    }

    /// Layer `l` (shape and activation). Panics if `l` is out of range, like slice indexing.
    pub fn layer(&self, l: usize) -> &Dense {
        &self.layers[l]
    }

    /// Layer `l`'s parameters (`W` then `b`), for initialisation.
    pub fn layer_params_mut(&mut self, l: usize) -> &mut [f32] {
        &mut self.params[self.offsets[l]..self.offsets[l + 1]]
    }

    /// All parameters, layer after layer.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// All parameters, mutable (optimiser steps).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// All accumulated gradients, aligned with [`Mlp::params`].
    pub fn grads(&self) -> &[f32] {
        &self.grads
    }

    /// Parameters and gradients together, for an optimiser step.
    pub fn params_and_grads(&mut self) -> (&mut [f32], &[f32]) {
        (&mut self.params, &self.grads)
    }

    /// Sets every accumulated gradient to zero.
    pub fn zero_grads(&mut self) {
        self.grads.fill(0.0);
    }

    /// True if no parameter is NaN or infinite.
    pub fn all_finite(&self) -> bool {
        all_finite(&self.params)
    }

    /// Forward pass of `batch` rows: `x` is `[batch×input]`, `extra` is `[batch×extra]` (empty
    /// if the net has no extra input). Returns the output `[batch×out]`.
    pub fn forward(&mut self, x: &[f32], extra: &[f32], batch: usize) -> Result<&[f32], NnError> {
        check_len("network input", x, batch * self.input_dim)?;
        check_len("network extra input", extra, batch * self.extra_dim())?;
        if self.x0.len() < x.len() {
            self.x0.resize(x.len(), 0.0);
        }
        self.x0[..x.len()].copy_from_slice(x);
        if self.extra_in.len() < extra.len() {
            self.extra_in.resize(extra.len(), 0.0);
        }
        self.extra_in[..extra.len()].copy_from_slice(extra);
        for l in 0..self.layers.len() {
            let (done, rest) = self.layers.split_at_mut(l);
            let prev: &[f32] = if l == 0 { x } else { done[l - 1].output(batch) };
            let p = &self.params[self.offsets[l]..self.offsets[l + 1]];
            let e: &[f32] = match self.extra {
                Some(e) if e.layer == l => extra,
                _ => &[],
            };
            rest[0].forward(p, prev, e, batch)?;
        }
        Ok(self.output(batch))
    }

    /// The output of the last forward pass of `batch` rows.
    pub fn output(&self, batch: usize) -> &[f32] {
        self.layers.last().map_or(&[], |l| l.output(batch))
    }

    /// Backward pass for the last forward pass: `grad_out` is `dL/d(output)` (`[batch×out]`);
    /// the gradients of every parameter are *added* into [`Mlp::grads`].
    pub fn backward_params(&mut self, grad_out: &[f32], batch: usize) -> Result<(), NnError> {
        self.backward(grad_out, batch, true)
    }

    /// Backward pass for the last forward pass that only computes `dL/d(extra input)`
    /// (`[batch×extra]`), stopping at the layer that receives it and leaving parameter
    /// gradients untouched: all the actor step needs from the critic.
    pub fn backward_extra(&mut self, grad_out: &[f32], batch: usize) -> Result<&[f32], NnError> {
        let Some(e) = self.extra else {
            return Err(NnError::new(
                "backward to the extra input of a network that has none",
            ));
        };
        self.backward(grad_out, batch, false)?;
        Ok(self.layers[e.layer].grad_in(batch))
    }

    fn backward(&mut self, grad_out: &[f32], batch: usize, params: bool) -> Result<(), NnError> {
        check_len(
            "network output gradient",
            grad_out,
            batch * self.output_dim(),
        )?;
        let last = self.layers.len() - 1;
        let stop = match (params, self.extra) {
            (false, Some(e)) => e.layer,
            _ => 0,
        };
        for l in (stop..=last).rev() {
            let (before, rest) = self.layers.split_at_mut(l);
            let (current, after) = rest.split_at_mut(1);
            let layer = &mut current[0];
            let go: &[f32] = if l == last {
                grad_out
            } else {
                after[0].grad_in(batch)
            };
            let (o0, o1) = (self.offsets[l], self.offsets[l + 1]);
            let in_dim = layer.in_dim();
            // The input this layer saw, and which input columns need a gradient: the previous
            // layer's outputs when training parameters, only the extra columns otherwise.
            let (extra, cols) = match self.extra {
                Some(e) if e.layer == l => {
                    let main = in_dim - e.dim;
                    let cols = if !params {
                        Some(main..in_dim)
                    } else if l > 0 {
                        Some(0..main)
                    } else {
                        None
                    };
                    (&self.extra_in[..batch * e.dim], cols)
                }
                _ if l == 0 => (&[][..], None),
                _ => (&[][..], Some(0..in_dim)),
            };
            let x = if l == 0 {
                &self.x0[..batch * self.input_dim]
            } else {
                before[l - 1].output(batch)
            };
            let grads = if params {
                Some(&mut self.grads[o0..o1])
            } else {
                None
            };
            layer.backward(&self.params[o0..o1], grads, x, extra, go, batch, cols)?;
        }
        Ok(())
    }

    /// Copies all parameters from `src`, which must have the same architecture.
    pub fn copy_params_from(&mut self, src: &Mlp) -> Result<(), NnError> {
        check_len("copied parameters", &src.params, self.params.len())?;
        self.params.copy_from_slice(&src.params);
        Ok(())
    }

    /// Polyak averaging `θ' ← τ θ + (1 − τ) θ'` towards `src` (the target-network update).
    pub fn soft_update_from(&mut self, src: &Mlp, tau: f32) -> Result<(), NnError> {
        check_len("soft-update source", &src.params, self.params.len())?;
        polyak(&mut self.params, &src.params, tau);
        Ok(())
    }

    /// The parameters in their serialisable form.
    pub fn to_params(&self) -> MlpParams {
        let layers = self
            .layers
            .iter()
            .enumerate()
            .map(|(l, layer)| {
                let p = &self.params[self.offsets[l]..self.offsets[l + 1]];
                let (w, b) = p.split_at(layer.in_dim() * layer.out_dim());
                DenseParams {
                    in_dim: layer.in_dim(),
                    out_dim: layer.out_dim(),
                    activation: layer.activation(),
                    weights: w.to_vec(),
                    bias: b.to_vec(),
                }
            })
            .collect();
        MlpParams { layers }
    }

    /// Loads `p` after checking it matches this network layer by layer; `name` (e.g.
    /// "critic") prefixes error messages. On error the network is left unchanged.
    pub fn load_params(&mut self, name: &str, p: &MlpParams) -> Result<(), NnError> {
        if p.layers.len() != self.layers.len() {
            return Err(NnError(format!(
                "{name}: expected {} layers, got {}",
                self.layers.len(),
                p.layers.len()
            )));
        }
        for (l, (layer, lp)) in self.layers.iter().zip(&p.layers).enumerate() {
            let (i, o, a) = (layer.in_dim(), layer.out_dim(), layer.activation());
            if (lp.in_dim, lp.out_dim, lp.activation) != (i, o, a) {
                return Err(NnError(format!(
                    "{name} layer {l}: expected shape {i}×{o} with {a:?}, got {}×{} with {:?}",
                    lp.in_dim, lp.out_dim, lp.activation
                )));
            }
            if lp.weights.len() != i * o || lp.bias.len() != o {
                return Err(NnError(format!(
                    "{name} layer {l}: expected {} weights and {o} biases, got {} and {}",
                    i * o,
                    lp.weights.len(),
                    lp.bias.len()
                )));
            }
            if !lp.weights.iter().chain(&lp.bias).all(|v| v.is_finite()) {
                return Err(NnError(format!(
                    "{name} layer {l}: contains NaN or infinite values"
                )));
            }
        }
        for (l, lp) in p.layers.iter().enumerate() {
            let dst = &mut self.params[self.offsets[l]..self.offsets[l + 1]];
            let (w, b) = dst.split_at_mut(lp.weights.len());
            w.copy_from_slice(&lp.weights);
            b.copy_from_slice(&lp.bias);
        }
        Ok(())
    }
}

#[cfg(not(all(target_arch = "wasm32", target_feature = "simd128")))]
multiversion! {
    /// True if no value is NaN or infinite. No early exit inside a chunk, so the check
    /// vectorises (it runs on every parameter after every update).
    fn all_finite(v: &[f32]) -> bool {
        v.chunks(64)
            .all(|c| c.iter().fold(true, |ok, x| ok & x.is_finite()))
    }
}

/// True if no value is NaN or infinite: the largest magnitude, compared as bits, is below
/// infinity's. LLVM turned the per-value `is_finite` fold above into lane extracts in wasm
/// (~3% of a wasm ensemble update, which checks 117,000 values).
#[cfg(all(target_arch = "wasm32", target_feature = "simd128"))]
fn all_finite(v: &[f32]) -> bool {
    use std::arch::wasm32::{
        i32x4_splat, u32x4_lt, u32x4_max, v128, v128_and, v128_any_true, v128_load, v128_not,
    };
    const INF_BITS: u32 = 0x7f80_0000;
    let mut quads = v.chunks_exact(4);
    let magnitude = i32x4_splat(0x7fff_ffff);
    let mut largest = i32x4_splat(0);
    for q in quads.by_ref() {
        // SAFETY: `q` holds 4 values; v128 loads need no alignment.
        let bits = unsafe { v128_load(q.as_ptr() as *const v128) };
        largest = u32x4_max(largest, v128_and(bits, magnitude));
    }
    let not_finite = v128_not(u32x4_lt(largest, i32x4_splat(INF_BITS as i32)));
    !v128_any_true(not_finite) && quads.remainder().iter().all(|x| x.is_finite())
}

multiversion! {
    /// `t ← τ s + (1 − τ) t`, element-wise.
    fn polyak(t: &mut [f32], s: &[f32], tau: f32) {
        for (t, &s) in t.iter_mut().zip(s) {
            *t = tau * s + (1.0 - tau) * *t;
        }
    }
}

#[cfg(test)]
mod tests;
