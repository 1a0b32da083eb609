//! The RAPID-Motion denoiser (paper 3.4): a transformer over motion tokens that attends to the
//! speech condition tokens inside a local window, takes the diffusion step and a seed prefix,
//! and is steered by the teaching act through one of three conditioning modes.

use super::DiffusionError;
use super::config::{ActHead, Conditioning, DenoiserConfig};
use super::window::cross_attention_mask;
use burn::module::Module;
use burn::nn::{LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::tensor::{Device, Tensor, TensorData, activation};

/// Multi-head attention with an additive float mask.
#[derive(Module, Debug)]
pub struct Attention {
    pub(crate) query: Linear,
    pub(crate) key: Linear,
    pub(crate) value: Linear,
    pub(crate) output: Linear,
    #[module(skip)]
    pub(crate) heads: usize,
}

impl Attention {
    fn new(d: usize, heads: usize, device: &Device) -> Attention {
        Attention {
            query: LinearConfig::new(d, d).init(device),
            key: LinearConfig::new(d, d).init(device),
            value: LinearConfig::new(d, d).init(device),
            output: LinearConfig::new(d, d).init(device),
            heads,
        }
    }

    /// The keys and values of `keys [B, M, d]`, split into heads.
    fn key_values(&self, keys: Tensor<3>) -> KeyValues {
        let [b, m, d] = keys.dims();
        let (h, dh) = (self.heads, d / self.heads);
        let split = |t: Tensor<3>| t.reshape([b, m, h, dh]).swap_dims(1, 2);
        KeyValues {
            keys: split(self.key.forward(keys.clone())),
            values: split(self.value.forward(keys)),
        }
    }

    /// `queries [B, N, d]` attend to prepared keys and values; `mask [N, M]` is added to the
    /// scores.
    fn attend(&self, queries: Tensor<3>, kv: &KeyValues, mask: Option<Tensor<2>>) -> Tensor<3> {
        let [b, n, d] = queries.dims();
        let h = self.heads;
        let dh = d / h;
        let q = self
            .query
            .forward(queries)
            .reshape([b, n, h, dh])
            .swap_dims(1, 2);
        let mut scores = q
            .matmul(kv.keys.clone().swap_dims(2, 3))
            .mul_scalar(1.0 / (dh as f64).sqrt());
        if let Some(mask) = mask {
            scores = scores + mask.unsqueeze_dims::<4>(&[0, 1]);
        }
        let attended = activation::softmax(scores, 3).matmul(kv.values.clone());
        self.output
            .forward(attended.swap_dims(1, 2).reshape([b, n, d]))
    }
}

/// Keys and values of one attention, split into heads: `[B, heads, M, d / heads]`.
#[derive(Debug, Clone)]
pub struct KeyValues {
    keys: Tensor<4>,
    values: Tensor<4>,
}

/// What stays fixed while one window is denoised: the positional code, the window mask and
/// the speech tokens' keys and values in every block, so that the DDIM steps of a window
/// compute them once.
#[derive(Debug, Clone)]
pub struct ConditionCache {
    /// What every frame's input gets added: its positional code, plus the frame-aligned
    /// speech when the network has that path.
    frame_input: Tensor<3>,
    mask: Tensor<2>,
    cross: Vec<KeyValues>,
}

/// One pre-norm transformer block: self-attention over motion, windowed cross-attention to
/// the speech condition, feed-forward.
#[derive(Module, Debug)]
pub struct Block {
    pub(crate) self_norm: LayerNorm,
    pub(crate) self_attention: Attention,
    pub(crate) cross_norm: LayerNorm,
    pub(crate) cross_attention: Attention,
    pub(crate) ff_norm: LayerNorm,
    pub(crate) ff_in: Linear,
    pub(crate) ff_out: Linear,
}

impl Block {
    fn new(config: &DenoiserConfig, device: &Device) -> Block {
        let d = config.network.d_model;
        Block {
            self_norm: LayerNormConfig::new(d).init(device),
            self_attention: Attention::new(d, config.network.heads, device),
            cross_norm: LayerNormConfig::new(d).init(device),
            cross_attention: Attention::new(d, config.network.heads, device),
            ff_norm: LayerNormConfig::new(d).init(device),
            ff_in: LinearConfig::new(d, config.network.ff).init(device),
            ff_out: LinearConfig::new(config.network.ff, d).init(device),
        }
    }

    fn forward(&self, h: Tensor<3>, condition: &KeyValues, window_mask: Tensor<2>) -> Tensor<3> {
        let x = self.self_norm.forward(h.clone());
        let own = self.self_attention.key_values(x.clone());
        let h = h + self.self_attention.attend(x, &own, None);
        let x = self.cross_norm.forward(h.clone());
        let h = h + self.cross_attention.attend(x, condition, Some(window_mask));
        let x = self.ff_norm.forward(h.clone());
        h.clone() + self.ff_out.forward(activation::gelu(self.ff_in.forward(x)))
    }
}

/// The act pathway: embeddings of the clip act and of each frame's scheduled act.
#[derive(Module, Debug)]
pub struct ActEmbedding {
    pub(crate) clip: Linear,
    pub(crate) frame: Linear,
}

/// The denoiser network.
#[derive(Module, Debug)]
pub struct Denoiser {
    pub(crate) motion_in: Linear,
    pub(crate) condition_in: Linear,
    pub(crate) time_hidden: Linear,
    pub(crate) time_out: Linear,
    pub(crate) act: Option<ActEmbedding>,
    pub(crate) blocks: Vec<Block>,
    pub(crate) act_head: Option<Linear>,
    pub(crate) out_norm: LayerNorm,
    pub(crate) out: Linear,
    /// Per-column gains of the noisy motion added to the output, from the time embedding
    /// ([`NetworkShape::input_skip`](super::NetworkShape::input_skip)).
    pub(crate) input_skip: Option<Linear>,
    /// The frame-aligned speech path: one linear layer over the projected speech of the
    /// frames within [`NetworkShape::speech_window`](super::NetworkShape::speech_window)
    /// either side, side by side.
    pub(crate) speech_in: Option<Linear>,
    #[module(skip)]
    pub(crate) config: DenoiserConfig,
}

/// The teaching-act inputs of one batch.
#[derive(Debug, Clone)]
pub struct ActInput {
    /// Clip act vectors, `[B, K]`.
    pub clip: Tensor<2>,
    /// Frame schedules, `[B, N, K]`.
    pub frames: Tensor<3>,
    /// Per-sample weight of the act signal, `[B, 1]`: 1 uses it, 0 drops it (act dropout and
    /// the unconditional half of classifier-free guidance).
    pub keep: Tensor<2>,
    /// Scale of the clip-level embedding (lambda_c).
    pub lambda_c: f32,
    /// Scale of the frame-level embedding (lambda_f).
    pub lambda_f: f32,
}

/// One denoiser call.
#[derive(Debug, Clone)]
pub struct DenoiserInput {
    /// Noisy motion x_s, `[B, N, gesture_dim]`.
    pub motion: Tensor<3>,
    /// The seed prefix in place (zeros after it) and a last column of 1 on seed frames,
    /// `[B, N, gesture_dim + 1]`.
    pub seed: Tensor<3>,
    /// Normalised speech features `[a || t]`, `[B, N, audio_dim + text_dim]`.
    pub condition: Tensor<3>,
    /// Diffusion step of each sample.
    pub steps: Vec<usize>,
    /// The teaching act; `None` runs the network without any act input.
    pub act: Option<ActInput>,
    /// Frames of the seed prefix (excluded from the act classifier's pooling).
    pub seed_frames: usize,
}

/// What the denoiser returns.
#[derive(Debug, Clone)]
pub struct DenoiserOutput {
    /// The prediction (noise, clean motion or v), `[B, N, gesture_dim]`.
    pub prediction: Tensor<3>,
    /// Clip-act logits of the auxiliary classifier, `[B, K]` (none in `none` mode).
    pub act_logits: Option<Tensor<2>>,
}

/// For each of `frames` frames, the projected speech rows (`[B, cond_len, d]`) of the frames
/// `w` either side of it side by side, zeros beyond the speech: `[B, frames, (2w + 1) d]`.
pub(crate) fn speech_neighbourhoods(projected: Tensor<3>, frames: usize, w: usize) -> Tensor<3> {
    let [b, cond_len, d] = projected.dims();
    let device = projected.device();
    let after = w + frames.saturating_sub(cond_len);
    let padded = Tensor::cat(
        vec![
            Tensor::zeros([b, w, d], &device),
            projected,
            Tensor::zeros([b, after, d], &device),
        ],
        1,
    );
    Tensor::cat(
        (0..=2 * w)
            .map(|o| padded.clone().narrow(1, o, frames))
            .collect(),
        2,
    )
}

/// Sinusoidal features of positions or steps, `[len, dim]`.
fn sinusoid(values: &[f32], dim: usize, device: &Device) -> Tensor<2> {
    let data = super::input::sinusoid(values, dim);
    Tensor::from_data(TensorData::new(data, [values.len(), dim]), device)
}

/// Redraws every linear layer's weights and biases from the engine's generator (uniform in
/// plus or minus 1/sqrt(fan-in), burn's default for `Linear`), leaving layer norms at one and
/// zero, so that initial weights depend on the seed alone and not on the device's shared
/// generator, which parallel work also draws from. Parameter ids are numbered in visiting
/// order, so that a resumed optimiser finds its state under the same ids.
struct SeededInit {
    rng: engine_core::rng::Rng,
    path: Vec<String>,
    fan_in: usize,
    next_id: u64,
}

/// Sets every parameter to zero, keeping its id (so that a checkpoint still matches).
struct Zeroed;

impl burn::module::ModuleMapper for Zeroed {
    fn map_float<const D: usize>(
        &mut self,
        param: burn::module::Param<Tensor<D>>,
    ) -> burn::module::Param<Tensor<D>> {
        let (id, t, mapper) = param.consume();
        let mut zero = t.zeros_like();
        if t.is_require_grad() {
            zero = zero.require_grad();
        }
        burn::module::Param::from_mapped_value(id, zero, mapper)
    }
}

impl burn::module::ModuleMapper for SeededInit {
    fn enter_module(&mut self, _name: &str, container_type: &str) {
        self.path.push(container_type.to_string());
    }

    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }

    fn map_float<const D: usize>(
        &mut self,
        param: burn::module::Param<Tensor<D>>,
    ) -> burn::module::Param<Tensor<D>> {
        self.next_id += 1;
        let id = burn::module::ParamId::from(self.next_id);
        let (_, t, mapper) = param.consume();
        if self.path.last().is_some_and(|t| t.contains("LayerNorm")) {
            return burn::module::Param::from_mapped_value(id, t, mapper);
        }
        let shape = t.shape();
        let dims = shape.dims::<D>();
        if D == 2 {
            self.fan_in = dims[0];
        }
        let bound = (1.0 / self.fan_in.max(1) as f64).sqrt();
        let values: Vec<f32> = (0..shape.num_elements())
            .map(|_| ((self.rng.unit() * 2.0 - 1.0) * bound) as f32)
            .collect();
        let mut fresh = Tensor::from_data(TensorData::new(values, shape), &t.device());
        if t.is_require_grad() {
            fresh = fresh.require_grad();
        }
        burn::module::Param::from_mapped_value(id, fresh, mapper)
    }
}

