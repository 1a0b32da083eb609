//! The denoiser's training pass on the CPU: the forward pass of [`super::model::Denoiser`] on
//! plain buffers, keeping what the backward pass needs, and the backward pass written out by
//! hand, so that a training step is a few hundred large matrix products (faer) instead of the
//! thousands of small tensor operations burn's autodiff records. Every variant the config
//! allows is covered: none, FiLM and additive conditioning, every prediction target, the
//! latent and the motion act head, the input skip and the frame-aligned speech path. The
//! losses are those of `train::batch_loss`; tests hold every gradient to burn's autodiff.
//!
//! The parameters live in one flat buffer in burn's visiting order ([`Layout`]), so that the
//! optimiser, the clipping and the EMA are loops over one slice, and a burn module converts to
//! and from it without naming a layer.

use std::ops::Range;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Tensor, TensorData};
use faer::linalg::matmul::matmul;
use faer::reborrow::ReborrowMut;
use faer::{Accum, MatMut, MatRef, Par};

use super::config::{ActHead, Conditioning, DenoiserConfig, SPEED_FLOOR};
use super::fast::count_matmul;
use super::input::{HostBatch, sinusoid};
use super::model::Denoiser;
use super::schedule::{NoiseSchedule, Prediction};
use super::simd::{clear_upper_registers, gelu_backward_in_place, gelu_in_place};
use engine_perception::reasoning::ACTS;

/// A linear layer's place in the parameter buffer: weight `[input, output]` row-major at `w`,
/// bias at `b`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lin {
    w: usize,
    b: usize,
    input: usize,
    output: usize,
}

/// A layer norm's place in the parameter buffer: gain at `g`, shift at `b`, `dim` each.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ln {
    g: usize,
    b: usize,
    dim: usize,
}

/// Query, key, value and output projections of one attention.
#[derive(Debug, Clone, Copy)]
struct AttentionLayout {
    query: Lin,
    key: Lin,
    value: Lin,
    output: Lin,
}

/// One block's layers.
#[derive(Debug, Clone, Copy)]
struct BlockLayout {
    self_norm: Ln,
    self_attention: AttentionLayout,
    cross_norm: Ln,
    cross_attention: AttentionLayout,
    ff_norm: Ln,
    ff_in: Lin,
    ff_out: Lin,
}

/// Where every parameter of a denoiser lives in one flat buffer, in the order burn visits the
/// module's parameters (field order; weight before bias, gain before shift).
#[derive(Debug, Clone)]
pub struct Layout {
    config: DenoiserConfig,
    motion_in: Lin,
    condition_in: Lin,
    time_hidden: Lin,
    time_out: Lin,
    act: Option<(Lin, Lin)>,
    blocks: Vec<BlockLayout>,
    act_head: Option<Lin>,
    out_norm: Ln,
    out: Lin,
    input_skip: Option<Lin>,
    speech_in: Option<Lin>,
    /// Each parameter tensor's range, in visiting order.
    tensors: Vec<Range<usize>>,
}

/// Hands out consecutive ranges of the buffer.
struct Allocator {
    tensors: Vec<Range<usize>>,
    next: usize,
}

impl Allocator {
    fn take(&mut self, len: usize) -> usize {
        let at = self.next;
        self.tensors.push(at..at + len);
        self.next += len;
        at
    }

    fn lin(&mut self, input: usize, output: usize) -> Lin {
        let w = self.take(input * output);
        let b = self.take(output);
        Lin {
            w,
            b,
            input,
            output,
        }
    }

    fn ln(&mut self, dim: usize) -> Ln {
        let g = self.take(dim);
        let b = self.take(dim);
        Ln { g, b, dim }
    }

    fn attention(&mut self, d: usize) -> AttentionLayout {
        AttentionLayout {
            query: self.lin(d, d),
            key: self.lin(d, d),
            value: self.lin(d, d),
            output: self.lin(d, d),
        }
    }
}

impl Layout {
    /// The layout of a denoiser of this shape.
    pub fn new(config: &DenoiserConfig) -> Layout {
        let net = &config.network;
        let (d, dm, k) = (net.d_model, config.gesture_dim, config.acts);
        let mut a = Allocator {
            tensors: Vec::new(),
            next: 0,
        };
        let motion_in = a.lin(2 * dm + 1, d);
        let condition_in = a.lin(config.condition_dim(), d);
        let time_hidden = a.lin(d, d);
        let time_out = a.lin(d, d);
        let act_width = match net.conditioning {
            Conditioning::None => 0,
            Conditioning::Additive => d,
            Conditioning::Film => 2 * d,
        };
        let act = (act_width > 0).then(|| (a.lin(k, act_width), a.lin(k, act_width)));
        let blocks = (0..net.layers)
            .map(|_| BlockLayout {
                self_norm: a.ln(d),
                self_attention: a.attention(d),
                cross_norm: a.ln(d),
                cross_attention: a.attention(d),
                ff_norm: a.ln(d),
                ff_in: a.lin(d, net.ff),
                ff_out: a.lin(net.ff, d),
            })
            .collect();
        let act_head = (net.conditioning != Conditioning::None).then(|| match net.act_head {
            ActHead::Latent => a.lin(d, k),
            ActHead::Motion => a.lin(3 * dm, k),
        });
        let out_norm = a.ln(d);
        let out = a.lin(d, dm);
        let input_skip = net.input_skip.then(|| a.lin(d, dm));
        let speech_in = (net.speech_window > 0).then(|| a.lin((2 * net.speech_window + 1) * d, d));
        Layout {
            config: config.clone(),
            motion_in,
            condition_in,
            time_hidden,
            time_out,
            act,
            blocks,
            act_head,
            out_norm,
            out,
            input_skip,
            speech_in,
            tensors: a.tensors,
        }
    }

    /// Values in the buffer.
    pub fn len(&self) -> usize {
        self.tensors.last().map_or(0, |r| r.end)
    }

    /// Whether the network has no parameters (never, for a valid config).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Each parameter tensor's range of the buffer, in burn's visiting order (what gradient
    /// clipping by norm treats as one tensor).
    pub fn tensors(&self) -> &[Range<usize>] {
        &self.tensors
    }

    /// The network's shape.
    pub fn config(&self) -> &DenoiserConfig {
        &self.config
    }

    /// The parameters of a burn network of this layout as one buffer; an error names the
    /// first tensor whose size differs (a network of another shape).
    pub fn flatten(&self, net: &Denoiser) -> Result<Vec<f32>, super::DiffusionError> {
        struct Gather(Vec<Vec<f32>>);
        impl ModuleVisitor for Gather {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                let values = param
                    .val()
                    .into_data()
                    .convert::<f32>()
                    .try_to_vec::<f32>()
                    .unwrap_or_default();
                self.0.push(values);
            }
        }
        let mut gathered = Gather(Vec::new());
        net.visit(&mut gathered);
        if gathered.0.len() != self.tensors.len() {
            return Err(super::DiffusionError::Mismatch {
                file: "network".into(),
                message: format!(
                    "the network has {} parameter tensors where its shape gives {}",
                    gathered.0.len(),
                    self.tensors.len()
                ),
            });
        }
        let mut flat = Vec::with_capacity(self.len());
        for (i, (values, range)) in gathered.0.iter().zip(&self.tensors).enumerate() {
            if values.len() != range.len() {
                return Err(super::DiffusionError::Mismatch {
                    file: "network".into(),
                    message: format!(
                        "parameter tensor {i} holds {} values where its shape gives {}",
                        values.len(),
                        range.len()
                    ),
                });
            }
            flat.extend_from_slice(values);
        }
        Ok(flat)
    }

    /// `net` with its parameters replaced by `flat` (ids and gradient tracking kept).
    pub fn unflatten(&self, net: Denoiser, flat: &[f32]) -> Denoiser {
        struct Scatter<'a> {
            flat: &'a [f32],
            tensors: &'a [Range<usize>],
            next: usize,
        }
        impl ModuleMapper for Scatter<'_> {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                let Some(range) = self.tensors.get(self.next).cloned() else {
                    return param;
                };
                self.next += 1;
                let (id, t, mapper) = param.consume();
                let shape = t.shape();
                let data = TensorData::new(self.flat[range].to_vec(), shape);
                let mut fresh = Tensor::from_data(data, &t.device());
                if t.is_require_grad() {
                    fresh = fresh.require_grad();
                }
                Param::from_mapped_value(id, fresh, mapper)
            }
        }
        net.map(&mut Scatter {
            flat,
            tensors: &self.tensors,
            next: 0,
        })
    }
}

/// A row-major `rows x cols` view.
fn rm(buffer: &[f32], rows: usize, cols: usize) -> MatRef<'_, f32> {
    MatRef::from_row_major_slice(&buffer[..rows * cols], rows, cols)
}

/// A row-major `rows x cols` view to write.
fn rm_mut(buffer: &mut [f32], rows: usize, cols: usize) -> MatMut<'_, f32> {
    MatMut::from_row_major_slice_mut(&mut buffer[..rows * cols], rows, cols)
}

