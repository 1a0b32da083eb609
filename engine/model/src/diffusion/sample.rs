//! Few-step sampling (paper 3.4: the reduced number of diffusion steps for real time): DDIM
//! over a chosen number of steps, the seed prefix held in place, classifier-free guidance on
//! the act signal, and long utterances window by window with the seed carried over and a
//! cross-fade, as DiffuseStyleGesture+ does. Decoding gives a BVH clip on the corpus skeleton.

use std::ops::ControlFlow;

use burn::tensor::Tensor;

use super::DiffusionError;
use super::config::Conditioning;
use super::fast::FastCache;
use super::file::RapidMotion;
use super::input::{
    DerivedColumns, condition_rows, seed_channel, tensor2, tensor3, unconditioned_rows,
};
use super::model::{ActInput, DenoiserInput};
use super::schedule::NoiseSchedule;
use crate::corpus::{decode_gesture_after, gesture_joint_indices};
use engine_core::motion::{Clip, parse_bvh};
use engine_core::rng::Rng;
use engine_perception::reasoning::ACTS;

/// One denoiser call's predictions: act-conditioned, and unconditioned when guiding.
type Predictions = (Vec<f32>, Option<Vec<f32>>);

/// The sampling knobs.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleOptions {
    /// DDIM steps.
    pub steps: usize,
    /// Exponent of the DDIM step spacing (1 = evenly spaced; above 1 more steps near the
    /// clean end, see [`NoiseSchedule::ddim_steps`]).
    pub spacing: f32,
    /// DDIM's eta (Song et al. 2021): 0 is the deterministic sampler; above 0 each step but
    /// the last adds fresh noise, eta sqrt((1 - a') / (1 - a)) sqrt(1 - a / a') of it (1 is
    /// DDPM's ancestral sampler), so that every network call sees a noisy motion of the kind
    /// it was trained on instead of its own earlier estimates.
    pub eta: f32,
    /// Classifier-free guidance scale on the act signal (1 is plain conditional sampling).
    pub guidance: f32,
    /// Standard deviation (frames) of a Gaussian filter that splits the guidance direction by
    /// frequency (0 turns the split off): only the part of the difference between the
    /// act-conditioned and unconditioned predictions that the filter passes is scaled by
    /// `guidance`, the frame-to-frame rest kept at scale 1, as frequency-decoupled guidance
    /// (Sadat et al. 2025) guides an image's coarse structure harder than its detail. Guidance
    /// then amplifies the act's movement, not the two predictions' jitter.
    pub guidance_filter: f32,
    /// Clip-level act scale; `None` keeps the model's training value. The defaults (guidance
    /// 2.5, both scales 1.5, over a model trained at 1) are where the shipped model's per-act
    /// statistics come closest to the corpus's (`rgvlmd eval ablation`) while 96.9% of its
    /// clips stay recognised (`rgvlmd motion eval`); weaker guidance blurs the acts together
    /// and stronger (guidance 4) over-shoots into jerky motion.
    pub lambda_c: Option<f32>,
    /// Frame-level act scale; `None` keeps the model's training value.
    pub lambda_f: Option<f32>,
    /// Noise seed.
    pub seed: u64,
    /// Frames blended between consecutive windows.
    pub fade: usize,
    /// Frames over which the offset between the seed's continuation and the first generated
    /// frame decays (inertialization, as game animation removes blend pops; 0 turns it off).
    pub seam_blend: usize,
    /// Standard deviation (frames) of a Gaussian temporal filter over the output, the seed
    /// as its left context (0 turns it off). The default 1.4 brings the shipped model's mean
    /// RMS jerk near the corpus's at the default guidance (ratio 0.94 in `rgvlmd motion eval`).
    pub smoothing: f32,
    /// Run the denoiser through burn on the model's device (a GPU with the `cuda` or `wgpu`
    /// features) instead of the CPU sampling kernel.
    pub burn: bool,
}

impl Default for SampleOptions {
    fn default() -> SampleOptions {
        SampleOptions {
            steps: 10,
            spacing: 1.0,
            eta: 0.0,
            guidance: 2.5,
            guidance_filter: 0.0,
            lambda_c: Some(1.5),
            lambda_f: Some(1.5),
            seed: 0,
            fade: 10,
            seam_blend: 8,
            smoothing: 1.4,
            burn: false,
        }
    }
}

/// What one utterance gives the generator, frame by frame at the model's rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Conditions {
    /// Frames to generate.
    pub frames: usize,
    /// `frames x audio_dim`, as packed (unnormalised).
    pub audio: Vec<f32>,
    /// `frames x text_dim`.
    pub text: Vec<f32>,
    /// The clip act vector.
    pub act_clip: [f32; ACTS],
    /// `frames x ACTS`: the act schedule.
    pub act_frames: Vec<f32>,
}

impl RapidMotion {
    /// Checks that conditions fit the model, naming the array and the sizes.
    pub fn check_conditions(&self, c: &Conditions) -> Result<(), DiffusionError> {
        let m = &self.meta.config;
        let checks = [
            ("audio", c.audio.len(), c.frames * m.audio_dim, m.audio_dim),
            ("text", c.text.len(), c.frames * m.text_dim, m.text_dim),
            ("act schedule", c.act_frames.len(), c.frames * ACTS, ACTS),
        ];
        if c.frames == 0 {
            return Err(DiffusionError::Input("no frames to generate".into()));
        }
        for (name, found, expected, cols) in checks {
            if found != expected {
                return Err(DiffusionError::Input(format!(
                    "the {name} conditioning has {found} values; {} frames of {cols} columns need {expected}",
                    c.frames
                )));
            }
        }
        if c.audio.iter().chain(&c.text).any(|v| !v.is_finite()) {
            return Err(DiffusionError::Input(
                "the speech conditioning holds a non-finite value".into(),
            ));
        }
        Ok(())
    }

    /// The clip- and frame-level act scales a sampling run uses: the options' values, or the
    /// model's training values where the options give none. A scale the model was trained at 0
    /// stays 0: that embedding never received a gradient, so switching it on at sampling would
    /// add its random initial weights to the latent (the ablation's model without the
    /// frame-level schedule is one such).
    pub fn act_scales(&self, options: &SampleOptions) -> (f32, f32) {
        let pick = |asked: Option<f32>, trained: f32| {
            if trained == 0.0 {
                0.0
            } else {
                asked.unwrap_or(trained)
            }
        };
        (
            pick(options.lambda_c, self.meta.lambda_c),
            pick(options.lambda_f, self.meta.lambda_f),
        )
    }

