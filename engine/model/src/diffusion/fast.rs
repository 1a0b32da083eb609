//! The denoiser's forward pass for sampling on the CPU, on plain buffers: the same weights and
//! the same arithmetic as [`super::model::Denoiser`] (a test holds the two within 1e-4), but
//! with few, large operations. burn runs the model as a few hundred small tensor operations per
//! call, each with its own dispatch and thread hand-off, which is what a 4 s clip spends most of
//! its sampling time on; here every matrix product is one faer call, the windowed
//! cross-attention visits only the 2W+1 speech tokens each frame may see, the act signal is
//! computed once per window, and the two halves of classifier-free guidance run on two
//! threads. Training keeps using burn, which owns the gradients.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use std::sync::atomic::{AtomicU64, Ordering};

use super::config::{Conditioning, DenoiserConfig};
use super::input::sinusoid;
use super::model::{Attention, Denoiser};
use super::simd::{
    add_into, clear_upper_registers, gelu_in_place, layer_norm, softmax_unnormalised,
};
use burn::nn::{LayerNorm, Linear};
use burn::tensor::Tensor;

/// Floating-point operations of the kernel's matrix products since the process started (two
/// per multiply-add; the element-wise loops are not counted), for the benchmark's GFLOP/s.
static MATMUL_FLOPS: AtomicU64 = AtomicU64::new(0);

/// Floating-point operations the kernel's matrix products have run so far in this process.
pub fn matmul_flops() -> u64 {
    MATMUL_FLOPS.load(Ordering::Relaxed)
}

/// Counts a `rows x inner` by `inner x cols` product.
pub(crate) fn count_matmul(rows: usize, inner: usize, cols: usize) {
    MATMUL_FLOPS.fetch_add(2 * (rows * inner * cols) as u64, Ordering::Relaxed);
}

/// How the engine (and with it the kernel) was compiled and which vector instructions its loops
/// use on this CPU, in one line.
pub fn kernel_build() -> String {
    let profile = match env!("RGVLMD_BUILD_PROFILE") {
        "debug" => "dev/test",
        other => other,
    };
    format!(
        "engine built in the {profile} profile at opt-level {}, debug assertions {}; vector instructions: {}",
        env!("RGVLMD_BUILD_OPT_LEVEL"),
        if cfg!(debug_assertions) { "on" } else { "off" },
        super::simd::vector_isa()
    )
}

/// A linear layer `y = x W + b` with `W` stored `[input, output]` row-major (burn's layout).
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    pub(crate) weight: Vec<f32>,
    pub(crate) bias: Vec<f32>,
    pub(crate) input: usize,
    pub(crate) output: usize,
}

impl Dense {
    /// `rows x input` to `rows x output`.
    fn forward(&self, x: &[f32], rows: usize) -> Vec<f32> {
        let mut out = Vec::with_capacity(rows * self.output);
        for _ in 0..rows {
            out.extend_from_slice(&self.bias);
        }
        matmul(
            MatMut::from_row_major_slice_mut(&mut out, rows, self.output),
            Accum::Add,
            MatRef::from_row_major_slice(x, rows, self.input),
            MatRef::from_row_major_slice(&self.weight, self.input, self.output),
            1.0f32,
            Par::Seq,
        );
        clear_upper_registers();
        count_matmul(rows, self.input, self.output);
        out
    }
}

/// Layer normalisation over the last dimension.
#[derive(Debug, Clone)]
pub(crate) struct Norm {
    pub(crate) gamma: Vec<f32>,
    pub(crate) beta: Vec<f32>,
    pub(crate) epsilon: f32,
}

impl Norm {
    fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut out = vec![0.0; x.len()];
        layer_norm(x, &self.gamma, &self.beta, self.epsilon, &mut out);
        out
    }
}

/// Query, key, value and output projections of the cross-attention (the keys and values of
/// the speech are computed once per window, the queries at every call).
#[derive(Debug, Clone)]
pub(crate) struct AttentionWeights {
    pub(crate) query: Dense,
    pub(crate) key: Dense,
    pub(crate) value: Dense,
    pub(crate) output: Dense,
}