/// `c (+)= alpha a b`, counted for the benchmark's GFLOP/s.
fn gemm(c: MatMut<'_, f32>, add: bool, a: MatRef<'_, f32>, b: MatRef<'_, f32>, alpha: f32) {
    count_matmul(a.nrows(), a.ncols(), b.ncols());
    let accum = if add { Accum::Add } else { Accum::Replace };
    matmul(c, accum, a, b, alpha, Par::Seq);
    clear_upper_registers();
}

impl Lin {
    fn weight<'a>(&self, p: &'a [f32]) -> MatRef<'a, f32> {
        rm(&p[self.w..], self.input, self.output)
    }

    /// `rows x input` to `rows x output`.
    fn forward(&self, p: &[f32], x: &[f32], rows: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(rows * self.output);
        for _ in 0..rows {
            out.extend_from_slice(&p[self.b..self.b + self.output]);
        }
        gemm(
            rm_mut(&mut out, rows, self.output),
            true,
            rm(x, rows, self.input),
            self.weight(p),
            1.0,
        );
        out
    }

    /// Adds this layer's weight and bias gradients for input `x` and output gradient `dy` to
    /// `g`, and `dy W^T` to `dx` when given.
    fn backward(
        &self,
        p: &[f32],
        g: &mut [f32],
        x: &[f32],
        dy: &[f32],
        rows: usize,
        dx: Option<&mut [f32]>,
    ) {
        let (input, output) = (self.input, self.output);
        gemm(
            rm_mut(&mut g[self.w..], input, output),
            true,
            rm(x, rows, input).transpose(),
            rm(dy, rows, output),
            1.0,
        );
        let bias = &mut g[self.b..self.b + output];
        for row in dy[..rows * output].chunks_exact(output) {
            for (b, v) in bias.iter_mut().zip(row) {
                *b += v;
            }
        }
        if let Some(dx) = dx {
            gemm(
                rm_mut(dx, rows, input),
                true,
                rm(dy, rows, output),
                self.weight(p).transpose(),
                1.0,
            );
        }
    }
}

/// What a layer norm's backward pass needs: the normalised rows and each row's inverse
/// deviation.
struct NormTape {
    normalised: Vec<f32>,
    inverse_std: Vec<f32>,
}

/// burn's `LayerNormConfig` default, which every norm of the network is built with.
const NORM_EPSILON: f32 = 1e-5;

impl Ln {
    fn forward(&self, p: &[f32], x: &[f32]) -> (Vec<f32>, NormTape) {
        let d = self.dim;
        let rows = x.len() / d;
        let (gain, shift) = (&p[self.g..self.g + d], &p[self.b..self.b + d]);
        let mut out = vec![0.0f32; x.len()];
        let mut normalised = vec![0.0f32; x.len()];
        let mut inverse_std = vec![0.0f32; rows];
        for (((row, o), nr), inv_out) in x
            .chunks_exact(d)
            .zip(out.chunks_exact_mut(d))
            .zip(normalised.chunks_exact_mut(d))
            .zip(inverse_std.iter_mut())
        {
            let mean = sum(row) / d as f32;
            for (n, &v) in nr.iter_mut().zip(row) {
                *n = v - mean;
            }
            let inv = 1.0 / (dot(nr, nr) / d as f32 + NORM_EPSILON).sqrt();
            *inv_out = inv;
            for (((n, o), &g), &b) in nr.iter_mut().zip(o.iter_mut()).zip(gain).zip(shift) {
                *n *= inv;
                *o = *n * g + b;
            }
        }
        (
            out,
            NormTape {
                normalised,
                inverse_std,
            },
        )
    }

    /// Adds the gain and shift gradients to `g` and the input gradient to `dx`.
    fn backward(&self, p: &[f32], g: &mut [f32], tape: &NormTape, dy: &[f32], dx: &mut [f32]) {
        let d = self.dim;
        let gain = &p[self.g..self.g + d];
        let (mut dgain, mut dshift) = (vec![0.0f32; d], vec![0.0f32; d]);
        let mut scaled = vec![0.0f32; d];
        for (((n, dyr), dxr), &inv) in tape
            .normalised
            .chunks_exact(d)
            .zip(dy.chunks_exact(d))
            .zip(dx.chunks_exact_mut(d))
            .zip(&tape.inverse_std)
        {
            for k in 0..d {
                dgain[k] += dyr[k] * n[k];
                dshift[k] += dyr[k];
                scaled[k] = dyr[k] * gain[k];
            }
            let mean_scaled = sum(&scaled) / d as f32;
            let mean_dot = dot(&scaled, n) / d as f32;
            for ((o, &sc), &nv) in dxr.iter_mut().zip(&scaled).zip(n) {
                *o += inv * (sc - mean_scaled - nv * mean_dot);
            }
        }
        add(&mut g[self.g..self.g + d], &dgain);
        add(&mut g[self.b..self.b + d], &dshift);
    }
}

/// The sum of a row, in sixteen running sums so that it vectorises.
fn sum(a: &[f32]) -> f32 {
    let mut sums = [0.0f32; 16];
    let chunks = a.chunks_exact(16);
    let tail: f32 = chunks.remainder().iter().sum();
    for x in chunks {
        for k in 0..16 {
            sums[k] += x[k];
        }
    }
    sums.iter().sum::<f32>() + tail
}

/// Query rows per band of the windowed cross-attention, as in the sampling kernel: a band
/// multiplies its queries with only the keys its rows' windows reach.
const CROSS_BAND: usize = 32;

/// A block of query rows and the keys they may see.
#[derive(Debug, Clone)]
struct Band {
    rows: Range<usize>,
    keys: Range<usize>,
    /// Where its probabilities start in a head's share of the store.
    offset: usize,
}

/// The bands of an attention over `n` queries and `n` keys: one for full attention, bands of
/// [`CROSS_BAND`] rows for a window of `w` frames either side.
fn bands(n: usize, window: Option<usize>) -> (Vec<Band>, usize) {
    let mut list = Vec::new();
    let mut offset = 0;
    let mut push = |rows: Range<usize>, keys: Range<usize>| {
        let size = rows.len() * keys.len();
        list.push(Band { rows, keys, offset });
        offset += size;
    };
    match window {
        None => push(0..n, 0..n),
        Some(w) => {
            for first in (0..n).step_by(CROSS_BAND) {
                let end = (first + CROSS_BAND).min(n);
                push(first..end, first.saturating_sub(w)..(end + w).min(n));
            }
        }
    }
    (list, offset)
}

/// The shape of one sample's attention: frames, width, heads, window and its bands.
struct AttentionShape {
    d: usize,
    heads: usize,
    window: Option<usize>,
    bands: Vec<Band>,
    per_head: usize,
}

impl AttentionShape {
    fn new(n: usize, d: usize, heads: usize, window: Option<usize>) -> AttentionShape {
        let (bands, per_head) = bands(n, window);
        AttentionShape {
            d,
            heads,
            window,
            bands,
            per_head,
        }
    }

    /// Probabilities stored per sample.
    fn store(&self) -> usize {
        self.heads * self.per_head
    }