    /// Denoises one window of `seed_frames + length` frames; returns it normalised.
    #[allow(clippy::too_many_arguments)]
    fn window(
        &self,
        condition: &[f32],
        act_clip: &[f32; ACTS],
        act_frames: &[f32],
        seed: &[f32],
        start: Option<NoisedStart<'_>>,
        options: &SampleOptions,
        rng: &mut Rng,
    ) -> Vec<f32> {
        let c = &self.meta.config;
        let inputs = WindowInputs {
            condition,
            act_clip,
            act_frames,
            seed,
            start,
            // A distilled model gives its teacher's guidance in its act-conditioned call.
            guided: options.guidance != 1.0
                && c.network.conditioning != Conditioning::None
                && !self.meta.training.is_distillation(),
            lambdas: self.act_scales(options),
        };
        if options.burn {
            let mut predict = self.burn_predictor(&inputs);
            self.denoise(seed, start, options, rng, &mut predict)
        } else {
            self.denoise_on_kernel(&inputs, options, rng)
        }
    }

    /// The DDIM loop of one window, whichever runs the denoiser: from pure noise or from a
    /// noised start, the seed prefix re-noised in place at every step, classifier-free
    /// guidance on the act, the seed restored at the end. `predict(x, t)` returns the
    /// act-conditioned prediction and, when guiding, the unconditioned one.
    fn denoise(
        &self,
        seed: &[f32],
        start: Option<NoisedStart<'_>>,
        options: &SampleOptions,
        rng: &mut Rng,
        predict: &mut dyn FnMut(&[f32], usize) -> Predictions,
    ) -> Vec<f32> {
        let c = &self.meta.config;
        let dm = c.gesture_dim;
        let s = self.meta.seed_frames;
        let n = s + self.meta.length;
        let schedule = NoiseSchedule::cosine(c.network.diffusion_steps);
        let seed_noise: Vec<f32> = (0..s * dm).map(|_| rng.normal() as f32).collect();
        let mut x: Vec<f32> = (0..n * dm).map(|_| rng.normal() as f32).collect();
        let spacing = options.spacing as f64;
        let steps = match start {
            Some(NoisedStart { rows, step }) => {
                x = schedule.add_noise(rows, &x, step);
                schedule.ddim_steps_from(step, options.steps, spacing)
            }
            None => schedule.ddim_steps(options.steps, spacing),
        };
        for (i, &t) in steps.iter().enumerate() {
            let noisy_seed = schedule.add_noise(seed, &seed_noise, t);
            x[..s * dm].copy_from_slice(&noisy_seed);
            let prediction = match predict(&x, t) {
                (cond, Some(uncond)) => guide(
                    &cond,
                    &uncond,
                    (options.guidance, options.guidance_filter),
                    dm,
                ),
                (cond, None) => cond,
            };
            let next = steps.get(i + 1).copied().unwrap_or(0);
            x = schedule.ddim_step_eta(
                c.network.prediction,
                &x,
                &prediction,
                (t, next),
                options.eta,
                rng,
            );
        }
        x[..s * dm].copy_from_slice(seed);
        x
    }

    /// The zero-padded seed prefix and its flag column, `n x (gesture_dim + 1)`.
    fn seed_rows(&self, seed: &[f32]) -> Vec<f32> {
        let dm = self.meta.config.gesture_dim;
        let s = self.meta.seed_frames;
        let n = s + self.meta.length;
        let mut seed_full = vec![0.0; n * dm];
        seed_full[..s * dm].copy_from_slice(seed);
        seed_channel(&seed_full, dm, n, s)
    }

    /// The DDIM loop of one window on the CPU sampling kernel. When guiding, the act-conditioned
    /// branch runs on a second thread that lives for the whole window and waits for each
    /// step's input spinning ([`GuidanceWorker`]), while this thread runs the unconditioned
    /// one; both start from the first layer, computed once (twice for a model guided on the
    /// speech, whose unconditioned branch reads none).
    fn denoise_on_kernel(
        &self,
        inputs: &WindowInputs<'_>,
        options: &SampleOptions,
        rng: &mut Rng,
    ) -> Vec<f32> {
        let dm = self.meta.config.gesture_dim;
        let n = self.meta.seed_frames + self.meta.length;
        let fast = &self.fast;
        let (lambda_c, lambda_f) = inputs.lambdas;
        let seed_rows = self.seed_rows(inputs.seed);
        let cache = fast.condition_cache(inputs.condition, n);
        // A model guided on the speech too: its unconditioned branch reads no speech.
        let guide_speech = self.meta.config.network.guide_speech;
        let speechless = (inputs.guided && guide_speech)
            .then(|| fast.condition_cache(&unconditioned_rows(inputs.condition, guide_speech), n));
        let signal = fast.act_signal(inputs.act_clip, inputs.act_frames, n, lambda_c, lambda_f);
        let embed_with = |x: &[f32], t: usize, cache: &FastCache| {
            let mut input = Vec::with_capacity(n * (2 * dm + 1));
            for f in 0..n {
                input.extend_from_slice(&x[f * dm..(f + 1) * dm]);
                input.extend_from_slice(&seed_rows[f * (dm + 1)..(f + 1) * (dm + 1)]);
            }
            fast.embed(&input, t, cache)
        };
        let embed = |x: &[f32], t: usize| embed_with(x, t, &cache);
        // The input skip's part, the same in both guidance branches.
        let with_skip = |mut prediction: Vec<f32>, x: &[f32], gains: &Option<Vec<f32>>| {
            if let Some(gains) = gains {
                super::fast::add_input_skip(&mut prediction, gains, x, dm);
            }
            prediction
        };
        if !inputs.guided {
            let mut predict = |x: &[f32], t: usize| -> Predictions {
                let prediction = fast.forward_embedded(embed(x, t), &cache, signal.as_deref());
                (with_skip(prediction, x, &fast.skip_gains(t)), None)
            };
            return self.denoise(inputs.seed, inputs.start, options, rng, &mut predict);
        }
        std::thread::scope(|scope| {
            let worker = GuidanceWorker::spawn(scope, |h| {
                fast.forward_embedded(h, &cache, signal.as_deref())
            });
            let mut predict = |x: &[f32], t: usize| -> Predictions {
                let embedded = embed(x, t);
                let uncond = match &speechless {
                    None => {
                        worker.send(embedded.clone());
                        fast.forward_embedded(embedded, &cache, None)
                    }
                    Some(speechless) => {
                        worker.send(embedded);
                        fast.forward_embedded(embed_with(x, t, speechless), speechless, None)
                    }
                };
                let gains = fast.skip_gains(t);
                (
                    with_skip(worker.receive(), x, &gains),
                    Some(with_skip(uncond, x, &gains)),
                )
            };
            self.denoise(inputs.seed, inputs.start, options, rng, &mut predict)
        })
    }

