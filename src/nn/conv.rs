//! A 2-D convolution layer for the paper's CNN baseline (Tables I and II): f32, NHWC
//! (batch, height, width, channels) row-major slices, valid padding, a square `k×k` kernel with
//! a stride, no bias (the tables count none: 5·5·3·16 = 1200) and an optional ReLU.
//!
//! Like [`crate::nn::Dense`], the layer does not own its weights: the network keeps
//! every parameter in one flat vector and hands each layer its slice, laid out as Keras stores a
//! `Conv2D` kernel, `[k][k][in_c][out_c]` row-major. The layer owns only scratch buffers, grown
//! to the largest batch seen and then reused, so training does not allocate.
//!
//! The pass is im2col followed by a matrix product: each output position's receptive field is
//! copied into one row of a `[positions × k·k·in_c]` matrix, and multiplied by the kernel seen
//! as a `[k·k·in_c × out_c]` matrix. The forward product and the input gradient `δ·Wᵀ` are
//! [`gemm_acc_dense`], matmul's product that adds every term (both accumulate onto a buffer
//! cleared to +0, where it gives the dense layers' [`super::matmul::gemm_acc`] bits), and the
//! ReLU and its mask are the dense layers'. The kernel gradient keeps its own loop
//! (`weight_grad_acc` says why). Every output element is accumulated in one fixed order and no
//! fused multiply-add is used, so native and wasm builds are bit-identical.

use super::dense::{relu, relu_backprop};
use super::matmul::{gemm_acc_dense, multiversion, transpose};
use super::{check_len, NnError};

/// The geometry of one convolution: input height, width and channels, output channels, kernel
/// size and stride. Only valid geometries can be built (see [`ConvShape::new`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvShape {
    in_h: usize,
    in_w: usize,
    in_c: usize,
    out_c: usize,
    kernel: usize,
    stride: usize,
}

impl ConvShape {
    /// A `kernel×kernel` convolution with `stride` from `in_h×in_w×in_c` to `out_c` channels,
    /// or `None` if a size is zero or the kernel does not fit in the input. A `const fn`, so the
    /// networks' fixed geometries are checked at compile time.
    pub const fn new(
        in_h: usize,
        in_w: usize,
        in_c: usize,
        out_c: usize,
        kernel: usize,
        stride: usize,
    ) -> Option<Self> {
        if in_h == 0 || in_w == 0 || in_c == 0 || out_c == 0 || kernel == 0 || stride == 0 {
            return None;
        }
        if kernel > in_h || kernel > in_w {
            return None;
        }
        Some(ConvShape {
            in_h,
            in_w,
            in_c,
            out_c,
            kernel,
            stride,
        })
    }

    /// Input `(height, width, channels)` of one sample.
    pub const fn input_dims(&self) -> (usize, usize, usize) {
        (self.in_h, self.in_w, self.in_c)
    }

    /// Output `(height, width, channels)` of one sample; valid padding, so
    /// `⌊(in − k) / stride⌋ + 1` positions along each axis.
    pub const fn output_dims(&self) -> (usize, usize, usize) {
        (
            (self.in_h - self.kernel) / self.stride + 1,
            (self.in_w - self.kernel) / self.stride + 1,
            self.out_c,
        )
    }

    /// Kernel side length.
    pub const fn kernel(&self) -> usize {
        self.kernel
    }

    /// Stride along both axes.
    pub const fn stride(&self) -> usize {
        self.stride
    }

    /// Values per input sample, `in_h·in_w·in_c`.
    pub const fn input_len(&self) -> usize {
        self.in_h * self.in_w * self.in_c
    }

    /// Values per output sample, `out_h·out_w·out_c`.
    pub const fn output_len(&self) -> usize {
        let (h, w, c) = self.output_dims();
        h * w * c
    }

    /// Values in one receptive field, `k·k·in_c`: the fan-in of every output unit.
    pub const fn patch_len(&self) -> usize {
        self.kernel * self.kernel * self.in_c
    }

    /// Number of weights, `k·k·in_c·out_c` (there is no bias).
    pub const fn param_len(&self) -> usize {
        self.patch_len() * self.out_c
    }

    /// Output positions per sample, `out_h·out_w`.
    const fn positions(&self) -> usize {
        let (h, w, _) = self.output_dims();
        h * w
    }
}