    /// Multi-head attention of one sample (`q`, `k`, `v`: `n x d` views) into `out`, keeping
    /// the normalised probabilities in `probs`. A windowed row sees keys [t - W, t + W]
    /// (burn's mask of -1e9 gives the others weight 0).
    fn forward(
        &self,
        [q, k, v]: [MatRef<'_, f32>; 3],
        probs: &mut [f32],
        mut out: MatMut<'_, f32>,
    ) {
        let dh = self.d / self.heads;
        let scale = 1.0 / (dh as f32).sqrt();
        for head in 0..self.heads {
            let cols = head * dh;
            for band in &self.bands {
                let (r, kk) = (band.rows.len(), band.keys.len());
                let at = head * self.per_head + band.offset;
                let p = &mut probs[at..at + r * kk];
                gemm(
                    rm_mut(p, r, kk),
                    false,
                    q.subrows(band.rows.start, r).subcols(cols, dh),
                    k.subrows(band.keys.start, kk).subcols(cols, dh).transpose(),
                    scale,
                );
                for (i, row) in p.chunks_exact_mut(kk).enumerate() {
                    let (lo, hi) = self.visible(band, band.rows.start + i);
                    row[..lo].fill(0.0);
                    row[hi..].fill(0.0);
                    softmax_in_place(&mut row[lo..hi]);
                }
                gemm(
                    out.rb_mut()
                        .subrows_mut(band.rows.start, r)
                        .subcols_mut(cols, dh),
                    false,
                    rm(p, r, kk),
                    v.subrows(band.keys.start, kk).subcols(cols, dh),
                    1.0,
                );
            }
        }
    }

    /// The visible keys of row `t` as a range within its band's keys.
    fn visible(&self, band: &Band, t: usize) -> (usize, usize) {
        let kk = band.keys.len();
        match self.window {
            None => (0, kk),
            Some(w) => {
                let lo = t.saturating_sub(w).max(band.keys.start) - band.keys.start;
                let hi = ((t + w + 1).min(band.keys.end) - band.keys.start).max(lo);
                (lo, hi)
            }
        }
    }

    /// Adds the gradients of `q`, `k` and `v` (views `n x d`) for the output gradient
    /// `dout`.
    fn backward(
        &self,
        [q, k, v]: [MatRef<'_, f32>; 3],
        probs: &[f32],
        dout: MatRef<'_, f32>,
        [mut dq, mut dk, mut dv]: [MatMut<'_, f32>; 3],
    ) {
        let dh = self.d / self.heads;
        let scale = 1.0 / (dh as f32).sqrt();
        let mut dp = Vec::new();
        for head in 0..self.heads {
            let cols = head * dh;
            for band in &self.bands {
                let (r, kk) = (band.rows.len(), band.keys.len());
                let at = head * self.per_head + band.offset;
                let p = &probs[at..at + r * kk];
                let dout_band = dout.subrows(band.rows.start, r).subcols(cols, dh);
                dp.resize(r * kk, 0.0);
                gemm(
                    rm_mut(&mut dp, r, kk),
                    false,
                    dout_band,
                    v.subrows(band.keys.start, kk).subcols(cols, dh).transpose(),
                    1.0,
                );
                gemm(
                    dv.rb_mut()
                        .subrows_mut(band.keys.start, kk)
                        .subcols_mut(cols, dh),
                    true,
                    rm(p, r, kk).transpose(),
                    dout_band,
                    1.0,
                );
                for (prow, drow) in p.chunks_exact(kk).zip(dp.chunks_exact_mut(kk)) {
                    let shift = dot(prow, drow);
                    for (dv, &pv) in drow.iter_mut().zip(prow) {
                        *dv = pv * (*dv - shift) * scale;
                    }
                }
                gemm(
                    dq.rb_mut()
                        .subrows_mut(band.rows.start, r)
                        .subcols_mut(cols, dh),
                    true,
                    rm(&dp, r, kk),
                    k.subrows(band.keys.start, kk).subcols(cols, dh),
                    1.0,
                );
                gemm(
                    dk.rb_mut()
                        .subrows_mut(band.keys.start, kk)
                        .subcols_mut(cols, dh),
                    true,
                    rm(&dp, r, kk).transpose(),
                    q.subrows(band.rows.start, r).subcols(cols, dh),
                    1.0,
                );
            }
        }
    }
}

/// The dot product of two rows, in sixteen running sums so that it vectorises.
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut sums = [0.0f32; 16];
    let (ca, cb) = (a.chunks_exact(16), b.chunks_exact(16));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..16 {
            sums[k] += x[k] * y[k];
        }
    }
    sums.iter().sum::<f32>() + tail
}

/// Softmax of a row in place.
fn softmax_in_place(row: &mut [f32]) {
    let inverse = super::simd::softmax_unnormalised(row);
    for v in row.iter_mut() {
        *v *= inverse;
    }
}

fn silu(x: f32) -> f32 {
    x / (1.0 + (-x).exp())
}

fn silu_derivative(x: f32) -> f32 {
    let s = 1.0 / (1.0 + (-x).exp());
    s * (1.0 + x * (1.0 - s))
}

/// The training-loss settings a batch's gradient needs (from the training config).
#[derive(Debug, Clone, Copy)]
pub struct LossWeights {
    /// Scale of the clip-level act embedding.
    pub lambda_c: f32,
    /// Scale of the frame-level act embedding.
    pub lambda_f: f32,
    /// Weight of the auxiliary act loss.
    pub lambda_act: f32,
    /// Weight of the velocity loss on the clean-motion estimate.
    pub velocity_weight: f32,
    /// Weight of the timing (pose speed) loss on the clean-motion estimate.
    pub speed_weight: f32,
    /// Seed-prefix frames of the model.
    pub seed_frames: usize,
}

/// The losses of a batch, as `train::batch_loss` gives them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Losses {
    /// reconstruction + velocity_weight x velocity + speed_weight x speed + lambda_act x act.
    pub total: f32,
    /// Mean squared error of the prediction on the frames after the seed.
    pub reconstruction: f32,
    /// Velocity loss of the clean-motion estimate.
    pub velocity: f32,
    /// Timing loss of the clean-motion estimate: the mean squared error of its frames' pose
    /// speeds.
    pub speed: f32,
    /// Auxiliary act cross-entropy (0 without an act head).
    pub act: f32,
}

/// What one block's backward pass reads, per stacked row.
struct BlockTape {
    /// The latent before the act signal (FiLM only: its gradient needs it).
    before_act: Option<Vec<f32>>,
    self_norm: NormTape,
    x1: Vec<f32>,
    /// Queries, keys and values side by side, `rows x 3d`.
    qkv: Vec<f32>,
    self_probs: Vec<f32>,
    self_attended: Vec<f32>,
    cross_norm: NormTape,
    x2: Vec<f32>,
    q2: Vec<f32>,
    /// The speech tokens' keys and values side by side, `rows x 2d`.
    kv2: Vec<f32>,
    cross_probs: Vec<f32>,
    cross_attended: Vec<f32>,
    ff_norm: NormTape,
    x3: Vec<f32>,
    ff_pre: Vec<f32>,
    ff_act: Vec<f32>,
}

/// What the forward pass of a range of samples keeps for the backward pass.
struct Tape {
    input: Vec<f32>,
    neighbourhoods: Option<Vec<f32>>,
    tokens: Vec<f32>,
    step_features: Vec<f32>,
    time_pre: Vec<f32>,
    time_silu: Vec<f32>,
    time: Vec<f32>,
    signal: Option<Vec<f32>>,
    blocks: Vec<BlockTape>,
    pooled: Option<Vec<f32>>,
    latent_logits: Option<Vec<f32>>,
    out_norm: NormTape,
    normed: Vec<f32>,
    prediction: Vec<f32>,
}

/// Loss sums of a range of samples, before dividing by the batch's counts.
#[derive(Debug, Clone, Copy, Default)]
struct LossSums {
    reconstruction: f64,
    velocity: f64,
    speed: f64,
    act: f64,
}

/// A range of a batch's samples, their rows stacked, run through the network with one
/// parameter buffer.
struct Pass<'a> {
    layout: &'a Layout,
    p: &'a [f32],
    batch: &'a HostBatch,
    samples: Range<usize>,
    weights: LossWeights,
}