/// The self-attention's projections: query, key and value side by side (`d x 3d`), so that its
/// input is projected in one matrix product instead of three, and the output projection.
#[derive(Debug, Clone)]
pub(crate) struct SelfAttentionWeights {
    pub(crate) query_key_value: Dense,
    pub(crate) output: Dense,
}

impl Dense {
    /// The layers' outputs side by side: one layer whose output row is each layer's output
    /// row in turn (all take the same input).
    fn side_by_side(layers: &[&Dense]) -> Dense {
        let input = layers[0].input;
        let output = layers.iter().map(|l| l.output).sum();
        let mut weight = Vec::with_capacity(input * output);
        for row in 0..input {
            for l in layers {
                weight.extend_from_slice(&l.weight[row * l.output..(row + 1) * l.output]);
            }
        }
        Dense {
            weight,
            bias: layers.iter().flat_map(|l| l.bias.iter().copied()).collect(),
            input,
            output,
        }
    }
}

/// One transformer block's weights.
#[derive(Debug, Clone)]
pub(crate) struct BlockWeights {
    pub(crate) self_norm: Norm,
    pub(crate) self_attention: SelfAttentionWeights,
    pub(crate) cross_norm: Norm,
    pub(crate) cross_attention: AttentionWeights,
    pub(crate) ff_norm: Norm,
    pub(crate) ff_in: Dense,
    pub(crate) ff_out: Dense,
}

/// The whole denoiser's weights, for sampling.
#[derive(Debug, Clone)]
pub struct FastDenoiser {
    pub(crate) config: DenoiserConfig,
    pub(crate) motion_in: Dense,
    pub(crate) condition_in: Dense,
    pub(crate) time_hidden: Dense,
    pub(crate) time_out: Dense,
    /// Clip and frame act embeddings.
    pub(crate) act: Option<(Dense, Dense)>,
    pub(crate) blocks: Vec<BlockWeights>,
    pub(crate) out_norm: Norm,
    pub(crate) out: Dense,
    /// Gains of the input skip, from the time embedding.
    pub(crate) input_skip: Option<Dense>,
    /// The frame-aligned speech path.
    pub(crate) speech_in: Option<Dense>,
}

/// What stays fixed while one window is denoised (the fast twin of `ConditionCache`).
#[derive(Debug, Clone)]
pub struct FastCache {
    frames: usize,
    cond_len: usize,
    /// Positions, plus the frame-aligned speech when the network has that path.
    frame_input: Vec<f32>,
    /// Per block: the speech tokens' keys and values, `cond_len x d`.
    cross: Vec<(Vec<f32>, Vec<f32>)>,
}

/// Keys and values attended to: `len x d` views each (rows of a wider buffer for
/// self-attention, whose keys and values come out of one fused projection).
struct Memory<'a> {
    keys: MatRef<'a, f32>,
    values: MatRef<'a, f32>,
}

/// Query rows per band of the windowed cross-attention: each band multiplies its queries with
/// only the keys its rows' windows reach (the band plus W either side) instead of all of them.
const CROSS_BAND: usize = 32;

/// A row-major `rows x cols` view of `cols` columns from `first` in a buffer `stride` wide.
fn columns(
    buffer: &[f32],
    rows: usize,
    stride: usize,
    first: usize,
    cols: usize,
) -> MatRef<'_, f32> {
    MatRef::from_row_major_slice_with_stride(&buffer[first..], rows, cols, stride)
}

fn silu(x: f32) -> f32 {
    x / (1.0 + (-x).exp())
}

/// A tensor's values on the host.
fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}

fn dense(layer: &Linear) -> Dense {
    let [input, output] = layer.weight.val().dims();
    Dense {
        weight: values(layer.weight.val()),
        bias: layer
            .bias
            .as_ref()
            .map_or_else(|| vec![0.0; output], |b| values(b.val())),
        input,
        output,
    }
}

fn norm(layer: &LayerNorm) -> Norm {
    let gamma = values(layer.gamma.val());
    Norm {
        beta: layer
            .beta
            .as_ref()
            .map_or_else(|| vec![0.0; gamma.len()], |b| values(b.val())),
        gamma,
        // The default of LayerNormConfig, which every norm here is built with.
        epsilon: 1e-5,
    }
}