/// One convolution layer: its geometry, whether a ReLU follows, and the scratch buffers of its
/// forward and backward passes.
#[derive(Clone, Debug)]
pub struct Conv2d {
    shape: ConvShape,
    relu: bool,
    /// Batch of the last forward pass: backward must see the same one.
    batch: usize,
    /// Copy of the last input, kept for the weight gradient. Storing the input rather than its
    /// im2col matrix needs several times less memory (6× for the 5×5/4 layers) and keeps the
    /// working set in cache; im2col is redone chunk by chunk in the backward pass.
    saved: SavedInput,
    /// im2col of one chunk of output positions, `[chunk_rows × patch]`.
    cols: Vec<f32>,
    /// Last output (after the ReLU, if any), `[batch·positions × out_c]`, i.e. NHWC.
    out: Vec<f32>,
    /// Gradient with respect to the pre-activation, same layout as `out`.
    delta: Vec<f32>,
    /// Gradient with respect to one chunk of `cols`.
    dcols: Vec<f32>,
    /// The kernel transposed to `[out_c × patch]`, so `δ·Wᵀ` is a plain product.
    wt: Vec<f32>,
    /// Gradient with respect to the input, NHWC.
    grad_in: Vec<f32>,
}

/// Values of one im2col chunk (128 KiB): large enough that the matrix products run at full
/// speed, small enough to stay in L2 between im2col and the product that consumes it.
const CHUNK_VALUES: usize = 32 * 1024;

impl Conv2d {
    /// A layer with geometry `shape`, followed by a ReLU if `relu`.
    pub fn new(shape: ConvShape, relu: bool) -> Self {
        Conv2d {
            shape,
            relu,
            batch: 0,
            saved: SavedInput::default(),
            cols: vec![0.0; chunk_rows(&shape) * shape.patch_len()],
            out: Vec::new(),
            delta: Vec::new(),
            dcols: vec![0.0; chunk_rows(&shape) * shape.patch_len()],
            wt: vec![0.0; shape.param_len()],
            grad_in: Vec::new(),
        }
    }

    /// The layer's geometry.
    pub fn shape(&self) -> ConvShape {
        self.shape
    }

    /// Whether a ReLU follows the convolution.
    pub fn relu(&self) -> bool {
        self.relu
    }

    /// Number of weights this layer expects in its parameter slice.
    pub fn param_len(&self) -> usize {
        self.shape.param_len()
    }

    /// Forward pass of `batch` NHWC samples `input` (`[batch·in_h·in_w·in_c]`) with `weights`
    /// (`[k][k][in_c][out_c]`). Returns the NHWC output, readable later through
    /// [`Conv2d::output`].
    pub fn forward(
        &mut self,
        weights: &[f32],
        input: &[f32],
        batch: usize,
    ) -> Result<&[f32], NnError> {
        check_len("conv input", input, batch * self.shape.input_len())?;
        self.saved.values.clear();
        self.saved.values.extend_from_slice(input);
        self.saved.from_pixels = false;
        self.forward_saved(weights, batch)
    }

    /// Forward pass straight from `u8` pixels, each mapped to `v · (1/255)` in [0, 1] while
    /// the im2col matrix is filled, so no f32 copy of the images is ever stored.
    pub fn forward_pixels(
        &mut self,
        weights: &[f32],
        pixels: &[u8],
        batch: usize,
    ) -> Result<&[f32], NnError> {
        check_len("conv input", pixels, batch * self.shape.input_len())?;
        self.saved.pixels.clear();
        self.saved.pixels.extend_from_slice(pixels);
        self.saved.from_pixels = true;
        self.forward_saved(weights, batch)
    }

    fn forward_saved(&mut self, weights: &[f32], batch: usize) -> Result<&[f32], NnError> {
        let s = self.shape;
        check_len("conv weights", weights, s.param_len())?;
        let (rows, patch, out_c) = (batch * s.positions(), s.patch_len(), s.out_c);
        grow(&mut self.out, rows * out_c);
        let out = &mut self.out[..rows * out_c];
        out.fill(0.0);
        let saved = self.saved.view();
        let step = chunk_rows(&s);
        for start in (0..rows).step_by(step) {
            let end = (start + step).min(rows);
            let cols = &mut self.cols[..(end - start) * patch];
            saved.im2col(&s, start, end, cols);
            let out_rows = &mut out[start * out_c..end * out_c];
            gemm_acc_dense(end - start, patch, out_c, cols, weights, out_rows);
        }
        if self.relu {
            relu(out);
        }
        self.batch = batch;
        Ok(out)
    }