impl Pass<'_> {
    fn n(&self) -> usize {
        self.batch.frames
    }

    fn count(&self) -> usize {
        self.samples.len()
    }

    fn rows(&self) -> usize {
        self.count() * self.n()
    }

    /// The rows of a per-row batch field `width` wide for this range.
    fn rows_of<'b>(&self, field: &'b [f32], width: usize) -> &'b [f32] {
        let n = self.n();
        &field[self.samples.start * n * width..self.samples.end * n * width]
    }

    /// The seed prefix as the losses and the latent head see it.
    fn seed(&self) -> usize {
        self.weights.seed_frames.min(self.n() - 1)
    }

    fn d(&self) -> usize {
        self.layout.config.network.d_model
    }

    fn dm(&self) -> usize {
        self.layout.config.gesture_dim
    }

    /// The noisy motion and seed channel side by side, one row per frame.
    fn input(&self) -> Vec<f32> {
        let dm = self.dm();
        let motion = self.rows_of(&self.batch.motion, dm);
        let seed = self.rows_of(&self.batch.seed, dm + 1);
        let mut input = Vec::with_capacity(self.rows() * (2 * dm + 1));
        for (m, s) in motion.chunks_exact(dm).zip(seed.chunks_exact(dm + 1)) {
            input.extend_from_slice(m);
            input.extend_from_slice(s);
        }
        input
    }

    fn forward(&self) -> Tape {
        let (l, p) = (self.layout, self.p);
        let (n, d, rows, count) = (self.n(), self.d(), self.rows(), self.count());
        let dc = l.condition_in.input;
        let condition = self.rows_of(&self.batch.condition, dc);
        let projected = l.condition_in.forward(p, condition, rows);
        let positions: Vec<f32> = (0..n).map(|i| i as f32).collect();
        let position = sinusoid(&positions, d);
        let mut frame_input: Vec<f32> = position.iter().copied().cycle().take(rows * d).collect();
        let neighbourhoods = l.speech_in.map(|layer| {
            let w = l.config.network.speech_window;
            let neighbourhoods = neighbourhoods(&projected, count, n, d, w);
            let aligned = layer.forward(p, &neighbourhoods, rows);
            add(&mut frame_input, &aligned);
            neighbourhoods
        });
        let mut tokens = projected;
        for row in tokens.chunks_exact_mut(n * d) {
            add(row, &position);
        }
        let steps: Vec<f32> = self.batch.steps[self.samples.clone()]
            .iter()
            .map(|&s| s as f32)
            .collect();
        let step_features = sinusoid(&steps, d);
        let time_pre = l.time_hidden.forward(p, &step_features, count);
        let time_silu: Vec<f32> = time_pre.iter().map(|&x| silu(x)).collect();
        let time = l.time_out.forward(p, &time_silu, count);
        let input = self.input();
        let mut h = l.motion_in.forward(p, &input, rows);
        add(&mut h, &frame_input);
        for (sample, t) in h.chunks_exact_mut(n * d).zip(time.chunks_exact(d)) {
            for row in sample.chunks_exact_mut(d) {
                add(row, t);
            }
        }
        let signal = self.act_signal();
        let mut blocks = Vec::with_capacity(l.blocks.len());
        let (mut pooled, mut latent_logits) = (None, None);
        for (i, block) in l.blocks.iter().enumerate() {
            let before_act = signal
                .as_ref()
                .and_then(|s| self.condition_on_act(&mut h, s));
            blocks.push(self.block_forward(block, &mut h, &tokens, before_act));
            if i == l.config.act_head_block()
                && l.config.network.act_head == ActHead::Latent
                && let Some(head) = l.act_head
            {
                let mean = self.pool(&h);
                latent_logits = Some(head.forward(p, &mean, count));
                pooled = Some(mean);
            }
        }
        let (normed, out_norm) = l.out_norm.forward(p, &h);
        let mut prediction = l.out.forward(p, &normed, rows);
        if let Some(skip) = l.input_skip {
            let gains = skip.forward(p, &time, count);
            let dm = self.dm();
            let motion = self.rows_of(&self.batch.motion, dm);
            for (s, g) in gains.chunks_exact(dm).enumerate() {
                let at = s * n * dm..(s + 1) * n * dm;
                for (pr, x) in prediction[at.clone()]
                    .chunks_exact_mut(dm)
                    .zip(motion[at].chunks_exact(dm))
                {
                    for k in 0..dm {
                        pr[k] += g[k] * x[k];
                    }
                }
            }
        }
        Tape {
            input,
            neighbourhoods,
            tokens,
            step_features,
            time_pre,
            time_silu,
            time,
            signal,
            blocks,
            pooled,
            latent_logits,
            out_norm,
            normed,
            prediction,
        }
    }

    /// The mean latent of each sample's frames after the seed.
    fn pool(&self, h: &[f32]) -> Vec<f32> {
        let (n, d, seed) = (self.n(), self.d(), self.seed());
        let mut pooled = vec![0.0f32; self.count() * d];
        for (s, out) in pooled.chunks_exact_mut(d).enumerate() {
            for f in seed..n {
                add(out, &h[(s * n + f) * d..(s * n + f + 1) * d]);
            }
            for v in out.iter_mut() {
                *v /= (n - seed) as f32;
            }
        }
        pooled
    }

    /// The act signal of every row (`rows x width`), each sample's weighted by its keep flag;
    /// none for a network without act embeddings.
    fn act_signal(&self) -> Option<Vec<f32>> {
        let (clip_layer, frame_layer) = self.layout.act?;
        let (n, count) = (self.n(), self.count());
        let clip = &self.batch.act_clip[self.samples.start * ACTS..self.samples.end * ACTS];
        let clip = clip_layer.forward(self.p, clip, count);
        let mut signal = frame_layer.forward(
            self.p,
            self.rows_of(&self.batch.act_frames, ACTS),
            n * count,
        );
        let width = clip_layer.output;
        let (lc, lf) = (self.weights.lambda_c, self.weights.lambda_f);
        for (s, sample) in signal.chunks_exact_mut(n * width).enumerate() {
            let keep = self.batch.keep[self.samples.start + s];
            let c = &clip[s * width..(s + 1) * width];
            for row in sample.chunks_exact_mut(width) {
                for (v, cv) in row.iter_mut().zip(c) {
                    *v = keep * (lc * cv + lf * *v);
                }
            }
        }
        Some(signal)
    }

    /// Applies the act signal to `h` in place; returns `h` as it was when the mode's gradient
    /// needs it (FiLM).
    fn condition_on_act(&self, h: &mut [f32], signal: &[f32]) -> Option<Vec<f32>> {
        let d = self.d();
        match self.layout.config.network.conditioning {
            Conditioning::None => None,
            Conditioning::Additive => {
                add(h, signal);
                None
            }
            Conditioning::Film => {
                let before = h.to_vec();
                for (row, s) in h.chunks_exact_mut(d).zip(signal.chunks_exact(2 * d)) {
                    for k in 0..d {
                        row[k] = row[k] * s[k] + row[k] + s[d + k];
                    }
                }
                Some(before)
            }
        }
    }

    fn attention_shapes(&self) -> (AttentionShape, AttentionShape) {
        let net = &self.layout.config.network;
        (
            AttentionShape::new(self.n(), self.d(), net.heads, None),
            AttentionShape::new(self.n(), self.d(), net.heads, Some(net.window)),
        )
    }

    /// One block on `h` in place.
    fn block_forward(
        &self,
        block: &BlockLayout,
        h: &mut [f32],
        tokens: &[f32],
        before_act: Option<Vec<f32>>,
    ) -> BlockTape {
        let (p, rows, d) = (self.p, self.rows(), self.d());
        let (full, windowed) = self.attention_shapes();
        let a = &block.self_attention;
        let (x1, self_norm) = block.self_norm.forward(p, h);
        let qkv = Fused::new(p, &[a.query, a.key, a.value]).forward(&x1, rows);
        let (self_probs, self_attended) = self.attend(
            &full,
            [(&qkv, 3 * d, 0), (&qkv, 3 * d, d), (&qkv, 3 * d, 2 * d)],
        );
        add(h, &a.output.forward(p, &self_attended, rows));
        let c = &block.cross_attention;
        let (x2, cross_norm) = block.cross_norm.forward(p, h);
        let q2 = c.query.forward(p, &x2, rows);
        let kv2 = Fused::new(p, &[c.key, c.value]).forward(tokens, rows);
        let (cross_probs, cross_attended) =
            self.attend(&windowed, [(&q2, d, 0), (&kv2, 2 * d, 0), (&kv2, 2 * d, d)]);
        add(h, &c.output.forward(p, &cross_attended, rows));
        let (x3, ff_norm) = block.ff_norm.forward(p, h);
        let ff_pre = block.ff_in.forward(p, &x3, rows);
        let mut ff_act = ff_pre.clone();
        gelu_in_place(&mut ff_act);
        add(h, &block.ff_out.forward(p, &ff_act, rows));
        BlockTape {
            before_act,
            self_norm,
            x1,
            qkv,
            self_probs,
            self_attended,
            cross_norm,
            x2,
            q2,
            kv2,
            cross_probs,
            cross_attended,
            ff_norm,
            x3,
            ff_pre,
            ff_act,
        }
    }

    /// Every sample's attention of `shape`, the queries, keys and values given as
    /// (buffer, row stride, first column) of stacked rows: the probabilities and the output.
    fn attend(
        &self,
        shape: &AttentionShape,
        qkv: [(&[f32], usize, usize); 3],
    ) -> (Vec<f32>, Vec<f32>) {
        let (n, d) = (self.n(), self.d());
        let mut probs = vec![0.0f32; self.count() * shape.store()];
        let mut out = vec![0.0f32; self.rows() * d];
        for s in 0..self.count() {
            let views = qkv.map(|(buffer, stride, first)| view(buffer, stride, first, s * n, n, d));
            shape.forward(
                views,
                &mut probs[s * shape.store()..(s + 1) * shape.store()],
                rm_mut(&mut out[s * n * d..], n, d),
            );
        }
        (probs, out)
    }
}

/// Rows `first_row..first_row + rows`, columns `first..first + cols` of a row-major buffer
/// `stride` wide.
fn view(
    buffer: &[f32],
    stride: usize,
    first: usize,
    first_row: usize,
    rows: usize,
    cols: usize,
) -> MatRef<'_, f32> {
    MatRef::from_row_major_slice_with_stride(
        &buffer[first_row * stride + first..],
        rows,
        cols,
        stride,
    )
}

/// The same for writing. (Built as the transpose of a column-major view: faer 0.24's
/// `from_row_major_slice_with_stride_mut` swaps the two strides.)
fn view_mut(
    buffer: &mut [f32],
    stride: usize,
    first: usize,
    first_row: usize,
    rows: usize,
    cols: usize,
) -> MatMut<'_, f32> {
    MatMut::from_column_major_slice_with_stride_mut(
        &mut buffer[first_row * stride + first..],
        cols,
        rows,
        stride,
    )
    .transpose_mut()
}

/// Linear layers that read the same input, side by side as one (the attention's query, key
/// and value projections), so that they run as one wider matrix product.
struct Fused {
    layers: Vec<Lin>,
    weight: Vec<f32>,
    bias: Vec<f32>,
    input: usize,
    output: usize,
}

impl Fused {
    fn new(p: &[f32], layers: &[Lin]) -> Fused {
        let input = layers[0].input;
        let output: usize = layers.iter().map(|l| l.output).sum();
        let mut weight = Vec::with_capacity(input * output);
        for row in 0..input {
            for l in layers {
                let at = l.w + row * l.output;
                weight.extend_from_slice(&p[at..at + l.output]);
            }
        }
        Fused {
            layers: layers.to_vec(),
            weight,
            bias: layers
                .iter()
                .flat_map(|l| p[l.b..l.b + l.output].iter().copied())
                .collect(),
            input,
            output,
        }
    }

    fn forward(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(rows * self.output);
        for _ in 0..rows {
            out.extend_from_slice(&self.bias);
        }
        gemm(
            rm_mut(&mut out, rows, self.output),
            true,
            rm(x, rows, self.input),
            rm(&self.weight, self.input, self.output),
            1.0,
        );
        out
    }

