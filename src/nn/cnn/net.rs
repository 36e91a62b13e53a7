//! The body both CNN nets share: three convolutions, flatten, an optional extra vector
//! appended, then dense layers, over one flat parameter vector and one gradient vector.

use super::arch::{Arch, CnnLayerWeights, CnnWeights, LayerInfo, FINAL_LAYER_RANGE};
use crate::nn::conv::Conv2d;
use crate::nn::dense::Dense;
use crate::nn::{check_len, NnError};
use crate::rng::Rng;

/// Which gradients a backward pass computes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Backprop {
    /// Every parameter gradient, plus the gradient of the extra input.
    Full,
    /// Only the gradient of the extra input, through the dense head, touching no parameter
    /// gradient: all the actor update needs from the critic.
    ExtraOnly,
}

/// The shared body of both nets: three convolutions, flatten, concatenation of an optional
/// extra vector, then dense layers, over flat parameter and gradient vectors.
#[derive(Clone, Debug)]
pub(super) struct CnnNet {
    pub(super) name: &'static str,
    pub(super) convs: Vec<Conv2d>,
    pub(super) dense: Vec<Dense>,
    pub(super) extra: usize,
    /// `offsets[l]..offsets[l + 1]` is layer `l`'s slice (convolutions first, then dense).
    pub(super) offsets: Vec<usize>,
    pub(super) params: Vec<f32>,
    pub(super) grads: Vec<f32>,
    /// Flattened features with the extra input appended, `[batch × (features + extra)]`.
    pub(super) head_in: Vec<f32>,
    /// Gradient of the loss with respect to the flattened features.
    pub(super) grad_features: Vec<f32>,
    /// Gradient of the loss with respect to the extra input.
    pub(super) grad_extra: Vec<f32>,
    /// Batch of the last forward pass.
    pub(super) batch: usize,
}

impl CnnNet {
    pub(super) fn new(arch: &Arch, rng: &mut Rng) -> Self {
        let convs: Vec<Conv2d> = arch.convs.iter().map(|&s| Conv2d::new(s, true)).collect();
        let mut in_dim = arch.convs[2].output_len() + arch.extra;
        let mut dense = Vec::with_capacity(arch.dense.len());
        for &(out, act) in arch.dense {
            dense.push(Dense::new(in_dim, out, act));
            in_dim = out;
        }
        let mut offsets = vec![0];
        let lens = convs.iter().map(Conv2d::param_len);
        for len in lens.chain(dense.iter().map(Dense::param_len)) {
            offsets.push(offsets[offsets.len() - 1] + len);
        }
        let total = offsets[offsets.len() - 1];
        let mut net = CnnNet {
            name: arch.name,
            convs,
            dense,
            extra: arch.extra,
            offsets,
            params: vec![0.0; total],
            grads: vec![0.0; total],
            head_in: Vec::new(),
            grad_features: Vec::new(),
            grad_extra: Vec::new(),
            batch: 0,
        };
        let fan_ins: Vec<usize> = (net.convs.iter().map(|c| c.shape().patch_len()))
            .chain(net.dense.iter().map(Dense::in_dim))
            .collect();
        let last = fan_ins.len() - 1;
        for (l, &fan_in) in fan_ins.iter().enumerate() {
            let limit = if l == last {
                FINAL_LAYER_RANGE
            } else {
                1.0 / (fan_in as f32).sqrt()
            };
            for p in &mut net.params[net.offsets[l]..net.offsets[l + 1]] {
                *p = rng.uniform_f32(-limit, limit);
            }
        }
        net
    }

    pub(super) fn features(&self) -> usize {
        self.convs[2].shape().output_len()
    }

    pub(super) fn input_len(&self) -> usize {
        self.convs[0].shape().input_len()
    }

    pub(super) fn layers(&self) -> Vec<LayerInfo> {
        let convs = self.convs.iter().enumerate().map(|(i, c)| {
            let (h, w, ch) = c.shape().output_dims();
            (format!("conv{}", i + 1), vec![h, w, ch], c.param_len())
        });
        let dense = (self.dense.iter().enumerate())
            .map(|(i, d)| (format!("dense{}", i + 1), vec![d.out_dim()], d.param_len()));
        convs
            .chain(dense)
            .map(|(name, output_shape, param_count)| LayerInfo {
                name,
                output_shape,
                param_count,
            })
            .collect()
    }