impl Denoiser {
    /// A freshly initialised network; the same `seed` gives the same weights.
    pub fn seeded(
        config: &DenoiserConfig,
        seed: u64,
        device: &Device,
    ) -> Result<Denoiser, DiffusionError> {
        let net = Denoiser::new(config, device)?;
        let mut net = net.map(&mut SeededInit {
            rng: engine_core::rng::Rng::new(seed),
            path: Vec::new(),
            fan_in: 1,
            next_id: 0x5EED_0000,
        });
        // The skip starts closed: the network starts as one without it.
        net.input_skip = net.input_skip.map(|skip| skip.map(&mut Zeroed));
        Ok(net)
    }

    /// A freshly initialised network from the device's generator.
    pub fn new(config: &DenoiserConfig, device: &Device) -> Result<Denoiser, DiffusionError> {
        config.validate()?;
        let d = config.network.d_model;
        let k = config.acts;
        let act_width = match config.network.conditioning {
            Conditioning::None => 0,
            Conditioning::Additive => d,
            Conditioning::Film => 2 * d,
        };
        Ok(Denoiser {
            motion_in: LinearConfig::new(2 * config.gesture_dim + 1, d).init(device),
            condition_in: LinearConfig::new(config.condition_dim(), d).init(device),
            time_hidden: LinearConfig::new(d, d).init(device),
            time_out: LinearConfig::new(d, d).init(device),
            act: (act_width > 0).then(|| ActEmbedding {
                clip: LinearConfig::new(k, act_width).init(device),
                frame: LinearConfig::new(k, act_width).init(device),
            }),
            blocks: (0..config.network.layers)
                .map(|_| Block::new(config, device))
                .collect(),
            act_head: (config.network.conditioning != Conditioning::None).then(|| {
                let input = match config.network.act_head {
                    ActHead::Latent => d,
                    ActHead::Motion => 3 * config.gesture_dim,
                };
                LinearConfig::new(input, k).init(device)
            }),
            out_norm: LayerNormConfig::new(d).init(device),
            out: LinearConfig::new(d, config.gesture_dim).init(device),
            input_skip: config
                .network
                .input_skip
                .then(|| LinearConfig::new(d, config.gesture_dim).init(device)),
            speech_in: (config.network.speech_window > 0).then(|| {
                LinearConfig::new((2 * config.network.speech_window + 1) * d, d).init(device)
            }),
            config: config.clone(),
        })
    }