    /// Adds each layer's weight and bias gradients to `g` and `dy W^T` to `dx`.
    fn backward(&self, g: &mut [f32], x: &[f32], dy: &[f32], rows: usize, dx: &mut [f32]) {
        let (input, output) = (self.input, self.output);
        let mut dw = vec![0.0f32; input * output];
        gemm(
            rm_mut(&mut dw, input, output),
            false,
            rm(x, rows, input).transpose(),
            rm(dy, rows, output),
            1.0,
        );
        let mut first = 0;
        for l in &self.layers {
            for row in 0..input {
                let from = row * output + first;
                add(
                    &mut g[l.w + row * l.output..l.w + (row + 1) * l.output],
                    &dw[from..from + l.output],
                );
            }
            for r in dy[..rows * output].chunks_exact(output) {
                add(&mut g[l.b..l.b + l.output], &r[first..first + l.output]);
            }
            first += l.output;
        }
        gemm(
            rm_mut(dx, rows, input),
            true,
            rm(dy, rows, output),
            rm(&self.weight, input, output).transpose(),
            1.0,
        );
    }
}

/// `into[i] += delta[i]`.
fn add(into: &mut [f32], delta: &[f32]) {
    super::simd::add_into(into, delta);
}

/// For each sample's frames, the projected speech of the frames `w` either side side by side,
/// zeros beyond the clip: `count n x (2w + 1) d` (the stacked twin of the model's
/// `speech_neighbourhoods`).
fn neighbourhoods(projected: &[f32], count: usize, n: usize, d: usize, w: usize) -> Vec<f32> {
    let span = 2 * w + 1;
    let mut out = vec![0.0f32; count * n * span * d];
    for s in 0..count {
        for f in 0..n {
            for o in 0..span {
                let Some(j) = (f + o).checked_sub(w).filter(|&j| j < n) else {
                    continue;
                };
                let at = ((s * n + f) * span + o) * d;
                let from = (s * n + j) * d;
                out[at..at + d].copy_from_slice(&projected[from..from + d]);
            }
        }
    }
    out
}

/// The adjoint of [`neighbourhoods`]: adds each slot's gradient to the row it was copied from.
fn scatter_neighbourhoods(
    gradient: &[f32],
    count: usize,
    n: usize,
    d: usize,
    w: usize,
    into: &mut [f32],
) {
    let span = 2 * w + 1;
    for s in 0..count {
        for f in 0..n {
            for o in 0..span {
                let Some(j) = (f + o).checked_sub(w).filter(|&j| j < n) else {
                    continue;
                };
                let at = ((s * n + f) * span + o) * d;
                let to = (s * n + j) * d;
                add(&mut into[to..to + d], &gradient[at..at + d]);
            }
        }
    }
}

/// Cross-entropy of `logits` (`count x K`) against target distributions, with its gradient
/// scaled by `weight / batch` added to `into`; returns the summed loss.
fn cross_entropy(
    logits: &[f32],
    targets: &[f32],
    weight: f32,
    batch: usize,
    into: &mut [f32],
) -> f64 {
    let mut total = 0.0f64;
    for ((row, target), grad) in logits
        .chunks_exact(ACTS)
        .zip(targets.chunks_exact(ACTS))
        .zip(into.chunks_exact_mut(ACTS))
    {
        let max = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let sum: f32 = row.iter().map(|v| (v - max).exp()).sum();
        let log_sum = max + sum.ln();
        let mass: f32 = target.iter().sum();
        for k in 0..ACTS {
            total -= (target[k] * (row[k] - log_sum)) as f64;
            let probability = (row[k] - log_sum).exp();
            grad[k] += weight * (probability * mass - target[k]) / batch as f32;
        }
    }
    total
}

/// How the clean-motion estimate follows from a prediction at one noise level:
/// `x0 = prediction_gain * prediction + motion_gain * noisy`.
fn clean_estimate_gains(kind: Prediction, level: f64) -> (f32, f32) {
    let (sa, sn) = (level.sqrt() as f32, (1.0 - level).sqrt() as f32);
    match kind {
        Prediction::X0 => (1.0, 0.0),
        Prediction::Epsilon => {
            let clamped = sa.max(0.05);
            (-sn / clamped, 1.0 / clamped)
        }
        Prediction::V => (-sn, sa),
        Prediction::X0Skip => (sn, sa),
    }
}

/// The act features of a clean-motion estimate's live frames (`m x dm`): each column's mean,
/// deviation and mean absolute change, as `Denoiser::motion_act_logits` reads them.
fn motion_features(live: &[f32], dm: usize) -> Vec<f32> {
    let m = live.len() / dm;
    let mut features = vec![0.0f32; 3 * dm];
    for j in 0..dm {
        let mean = (0..m).map(|f| live[f * dm + j]).sum::<f32>() / m as f32;
        let var = (0..m)
            .map(|f| (live[f * dm + j] - mean).powi(2))
            .sum::<f32>()
            / m as f32;
        let change = (1..m)
            .map(|f| (live[f * dm + j] - live[(f - 1) * dm + j]).abs())
            .sum::<f32>()
            / (m - 1) as f32;
        features[j] = mean;
        features[dm + j] = (var + 1e-6).sqrt();
        features[2 * dm + j] = change;
    }
    features
}

/// The gradient of [`motion_features`] for `dfeatures`, added to `dlive`.
fn motion_features_backward(live: &[f32], dm: usize, dfeatures: &[f32], dlive: &mut [f32]) {
    let m = live.len() / dm;
    for j in 0..dm {
        let mean = (0..m).map(|f| live[f * dm + j]).sum::<f32>() / m as f32;
        let var = (0..m)
            .map(|f| (live[f * dm + j] - mean).powi(2))
            .sum::<f32>()
            / m as f32;
        let deviation = (var + 1e-6).sqrt();
        let (dmean, ddev, dchange) = (dfeatures[j], dfeatures[dm + j], dfeatures[2 * dm + j]);
        for f in 0..m {
            dlive[f * dm + j] +=
                dmean / m as f32 + ddev * (live[f * dm + j] - mean) / (m as f32 * deviation);
        }
        for f in 1..m {
            let delta = live[f * dm + j] - live[(f - 1) * dm + j];
            let sign = if delta > 0.0 {
                1.0
            } else if delta < 0.0 {
                -1.0
            } else {
                0.0
            };
            let g = dchange * sign / (m - 1) as f32;
            dlive[f * dm + j] += g;
            dlive[(f - 1) * dm + j] -= g;
        }
    }
}

impl Pass<'_> {
    /// The losses' sums over this range and their gradients: of the prediction (`rows x dm`)
    /// and of the latent act head's logits.
    /// The motion head's weight gradient goes straight to `g`.
    fn loss_gradient(
        &self,
        tape: &Tape,
        schedule: &NoiseSchedule,
        g: &mut [f32],
    ) -> (LossSums, Vec<f32>, Option<Vec<f32>>) {
        let (n, dm, seed) = (self.n(), self.dm(), self.seed());
        let batch = self.batch.size;
        let live = n - seed;
        let kind = self.layout.config.network.prediction;
        let w = self.weights;
        let reconstruction_scale = 2.0 / (batch * live * dm) as f32;
        let velocity = w.velocity_weight > 0.0 && live > 1;
        let velocity_scale = w.velocity_weight * 2.0 / (batch * (live.max(2) - 1) * dm) as f32;
        let speed = w.speed_weight > 0.0 && live > 1;
        let speed_scale = w.speed_weight * 2.0 / (batch * (live.max(2) - 1)) as f32;
        let motion_head = self.layout.config.network.act_head == ActHead::Motion;
        let targets = self.rows_of(&self.batch.target, dm);
        let clean = self.rows_of(&self.batch.clean, dm);
        let noisy = self.rows_of(&self.batch.motion, dm);
        let mut sums = LossSums::default();
        let mut dprediction = vec![0.0f32; self.rows() * dm];
        for s in 0..self.count() {
            let step = self.batch.steps[self.samples.start + s];
            let level = schedule.level(step);
            let scale = kind.x0_error_scale(level).unwrap_or(1.0);
            let at = (s * n + seed) * dm..(s + 1) * n * dm;
            let prediction = &tape.prediction[at.clone()];
            let grad = &mut dprediction[at.clone()];
            for ((dy, &y), &t) in grad.iter_mut().zip(prediction).zip(&targets[at.clone()]) {
                let e = (y - t) * scale;
                sums.reconstruction += (e * e) as f64;
                *dy += reconstruction_scale * e * scale;
            }
            if !velocity && !speed && !motion_head {
                continue;
            }
            // The clean-motion estimate of the whole window: the velocity and speed losses
            // read it after the seed, the motion head from min(seed, n - 2).
            let (gain, noisy_gain) = clean_estimate_gains(kind, level);
            let whole = s * n * dm..(s + 1) * n * dm;
            let x0: Vec<f32> = tape.prediction[whole.clone()]
                .iter()
                .zip(&noisy[whole.clone()])
                .map(|(&y, &x)| gain * y + noisy_gain * x)
                .collect();
            let mut dx0 = vec![0.0f32; x0.len()];
            if velocity {
                let c = &clean[whole.clone()];
                for f in seed + 1..n {
                    for j in 0..dm {
                        let (i, i0) = (f * dm + j, (f - 1) * dm + j);
                        let e = (x0[i] - x0[i0]) - (c[i] - c[i0]);
                        sums.velocity += (e * e) as f64;
                        dx0[i] += velocity_scale * e;
                        dx0[i0] -= velocity_scale * e;
                    }
                }
            }
            if speed {
                let c = &clean[whole.clone()];
                sums.speed += speed_loss(&x0, c, (seed, dm), speed_scale, &mut dx0);
            }
            if motion_head && let Some(head) = self.layout.act_head {
                let from = seed.min(n.saturating_sub(2)) * dm;
                let features = motion_features(&x0[from..], dm);
                let logits = head.forward(self.p, &features, 1);
                let target = &self.batch.act_clip[(self.samples.start + s) * ACTS..][..ACTS];
                let mut dlogits = vec![0.0f32; ACTS];
                sums.act += cross_entropy(&logits, target, w.lambda_act, batch, &mut dlogits);
                let mut dfeatures = vec![0.0f32; 3 * dm];
                gemm(
                    rm_mut(&mut dfeatures, 1, 3 * dm),
                    false,
                    rm(&dlogits, 1, ACTS),
                    head.weight(self.p).transpose(),
                    1.0,
                );
                motion_features_backward(&x0[from..], dm, &dfeatures, &mut dx0[from..]);
                head.backward(self.p, g, &features, &dlogits, 1, None);
            }
            for (dy, dx) in dprediction[whole].iter_mut().zip(&dx0) {
                *dy += gain * dx;
            }
        }
        let dlatent = tape.latent_logits.as_ref().map(|logits| {
            let targets = &self.batch.act_clip[self.samples.start * ACTS..self.samples.end * ACTS];
            let mut dlogits = vec![0.0f32; logits.len()];
            sums.act += cross_entropy(logits, targets, w.lambda_act, batch, &mut dlogits);
            dlogits
        });
        (sums, dprediction, dlatent)
    }
}