    /// The denoiser through burn on the model's device; the guidance branches are one batch of
    /// two, the second with the act signal dropped (and the speech, for a model guided on it).
    fn burn_predictor<'a>(
        &'a self,
        inputs: &WindowInputs<'_>,
    ) -> impl FnMut(&[f32], usize) -> Predictions + 'a {
        let WindowInputs {
            condition,
            act_clip,
            act_frames,
            seed,
            guided,
            lambdas: (lambda_c, lambda_f),
            start: _,
        } = *inputs;
        let c = &self.meta.config;
        let dm = c.gesture_dim;
        let s = self.meta.seed_frames;
        let n = s + self.meta.length;
        let dc = c.condition_dim();
        let device = &self.device;
        let b = if guided { 2 } else { 1 };
        let repeat = move |data: &[f32]| -> Vec<f32> { data.repeat(b) };
        let seed_tensor = tensor3(repeat(&self.seed_rows(seed)), [b, n, dm + 1], device);
        let rows = if guided {
            [
                condition,
                &unconditioned_rows(condition, c.network.guide_speech),
            ]
            .concat()
        } else {
            condition.to_vec()
        };
        let condition = tensor3(rows, [b, n, dc], device);
        let cache = self.net.condition_cache(condition.clone(), n);
        let act = (c.network.conditioning != Conditioning::None).then(|| ActInput {
            clip: tensor2(repeat(act_clip), [b, ACTS], device),
            frames: tensor3(repeat(act_frames), [b, n, ACTS], device),
            keep: tensor2(
                if guided { vec![1.0, 0.0] } else { vec![1.0] },
                [b, 1],
                device,
            ),
            lambda_c,
            lambda_f,
        });
        move |x, t| {
            let output = self.net.forward_cached(
                DenoiserInput {
                    motion: tensor3(repeat(x), [b, n, dm], device),
                    seed: seed_tensor.clone(),
                    condition: condition.clone(),
                    steps: vec![t; b],
                    act: act.clone(),
                    seed_frames: s,
                },
                &cache,
            );
            let mut prediction = to_vec(output.prediction);
            if guided {
                let uncond = prediction.split_off(n * dm);
                (prediction, Some(uncond))
            } else {
                (prediction, None)
            }
        }
    }

    /// Generates normalised motion for the conditions: `frames x gesture_dim`. `seed` is the
    /// normalised motion to continue (`seed_frames x gesture_dim`); none starts from the mean
    /// pose.
    pub fn generate(
        &self,
        c: &Conditions,
        seed: Option<&[f32]>,
        options: &SampleOptions,
    ) -> Result<Vec<f32>, DiffusionError> {
        self.generate_streaming(c, seed, options, &mut |_, _| ControlFlow::Continue(()))
    }

    /// Generates like [`RapidMotion::generate`], handing over each run of frames as soon as no
    /// later window can change it (the cross-fade and the smoothing filter reach back a few
    /// frames): `on_final(first_frame, rows)`. The runs cover every frame once, in order, and
    /// are exactly the frames `generate` returns. Breaking from `on_final` stops generation;
    /// the frames handed over so far are returned.
    pub fn generate_streaming(
        &self,
        c: &Conditions,
        seed: Option<&[f32]>,
        options: &SampleOptions,
        on_final: &mut dyn FnMut(usize, &[f32]) -> ControlFlow<()>,
    ) -> Result<Vec<f32>, DiffusionError> {
        self.run(c, seed, None, options, on_final)
    }

    /// A variation of `reference` (normalised motion, `frames x gesture_dim`, as
    /// [`RapidMotion::generate`] returns): the motion noised to `strength` of the schedule
    /// (in (0, 1]; 1 is nearly pure noise) and denoised under the conditions, so that a low
    /// strength keeps its timing and shape and a high one keeps little (SDEdit, Meng et al.
    /// 2022). `options.steps` DDIM steps cover the part of the schedule below the start.
    pub fn vary(
        &self,
        c: &Conditions,
        seed: Option<&[f32]>,
        reference: &[f32],
        strength: f32,
        options: &SampleOptions,
    ) -> Result<Vec<f32>, DiffusionError> {
        let dm = self.meta.config.gesture_dim;
        if reference.len() != c.frames * dm {
            return Err(DiffusionError::Input(format!(
                "the motion to vary has {} values; {} frames of {dm} columns need {}",
                reference.len(),
                c.frames,
                c.frames * dm
            )));
        }
        if !(strength > 0.0 && strength <= 1.0) {
            return Err(DiffusionError::Input(format!(
                "the variation strength is {strength}; it must lie in (0, 1]"
            )));
        }
        if reference.iter().any(|v| !v.is_finite()) {
            return Err(DiffusionError::Input(
                "the motion to vary holds a non-finite value".into(),
            ));
        }
        let total = self.meta.config.network.diffusion_steps;
        let step = ((strength as f64 * total as f64).ceil() as usize).clamp(1, total);
        self.run(c, seed, Some((reference, step)), options, &mut |_, _| {
            ControlFlow::Continue(())
        })
    }

    /// The sampling loop behind [`RapidMotion::generate_streaming`] and
    /// [`RapidMotion::vary`]: windows one after another, each continuing the last, from pure
    /// noise or from `reference` noised to a step.
    fn run(
        &self,
        c: &Conditions,
        seed: Option<&[f32]>,
        reference: Option<(&[f32], usize)>,
        options: &SampleOptions,
        on_final: &mut dyn FnMut(usize, &[f32]) -> ControlFlow<()>,
    ) -> Result<Vec<f32>, DiffusionError> {
        self.check_conditions(c)?;
        let m = &self.meta;
        let dm = m.config.gesture_dim;
        let (s, l) = (m.seed_frames, m.length);
        if options.steps == 0 {
            return Err(DiffusionError::Input(
                "at least one DDIM step is needed".into(),
            ));
        }
        let fade = options.fade.min(l.saturating_sub(1));
        let mut seed = self.seed_or_rest(seed)?;
        let rows = condition_rows(
            &c.audio,
            &c.text,
            c.frames,
            (&m.condition_mean, &m.condition_std),
            DerivedColumns::of(&m.config.network),
        );
        let dc = m.config.condition_dim();
        // The first seed, then the raw output: the smoothing filter's input.
        let mut joined = seed.clone();
        joined.resize((s + c.frames) * dm, 0.0);
        let radius = smoothing_radius(options.smoothing);
        let mut emitted = 0usize;
        let mut start = 0usize;
        let mut written = 0usize;
        let mut index = 0u64;
        loop {
            let gather = |per_frame: &[f32], width: usize| {
                window_rows(per_frame, width, (start, s + l), (s, c.frames))
            };
            let condition = gather(&rows, dc);
            let act_frames = gather(&c.act_frames, ACTS);
            let start_rows = reference.map(|(motion, step)| (gather(motion, dm), step));
            let noised_start = start_rows
                .as_ref()
                .map(|(rows, step)| NoisedStart { rows, step: *step });
            let mut rng = Rng::new(options.seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            let mut window = self.window(
                &condition,
                &c.act_clip,
                &act_frames,
                &seed,
                noised_start,
                options,
                &mut rng,
            );
            inertialize(&mut window, dm, s, options.seam_blend);
            let generated = &window[s * dm..];
            cross_fade_into(
                &mut joined[s * dm..],
                generated,
                dm,
                start,
                written,
                fade,
                c.frames,
            );
            written = (start + l).min(c.frames);
            let done = written >= c.frames;
            // Frames before the next window's cross-fade are final; smoothing needs `radius`
            // final frames after each one.
            let ready = if done {
                c.frames
            } else {
                (written - fade).saturating_sub(radius)
            };
            if ready > emitted {
                let chunk = smooth_range(&joined, dm, options.smoothing, s + emitted, s + ready);
                let first = emitted;
                emitted = ready;
                if on_final(first, &chunk).is_break() {
                    break;
                }
            }
            if done {
                break;
            }
            start = written - fade;
            seed = (0..s)
                .flat_map(|k| {
                    let f = (start + k).saturating_sub(s);
                    joined[(s + f) * dm..(s + f + 1) * dm].to_vec()
                })
                .collect();
            index += 1;
        }
        Ok(smooth_range(&joined, dm, options.smoothing, s, s + emitted))
    }

    /// The seed prefix given, checked against the model's seed length, or rest (zeros).
    fn seed_or_rest(&self, seed: Option<&[f32]>) -> Result<Vec<f32>, DiffusionError> {
        let (s, dm) = (self.meta.seed_frames, self.meta.config.gesture_dim);
        match seed {
            Some(v) if v.len() == s * dm => Ok(v.to_vec()),
            Some(v) => Err(DiffusionError::Input(format!(
                "the seed has {} values; {s} frames of {dm} columns need {}",
                v.len(),
                s * dm
            ))),
            None => Ok(vec![0.0; s * dm]),
        }
    }

    /// Undoes the corpus normalisation.
    pub fn denormalise(&self, rows: &[f32]) -> Vec<f32> {
        let dm = self.meta.config.gesture_dim;
        rows.iter()
            .enumerate()
            .map(|(i, v)| v * self.meta.gesture_std[i % dm] + self.meta.gesture_mean[i % dm])
            .collect()
    }

    /// Normalises raw gesture rows with the corpus statistics.
    pub fn normalise(&self, rows: &[f32]) -> Vec<f32> {
        let dm = self.meta.config.gesture_dim;
        rows.iter()
            .enumerate()
            .map(|(i, v)| (v - self.meta.gesture_mean[i % dm]) / self.meta.gesture_std[i % dm])
            .collect()
    }

    /// Decodes normalised generated motion to a clip on the corpus skeleton.
    pub fn to_clip(&self, rows: &[f32]) -> Result<Clip, DiffusionError> {
        self.to_clip_after(rows, None)
    }

    /// Decodes normalised motion that continues the BVH frame `previous` (channel values), as
    /// streaming does piece by piece: the pieces join into the clip [`RapidMotion::to_clip`]
    /// gives for the whole.
    pub fn to_clip_after(
        &self,
        rows: &[f32],
        previous: Option<&[f64]>,
    ) -> Result<Clip, DiffusionError> {
        let header = &self.meta.skeleton_bvh;
        let skeleton_clip = parse_bvh(header.as_bytes(), "the model's skeleton")
            .map_err(|e| DiffusionError::Input(e.to_string()))?;
        let skeleton = skeleton_clip.skeleton();
        let joints = gesture_joint_indices(skeleton)
            .map_err(|e| DiffusionError::Input(format!("the model's skeleton: {e}")))?;
        Ok(decode_gesture_after(
            skeleton,
            &joints,
            &self.denormalise(rows),
            1.0 / self.meta.representation.fps,
            previous,
        )?)
    }
}