    /// The output of the last forward pass of `batch` samples.
    pub fn output(&self, batch: usize) -> &[f32] {
        &self.out[..(batch * self.shape.output_len()).min(self.out.len())]
    }

    /// Backward pass for the last forward pass, which must have had `batch` samples.
    /// `grad_out` is `dL/d(output)` (NHWC). If `grads` is given, `dL/dW` is *added* to it. If
    /// `want_grad_in`, `dL/d(input)` is computed and readable through [`Conv2d::grad_in`]; a
    /// net's first layer, which sees pixels, skips it.
    pub fn backward(
        &mut self,
        weights: &[f32],
        grads: Option<&mut [f32]>,
        grad_out: &[f32],
        batch: usize,
        want_grad_in: bool,
    ) -> Result<(), NnError> {
        let s = self.shape;
        check_len("conv weights", weights, s.param_len())?;
        check_len("conv output gradient", grad_out, batch * s.output_len())?;
        if batch != self.batch {
            return Err(NnError(format!(
                "conv backward: batch {batch} but the last forward pass had batch {}",
                self.batch
            )));
        }
        let rows = batch * s.positions();
        let (patch, out_c) = (s.patch_len(), s.out_c);
        grow(&mut self.delta, rows * out_c);
        let delta = &mut self.delta[..rows * out_c];
        if self.relu {
            relu_backprop(&self.out[..rows * out_c], grad_out, delta);
        } else {
            delta.copy_from_slice(grad_out);
        }
        if let Some(g) = &grads {
            check_len("conv weight gradients", g, s.param_len())?;
        }
        if want_grad_in {
            transpose(patch, out_c, weights, &mut self.wt);
            grow(&mut self.grad_in, batch * s.input_len());
            self.grad_in[..batch * s.input_len()].fill(0.0);
        }
        let mut grads = grads;
        let saved = self.saved.view();
        let step = chunk_rows(&s);
        for start in (0..rows).step_by(step) {
            let end = (start + step).min(rows);
            let delta = &self.delta[start * out_c..end * out_c];
            if let Some(g) = grads.as_deref_mut() {
                let cols = &mut self.cols[..(end - start) * patch];
                saved.im2col(&s, start, end, cols);
                weight_grad_acc(end - start, patch, out_c, cols, delta, g);
            }
            if want_grad_in {
                let dcols = &mut self.dcols[..(end - start) * patch];
                dcols.fill(0.0);
                gemm_acc_dense(end - start, out_c, patch, delta, &self.wt, dcols);
                col2im(&s, dcols, start, end, &mut self.grad_in);
            }
        }
        Ok(())
    }

    /// `dL/d(input)` of the last backward pass run with `want_grad_in`.
    pub fn grad_in(&self, batch: usize) -> &[f32] {
        &self.grad_in[..(batch * self.shape.input_len()).min(self.grad_in.len())]
    }
}

/// Grows `v` to at least `len` values; never shrinks, so a smaller batch reuses the memory.
fn grow(v: &mut Vec<f32>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

/// A layer's last input: pixels (bytes) for a net's first layer, values otherwise.
#[derive(Clone, Debug, Default)]
struct SavedInput {
    pixels: Vec<u8>,
    values: Vec<f32>,
    from_pixels: bool,
}

impl SavedInput {
    fn view(&self) -> Saved<'_> {
        if self.from_pixels {
            Saved::Pixels(&self.pixels)
        } else {
            Saved::Values(&self.values)
        }
    }
}

/// A borrowed [`SavedInput`], whichever type it came as.
#[derive(Clone, Copy)]
enum Saved<'a> {
    Pixels(&'a [u8]),
    Values(&'a [f32]),
}

impl Saved<'_> {
    /// im2col of output rows `start..end` into `cols`; pixels become `v · (1/255)`.
    fn im2col(self, s: &ConvShape, start: usize, end: usize, cols: &mut [f32]) {
        match self {
            Saved::Pixels(p) => im2col(s, p, start, end, cols, |v| f32::from(v) * (1.0 / 255.0)),
            Saved::Values(v) => im2col(s, v, start, end, cols, |v| v),
        }
    }
}

/// Output rows per im2col chunk: about [`CHUNK_VALUES`] values, a multiple of the
/// [`GRAD_ROWS`] the kernel gradient groups (so chunking never changes its sums).
fn chunk_rows(s: &ConvShape) -> usize {
    (CHUNK_VALUES / s.patch_len() / GRAD_ROWS * GRAD_ROWS).max(GRAD_ROWS)
}