impl Pass<'_> {
    /// Adds the gradient of every parameter to `g`, from the prediction's gradient and the
    /// latent head's.
    fn backward(&self, tape: &Tape, dprediction: &[f32], dlatent: Option<&[f32]>, g: &mut [f32]) {
        let (l, p) = (self.layout, self.p);
        let (n, d, dm, rows, count) = (self.n(), self.d(), self.dm(), self.rows(), self.count());
        let mut dtime = vec![0.0f32; count * d];
        if let Some(skip) = l.input_skip {
            let motion = self.rows_of(&self.batch.motion, dm);
            let mut dgains = vec![0.0f32; count * dm];
            for (s, dg) in dgains.chunks_exact_mut(dm).enumerate() {
                let at = s * n * dm..(s + 1) * n * dm;
                for (dy, x) in dprediction[at.clone()]
                    .chunks_exact(dm)
                    .zip(motion[at].chunks_exact(dm))
                {
                    for k in 0..dm {
                        dg[k] += dy[k] * x[k];
                    }
                }
            }
            skip.backward(p, g, &tape.time, &dgains, count, Some(&mut dtime));
        }
        let mut dnormed = vec![0.0f32; rows * d];
        l.out
            .backward(p, g, &tape.normed, dprediction, rows, Some(&mut dnormed));
        let mut dh = vec![0.0f32; rows * d];
        l.out_norm.backward(p, g, &tape.out_norm, &dnormed, &mut dh);
        let mut dtokens = vec![0.0f32; rows * d];
        let mut dsignal = tape.signal.as_ref().map(|s| vec![0.0f32; s.len()]);
        for (i, (block, bt)) in l.blocks.iter().zip(&tape.blocks).enumerate().rev() {
            if i == l.config.act_head_block()
                && let (Some(head), Some(pooled), Some(dlogits)) =
                    (l.act_head, &tape.pooled, dlatent)
            {
                self.pool_backward(head, pooled, dlogits, g, &mut dh);
            }
            self.block_backward(block, bt, &tape.tokens, g, &mut dh, &mut dtokens);
            if let (Some(signal), Some(dsignal)) = (&tape.signal, dsignal.as_mut()) {
                self.act_backward(signal, bt.before_act.as_deref(), &mut dh, dsignal);
            }
        }
        l.motion_in.backward(p, g, &tape.input, &dh, rows, None);
        for (dt, sample) in dtime.chunks_exact_mut(d).zip(dh.chunks_exact(n * d)) {
            for row in sample.chunks_exact(d) {
                add(dt, row);
            }
        }
        let mut dprojected = dtokens;
        if let (Some(layer), Some(neighbourhoods)) = (l.speech_in, &tape.neighbourhoods) {
            let w = l.config.network.speech_window;
            let mut dn = vec![0.0f32; neighbourhoods.len()];
            layer.backward(p, g, neighbourhoods, &dh, rows, Some(&mut dn));
            scatter_neighbourhoods(&dn, count, n, d, w, &mut dprojected);
        }
        let condition = self.rows_of(&self.batch.condition, l.condition_in.input);
        l.condition_in
            .backward(p, g, condition, &dprojected, rows, None);
        let mut dsilu = vec![0.0f32; count * d];
        l.time_out
            .backward(p, g, &tape.time_silu, &dtime, count, Some(&mut dsilu));
        for (ds, &x) in dsilu.iter_mut().zip(&tape.time_pre) {
            *ds *= silu_derivative(x);
        }
        l.time_hidden
            .backward(p, g, &tape.step_features, &dsilu, count, None);
        if let (Some(dsignal), Some((clip_layer, frame_layer))) = (dsignal, l.act) {
            self.signal_backward(clip_layer, frame_layer, &dsignal, g);
        }
    }

    /// The latent head's gradient, and its pooling's into `dh`.
    fn pool_backward(
        &self,
        head: Lin,
        pooled: &[f32],
        dlogits: &[f32],
        g: &mut [f32],
        dh: &mut [f32],
    ) {
        let (n, d, seed, count) = (self.n(), self.d(), self.seed(), self.count());
        let mut dpooled = vec![0.0f32; count * d];
        head.backward(self.p, g, pooled, dlogits, count, Some(&mut dpooled));
        for (s, dp) in dpooled.chunks_exact(d).enumerate() {
            let share: Vec<f32> = dp.iter().map(|v| v / (n - seed) as f32).collect();
            for f in seed..n {
                add(&mut dh[(s * n + f) * d..(s * n + f + 1) * d], &share);
            }
        }
    }

    /// The act conditioning's backward step at one block's input: the signal's gradient
    /// added to `dsignal`, `dh` carried through.
    fn act_backward(
        &self,
        signal: &[f32],
        before: Option<&[f32]>,
        dh: &mut [f32],
        dsignal: &mut [f32],
    ) {
        let d = self.d();
        match (self.layout.config.network.conditioning, before) {
            (Conditioning::Film, Some(before)) => {
                for (((dhr, ds), s), h) in dh
                    .chunks_exact_mut(d)
                    .zip(dsignal.chunks_exact_mut(2 * d))
                    .zip(signal.chunks_exact(2 * d))
                    .zip(before.chunks_exact(d))
                {
                    for k in 0..d {
                        ds[k] += dhr[k] * h[k];
                        ds[d + k] += dhr[k];
                        dhr[k] *= 1.0 + s[k];
                    }
                }
            }
            (Conditioning::Additive, _) => add(dsignal, dh),
            _ => {}
        }
    }

    /// The act embeddings' gradients from the signal's.
    fn signal_backward(&self, clip_layer: Lin, frame_layer: Lin, dsignal: &[f32], g: &mut [f32]) {
        let (n, count) = (self.n(), self.count());
        let width = clip_layer.output;
        let (lc, lf) = (self.weights.lambda_c, self.weights.lambda_f);
        let mut dclip = vec![0.0f32; count * width];
        let mut dframe = vec![0.0f32; dsignal.len()];
        for s in 0..count {
            let keep = self.batch.keep[self.samples.start + s];
            let at = s * n * width..(s + 1) * n * width;
            for (df, ds) in dframe[at.clone()].iter_mut().zip(&dsignal[at.clone()]) {
                *df = keep * lf * ds;
            }
            let dc = &mut dclip[s * width..(s + 1) * width];
            for row in dsignal[at].chunks_exact(width) {
                for (c, v) in dc.iter_mut().zip(row) {
                    *c += keep * lc * v;
                }
            }
        }
        let clip = &self.batch.act_clip[self.samples.start * ACTS..self.samples.end * ACTS];
        clip_layer.backward(self.p, g, clip, &dclip, count, None);
        let frames = self.rows_of(&self.batch.act_frames, ACTS);
        frame_layer.backward(self.p, g, frames, &dframe, n * count, None);
    }

    /// One block's backward step: `dh` in place from the block's output to its input, the
    /// speech tokens' gradient added to `dtokens`.
    fn block_backward(
        &self,
        block: &BlockLayout,
        t: &BlockTape,
        tokens: &[f32],
        g: &mut [f32],
        dh: &mut [f32],
        dtokens: &mut [f32],
    ) {
        let (p, rows, d) = (self.p, self.rows(), self.d());
        let ff = block.ff_in.output;
        let mut dact = vec![0.0f32; rows * ff];
        block
            .ff_out
            .backward(p, g, &t.ff_act, dh, rows, Some(&mut dact));
        gelu_backward_in_place(&mut dact, &t.ff_pre);
        let mut dx = vec![0.0f32; rows * d];
        block
            .ff_in
            .backward(p, g, &t.x3, &dact, rows, Some(&mut dx));
        block.ff_norm.backward(p, g, &t.ff_norm, &dx, dh);
        let (full, windowed) = self.attention_shapes();
        let c = &block.cross_attention;
        let mut dq2 = vec![0.0f32; rows * d];
        let mut dkv2 = vec![0.0f32; rows * 2 * d];
        let inputs = [
            (&t.q2[..], d, 0),
            (&t.kv2[..], 2 * d, 0),
            (&t.kv2[..], 2 * d, d),
        ];
        let attention = (
            &windowed,
            c.output,
            &t.cross_attended[..],
            inputs,
            &t.cross_probs[..],
        );
        self.attention_backward(attention, dh, g, &mut dq2, Some(&mut dkv2));
        dx.fill(0.0);
        c.query.backward(p, g, &t.x2, &dq2, rows, Some(&mut dx));
        Fused::new(p, &[c.key, c.value]).backward(g, tokens, &dkv2, rows, dtokens);
        block.cross_norm.backward(p, g, &t.cross_norm, &dx, dh);
        let a = &block.self_attention;
        let mut dqkv = vec![0.0f32; rows * 3 * d];
        let inputs = [
            (&t.qkv[..], 3 * d, 0),
            (&t.qkv[..], 3 * d, d),
            (&t.qkv[..], 3 * d, 2 * d),
        ];
        let attention = (
            &full,
            a.output,
            &t.self_attended[..],
            inputs,
            &t.self_probs[..],
        );
        self.attention_backward(attention, dh, g, &mut dqkv, None);
        dx.fill(0.0);
        Fused::new(p, &[a.query, a.key, a.value]).backward(g, &t.x1, &dqkv, rows, &mut dx);
        block.self_norm.backward(p, g, &t.self_norm, &dx, dh);
    }

    /// The output projection's and the attention's backward step for the residual gradient
    /// `dh`: the gradients of the queries into `dq` and of the keys and values into `dkv`
    /// (`rows x 2d`), or with them into `dq` (`rows x 3d`) when `dkv` is none.
    fn attention_backward(
        &self,
        (shape, output, attended, inputs, probs): Attention<'_>,
        dh: &[f32],
        g: &mut [f32],
        dq: &mut [f32],
        mut dkv: Option<&mut [f32]>,
    ) {
        let (rows, n, d) = (self.rows(), self.n(), self.d());
        let mut dattended = vec![0.0f32; rows * d];
        output.backward(self.p, g, attended, dh, rows, Some(&mut dattended));
        let store = shape.store();
        for s in 0..self.count() {
            let views =
                inputs.map(|(buffer, stride, first)| view(buffer, stride, first, s * n, n, d));
            let dout = view(&dattended, d, 0, s * n, n, d);
            let p = &probs[s * store..(s + 1) * store];
            match dkv.as_deref_mut() {
                Some(dkv) => {
                    let dq = view_mut(dq, d, 0, s * n, n, d);
                    let (dk, dv) = view_mut(dkv, 2 * d, 0, s * n, n, 2 * d).split_at_col_mut(d);
                    shape.backward(views, p, dout, [dq, dk, dv]);
                }
                None => {
                    let (dq, rest) = view_mut(dq, 3 * d, 0, s * n, n, 3 * d).split_at_col_mut(d);
                    let (dk, dv) = rest.split_at_col_mut(d);
                    shape.backward(views, p, dout, [dq, dk, dv]);
                }
            }
        }
    }
}