/// Removes the jump between a window's seed and its first generated frame: the offset from
/// the seed's linear continuation decays to zero over `blend` frames (a cosine ease).
fn inertialize(window: &mut [f32], dim: usize, seed: usize, blend: usize) {
    let frames = window.len() / dim;
    if blend == 0 || seed < 2 || seed >= frames {
        return;
    }
    let offset: Vec<f32> = (0..dim)
        .map(|k| {
            let last = window[(seed - 1) * dim + k];
            let before = window[(seed - 2) * dim + k];
            window[seed * dim + k] - (2.0 * last - before)
        })
        .collect();
    for j in 0..blend.min(frames - seed) {
        let w = 0.5 * (1.0 + (std::f32::consts::PI * j as f32 / blend as f32).cos());
        for k in 0..dim {
            window[(seed + j) * dim + k] -= w * offset[k];
        }
    }
}

/// Classifier-free guidance of the act-conditioned prediction `cond` away from the
/// unconditioned `uncond` (rows of `dim` columns) by `scale`, over the frequencies a Gaussian
/// filter of `filter` frames passes (all of them when it is 0): the sampler's
/// `(guidance, guidance_filter)`, and the distillation teacher's targets.
pub(crate) fn guide(
    cond: &[f32],
    uncond: &[f32],
    (scale, filter): (f32, f32),
    dim: usize,
) -> Vec<f32> {
    if filter <= 0.0 {
        return cond
            .iter()
            .zip(uncond)
            .map(|(c, u)| u + scale * (c - u))
            .collect();
    }
    let difference: Vec<f32> = cond.iter().zip(uncond).map(|(c, u)| c - u).collect();
    let slow = smooth_range(&difference, dim, filter, 0, cond.len() / dim);
    cond.iter()
        .zip(&slow)
        .map(|(c, d)| c + (scale - 1.0) * d)
        .collect()
}