fn attention_weights(a: &Attention) -> AttentionWeights {
    AttentionWeights {
        query: dense(&a.query),
        key: dense(&a.key),
        value: dense(&a.value),
        output: dense(&a.output),
    }
}

fn self_attention_weights(a: &Attention) -> SelfAttentionWeights {
    let (query, key, value) = (dense(&a.query), dense(&a.key), dense(&a.value));
    SelfAttentionWeights {
        query_key_value: Dense::side_by_side(&[&query, &key, &value]),
        output: dense(&a.output),
    }
}

/// The same weights on plain buffers, for fast sampling on the CPU.
impl From<&Denoiser> for FastDenoiser {
    fn from(net: &Denoiser) -> FastDenoiser {
        FastDenoiser {
            config: net.config.clone(),
            motion_in: dense(&net.motion_in),
            condition_in: dense(&net.condition_in),
            time_hidden: dense(&net.time_hidden),
            time_out: dense(&net.time_out),
            act: net.act.as_ref().map(|a| (dense(&a.clip), dense(&a.frame))),
            blocks: net
                .blocks
                .iter()
                .map(|b| BlockWeights {
                    self_norm: norm(&b.self_norm),
                    self_attention: self_attention_weights(&b.self_attention),
                    cross_norm: norm(&b.cross_norm),
                    cross_attention: attention_weights(&b.cross_attention),
                    ff_norm: norm(&b.ff_norm),
                    ff_in: dense(&b.ff_in),
                    ff_out: dense(&b.ff_out),
                })
                .collect(),
            out_norm: norm(&net.out_norm),
            out: dense(&net.out),
            input_skip: net.input_skip.as_ref().map(dense),
            speech_in: net.speech_in.as_ref().map(dense),
        }
    }
}

impl FastDenoiser {
    /// The network's shape.
    pub fn config(&self) -> &DenoiserConfig {
        &self.config
    }

    /// Prepares the speech side of a window: `condition` is `cond_len x (audio + text)`
    /// normalised rows; `frames` motion frames attend to it.
    pub fn condition_cache(&self, condition: &[f32], frames: usize) -> FastCache {
        let d = self.config.network.d_model;
        let dc = self.condition_in.input;
        let cond_len = condition.len() / dc.max(1);
        let span = frames.max(cond_len);
        let positions: Vec<f32> = (0..span).map(|i| i as f32).collect();
        let position = sinusoid(&positions, d);
        let mut tokens = self.condition_in.forward(condition, cond_len);
        let mut frame_input = position[..frames * d].to_vec();
        if let Some(layer) = &self.speech_in {
            let w = self.config.network.speech_window;
            let aligned = speech_neighbourhoods(&tokens, cond_len, d, frames, w);
            add_into(&mut frame_input, &layer.forward(&aligned, frames));
        }
        add_into(&mut tokens, &position[..cond_len * d]);
        let cross = self
            .blocks
            .iter()
            .map(|b| {
                (
                    b.cross_attention.key.forward(&tokens, cond_len),
                    b.cross_attention.value.forward(&tokens, cond_len),
                )
            })
            .collect();
        FastCache {
            frames,
            cond_len,
            frame_input,
            cross,
        }
    }

    /// The act signal added before every block (`frames x width`, width d for additive and
    /// 2d for FiLM), from a clip act vector and a frame schedule; none in `none` mode.
    pub fn act_signal(
        &self,
        clip: &[f32],
        frames_schedule: &[f32],
        frames: usize,
        lambda_c: f32,
        lambda_f: f32,
    ) -> Option<Vec<f32>> {
        let (clip_layer, frame_layer) = self.act.as_ref()?;
        let clip_embedding = clip_layer.forward(clip, 1);
        let mut signal = frame_layer.forward(frames_schedule, frames);
        let width = clip_layer.output;
        for row in signal.chunks_exact_mut(width) {
            for (s, c) in row.iter_mut().zip(&clip_embedding) {
                *s = lambda_c * c + lambda_f * *s;
            }
        }
        Some(signal)
    }