/// The first input value (sample, row, column, channel 0) of kernel row `ky` of output row `r`
/// (output rows run over samples, then output y, then output x).
fn field_start(s: &ConvShape, r: usize, ky: usize) -> usize {
    let (oh, ow, _) = s.output_dims();
    let (b, pos) = (r / (oh * ow), r % (oh * ow));
    let (oy, ox) = (pos / ow, pos % ow);
    b * s.input_len() + ((oy * s.stride + ky) * s.in_w + ox * s.stride) * s.in_c
}

/// Copies the receptive fields of output rows `start..end` into the rows of `cols`. In NHWC the
/// `k·in_c` values of one kernel row are contiguous in the input, so each is one slice copy.
fn im2col<T: Copy>(
    s: &ConvShape,
    input: &[T],
    start: usize,
    end: usize,
    cols: &mut [f32],
    to_f32: impl Fn(T) -> f32,
) {
    let seg = s.kernel * s.in_c;
    for (r, row) in (start..end).zip(cols.chunks_exact_mut(s.patch_len())) {
        for (ky, dst) in row.chunks_exact_mut(seg).enumerate() {
            let from = field_start(s, r, ky);
            for (d, &v) in dst.iter_mut().zip(&input[from..from + seg]) {
                *d = to_f32(v);
            }
        }
    }
}

/// The inverse scatter of [`im2col`]: adds the rows of `dcols` (output rows `start..end`) back
/// onto the input values they were copied from; overlapping fields (stride < k) sum.
fn col2im(s: &ConvShape, dcols: &[f32], start: usize, end: usize, grad_in: &mut [f32]) {
    let seg = s.kernel * s.in_c;
    for (r, row) in (start..end).zip(dcols.chunks_exact(s.patch_len())) {
        for (ky, src) in row.chunks_exact(seg).enumerate() {
            let to = field_start(s, r, ky);
            for (d, &v) in grad_in[to..to + seg].iter_mut().zip(src) {
                *d += v;
            }
        }
    }
}

/// im2col rows the kernel gradient adds into `dw` at a time.
const GRAD_ROWS: usize = 4;

multiversion! {
    /// `dw[k×n] += colsᵀ · delta` with `cols` `[m×k]` and `delta` `[m×n]`: the kernel gradient.
    ///
    /// Walks the (many) im2col rows once, [`GRAD_ROWS`] at a time, adding their outer products
    /// into `dw`, which is small enough to stay in cache. (A register-tiled `colsᵀ·delta` would
    /// instead stream the whole im2col matrix once per tile of `dw`.) Each `dw` element receives
    /// the rows in ascending order, grouped by four, on every platform.
    ///
    /// Not [`super::matmul::gemm_tn_acc`], although it is the same product: that one adds each
    /// term to the accumulator on its own, and this one first sums four rows' terms and adds
    /// the sum, which rounds differently. The pinned training runs (`train::fingerprint`, whose
    /// `cnn` run trains these layers) fix this grouping; changing it changes their values.
    fn weight_grad_acc(m: usize, k: usize, n: usize, cols: &[f32], delta: &[f32], dw: &mut [f32]) {
        let dw = &mut dw[..k * n];
        let mut i0 = 0;
        while i0 + GRAD_ROWS <= m {
            let c4 = &cols[i0 * k..(i0 + GRAD_ROWS) * k];
            let d4 = &delta[i0 * n..(i0 + GRAD_ROWS) * n];
            let (d0, rest) = d4.split_at(n);
            let (d1, rest) = rest.split_at(n);
            let (d2, d3) = rest.split_at(n);
            for (p, row) in dw.chunks_exact_mut(n).enumerate() {
                let (a0, a1, a2, a3) = (c4[p], c4[k + p], c4[2 * k + p], c4[3 * k + p]);
                for j in 0..n {
                    row[j] += a0 * d0[j] + a1 * d1[j] + a2 * d2[j] + a3 * d3[j];
                }
            }
            i0 += GRAD_ROWS;
        }
        for i in i0..m {
            let (ci, di) = (&cols[i * k..(i + 1) * k], &delta[i * n..(i + 1) * n]);
            for (row, &a) in dw.chunks_exact_mut(n).zip(ci) {
                for (w, &d) in row.iter_mut().zip(di) {
                    *w += a * d;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests;