/// Frames on each side that the smoothing filter of standard deviation `sigma` reads.
fn smoothing_radius(sigma: f32) -> usize {
    if sigma > 0.0 {
        (3.0 * sigma).ceil() as usize
    } else {
        0
    }
}

/// Frames `from..to` of a Gaussian filter along time, column by column, edges held (a copy
/// when `sigma` is 0): only rows within the filter's radius of the range are read. The
/// sampler's temporal filter; the corpus probe applies it to corpus windows.
pub fn smooth_range(rows: &[f32], dim: usize, sigma: f32, from: usize, to: usize) -> Vec<f32> {
    if sigma <= 0.0 {
        return rows[from * dim..to * dim].to_vec();
    }
    let frames = rows.len() / dim;
    let radius = smoothing_radius(sigma) as isize;
    let weights: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f32 = weights.iter().sum();
    let mut out = vec![0.0; (to - from) * dim];
    for f in from..to {
        let o = (f - from) * dim;
        for (i, w) in weights.iter().enumerate() {
            let g = (f as isize + i as isize - radius).clamp(0, frames as isize - 1) as usize;
            for k in 0..dim {
                out[o + k] += w / total * rows[g * dim + k];
            }
        }
    }
    out
}

fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().unwrap_or_default()
}

impl Conditions {
    /// The conditions of a spoken plan: the utterance's speech features at the model's frame
    /// and speech rates, the plan's clip act, and its per-word acts as the frame schedule.
    pub fn from_plan(
        plan: &engine_perception::reasoning::Plan,
        utterance: &engine_core::speech::Utterance,
        vectors: &engine_core::speech::WordVectors,
        representation: &engine_core::motion::Representation,
    ) -> Result<Conditions, DiffusionError> {
        let fps = representation.fps;
        let frames = ((utterance.audio.duration() * fps).round() as usize).max(1);
        let rows = crate::corpus::speech_rows(
            &utterance.audio,
            &utterance.words,
            vectors,
            fps,
            representation.speech_rate,
            frames,
        )
        .map_err(|e| DiffusionError::Input(e.to_string()))?;
        // Speech whose words are unknown (a recording without an alignment) plays the plan's
        // act throughout.
        let schedule = if utterance.words.is_empty() {
            vec![plan.act; frames]
        } else {
            plan.schedule(&utterance.words, frames, fps)
                .map_err(|e| DiffusionError::Input(e.to_string()))?
        };
        Ok(Conditions {
            frames,
            audio: rows.audio,
            text: rows.text,
            act_clip: plan.clip_vector(),
            act_frames: schedule
                .into_iter()
                .flat_map(engine_perception::reasoning::one_hot)
                .collect(),
        })
    }

    /// The speech and acts of a corpus window after its seed prefix: what a model continuing
    /// the window is conditioned on.
    pub fn continuing(w: &crate::corpus::Window) -> Conditions {
        let total = w.act_frames.len() / ACTS;
        let (da, dt) = (w.audio.len() / total.max(1), w.text.len() / total.max(1));
        Conditions {
            frames: total - w.seed,
            audio: w.audio[w.seed * da..].to_vec(),
            text: w.text[w.seed * dt..].to_vec(),
            act_clip: w.act_clip,
            act_frames: w.act_frames[w.seed * ACTS..].to_vec(),
        }
    }

    /// The same speech with every frame and the clip set to one act (for controllability
    /// tests and the studio's act slider).
    pub fn with_act(&self, act: engine_core::acts::TeachingAct) -> Conditions {
        let one = engine_perception::reasoning::one_hot(act);
        Conditions {
            act_clip: one,
            act_frames: (0..self.frames).flat_map(|_| one).collect(),
            ..self.clone()
        }
    }
}

/// The rows of `per_frame` (`width` values a frame, `frames` frames) under each frame of the
/// window of `len` frames that starts at `start`: the seed region sits before `start` (the
/// first frame stands in before the clip begins) and frames past the end repeat the last.
fn window_rows(
    per_frame: &[f32],
    width: usize,
    (start, len): (usize, usize),
    (seed_frames, frames): (usize, usize),
) -> Vec<f32> {
    (0..len)
        .flat_map(|k| {
            let f = (start + k).saturating_sub(seed_frames).min(frames - 1);
            per_frame[f * width..(f + 1) * width].iter().copied()
        })
        .collect()
}

/// What one window is denoised from, whichever runs the denoiser: the normalised speech rows,
/// the clip act vector and frame schedule, the seed prefix, whether guidance runs the
/// unconditioned branch too, the act scales (lambda_c, lambda_f), and where the run starts.
#[derive(Clone, Copy)]
struct WindowInputs<'a> {
    condition: &'a [f32],
    act_clip: &'a [f32; ACTS],
    act_frames: &'a [f32],
    seed: &'a [f32],
    guided: bool,
    lambdas: (f32, f32),
    start: Option<NoisedStart<'a>>,
}

/// A window's run from a given motion noised to a step of the schedule instead of from pure
/// noise ([`RapidMotion::vary`]): the window's rows (normalised, the seed region included
/// though it is replaced) and the step.
#[derive(Clone, Copy)]
struct NoisedStart<'a> {
    rows: &'a [f32],
    step: usize,
}