    fn condition_on_act(&self, h: &mut [f32], signal: &[f32]) {
        let d = self.config.network.d_model;
        match self.config.network.conditioning {
            Conditioning::None => {}
            Conditioning::Additive => add_into(h, signal),
            Conditioning::Film => {
                for (row, s) in h.chunks_exact_mut(d).zip(signal.chunks_exact(2 * d)) {
                    for k in 0..d {
                        row[k] = row[k] * s[k] + row[k] + s[d + k];
                    }
                }
            }
        }
    }

    /// Multi-head attention of the queries `q` (`n x d`, projected) to `memory` (`m x d`);
    /// `window` restricts query t to keys [t - W, t + W]. Returns the heads' outputs
    /// side by side, before the output projection.
    fn attend(&self, q: MatRef<'_, f32>, memory: Memory<'_>, window: Option<usize>) -> Vec<f32> {
        let d = self.config.network.d_model;
        let dh = d / self.config.network.heads;
        let n = q.nrows();
        let mut attended = vec![0.0f32; n * d];
        match window {
            None => attend_rows(
                q,
                &memory,
                0..n,
                0..memory.keys.nrows(),
                None,
                dh,
                &mut attended,
            ),
            Some(w) => {
                let m = memory.keys.nrows();
                for first in (0..n).step_by(CROSS_BAND) {
                    let rows = first..(first + CROSS_BAND).min(n);
                    // A row whose window holds no key attends to every key alike (burn's
                    // softmax over an all-masked row), so a band with one sees them all.
                    let keys = if rows.end > m + w {
                        0..m
                    } else {
                        first.saturating_sub(w).min(m)..(rows.end + w).min(m)
                    };
                    attend_rows(q, &memory, rows, keys, Some(w), dh, &mut attended);
                }
            }
        }
        attended
    }

    /// The first layer of a denoising call, which the two guidance branches share: the
    /// motion and seed channel projected, plus positions and the step embedding. `motion_and_seed`
    /// is `frames x (2 gesture_dim + 1)` (the noisy motion, then the seed channel).
    pub fn embed(&self, motion_and_seed: &[f32], step: usize, cache: &FastCache) -> Vec<f32> {
        let d = self.config.network.d_model;
        let time = self.time_embedding(step);
        let mut h = self.motion_in.forward(motion_and_seed, cache.frames);
        add_into(&mut h, &cache.frame_input);
        for row in h.chunks_exact_mut(d) {
            add_into(row, &time);
        }
        h
    }

    /// The step embedding.
    fn time_embedding(&self, step: usize) -> Vec<f32> {
        let d = self.config.network.d_model;
        let hidden: Vec<f32> = self
            .time_hidden
            .forward(&sinusoid(&[step as f32], d), 1)
            .into_iter()
            .map(silu)
            .collect();
        self.time_out.forward(&hidden, 1)
    }

    /// The input skip's per-column gains at a step (`gesture_dim` values; none without a
    /// skip): a denoising call's prediction is [`FastDenoiser::forward_embedded`]'s plus the
    /// noisy motion times these gains, the same in both guidance branches.
    pub fn skip_gains(&self, step: usize) -> Option<Vec<f32>> {
        let skip = self.input_skip.as_ref()?;
        Some(skip.forward(&self.time_embedding(step), 1))
    }