    /// The network's shape.
    pub fn config(&self) -> &DenoiserConfig {
        &self.config
    }

    /// Applies the act signal to the latent `h [B, N, d]` according to the mode.
    fn condition_on_act(&self, h: Tensor<3>, act: &ActInput) -> Tensor<3> {
        let Some(embed) = &self.act else {
            return h;
        };
        let keep = act.keep.clone().unsqueeze_dim::<3>(2);
        let clip = embed.clip.forward(act.clip.clone()).unsqueeze_dim::<3>(1) * keep.clone();
        let frame = embed.frame.forward(act.frames.clone()) * keep;
        let signal = clip.mul_scalar(act.lambda_c) + frame.mul_scalar(act.lambda_f);
        match self.config.network.conditioning {
            Conditioning::None => h,
            Conditioning::Additive => h + signal,
            Conditioning::Film => {
                let d = self.config.network.d_model;
                let gamma = signal.clone().narrow(2, 0, d);
                let beta = signal.narrow(2, d, d);
                h.clone() * gamma + h + beta
            }
        }
    }

    /// The speech side of a call for `frames` motion frames (see [`ConditionCache`]).
    pub fn condition_cache(&self, condition: Tensor<3>, frames: usize) -> ConditionCache {
        let device = condition.device();
        let d = self.config.network.d_model;
        let cond_len = condition.dims()[1];
        let span = frames.max(cond_len);
        let positions: Vec<f32> = (0..span).map(|i| i as f32).collect();
        let position = sinusoid(&positions, d, &device).unsqueeze_dim::<3>(0);
        let projected = self.condition_in.forward(condition);
        let mut frame_input = position.clone().narrow(1, 0, frames);
        if let Some(layer) = &self.speech_in {
            let w = self.config.network.speech_window;
            frame_input =
                frame_input + layer.forward(speech_neighbourhoods(projected.clone(), frames, w));
        }
        let tokens = projected + position.narrow(1, 0, cond_len);
        let mask: Vec<f32> = cross_attention_mask(frames, cond_len, self.config.network.window)
            .into_iter()
            .map(|v| if v.is_finite() { v } else { -1e9 })
            .collect();
        ConditionCache {
            frame_input,
            mask: Tensor::<2>::from_data(TensorData::new(mask, [frames, cond_len]), &device),
            cross: self
                .blocks
                .iter()
                .map(|b| b.cross_attention.key_values(tokens.clone()))
                .collect(),
        }
    }