/// A thread that runs one guidance branch for every step of a window. It waits for each job
/// spinning for up to [`SPIN`] before it sleeps, and so does the caller for the result: the
/// steps follow each other within microseconds, and on a 2-core host a thread spawned for each
/// step (as before), or a sleeping one woken for it, cost about as much as the branch's own
/// work.
struct GuidanceWorker {
    jobs: std::sync::mpsc::Sender<Vec<f32>>,
    results: std::sync::mpsc::Receiver<Vec<f32>>,
}

/// How long a [`GuidanceWorker`] and its caller spin before they block.
const SPIN: std::time::Duration = std::time::Duration::from_millis(2);

/// The next message of a channel, spinning for up to [`SPIN`] before blocking; `None` once the
/// other side has gone.
fn receive_spinning<T>(from: &std::sync::mpsc::Receiver<T>) -> Option<T> {
    use std::sync::mpsc::TryRecvError;
    let started = std::time::Instant::now();
    loop {
        match from.try_recv() {
            Ok(message) => return Some(message),
            Err(TryRecvError::Disconnected) => return None,
            Err(TryRecvError::Empty) if started.elapsed() < SPIN => std::hint::spin_loop(),
            Err(TryRecvError::Empty) => return from.recv().ok(),
        }
    }
}

impl GuidanceWorker {
    /// Starts the thread in `scope`; it runs `branch` on each job until the worker is dropped.
    fn spawn<'scope, 'env, F>(
        scope: &'scope std::thread::Scope<'scope, 'env>,
        branch: F,
    ) -> GuidanceWorker
    where
        F: Fn(Vec<f32>) -> Vec<f32> + Send + 'scope,
    {
        let (jobs, job_inbox) = std::sync::mpsc::channel::<Vec<f32>>();
        let (result_outbox, results) = std::sync::mpsc::channel();
        scope.spawn(move || {
            while let Some(job) = receive_spinning(&job_inbox) {
                if result_outbox.send(branch(job)).is_err() {
                    break;
                }
            }
        });
        GuidanceWorker { jobs, results }
    }

    /// Hands the thread one step's input.
    fn send(&self, job: Vec<f32>) {
        // A worker that has gone has panicked; receive says so.
        let _ = self.jobs.send(job);
    }

    /// The thread's result for the last input sent. A worker that panicked takes the
    /// sampler down with it, as the scope would at its end.
    fn receive(&self) -> Vec<f32> {
        match receive_spinning(&self.results) {
            Some(result) => result,
            None => panic!("the guidance branch's thread stopped (it panicked)"),
        }
    }
}

/// Writes a window's generated frames (`rows`, `dm` columns each) into the clip's output from
/// frame `start` on, stopping at `frames`: frames before `written` (those the last window
/// already wrote) are cross-faded over `fade` frames, the rest copied.
fn cross_fade_into(
    out: &mut [f32],
    rows: &[f32],
    dm: usize,
    start: usize,
    written: usize,
    fade: usize,
    frames: usize,
) {
    for (j, new) in rows.chunks_exact(dm).enumerate() {
        let f = start + j;
        if f >= frames {
            break;
        }
        let row = &mut out[f * dm..(f + 1) * dm];
        if f < written {
            let w = (j + 1) as f32 / (fade + 1) as f32;
            for (o, n) in row.iter_mut().zip(new) {
                *o = (1.0 - w) * *o + w * n;
            }
        } else {
            row.copy_from_slice(new);
        }
    }
}

/// Speech-like conditioning for timing and smoke runs: the model's mean speech features with a
/// syllable-rate modulation, one act throughout.
pub fn synthetic_conditions(
    model: &RapidMotion,
    frames: usize,
    act: engine_core::acts::TeachingAct,
) -> Conditions {
    let m = &model.meta;
    let (da, dt) = (m.config.audio_dim, m.config.text_dim);
    let mut audio = Vec::with_capacity(frames * da);
    let mut text = Vec::with_capacity(frames * dt);
    for f in 0..frames {
        let wobble = (f as f32 * 0.8).sin();
        for k in 0..da {
            audio.push(m.condition_mean[k] + wobble * m.condition_std[k]);
        }
        text.extend_from_slice(&m.condition_mean[da..da + dt]);
    }
    let one = engine_perception::reasoning::one_hot(act);
    Conditions {
        frames,
        audio,
        text,
        act_clip: one,
        act_frames: (0..frames).flat_map(|_| one).collect(),
    }
}

/// Seconds of the clip [`time_sampling`] generates.
pub const TIMED_CLIP_SECONDS: f64 = 4.0;

/// DDIM step counts the sampling benchmarks time.
pub const TIMED_STEPS: [usize; 4] = [5, 10, 20, 50];

/// The sampling settings the benchmarks compare, named: the defaults on the CPU kernel, the
/// same without guidance (one denoiser pass per step instead of two), guidance split by
/// frequency with the output filter off (the dev pick of the velocity-loss model), and the
/// defaults through burn.
pub fn timed_settings() -> [(&'static str, SampleOptions); 4] {
    let default = SampleOptions::default();
    [
        ("CPU kernel, default guidance", default.clone()),
        (
            "CPU kernel, guidance 1",
            SampleOptions {
                guidance: 1.0,
                ..default.clone()
            },
        ),
        (
            "CPU kernel, guidance over a 2-frame filter, output filter off",
            SampleOptions {
                guidance_filter: 2.0,
                smoothing: 0.0,
                ..default.clone()
            },
        ),
        (
            "burn, default guidance",
            SampleOptions {
                burn: true,
                ..default
            },
        ),
    ]
}

/// One timed setting: the DDIM step count, the median wall time of a clip and the kernel's
/// matrix-product work per clip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// DDIM steps.
    pub steps: usize,
    /// Median wall seconds per clip.
    pub seconds: f64,
    /// Billions of floating-point operations of the kernel's matrix products per clip (0 when
    /// the clip was sampled through burn, which the count does not see).
    pub gflop: f64,
}

/// [`time_sampling`] results as a text table: steps, median milliseconds, the real-time factor
/// (clip seconds over wall seconds), and the kernel's achieved GFLOP/s with its share of the
/// measured matrix-product peak.
pub fn timing_table(table: &[Timing], peak_gflops: f64) -> String {
    let mut out = String::from("steps  median ms  real-time factor  GFLOP/s  of peak\n");
    for t in table {
        let rate = t.gflop / t.seconds;
        let (rate, share) = if t.gflop > 0.0 {
            (
                format!("{rate:.1}"),
                format!("{:.0}%", 100.0 * rate / peak_gflops),
            )
        } else {
            ("-".into(), "-".into())
        };
        out.push_str(&format!(
            "{:>5}  {:>9.1}  {:>15.1}x  {rate:>7}  {share:>7}\n",
            t.steps,
            t.seconds * 1000.0,
            TIMED_CLIP_SECONDS / t.seconds
        ));
    }
    out
}