/// One attention's forward record: its shape, output projection, attended values (before
/// the projection), its queries, keys and values as (buffer, row stride, first column), and
/// its probabilities.
type Attention<'a> = (
    &'a AttentionShape,
    Lin,
    &'a [f32],
    [(&'a [f32], usize, usize); 3],
    &'a [f32],
);

/// The gradient of a batch's training loss for one parameter buffer, the samples split over
/// `threads` threads (each its own share of the rows; the gradients summed in thread order, so
/// the result depends on the thread count only through float rounding).
pub(crate) fn batch_gradient(
    layout: &Layout,
    params: &[f32],
    batch: &HostBatch,
    weights: LossWeights,
    schedule: &NoiseSchedule,
    threads: usize,
) -> (Losses, Vec<f32>) {
    let parts = split(batch.size, threads);
    let run = |samples: Range<usize>| {
        let pass = Pass {
            layout,
            p: params,
            batch,
            samples,
            weights,
        };
        let mut g = vec![0.0f32; layout.len()];
        let tape = pass.forward();
        let (sums, dprediction, dlatent) = pass.loss_gradient(&tape, schedule, &mut g);
        pass.backward(&tape, &dprediction, dlatent.as_deref(), &mut g);
        (sums, g)
    };
    let results: Vec<(LossSums, Vec<f32>)> = if parts.len() == 1 {
        parts.into_iter().map(run).collect()
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = parts
                .into_iter()
                .map(|samples| scope.spawn(move || run(samples)))
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                .collect()
        })
    };
    let mut total = LossSums::default();
    let mut gradient = vec![0.0f32; layout.len()];
    for (sums, g) in results {
        total.reconstruction += sums.reconstruction;
        total.velocity += sums.velocity;
        total.speed += sums.speed;
        total.act += sums.act;
        add(&mut gradient, &g);
    }
    (losses(total, batch, weights, layout), gradient)
}

/// The reconstruction loss of a batch (no gradient), as validation measures it.
pub(crate) fn batch_losses(
    layout: &Layout,
    params: &[f32],
    batch: &HostBatch,
    weights: LossWeights,
    schedule: &NoiseSchedule,
) -> Losses {
    let pass = Pass {
        layout,
        p: params,
        batch,
        samples: 0..batch.size,
        weights,
    };
    let tape = pass.forward();
    let mut scratch = vec![0.0f32; layout.len()];
    let (sums, _, _) = pass.loss_gradient(&tape, schedule, &mut scratch);
    losses(sums, batch, weights, layout)
}

/// The means of a batch's loss sums.
fn losses(sums: LossSums, batch: &HostBatch, weights: LossWeights, layout: &Layout) -> Losses {
    let n = batch.frames;
    let live = n - weights.seed_frames.min(n - 1);
    let dm = layout.config.gesture_dim as f64;
    let b = batch.size as f64;
    let reconstruction = (sums.reconstruction / (b * live as f64 * dm)) as f32;
    let (velocity, speed) = if live > 1 {
        let changes = b * (live - 1) as f64;
        (
            (sums.velocity / (changes * dm)) as f32,
            (sums.speed / changes) as f32,
        )
    } else {
        (0.0, 0.0)
    };
    let act = (sums.act / b) as f32;
    let velocity_part = if weights.velocity_weight > 0.0 {
        weights.velocity_weight * velocity
    } else {
        0.0
    };
    let speed_part = if weights.speed_weight > 0.0 {
        weights.speed_weight * speed
    } else {
        0.0
    };
    Losses {
        total: reconstruction + velocity_part + speed_part + weights.lambda_act * act,
        reconstruction,
        velocity,
        speed,
        act,
    }
}

/// The timing loss's squared-error sum over one window's frames after `seed` (`dm` columns
/// a row), its gradient times `scale` added to `dx0`: each frame's pose speed in the
/// clean-motion estimate `x0` against the clean motion's.
fn speed_loss(
    x0: &[f32],
    clean: &[f32],
    (seed, dm): (usize, usize),
    scale: f32,
    dx0: &mut [f32],
) -> f64 {
    let mut sum = 0.0;
    for f in seed + 1..x0.len() / dm {
        let (now, before) = (f * dm..(f + 1) * dm, (f - 1) * dm..f * dm);
        let estimate = pose_speed(&x0[now.clone()], &x0[before.clone()]);
        let e = estimate - pose_speed(&clean[now.clone()], &clean[before.clone()]);
        sum += (e * e) as f64;
        let g = scale * e / estimate;
        for j in 0..dm {
            let change = g * (x0[now.start + j] - x0[before.start + j]);
            dx0[now.start + j] += change;
            dx0[before.start + j] -= change;
        }
    }
    sum
}

/// The speed of a pose between two frames: the norm of its change over every column.
fn pose_speed(now: &[f32], before: &[f32]) -> f32 {
    let squared: f32 = now.iter().zip(before).map(|(a, b)| (a - b) * (a - b)).sum();
    (squared + SPEED_FLOOR).sqrt()
}