    /// Forward pass of `batch` stacked NHWC frames `pixels` with the extra input `extra`.
    pub(super) fn forward(
        &mut self,
        pixels: &[u8],
        extra: &[f32],
        batch: usize,
    ) -> Result<&[f32], NnError> {
        check_net_len(self.name, "frames", pixels, batch * self.input_len())?;
        check_net_len(self.name, "actions", extra, batch * self.extra)?;
        let (f, e) = (self.features(), self.extra);
        let CnnNet {
            convs,
            dense,
            offsets,
            params,
            head_in,
            ..
        } = self;
        let slice = |l: usize| &params[offsets[l]..offsets[l + 1]];
        convs[0].forward_pixels(slice(0), pixels, batch)?;
        for l in 1..convs.len() {
            let (done, rest) = convs.split_at_mut(l);
            rest[0].forward(slice(l), done[l - 1].output(batch), batch)?;
        }
        let features = convs[convs.len() - 1].output(batch);
        head_in.resize(batch * (f + e), 0.0);
        for (b, row) in head_in.chunks_exact_mut(f + e).enumerate() {
            row[..f].copy_from_slice(&features[b * f..(b + 1) * f]);
            row[f..].copy_from_slice(&extra[b * e..(b + 1) * e]);
        }
        let nc = convs.len();
        dense[0].forward(slice(nc), head_in, &[], batch)?;
        for l in 1..dense.len() {
            let (done, rest) = dense.split_at_mut(l);
            rest[0].forward(slice(nc + l), done[l - 1].output(batch), &[], batch)?;
        }
        self.batch = batch;
        Ok(self.dense[self.dense.len() - 1].output(batch))
    }

    /// Backward pass for the last forward pass; returns `dL/d(extra)`.
    pub(super) fn backward(&mut self, grad_out: &[f32], mode: Backprop) -> Result<&[f32], NnError> {
        let batch = self.batch;
        let out_dim = self.dense[self.dense.len() - 1].out_dim();
        check_net_len(self.name, "output gradient", grad_out, batch * out_dim)?;
        let (f, e, nc) = (self.features(), self.extra, self.convs.len());
        let CnnNet {
            convs,
            dense,
            offsets,
            params,
            grads,
            grad_features,
            grad_extra,
            head_in,
            ..
        } = self;
        // Layer `l`'s gradient slice, or none when only `dL/d(extra)` is wanted. A macro, not a
        // closure: a closure cannot hand out `&mut` borrows of what it captured.
        macro_rules! grad_of {
            ($l:expr) => {
                match mode {
                    Backprop::Full => Some(&mut grads[offsets[$l]..offsets[$l + 1]]),
                    Backprop::ExtraOnly => None,
                }
            };
        }
        let slice = |l: usize| &params[offsets[l]..offsets[l + 1]];
        for l in (0..dense.len()).rev() {
            let (now, later) = dense.split_at_mut(l + 1);
            let g_out = later.first().map_or(grad_out, |d| d.grad_in(batch));
            let (before, this) = now.split_at_mut(l);
            let x: &[f32] = match before.last() {
                Some(prev) => prev.output(batch),
                None => head_in,
            };
            let cols = 0..this[0].in_dim();
            this[0].backward(
                slice(nc + l),
                grad_of!(nc + l),
                x,
                &[],
                g_out,
                batch,
                Some(cols),
            )?;
        }
        let g_head = dense[0].grad_in(batch);
        grad_features.resize(batch * f, 0.0);
        grad_extra.resize(batch * e, 0.0);
        for (b, row) in g_head.chunks_exact(f + e).enumerate() {
            grad_features[b * f..(b + 1) * f].copy_from_slice(&row[..f]);
            grad_extra[b * e..(b + 1) * e].copy_from_slice(&row[f..]);
        }
        if mode == Backprop::Full {
            for l in (0..nc).rev() {
                let (now, later) = convs.split_at_mut(l + 1);
                let g_out = later
                    .first()
                    .map_or(&grad_features[..], |c| c.grad_in(batch));
                now[l].backward(slice(l), grad_of!(l), g_out, batch, l > 0)?;
            }
        }
        Ok(&self.grad_extra[..batch * e])
    }