    /// The rest of a denoising call from [`FastDenoiser::embed`]'s output, with or without the
    /// act signal; returns the prediction without the input skip's part, `frames x
    /// gesture_dim`.
    pub fn forward_embedded(
        &self,
        mut h: Vec<f32>,
        cache: &FastCache,
        act_signal: Option<&[f32]>,
    ) -> Vec<f32> {
        let d = self.config.network.d_model;
        let n = cache.frames;
        for (block, (keys, values)) in self.blocks.iter().zip(&cache.cross) {
            if let Some(signal) = act_signal {
                self.condition_on_act(&mut h, signal);
            }
            let x = block.self_norm.forward(&h);
            let qkv = block.self_attention.query_key_value.forward(&x, n);
            let own = Memory {
                keys: columns(&qkv, n, 3 * d, d, d),
                values: columns(&qkv, n, 3 * d, 2 * d, d),
            };
            let attended = self.attend(columns(&qkv, n, 3 * d, 0, d), own, None);
            add_into(&mut h, &block.self_attention.output.forward(&attended, n));
            let x = block.cross_norm.forward(&h);
            let q = block.cross_attention.query.forward(&x, n);
            let speech = Memory {
                keys: columns(keys, cache.cond_len, d, 0, d),
                values: columns(values, cache.cond_len, d, 0, d),
            };
            let attended = self.attend(
                columns(&q, n, d, 0, d),
                speech,
                Some(self.config.network.window),
            );
            add_into(&mut h, &block.cross_attention.output.forward(&attended, n));
            let x = block.ff_norm.forward(&h);
            let mut hidden = block.ff_in.forward(&x, n);
            gelu_in_place(&mut hidden);
            add_into(&mut h, &block.ff_out.forward(&hidden, n));
        }
        self.out.forward(&self.out_norm.forward(&h), n)
    }

    /// One denoising call for one sample: `motion_and_seed` is `frames x (2 gesture_dim + 1)`
    /// (the noisy motion, then the seed channel); returns the prediction,
    /// `frames x gesture_dim`.
    pub fn forward(
        &self,
        motion_and_seed: &[f32],
        step: usize,
        cache: &FastCache,
        act_signal: Option<&[f32]>,
    ) -> Vec<f32> {
        let mut prediction =
            self.forward_embedded(self.embed(motion_and_seed, step, cache), cache, act_signal);
        if let Some(gains) = self.skip_gains(step) {
            let width = motion_and_seed.len() / cache.frames.max(1);
            add_input_skip(&mut prediction, &gains, motion_and_seed, width);
        }
        prediction
    }
}

/// For each of `frames` frames, the `d`-wide projected speech rows (`cond_len` of them) of the
/// frames `w` either side of it side by side, zeros beyond the speech: `frames x (2w + 1) d`.
fn speech_neighbourhoods(
    projected: &[f32],
    cond_len: usize,
    d: usize,
    frames: usize,
    w: usize,
) -> Vec<f32> {
    let span = 2 * w + 1;
    let mut out = vec![0.0f32; frames * span * d];
    for (f, row) in out.chunks_exact_mut(span * d).enumerate() {
        for (o, slot) in row.chunks_exact_mut(d).enumerate() {
            let Some(source) = (f + o).checked_sub(w).filter(|&j| j < cond_len) else {
                continue;
            };
            slot.copy_from_slice(&projected[source * d..(source + 1) * d]);
        }
    }
    out
}

/// Adds the input skip's part to a prediction (`frames x gesture_dim`): each frame's noisy
/// motion times the per-column `gains`. Frame f's motion is the first `gains.len()` values
/// from `f * stride` of `motion` (`stride` is `gesture_dim` for bare motion, more when each
/// row carries the seed channel too).
pub(crate) fn add_input_skip(prediction: &mut [f32], gains: &[f32], motion: &[f32], stride: usize) {
    for (row, frame) in prediction
        .chunks_exact_mut(gains.len())
        .zip(motion.chunks(stride))
    {
        for ((p, g), x) in row.iter_mut().zip(gains).zip(frame) {
            *p += g * x;
        }
    }
}