/// Median wall time of generating a [`TIMED_CLIP_SECONDS`] clip after a seed, for each DDIM
/// step count, over `runs` runs, with the kernel's matrix-product work per clip.
pub fn time_sampling(
    model: &RapidMotion,
    steps: &[usize],
    runs: usize,
    base: &SampleOptions,
) -> Result<Vec<Timing>, DiffusionError> {
    let m = &model.meta;
    let frames = (TIMED_CLIP_SECONDS * m.representation.fps).round() as usize;
    let conditions = synthetic_conditions(model, frames, engine_core::acts::TeachingAct::Explain);
    let seed = vec![0.0f32; m.seed_frames * m.config.gesture_dim];
    let mut out = Vec::new();
    for &count in steps {
        let options = SampleOptions {
            steps: count,
            ..base.clone()
        };
        let runs = runs.max(1);
        let mut times = Vec::with_capacity(runs);
        let flops_before = super::fast::matmul_flops();
        for _ in 0..runs {
            let started = std::time::Instant::now();
            model.generate(&conditions, Some(&seed), &options)?;
            times.push(started.elapsed().as_secs_f64());
        }
        let flops = super::fast::matmul_flops() - flops_before;
        times.sort_by(f64::total_cmp);
        out.push(Timing {
            steps: count,
            seconds: times[times.len() / 2],
            gflop: flops as f64 / runs as f64 / 1e9,
        });
    }
    Ok(out)
}

/// The matrix-product peak of this machine as the kernel can reach it: `threads` threads (the
/// kernel's two guidance branches run on two) each multiplying 384-square f32 matrices with
/// faer for about `seconds`, in GFLOP/s over all threads.
pub fn matmul_peak_gflops(threads: usize, seconds: f64) -> f64 {
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Mat, Par};
    const N: usize = 384;
    let started = std::time::Instant::now();
    let products: usize = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads.max(1))
            .map(|t| {
                scope.spawn(move || {
                    let a =
                        Mat::<f32>::from_fn(N, N, |i, j| ((i * 7 + j * 3 + t) % 11) as f32 * 0.1);
                    let b = Mat::<f32>::from_fn(N, N, |i, j| ((i + j * 5) % 13) as f32 * 0.1);
                    let mut c = Mat::<f32>::zeros(N, N);
                    let mut count = 0usize;
                    let begun = std::time::Instant::now();
                    while count < 3 || begun.elapsed().as_secs_f64() < seconds {
                        matmul(
                            c.as_mut(),
                            Accum::Replace,
                            a.as_ref(),
                            b.as_ref(),
                            1.0,
                            Par::Seq,
                        );
                        count += 1;
                    }
                    std::hint::black_box(c[(0, 0)]);
                    count
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join().unwrap_or(0)).sum()
    });
    (2 * N * N * N * products) as f64 / started.elapsed().as_secs_f64() / 1e9
}