    pub(super) fn soft_update_from(&mut self, other: &CnnNet, tau: f32) {
        for (p, &q) in self.params.iter_mut().zip(&other.params) {
            *p = tau * q + (1.0 - tau) * *p;
        }
    }

    pub(super) fn to_weights(&self) -> CnnWeights {
        let mut layers = Vec::new();
        for (l, info) in self.layers().into_iter().enumerate() {
            let p = &self.params[self.offsets[l]..self.offsets[l + 1]];
            let kernel_shape = self.kernel_shape(l);
            let (kernel, bias) = p.split_at(kernel_shape.iter().product());
            layers.push(CnnLayerWeights {
                name: info.name,
                kernel_shape,
                kernel: kernel.to_vec(),
                bias: bias.to_vec(),
            });
        }
        CnnWeights {
            net: self.name.to_string(),
            layers,
        }
    }

    pub(super) fn kernel_shape(&self, l: usize) -> Vec<usize> {
        match self.convs.get(l) {
            Some(c) => {
                let (_, _, in_c) = c.shape().input_dims();
                let (_, _, out_c) = c.shape().output_dims();
                vec![c.shape().kernel(), c.shape().kernel(), in_c, out_c]
            }
            None => {
                let d = &self.dense[l - self.convs.len()];
                vec![d.in_dim(), d.out_dim()]
            }
        }
    }

    /// Copies `w` into the parameters after checking every layer's name and shapes; on error
    /// the parameters are unchanged.
    pub(super) fn load_weights(&mut self, w: &CnnWeights) -> Result<(), NnError> {
        let name = self.name;
        if w.net != name {
            return Err(NnError(format!("expected {name} weights, got {:?}", w.net)));
        }
        let infos = self.layers();
        if w.layers.len() != infos.len() {
            return Err(NnError(format!(
                "{name}: expected {} layers, got {}",
                infos.len(),
                w.layers.len()
            )));
        }
        for (l, (lw, info)) in w.layers.iter().zip(&infos).enumerate() {
            let what = format!("{name} layer {}", info.name);
            if lw.name != info.name {
                return Err(NnError(format!("{what}: found layer named {:?}", lw.name)));
            }
            let shape = self.kernel_shape(l);
            if lw.kernel_shape != shape {
                return Err(NnError(format!(
                    "{what}: kernel shape {:?} but the network expects {shape:?}",
                    lw.kernel_shape
                )));
            }
            let k_len: usize = shape.iter().product();
            check_len(&format!("{what} kernel"), &lw.kernel, k_len)?;
            check_len(&format!("{what} bias"), &lw.bias, info.param_count - k_len)?;
        }
        for (l, lw) in w.layers.iter().enumerate() {
            let p = &mut self.params[self.offsets[l]..self.offsets[l + 1]];
            let (kernel, bias) = p.split_at_mut(lw.kernel.len());
            kernel.copy_from_slice(&lw.kernel);
            bias.copy_from_slice(&lw.bias);
        }
        Ok(())
    }
}

/// [`check_len`] with the message `"{net} {what}"`, built only on error: the passes run this
/// on every call, and a `format!` each time would allocate in the training loop.
pub(super) fn check_net_len<T>(
    net: &str,
    what: &str,
    slice: &[T],
    expected: usize,
) -> Result<(), NnError> {
    if slice.len() == expected {
        Ok(())
    } else {
        check_len(&format!("{net} {what}"), slice, expected)
    }
}

/// Number of samples in `len` values of `per_sample` each, or an error naming `what`.
pub(super) fn batch_of(what: &str, len: usize, per_sample: usize) -> Result<usize, NnError> {
    if len.is_multiple_of(per_sample) {
        Ok(len / per_sample)
    } else {
        Err(NnError(format!(
            "{what}: {len} values is not a whole number of samples of {per_sample}"
        )))
    }
}