/// `size` samples in up to `threads` contiguous ranges of nearly equal length.
fn split(size: usize, threads: usize) -> Vec<Range<usize>> {
    let parts = threads.clamp(1, size.max(1));
    (0..parts)
        .map(|i| (i * size / parts)..((i + 1) * size / parts))
        .filter(|r| !r.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::TrainConfig;
    use crate::diffusion::train::batch_loss;
    use crate::diffusion::train::tests::{first_batch, meta_for, tiny_config, toy_corpus};
    use burn::tensor::{Device, Gradients};

    /// burn's gradient of every parameter tensor, in visiting order (zeros where burn has
    /// none).
    fn burn_gradients(net: &Denoiser, grads: &Gradients) -> Vec<Vec<f32>> {
        struct Gather<'a>(&'a Gradients, Vec<Vec<f32>>);
        impl ModuleVisitor for Gather<'_> {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                let len = param.val().shape().num_elements();
                let values = param
                    .val()
                    .grad(self.0)
                    .map(|g| g.into_data().convert::<f32>().try_to_vec::<f32>().unwrap())
                    .unwrap_or_else(|| vec![0.0; len]);
                self.1.push(values);
            }
        }
        let mut gather = Gather(grads, Vec::new());
        net.visit(&mut gather);
        gather.1
    }

    fn weights(config: &TrainConfig, seed_frames: usize) -> LossWeights {
        LossWeights {
            lambda_c: config.lambda_c,
            lambda_f: config.lambda_f,
            lambda_act: config.lambda_act,
            velocity_weight: config.velocity_weight,
            speed_weight: config.speed_weight,
            seed_frames,
        }
    }

    /// The largest relative difference of the kernel's gradient from burn's over the
    /// tensors (each tensor's error norm over its gradient norm), and the losses' relative
    /// differences.
    fn compare(config: &TrainConfig, frames: usize, batch_size: usize) -> (f32, f32, String) {
        let corpus = toy_corpus(8, frames);
        let meta = meta_for(&corpus, config);
        let schedule = NoiseSchedule::cosine(config.network.diffusion_steps);
        let mut batch = first_batch(&corpus, config, &meta);
        if batch_size > batch.size {
            let extra = batch.clone();
            for _ in 1..batch_size / extra.size {
                append(&mut batch, &extra);
            }
        }
        // One sample without its act signal, as act dropout leaves it.
        batch.keep[1] = 0.0;
        let device = Device::flex().autodiff();
        let net = Denoiser::seeded(&meta.config, 7, &device).unwrap();
        let layout = Layout::new(&meta.config);
        let params = layout.flatten(&net.valid()).unwrap();
        let (total, rec, act) = batch_loss(&net, batch.clone(), &meta, config, &schedule, &device);
        let expected = burn_gradients(&net, &total.backward());
        let seed = meta.seed_frames;
        let (losses, gradient) = batch_gradient(
            &layout,
            &params,
            &batch,
            weights(config, seed),
            &schedule,
            2,
        );
        let scalar = |t: Tensor<1>| t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()[0];
        let loss_error = [
            (losses.total, scalar(total)),
            (losses.reconstruction, scalar(rec)),
            (losses.act, scalar(act)),
        ]
        .iter()
        .map(|(a, b)| (a - b).abs() / b.abs().max(1e-6))
        .fold(0.0f32, f32::max);
        let (mut worst, mut at) = (0.0f32, String::new());
        let whole: f32 = expected.iter().flatten().map(|b| b * b).sum::<f32>().sqrt();
        for (i, (range, want)) in layout.tensors().iter().zip(&expected).enumerate() {
            let got = &gradient[range.clone()];
            let error: f32 = got
                .iter()
                .zip(want)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f32>()
                .sqrt();
            let norm: f32 = want.iter().map(|b| b * b).sum::<f32>().sqrt();
            // A tensor whose true gradient is zero (the attention keys' biases: a shift every
            // score of a row shares) holds only rounding; it is measured against the whole
            // gradient's norm.
            let relative = error / norm.max(1e-3 * whole);
            if relative > worst {
                (worst, at) = (relative, format!("tensor {i} (norm {norm:.3e})"));
            }
        }
        (worst, loss_error, at)
    }

    fn append(batch: &mut HostBatch, other: &HostBatch) {
        batch.size += other.size;
        batch.motion.extend_from_slice(&other.motion);
        batch.seed.extend_from_slice(&other.seed);
        batch.condition.extend_from_slice(&other.condition);
        batch.steps.extend_from_slice(&other.steps);
        batch.act_clip.extend_from_slice(&other.act_clip);
        batch.act_frames.extend_from_slice(&other.act_frames);
        batch.keep.extend_from_slice(&other.keep);
        batch.target.extend_from_slice(&other.target);
        batch.clean.extend_from_slice(&other.clean);
    }

    /// f32 gradients summed in another order than burn's: each tensor's error norm stays
    /// within 1e-4 of its gradient's norm.
    const GRADIENT_TOLERANCE: f32 = 1e-4;

    #[test]
    fn the_kernels_gradient_is_burns_in_every_variant() {
        for (mode, prediction, head, skip, speech, velocity, speed) in [
            (
                Conditioning::None,
                Prediction::X0,
                ActHead::Latent,
                false,
                0,
                0.0,
                0.0,
            ),
            (
                Conditioning::Film,
                Prediction::Epsilon,
                ActHead::Latent,
                false,
                0,
                1.0,
                0.7,
            ),
            (
                Conditioning::Additive,
                Prediction::V,
                ActHead::Latent,
                false,
                0,
                0.0,
                0.0,
            ),
            (
                Conditioning::Additive,
                Prediction::X0Skip,
                ActHead::Motion,
                false,
                0,
                1.0,
                0.3,
            ),
            (
                Conditioning::Film,
                Prediction::X0,
                ActHead::Motion,
                true,
                0,
                0.0,
                0.0,
            ),
            (
                Conditioning::Additive,
                Prediction::X0,
                ActHead::Latent,
                true,
                3,
                1.0,
                0.5,
            ),
            (
                Conditioning::None,
                Prediction::Epsilon,
                ActHead::Latent,
                false,
                2,
                1.0,
                2.0,
            ),
        ] {
            let mut config = TrainConfig {
                lambda_act: 0.5,
                lambda_c: 0.8,
                lambda_f: 1.3,
                velocity_weight: velocity,
                speed_weight: speed,
                ..tiny_config(mode)
            };
            config.network.prediction = prediction;
            config.network.act_head = head;
            config.network.input_skip = skip;
            config.network.speech_window = speech;
            let (worst, loss_error, at) = compare(&config, 40, 4);
            let variant = format!(
                "{mode:?} {prediction:?} {head:?} skip {skip} speech {speech} velocity {velocity} speed {speed}"
            );
            assert!(
                loss_error < 1e-5,
                "{variant}: losses differ by {loss_error:e}"
            );
            assert!(
                worst < GRADIENT_TOLERANCE,
                "{variant}: {at} off by {worst:e}"
            );
        }
    }

    #[test]
    fn the_kernels_gradient_is_burns_on_the_shipped_config() {
        let text = include_str!("../../../../assets/config/rapid_motion.toml");
        let mut config = TrainConfig::from_toml_str(text).unwrap();
        config.batch = 4;
        let (worst, loss_error, at) = compare(&config, config.length + config.seed_frames + 10, 4);
        assert!(loss_error < 1e-5, "losses differ by {loss_error:e}");
        assert!(worst < GRADIENT_TOLERANCE, "{at} off by {worst:e}");
    }

    #[test]
    fn a_batch_split_over_threads_gives_the_gradient_of_one_thread() {
        let config = tiny_config(Conditioning::Additive);
        let corpus = toy_corpus(4, 40);
        let meta = meta_for(&corpus, &config);
        let schedule = NoiseSchedule::cosine(100);
        let batch = first_batch(&corpus, &config, &meta);
        let net = Denoiser::seeded(&meta.config, 3, &Device::flex()).unwrap();
        let layout = Layout::new(&meta.config);
        let params = layout.flatten(&net).unwrap();
        let w = weights(&config, meta.seed_frames);
        let (one, g1) = batch_gradient(&layout, &params, &batch, w, &schedule, 1);
        let (three, g3) = batch_gradient(&layout, &params, &batch, w, &schedule, 3);
        assert!((one.total - three.total).abs() < 1e-6 * one.total.abs().max(1.0));
        let scale = g1.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        let worst = g1
            .iter()
            .zip(&g3)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(worst < 1e-5 * scale, "{worst} against {scale}");
    }

    #[test]
    fn a_network_flattened_and_restored_is_the_same_network() {
        let config = tiny_config(Conditioning::Film);
        let corpus = toy_corpus(4, 40);
        let meta = meta_for(&corpus, &config);
        let device = Device::flex();
        let net = Denoiser::seeded(&meta.config, 3, &device).unwrap();
        let other = Denoiser::seeded(&meta.config, 4, &device).unwrap();
        let layout = Layout::new(&meta.config);
        let flat = layout.flatten(&net).unwrap();
        assert_eq!(flat.len(), net.num_params());
        let restored = layout.unflatten(other, &flat);
        assert_eq!(layout.flatten(&restored).unwrap(), flat);
        let wider = Layout::new(&crate::diffusion::DenoiserConfig {
            gesture_dim: meta.config.gesture_dim + 1,
            ..meta.config.clone()
        });
        let error = wider.flatten(&net).unwrap_err().to_string();
        assert!(error.contains("parameter tensor 0"), "{error}");
    }
}