    /// One denoising call.
    pub fn forward(&self, input: DenoiserInput) -> DenoiserOutput {
        let n = input.motion.dims()[1];
        let cache = self.condition_cache(input.condition.clone(), n);
        self.forward_cached(input, &cache)
    }

    /// One denoising call with the speech side prepared (`input.condition` is not read).
    pub fn forward_cached(&self, input: DenoiserInput, cache: &ConditionCache) -> DenoiserOutput {
        let device = input.motion.device();
        let [b, n, _] = input.motion.dims();
        let d = self.config.network.d_model;
        let steps: Vec<f32> = input.steps.iter().map(|&s| s as f32).collect();
        let time = self.time_out.forward(activation::silu(
            self.time_hidden.forward(sinusoid(&steps, d, &device)),
        ));
        let skipped = self
            .input_skip
            .as_ref()
            .map(|skip| skip.forward(time.clone()).unsqueeze_dim::<3>(1) * input.motion.clone());
        let mut h = self
            .motion_in
            .forward(Tensor::cat(vec![input.motion, input.seed], 2))
            + cache.frame_input.clone()
            + time.unsqueeze_dim::<3>(1);
        let mut act_logits = None;
        for (i, block) in self.blocks.iter().enumerate() {
            if let Some(act) = &input.act {
                h = self.condition_on_act(h, act);
            }
            h = block.forward(h, &cache.cross[i], cache.mask.clone());
            if i == self.config.act_head_block()
                && self.config.network.act_head == ActHead::Latent
                && let Some(head) = &self.act_head
            {
                let seed = input.seed_frames.min(n.saturating_sub(1));
                let pooled = h
                    .clone()
                    .narrow(1, seed, n - seed)
                    .mean_dim(1)
                    .reshape([b, d]);
                act_logits = Some(head.forward(pooled));
            }
        }
        let prediction = self.out.forward(self.out_norm.forward(h));
        DenoiserOutput {
            prediction: match skipped {
                Some(skipped) => prediction + skipped,
                None => prediction,
            },
            act_logits,
        }
    }