/// The whole sampling benchmark as text: the build the kernel runs in, the matrix-product peak
/// it is measured against, and a [`timing_table`] for each of the [`timed_settings`], the
/// median of `runs` runs. `rgvlmd motion bench` and the `diffusion` bench print it.
pub fn sampling_report(model: &RapidMotion, runs: usize) -> Result<String, DiffusionError> {
    let peak = matmul_peak_gflops(2, 0.5);
    let mut out = format!(
        "RAPID-Motion ({} parameters, {} conditioning): {TIMED_CLIP_SECONDS} s clip after a {}-frame seed, median of {runs}\n\
         build: {}\n\
         matrix-product peak (faer, 384-square f32, 2 threads): {peak:.1} GFLOP/s\n",
        model.parameters(),
        model.meta.config.network.conditioning.name(),
        model.meta.seed_frames,
        super::fast::kernel_build(),
    );
    for (name, base) in timed_settings() {
        let table = time_sampling(model, &TIMED_STEPS, runs, &base)?;
        out.push_str(&format!("{name}\n{}", timing_table(&table, peak)));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timing_table_gives_milliseconds_and_the_real_time_factor() {
        let timing = |steps, seconds, gflop| Timing {
            steps,
            seconds,
            gflop,
        };
        let text = timing_table(&[timing(10, 0.1, 2.0), timing(50, 2.0, 0.0)], 40.0);
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(
            rows[0],
            "steps  median ms  real-time factor  GFLOP/s  of peak"
        );
        // 2 GFLOP in 0.1 s is 20 GFLOP/s, half of a 40 GFLOP/s peak.
        assert_eq!(
            rows[1],
            "   10      100.0             40.0x     20.0      50%"
        );
        assert_eq!(
            rows[2],
            "   50     2000.0              2.0x        -        -"
        );
    }

    #[test]
    fn a_variation_starts_from_its_motion_noised_to_the_strength() {
        use burn::nn::{Initializer, LinearConfig};
        let device = burn::tensor::Device::default();
        let shipped = RapidMotion::default_model(&device).unwrap();
        let mut meta = shipped.meta.clone();
        meta.config.network.prediction = super::super::Prediction::X0Skip;
        // A network that always outputs zero: through the skip its clean estimate is
        // sqrt(a) times its input, so the run only carries the noised start down the schedule.
        let mut net = shipped.net.clone();
        net.out = LinearConfig::new(meta.config.network.d_model, meta.config.gesture_dim)
            .with_initializer(Initializer::Zeros)
            .init(&device);
        let model = RapidMotion::from_parts(meta, net, device);
        let (dim, frames) = (model.meta.config.gesture_dim, model.meta.length);
        let c = synthetic_conditions(&model, frames, engine_core::acts::TeachingAct::Hint);
        let reference: Vec<f32> = (0..frames * dim)
            .map(|i| (i as f32 * 0.37).sin() + 0.5)
            .collect();
        let options = SampleOptions {
            guidance: 1.0,
            smoothing: 0.0,
            seam_blend: 0,
            ..SampleOptions::default()
        };
        let mean_gap = |rows: &[f32]| {
            rows.iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .sum::<f32>()
                / rows.len() as f32
        };
        let size = reference.iter().map(|v| v.abs()).sum::<f32>() / reference.len() as f32;
        let light = mean_gap(&model.vary(&c, None, &reference, 0.05, &options).unwrap());
        let heavy = mean_gap(&model.vary(&c, None, &reference, 1.0, &options).unwrap());
        assert!(
            light < 0.2 * size,
            "strength 0.05 ended {light} from the motion (size {size})"
        );
        assert!(
            heavy > 0.8 * size,
            "strength 1 ended {heavy} from the motion (size {size})"
        );
        // A motion of the wrong length and a strength outside (0, 1] are refused by name.
        let short = model
            .vary(&c, None, &reference[dim..], 0.5, &options)
            .unwrap_err();
        assert!(short.to_string().contains("motion to vary"), "{short}");
        for strength in [0.0, 1.5, f32::NAN] {
            let err = model
                .vary(&c, None, &reference, strength, &options)
                .unwrap_err();
            assert!(err.to_string().contains("strength"), "{err}");
        }
    }

    #[test]
    fn eta_draws_fresh_noise_from_the_seed_at_every_step() {
        let device = burn::tensor::Device::default();
        let model = RapidMotion::default_model(&device).unwrap();
        let c = synthetic_conditions(
            &model,
            model.meta.length,
            engine_core::acts::TeachingAct::Hint,
        );
        let run = |eta: f32, seed: u64| {
            let options = SampleOptions {
                eta,
                seed,
                ..SampleOptions::default()
            };
            model.generate(&c, None, &options).unwrap()
        };
        let mean_gap = |a: &[f32], b: &[f32]| {
            a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum::<f32>() / a.len() as f32
        };
        let stochastic = run(1.0, 5);
        assert_eq!(
            stochastic,
            run(1.0, 5),
            "the same seed gives the same motion"
        );
        assert!(stochastic.iter().all(|v| v.is_finite()));
        let deterministic = run(0.0, 5);
        assert!(
            mean_gap(&stochastic, &deterministic) > 1e-3,
            "eta 1 gave the deterministic sampler's motion"
        );
        // A small eta stays nearer the deterministic sampler than eta 1 does.
        assert!(
            mean_gap(&run(0.1, 5), &deterministic) < mean_gap(&stochastic, &deterministic),
            "eta 0.1 strayed further than eta 1"
        );
    }

    #[test]
    fn a_scale_trained_at_zero_is_not_switched_on_at_sampling() {
        let device = burn::tensor::Device::default();
        let mut model = RapidMotion::default_model(&device).unwrap();
        model.meta.lambda_c = 1.0;
        model.meta.lambda_f = 0.0;
        let asked = SampleOptions {
            lambda_c: Some(1.5),
            lambda_f: Some(1.5),
            ..SampleOptions::default()
        };
        assert_eq!(model.act_scales(&asked), (1.5, 0.0));
        let trained = SampleOptions {
            lambda_c: None,
            lambda_f: None,
            ..SampleOptions::default()
        };
        model.meta.lambda_f = 0.7;
        assert_eq!(model.act_scales(&trained), (1.0, 0.7));
        assert_eq!(model.act_scales(&asked), (1.5, 1.5));
    }

    #[test]
    fn inertialization_removes_the_seam_jump_and_fades_out() {
        // Two columns: a seed ramp, then generated frames offset by a jump of 5.
        let dim = 2;
        let mut rows = Vec::new();
        for f in 0..20 {
            let v = f as f32 * 0.1 + if f >= 6 { 5.0 } else { 0.0 };
            rows.extend([v, -v]);
        }
        let original = rows.clone();
        inertialize(&mut rows, dim, 6, 8);
        // The first generated frame continues the seed's slope exactly.
        assert!((rows[6 * dim] - 0.6).abs() < 1e-5, "{}", rows[6 * dim]);
        assert!((rows[6 * dim + 1] + 0.6).abs() < 1e-5);
        // After the blend, frames are untouched; the seed is never touched.
        assert_eq!(&rows[14 * dim..], &original[14 * dim..]);
        assert_eq!(&rows[..6 * dim], &original[..6 * dim]);
        // Steps through the blend stay far below the jump.
        let worst = (7..15)
            .map(|f| (rows[f * dim] - rows[(f - 1) * dim]).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1.2, "{worst}");
    }

    #[test]
    fn smoothing_keeps_constants_and_damps_alternation() {
        let dim = 1;
        let constant = vec![3.0f32; 30];
        assert!(
            smooth_range(&constant, dim, 1.5, 0, 30)
                .iter()
                .all(|v| (v - 3.0).abs() < 1e-5)
        );
        let zigzag: Vec<f32> = (0..30)
            .map(|f| if f % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let out = smooth_range(&zigzag, dim, 1.5, 0, 30);
        assert!(
            out[5..25].iter().all(|v| v.abs() < 0.05),
            "{:?}",
            &out[5..25]
        );
    }

    #[test]
    fn split_guidance_scales_the_slow_part_of_the_act_effect_and_keeps_the_jitter() {
        let dim = 2;
        let uncond = vec![0.5f32; 2 * 40];
        // Column 0: the act shifts the prediction by a constant; column 1: by an alternation.
        let cond: Vec<f32> = (0..40)
            .flat_map(|f| [1.5, if f % 2 == 0 { 1.5 } else { -0.5 }])
            .collect();
        let all = guide(&cond, &uncond, (3.0, 0.0), dim);
        let split = guide(&cond, &uncond, (3.0, 1.5), dim);
        for f in 5..35 {
            assert!((all[2 * f] - 3.5).abs() < 1e-5, "{}", all[2 * f]);
            assert!(
                (split[2 * f] - 3.5).abs() < 1e-4,
                "the slow shift is guided in full"
            );
            let amplified = (all[2 * f + 1] - 0.5).abs();
            assert!((amplified - 3.0).abs() < 1e-5, "{amplified}");
            let kept = split[2 * f + 1] - cond[2 * f + 1];
            assert!(
                kept.abs() < 0.05,
                "frame {f}: the alternation stays at scale 1 ({kept})"
            );
        }
    }
}