/// Attention of the query rows `rows` to the keys `keys` (a range of the memory), every head,
/// into those rows of `attended` (`n x d`). With a window, row t's weights outside
/// [t - W, t + W] are 0, as the mask's -1e9 makes them; a row whose window is empty weighs
/// every key of the range alike. The softmax is left unnormalised and each output row scaled
/// by its inverse sum instead, which touches `dh` values per row rather than every weight.
fn attend_rows(
    q: MatRef<'_, f32>,
    memory: &Memory<'_>,
    rows: std::ops::Range<usize>,
    keys: std::ops::Range<usize>,
    window: Option<usize>,
    dh: usize,
    attended: &mut [f32],
) {
    let d = q.ncols();
    let heads = d / dh;
    let scale = 1.0 / (dh as f32).sqrt();
    let (r, k) = (rows.len(), keys.len());
    let mut scores = vec![0.0f32; r * k];
    let mut inverse = vec![0.0f32; r];
    let q = q.subrows(rows.start, r);
    let key_rows = memory.keys.subrows(keys.start, k);
    let value_rows = memory.values.subrows(keys.start, k);
    for head in 0..heads {
        let cols = head * dh;
        matmul(
            MatMut::from_row_major_slice_mut(&mut scores, r, k),
            Accum::Replace,
            q.subcols(cols, dh),
            key_rows.subcols(cols, dh).transpose(),
            scale,
            Par::Seq,
        );
        clear_upper_registers();
        for (i, row) in scores.chunks_exact_mut(k).enumerate() {
            inverse[i] = match window {
                None => softmax_unnormalised(row),
                Some(w) => {
                    let t = rows.start + i;
                    let lo = t.saturating_sub(w).max(keys.start).min(keys.end) - keys.start;
                    let hi = (t + w + 1).min(keys.end).max(lo + keys.start) - keys.start;
                    if lo == hi {
                        row.fill(1.0);
                        1.0 / k.max(1) as f32
                    } else {
                        row[..lo].fill(0.0);
                        row[hi..].fill(0.0);
                        softmax_unnormalised(&mut row[lo..hi])
                    }
                }
            };
        }
        count_matmul(r, dh, k);
        count_matmul(r, k, dh);
        let out = &mut attended[rows.start * d..rows.end * d];
        matmul(
            MatMut::from_row_major_slice_mut(out, r, d).subcols_mut(cols, dh),
            Accum::Replace,
            MatRef::from_row_major_slice(&scores, r, k),
            value_rows.subcols(cols, dh),
            1.0f32,
            Par::Seq,
        );
        clear_upper_registers();
        for (row, &inv) in out.chunks_exact_mut(d).zip(&inverse) {
            for v in &mut row[cols..cols + dh] {
                *v *= inv;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::RapidMotion;
    use crate::diffusion::input::{tensor2, tensor3};
    use crate::diffusion::model::{ActInput, DenoiserInput};
    use engine_core::rng::Rng;

    fn burn_values(t: burn::tensor::Tensor<3>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// The kernel and burn agree on the shipped model, with the act signal (at scales other
    /// than 1), without it, and at different steps.
    #[test]
    fn the_kernel_computes_what_burn_computes() {
        let device = burn::tensor::Device::default();
        let model = RapidMotion::default_model(&device).unwrap();
        let c = model.net.config().clone();
        let (dm, dc, k) = (c.gesture_dim, c.condition_dim(), c.acts);
        let n = 60;
        let mut rng = Rng::new(5);
        let mut draw = |len: usize| -> Vec<f32> { (0..len).map(|_| rng.normal() as f32).collect() };
        let motion = draw(n * dm);
        let mut seed = vec![0.0f32; n * (dm + 1)];
        for f in 0..12 {
            for j in 0..dm {
                seed[f * (dm + 1) + j] = motion[f * dm + j] * 0.5;
            }
            seed[f * (dm + 1) + dm] = 1.0;
        }
        let condition = draw(n * dc);
        let mut clip = vec![0.0f32; k];
        clip[2] = 1.0;
        let frames: Vec<f32> = (0..n)
            .flat_map(|f| {
                let mut row = vec![0.0f32; k];
                row[(f / 20) % k] = 1.0;
                row
            })
            .collect();
        let fast = FastDenoiser::from(&model.net);
        let cache = fast.condition_cache(&condition, n);
        let mut input = Vec::new();
        for f in 0..n {
            input.extend_from_slice(&motion[f * dm..(f + 1) * dm]);
            input.extend_from_slice(&seed[f * (dm + 1)..(f + 1) * (dm + 1)]);
        }
        for (step, with_act) in [(900, true), (37, true), (500, false)] {
            let act = with_act.then(|| ActInput {
                clip: tensor2(clip.clone(), [1, k], &device),
                frames: tensor3(frames.clone(), [1, n, k], &device),
                keep: tensor2(vec![1.0], [1, 1], &device),
                lambda_c: 1.3,
                lambda_f: 0.7,
            });
            let expected = burn_values(
                model
                    .net
                    .forward(DenoiserInput {
                        motion: tensor3(motion.clone(), [1, n, dm], &device),
                        seed: tensor3(seed.clone(), [1, n, dm + 1], &device),
                        condition: tensor3(condition.clone(), [1, n, dc], &device),
                        steps: vec![step],
                        act,
                        seed_frames: 12,
                    })
                    .prediction,
            );
            let signal = with_act
                .then(|| fast.act_signal(&clip, &frames, n, 1.3, 0.7))
                .flatten();
            let got = fast.forward(&input, step, &cache, signal.as_deref());
            let worst = expected
                .iter()
                .zip(&got)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst < 1e-4,
                "step {step}, act {with_act}: differs by {worst}"
            );
            let scale = expected.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
            assert!(scale > 0.1, "the prediction is not trivially zero");
        }
    }

    /// Frame f's neighbourhood holds speech rows f - w .. f + w in order, zeros beyond the
    /// speech, in the kernel as in burn, with the speech shorter and longer than the motion.
    #[test]
    fn speech_neighbourhoods_place_each_row_at_its_offset() {
        let (d, w) = (2, 2);
        for (cond_len, frames) in [(6, 6), (4, 6), (8, 6)] {
            let projected: Vec<f32> = (0..cond_len * d).map(|i| 1.0 + i as f32).collect();
            let got = speech_neighbourhoods(&projected, cond_len, d, frames, w);
            let span = 2 * w + 1;
            assert_eq!(got.len(), frames * span * d);
            for f in 0..frames {
                for o in 0..span {
                    let slot = &got[(f * span + o) * d..(f * span + o + 1) * d];
                    let j = f as isize + o as isize - w as isize;
                    if j < 0 || j >= cond_len as isize {
                        assert_eq!(slot, &[0.0, 0.0], "frame {f}, offset {o}");
                    } else {
                        let j = j as usize;
                        assert_eq!(
                            slot,
                            &projected[j * d..(j + 1) * d],
                            "frame {f}, offset {o}"
                        );
                    }
                }
            }
            let device = burn::tensor::Device::default();
            let burn = burn_values(super::super::model::speech_neighbourhoods(
                tensor3(projected.clone(), [1, cond_len, d], &device),
                frames,
                w,
            ));
            assert_eq!(burn, got);
        }
    }

    /// The same on freshly seeded networks of every conditioning mode (FiLM and none are
    /// what the ablation samples through the kernel).
    #[test]
    fn the_kernel_matches_burn_in_every_conditioning_mode() {
        use crate::diffusion::config::Conditioning;
        use crate::diffusion::model::Denoiser;
        let device = burn::tensor::Device::default();
        for (mode, input_skip, speech_window, word_phase) in [
            (Conditioning::None, false, 0, false),
            (Conditioning::Film, false, 0, false),
            (Conditioning::Additive, false, 0, false),
            (Conditioning::Additive, true, 0, false),
            (Conditioning::Additive, false, 2, true),
        ] {
            let config = DenoiserConfig {
                gesture_dim: 7,
                audio_dim: 5,
                text_dim: 3,
                acts: 8,
                network: crate::diffusion::NetworkShape {
                    d_model: 16,
                    heads: 2,
                    layers: 3,
                    ff: 24,
                    window: 3,
                    conditioning: mode,
                    prediction: crate::diffusion::Prediction::X0,
                    diffusion_steps: 100,
                    act_head: Default::default(),
                    input_skip,
                    speech_window,
                    word_phase,
                    prominence_phase: false,
                    guide_speech: false,
                },
            };
            let mut net = Denoiser::seeded(&config, 4, &device).unwrap();
            // An open skip (a seeded one starts at zero, which would match trivially).
            if input_skip {
                net.input_skip = Some(burn::nn::LinearConfig::new(16, 7).init(&device));
            }
            let fast = FastDenoiser::from(&net);
            let n = 20;
            let mut rng = Rng::new(8);
            let mut draw =
                |len: usize| -> Vec<f32> { (0..len).map(|_| rng.normal() as f32).collect() };
            let dc = config.condition_dim();
            let (motion, seed, condition) = (draw(n * 7), draw(n * 8), draw(n * dc));
            let clip = one_hot_vec(3);
            let frames: Vec<f32> = (0..n).flat_map(|f| one_hot_vec(f % 8)).collect();
            let act = (mode != Conditioning::None).then(|| ActInput {
                clip: tensor2(clip.clone(), [1, 8], &device),
                frames: tensor3(frames.clone(), [1, n, 8], &device),
                keep: tensor2(vec![1.0], [1, 1], &device),
                lambda_c: 0.8,
                lambda_f: 1.2,
            });
            let expected = burn_values(
                net.forward(DenoiserInput {
                    motion: tensor3(motion.clone(), [1, n, 7], &device),
                    seed: tensor3(seed.clone(), [1, n, 8], &device),
                    condition: tensor3(condition.clone(), [1, n, dc], &device),
                    steps: vec![42],
                    act,
                    seed_frames: 4,
                })
                .prediction,
            );
            let mut input = Vec::new();
            for f in 0..n {
                input.extend_from_slice(&motion[f * 7..(f + 1) * 7]);
                input.extend_from_slice(&seed[f * 8..(f + 1) * 8]);
            }
            let cache = fast.condition_cache(&condition, n);
            let signal = fast.act_signal(&clip, &frames, n, 0.8, 1.2);
            assert_eq!(signal.is_some(), mode != Conditioning::None);
            let got = fast.forward(&input, 42, &cache, signal.as_deref());
            let worst = expected
                .iter()
                .zip(&got)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            assert!(
                worst < 1e-4,
                "{mode:?}, input skip {input_skip}, speech window {speech_window}: differs by {worst}"
            );
        }
    }

    fn one_hot_vec(k: usize) -> Vec<f32> {
        let mut v = vec![0.0f32; 8];
        v[k] = 1.0;
        v
    }

    /// Whole windows sampled through the kernel and through burn, with guidance (the
    /// unconditional half has no act signal in both, and no speech when guided on it), agree:
    /// for the shipped model, for it with an open input skip and for it guided on the speech.
    #[test]
    fn sampling_on_the_kernel_matches_sampling_on_burn() {
        use crate::diffusion::sample::{SampleOptions, synthetic_conditions};
        let device = burn::tensor::Device::default();
        let shipped = RapidMotion::default_model(&device).unwrap();
        let mut meta = shipped.meta.clone();
        meta.config.network.input_skip = true;
        let mut net = shipped.net.clone();
        net.config.network.input_skip = true;
        let (d, dm) = (meta.config.network.d_model, meta.config.gesture_dim);
        net.input_skip = Some(burn::nn::LinearConfig::new(d, dm).init(&device));
        let skipped = RapidMotion::from_parts(meta, net, device.clone());
        let mut meta = shipped.meta.clone();
        meta.config.network.guide_speech = true;
        let mut net = shipped.net.clone();
        net.config.network.guide_speech = true;
        let speech_guided = RapidMotion::from_parts(meta, net, device);
        let options = SampleOptions {
            steps: 4,
            guidance: 4.0,
            ..SampleOptions::default()
        };
        let mut outputs = Vec::new();
        for model in [&shipped, &skipped, &speech_guided] {
            let conditions =
                synthetic_conditions(model, 60, engine_core::acts::TeachingAct::Praise);
            let fast = model.generate(&conditions, None, &options).unwrap();
            let reference = model
                .generate(
                    &conditions,
                    None,
                    &SampleOptions {
                        burn: true,
                        ..options.clone()
                    },
                )
                .unwrap();
            let worst = fast
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0f32, f32::max);
            let spread = reference.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
            let skip = model.meta.config.network.input_skip;
            assert!(
                worst < 1e-3,
                "skip {skip}: differs by {worst} (values up to {spread})"
            );
            outputs.push(fast);
        }
        assert_ne!(outputs[0], outputs[1], "the open skip changed nothing");
        assert_ne!(
            outputs[0], outputs[2],
            "guiding on the speech changed nothing"
        );
    }
}