    /// Clip-act logits of a motion-reading act head ([`ActHead::Motion`]) for the clean-motion
    /// estimate `clean [B, N, gesture_dim]`, from its frames after the seed prefix; `None` for
    /// a latent-reading head or a model without one. The features are those of
    /// [`crate::metrics::window_features`], computed on tensors so that gradients reach the
    /// motion.
    pub fn motion_act_logits(&self, clean: Tensor<3>, seed_frames: usize) -> Option<Tensor<2>> {
        let head = self.act_head.as_ref()?;
        if self.config.network.act_head != ActHead::Motion {
            return None;
        }
        let [b, n, dm] = clean.dims();
        let seed = seed_frames.min(n.saturating_sub(2));
        let live = clean.narrow(1, seed, n - seed);
        let m = n - seed;
        let mean = live.clone().mean_dim(1);
        let deviation = (live.clone() - mean.clone())
            .powf_scalar(2.0)
            .mean_dim(1)
            .add_scalar(1e-6)
            .sqrt();
        let change = (live.clone().narrow(1, 1, m - 1) - live.narrow(1, 0, m - 1))
            .abs()
            .mean_dim(1);
        let features = Tensor::cat(vec![mean, deviation, change], 2).reshape([b, 3 * dm]);
        Some(head.forward(features))
    }
}
