//! DDPM training of the denoiser (paper 3.4.5): fixed-length windows with a seed prefix, the
//! reconstruction loss on the non-seed frames plus lambda_act times the auxiliary act loss,
//! AdamW with warm-up and cosine decay, EMA weights, a held-out validation loss, checkpoints
//! that resume bit for bit, and act dropout for classifier-free guidance. With a teacher
//! (`TrainConfig::teacher`) the same loop distils its guidance (`distill`).

use std::path::{Path, PathBuf};

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId};
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Tensor, activation};
use serde::{Deserialize, Serialize};

use super::DiffusionError;
use super::config::{ActHead, Conditioning, NetworkShape, SPEED_FLOOR, TrainConfig};
use super::distill::Teacher;
use super::file::{ModelMeta, RapidMotion, write_atomic};
use super::input::{
    DerivedColumns, HostBatch, condition_rows, raw_condition_rows, seed_channel, tensor2, tensor3,
    unconditioned_rows,
};
use super::model::{ActInput, Denoiser, DenoiserInput};
use super::schedule::{NoiseSchedule, Prediction, StepDraw};
use crate::corpus::{PackedCorpus, Window, WindowSampler};
use engine_core::rng::Rng;
use engine_perception::reasoning::ACTS;

/// One point of the training curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Optimiser step (1-based).
    pub step: usize,
    /// Training loss (reconstruction + lambda_act x act), mean since the last point.
    pub train: f32,
    /// Reconstruction part of it.
    pub reconstruction: f32,
    /// Auxiliary act cross-entropy.
    pub act: f32,
    /// Validation reconstruction loss of the EMA weights (measured at validation steps).
    pub validation: Option<f32>,
}

/// Progress of a run, reported after every step.
#[derive(Debug, Clone, Copy)]
pub struct TrainProgress {
    /// Steps done.
    pub step: usize,
    /// Steps in the run.
    pub steps: usize,
    /// Loss of this step.
    pub loss: f32,
    /// The latest validation loss.
    pub validation: Option<f32>,
}

/// Column statistics of the speech condition (with the columns `network` derives from it), so
/// that the network sees unit-scale inputs.
pub fn condition_statistics(corpus: &PackedCorpus, network: &NetworkShape) -> (Vec<f32>, Vec<f32>) {
    let r = &corpus.representation;
    let derived = DerivedColumns::of(network);
    let width = r.audio_dim() + r.text_dim() + derived.width();
    let mut sum = vec![0.0f64; width];
    let mut sq = vec![0.0f64; width];
    let mut n = 0.0f64;
    for clip in &corpus.clips {
        let rows = raw_condition_rows(&clip.audio, &clip.text, clip.frames, derived);
        for row in rows.chunks(width) {
            for (k, &v) in row.iter().enumerate() {
                sum[k] += v as f64;
                sq[k] += (v as f64).powi(2);
            }
            n += 1.0;
        }
    }
    let n = n.max(1.0);
    let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
    let std = sum
        .iter()
        .zip(&sq)
        .map(|(s, q)| {
            let m = s / n;
            ((q / n - m * m).max(0.0).sqrt() as f32).max(1e-3)
        })
        .collect();
    (mean, std)
}

pub(crate) fn assemble(
    windows: &[Window],
    meta: &ModelMeta,
    schedule: &NoiseSchedule,
    draw: StepDraw,
    rng: &mut Rng,
    act_dropout: f32,
) -> HostBatch {
    let dm = meta.config.gesture_dim;
    let frames = windows[0].gesture.len() / dm;
    let mut b = HostBatch {
        size: windows.len(),
        frames,
        motion: Vec::new(),
        seed: Vec::new(),
        condition: Vec::new(),
        steps: Vec::new(),
        act_clip: Vec::new(),
        act_frames: Vec::new(),
        keep: Vec::new(),
        target: Vec::new(),
        clean: Vec::new(),
    };
    for w in windows {
        let t = draw.draw(schedule, rng);
        let noise: Vec<f32> = (0..w.gesture.len()).map(|_| rng.normal() as f32).collect();
        b.motion.extend(schedule.add_noise(&w.gesture, &noise, t));
        b.target
            .extend(schedule.target(meta.config.network.prediction, &w.gesture, &noise, t));
        b.clean.extend_from_slice(&w.gesture);
        b.seed.extend(seed_channel(&w.gesture, dm, frames, w.seed));
        let keep = if rng.unit() < act_dropout as f64 {
            0.0
        } else {
            1.0
        };
        let rows = condition_rows(
            &w.audio,
            &w.text,
            frames,
            (&meta.condition_mean, &meta.condition_std),
            DerivedColumns::of(&meta.config.network),
        );
        if keep == 0.0 {
            b.condition
                .extend_from_slice(&unconditioned_rows(&rows, meta.config.network.guide_speech));
        } else {
            b.condition.extend(rows);
        }
        b.steps.push(t);
        b.act_clip.extend_from_slice(&w.act_clip);
        b.act_frames.extend_from_slice(&w.act_frames);
        b.keep.push(keep);
    }
    b
}

/// The losses of one batch: (total, reconstruction, act).
pub(crate) fn batch_loss(
    net: &Denoiser,
    batch: HostBatch,
    meta: &ModelMeta,
    config: &TrainConfig,
    schedule: &NoiseSchedule,
    device: &Device,
) -> (Tensor<1>, Tensor<1>, Tensor<1>) {
    let c = &meta.config;
    let (b, n, dm) = (batch.size, batch.frames, c.gesture_dim);
    let seed = meta.seed_frames.min(n - 1);
    let act = (c.network.conditioning != Conditioning::None).then(|| ActInput {
        clip: tensor2(batch.act_clip.clone(), [b, ACTS], device),
        frames: tensor3(batch.act_frames, [b, n, ACTS], device),
        keep: tensor2(batch.keep, [b, 1], device),
        lambda_c: config.lambda_c,
        lambda_f: config.lambda_f,
    });
    let motion = tensor3(batch.motion.clone(), [b, n, dm], device);
    let output = net.forward(DenoiserInput {
        motion: motion.clone(),
        seed: tensor3(batch.seed, [b, n, dm + 1], device),
        condition: tensor3(batch.condition, [b, n, c.condition_dim()], device),
        steps: batch.steps.clone(),
        act,
        seed_frames: seed,
    });
    let target = tensor3(batch.target, [b, n, dm], device);
    let live = |t: Tensor<3>| t.narrow(1, seed, n - seed);
    let mut error = live(output.prediction.clone()) - live(target);
    let scales: Option<Vec<f32>> = batch
        .steps
        .iter()
        .map(|&t| c.network.prediction.x0_error_scale(schedule.level(t)))
        .collect();
    if let Some(scales) = scales {
        error = error * tensor3(scales, [b, 1, 1], device);
    }
    let reconstruction = error.powf_scalar(2.0).mean();
    let mut total = reconstruction.clone();
    let velocity_loss = config.velocity_weight > 0.0 && n - seed > 1;
    let speed_loss = config.speed_weight > 0.0 && n - seed > 1;
    let motion_head = c.network.act_head == ActHead::Motion;
    let x0 = (velocity_loss || speed_loss || motion_head).then(|| {
        clean_motion_estimate(
            motion,
            output.prediction.clone(),
            &batch.steps,
            c.network.prediction,
            schedule,
        )
    });
    let velocity = |t: Tensor<3>| {
        let t = live(t);
        let m = t.dims()[1];
        t.clone().narrow(1, 1, m - 1) - t.narrow(1, 0, m - 1)
    };
    // The clean motion goes to the device only for a loss that reads it.
    let clean = (velocity_loss || speed_loss).then(|| tensor3(batch.clean, [b, n, dm], device));
    if let (Some(x0), Some(clean)) = (x0.as_ref(), clean) {
        if velocity_loss {
            let v_error = (velocity(x0.clone()) - velocity(clean.clone()))
                .powf_scalar(2.0)
                .mean();
            total = total + v_error.mul_scalar(config.velocity_weight);
        }
        if speed_loss {
            let speed =
                |t: Tensor<3>| (velocity(t).powf_scalar(2.0).sum_dim(2) + SPEED_FLOOR).sqrt();
            let s_error = (speed(x0.clone()) - speed(clean)).powf_scalar(2.0).mean();
            total = total + s_error.mul_scalar(config.speed_weight);
        }
    }
    let logits = match c.network.act_head {
        ActHead::Latent => output.act_logits,
        ActHead::Motion => x0.and_then(|x0| net.motion_act_logits(x0, seed)),
    };
    let act_loss = match logits {
        Some(logits) => {
            let targets = tensor2(batch.act_clip, [b, ACTS], device);
            let ce = (activation::log_softmax(logits, 1) * targets)
                .sum_dim(1)
                .mean()
                .neg();
            total = total + ce.clone().mul_scalar(config.lambda_act);
            ce
        }
        None => Tensor::<1>::zeros([1], device),
    };
    (total, reconstruction, act_loss)
}

/// The clean motion implied by a prediction at each sample's noise level.
fn clean_motion_estimate(
    noisy: Tensor<3>,
    prediction: Tensor<3>,
    steps: &[usize],
    kind: Prediction,
    schedule: &NoiseSchedule,
) -> Tensor<3> {
    let device = noisy.device();
    let b = steps.len();
    let levels: Vec<f32> = steps.iter().map(|&t| schedule.level(t) as f32).collect();
    let sa = tensor3(
        levels.iter().map(|a| a.sqrt()).collect(),
        [b, 1, 1],
        &device,
    );
    let sn = tensor3(
        levels.iter().map(|a| (1.0 - a).sqrt()).collect(),
        [b, 1, 1],
        &device,
    );
    match kind {
        Prediction::X0 => prediction,
        Prediction::Epsilon => (noisy - prediction * sn) / sa.clamp_min(0.05),
        Prediction::V => noisy * sa - prediction * sn,
        Prediction::X0Skip => noisy * sa + prediction * sn,
    }
}

pub(crate) fn scalar(t: Tensor<1>) -> f32 {
    t.into_data()
        .try_to_vec::<f32>()
        .ok()
        .and_then(|v| v.first().copied())
        .unwrap_or(f32::NAN)
}

/// Collects the parameter tensors of a module by id.
struct Collect(Vec<(ParamId, Tensor<1>)>);

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let flat = param.val().detach();
        let len = flat.shape().num_elements();
        self.0.push((param.id, flat.reshape([len])));
    }
}

/// Moves every parameter of the EMA module towards the live one.
struct EmaUpdate {
    live: std::collections::HashMap<ParamId, Tensor<1>>,
    decay: f32,
}

impl ModuleMapper for EmaUpdate {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(live) = self.live.remove(&param.id) else {
            return param;
        };
        let decay = self.decay;
        param.map(|ema| {
            let shape = ema.shape();
            ema.mul_scalar(decay) + live.reshape(shape).mul_scalar(1.0 - decay)
        })
    }
}

/// Pairs the parameters of two modules of the same structure by visiting order.
fn paired(live: &Denoiser, ema: &Denoiser) -> std::collections::HashMap<ParamId, Tensor<1>> {
    let mut l = Collect(Vec::new());
    live.visit(&mut l);
    let mut e = Collect(Vec::new());
    ema.visit(&mut e);
    e.0.into_iter()
        .zip(l.0)
        .map(|((id, _), (_, t))| (id, t))
        .collect()
}

/// Learning rate at a step: linear warm-up, then cosine decay to a tenth.
pub fn learning_rate(config: &TrainConfig, step: usize) -> f64 {
    let peak = config.learning_rate;
    if step < config.warmup {
        return peak * (step + 1) as f64 / config.warmup as f64;
    }
    let span = (config.steps - config.warmup.min(config.steps)).max(1) as f64;
    let done = ((step - config.warmup) as f64 / span).min(1.0);
    peak * (0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * done).cos()))
}

/// The saved state of an unfinished run, beside the model file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RunState {
    pub(crate) step: usize,
    config: TrainConfig,
    pub(crate) curve: Vec<CurvePoint>,
}

/// Where a model's checkpoint lives: `MODEL.ckpt/`.
pub fn checkpoint_dir(model: &Path) -> PathBuf {
    let mut name = model.as_os_str().to_owned();
    name.push(".ckpt");
    PathBuf::from(name)
}

/// The result of a run.
#[derive(Debug)]
pub struct TrainOutcome {
    /// The trained model (EMA weights).
    pub model: RapidMotion,
    /// Loss curve.
    pub curve: Vec<CurvePoint>,
    /// Steps run by this call (less than the total when resumed).
    pub steps_run: usize,
    /// The snapshots this call wrote ([`RunControl::snapshot_every`]), in step order.
    pub snapshots: Vec<PathBuf>,
}

/// Splits a corpus into (training, held-out) clips: a corpus with a split table trains on
/// its train clips and validates on its dev clips (test stays untouched); otherwise every
/// `every`-th clip is held out, and a corpus too small to spare one validates on its
/// training clips. Evaluation without a split uses the same division, so it never generates
/// for clips the model was trained on.
pub fn hold_out(corpus: &PackedCorpus, every: usize) -> (PackedCorpus, PackedCorpus) {
    if corpus.has_splits() {
        let dev = corpus.only(crate::corpus::Split::Dev);
        if !dev.clips.is_empty() {
            return (corpus.only(crate::corpus::Split::Train), dev);
        }
    }
    let empty = || PackedCorpus {
        representation: corpus.representation.clone(),
        skeleton_bvh: corpus.skeleton_bvh.clone(),
        gesture_mean: corpus.gesture_mean.clone(),
        gesture_std: corpus.gesture_std.clone(),
        clips: Vec::new(),
    };
    let (mut train, mut valid) = (empty(), empty());
    for (i, clip) in corpus.clips.iter().enumerate() {
        if corpus.clips.len() >= every && i % every == every - 1 {
            valid.clips.push(clip.clone());
        } else {
            train.clips.push(clip.clone());
        }
    }
    if valid.clips.is_empty() {
        valid.clips = train.clips.clone();
    }
    (train, valid)
}

/// The run state of the checkpoint in `ckpt`, if it was made with `config`.
pub(crate) fn resumable_state(
    ckpt: &Path,
    config: &TrainConfig,
) -> Result<RunState, DiffusionError> {
    let state: RunState = read_json(&ckpt.join("state.json"))?;
    if state.config != *config {
        return Err(DiffusionError::Mismatch {
            file: ckpt.display().to_string(),
            message: format!(
                "the checkpoint was made with another config ({})",
                config_difference(&state.config, config)
            ),
        });
    }
    Ok(state)
}

/// The fixed held-out windows of a run's validation loss.
pub(crate) fn validation_windows(sampler: &WindowSampler<'_>, config: &TrainConfig) -> Vec<Window> {
    let mut rng = Rng::new(config.seed ^ 0x005E_ED0F_7A11);
    (0..config.validation_windows.max(1))
        .map(|_| sampler.draw(&mut rng))
        .collect()
}

/// The EMA weights after optimiser step `step` of the live network `net`.
pub(crate) fn ema_step(
    net: &Denoiser,
    ema: Denoiser,
    config: &TrainConfig,
    step: usize,
) -> Denoiser {
    let decay = config
        .ema_decay
        .min((1.0 + step as f32) / (10.0 + step as f32));
    // The live weights are read through `valid()`: taken from the autodiff module itself,
    // the EMA tensors stayed on the autodiff device and every step slowed the next.
    let live = paired(&net.valid(), &ema);
    ema.map(&mut EmaUpdate { live, decay })
}

/// AdamW with the config's weight decay and gradient-norm clip.
pub(crate) fn new_optimizer(config: &TrainConfig) -> burn::optim::ModuleOptimizer {
    AdamWConfig::new()
        .with_weight_decay(config.weight_decay)
        .with_grad_clipping((config.grad_clip > 0.0).then_some(
            burn::grad_clipping::GradientClippingConfig::Norm(config.grad_clip),
        ))
        .init()
}

/// The optimiser state saved in a checkpoint file, the file named in the error.
pub(crate) fn load_optimizer(
    optimizer: burn::optim::ModuleOptimizer,
    path: &Path,
) -> Result<burn::optim::ModuleOptimizer, DiffusionError> {
    let err = |message: String| DiffusionError::Checkpoint {
        file: path.display().to_string(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    optimizer
        .from_bytes(burn::tensor::Bytes::from_bytes_vec(bytes))
        .map_err(|e| err(format!("{e:?}")))
}

/// The training batch of one step, from that step's own generator: windows drawn at random, or
/// cycling through the acts when the config balances them, noised at levels drawn as the config
/// says.
pub(crate) fn training_batch(
    sampler: &WindowSampler<'_>,
    meta: &ModelMeta,
    schedule: &NoiseSchedule,
    config: &TrainConfig,
    step: usize,
) -> HostBatch {
    let mut rng = Rng::new(config.seed ^ (step as u64 + 1).wrapping_mul(0x9E37_79B9));
    let windows: Vec<Window> = (0..config.batch)
        .map(|i| {
            if config.balance_acts {
                sampler.draw_with_act(&mut rng, (step * config.batch + i) % ACTS, 64)
            } else {
                sampler.draw(&mut rng)
            }
        })
        .collect();
    let draw = config.step_draw;
    assemble(&windows, meta, schedule, draw, &mut rng, config.act_dropout)
}

/// The network a run starts from (seeded, or a distillation's teacher's weights) and the
/// teacher, if any.
pub(crate) fn initial_network(
    config: &TrainConfig,
    meta: &ModelMeta,
    device: &Device,
    train_device: &Device,
) -> Result<(Denoiser, Option<Teacher>), DiffusionError> {
    let net = Denoiser::seeded(&meta.config, config.seed, train_device)?;
    if !config.is_distillation() {
        return Ok((net, None));
    }
    let teacher = Teacher::load(config, meta, device)?;
    // The student starts from the teacher's weights.
    let net = super::file::load_weights(net, Path::new(&config.teacher))?;
    Ok((net, Some(teacher)))
}

/// How one call of [`train`] runs, beside what it trains (the config).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunControl {
    /// Continue from the checkpoint beside the model file; a checkpoint made with another
    /// config is refused.
    pub resume: bool,
    /// End the call after this many steps, leaving a checkpoint to resume from.
    pub stop_after: Option<usize>,
    /// Which implementation runs the steps.
    pub path: TrainPath,
    /// Also write the EMA model every this many steps of the whole run ([`snapshot_path`]),
    /// so that a long run can be evaluated at points along it while it trains. It is not kept
    /// in the checkpoint: a resumed call writes snapshots only if it is given again.
    pub snapshot_every: Option<usize>,
}

impl RunControl {
    /// Whether a snapshot is written once `step` steps are done.
    pub fn snapshot_due(&self, step: usize) -> bool {
        self.snapshot_every
            .is_some_and(|every| every > 0 && step.is_multiple_of(every))
    }
}

/// Where the snapshot of a run writing `model` after `step` steps goes: `MODEL.stepN.safetensors`
/// beside it (`long.safetensors` gives `long.step2000.safetensors`).
pub fn snapshot_path(model: &Path, step: usize) -> PathBuf {
    let mut name = model.file_stem().unwrap_or_default().to_owned();
    name.push(format!(".step{step}"));
    if let Some(extension) = model.extension() {
        name.push(".");
        name.push(extension);
    }
    model.with_file_name(name)
}

/// Which implementation runs a training step: the same network, losses and AdamW either way
/// (tests hold the two within float rounding), with checkpoints either can resume.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TrainPath {
    /// The CPU kernel (`backprop`): the hand-written backward pass on faer products, the
    /// batch split across the cores.
    #[default]
    Kernel,
    /// burn's autodiff on the engine's device (the `cuda` or `wgpu` backends when built in).
    Burn,
}

impl TrainPath {
    /// Parses `kernel` or `burn`.
    pub fn parse(text: &str) -> Option<TrainPath> {
        match text {
            "kernel" => Some(TrainPath::Kernel),
            "burn" => Some(TrainPath::Burn),
            _ => None,
        }
    }
}

/// What one training step reports.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepLosses {
    pub(crate) total: f32,
    pub(crate) reconstruction: f32,
    pub(crate) act: f32,
}

/// One implementation of a run's state and step (burn's autodiff or the CPU kernel), behind
/// the loop both share.
pub(crate) trait Stepper {
    /// Optimiser step `step` (0-based) on a batch, then the EMA update.
    fn step(&mut self, run: &Run<'_>, batch: HostBatch, step: usize) -> StepLosses;
    /// The validation loss of the EMA weights on fixed windows.
    fn validation(&self, windows: &[Window], run: &Run<'_>) -> f32;
    /// Writes the checkpoint after `step` steps.
    fn checkpoint(
        &self,
        run: &Run<'_>,
        step: usize,
        curve: &[CurvePoint],
    ) -> Result<(), DiffusionError>;
    /// The model of the EMA weights as they stand.
    fn ema_model(&self, run: &Run<'_>) -> RapidMotion;
}

/// What a run fixes before its first step.
pub(crate) struct Run<'a> {
    pub(crate) config: &'a TrainConfig,
    pub(crate) meta: ModelMeta,
    pub(crate) schedule: NoiseSchedule,
    pub(crate) device: Device,
    pub(crate) ckpt: PathBuf,
}

/// burn's autodiff: the live network on the autodiff device, its EMA twin and burn's AdamW.
pub(crate) struct BurnStepper {
    net: Denoiser,
    ema: Denoiser,
    optimizer: burn::optim::ModuleOptimizer,
    train_device: Device,
}

impl BurnStepper {
    /// A fresh run from `net`, or the checkpoint's state when resuming.
    pub(crate) fn start(
        net: Denoiser,
        run: &Run<'_>,
        resume: bool,
    ) -> Result<(BurnStepper, Option<RunState>), DiffusionError> {
        let mut stepper = BurnStepper {
            ema: net.valid(),
            net,
            optimizer: new_optimizer(run.config),
            train_device: run.device.clone().autodiff(),
        };
        if !resume {
            return Ok((stepper, None));
        }
        let state = resumable_state(&run.ckpt, run.config)?;
        stepper.net = super::file::load_burnpack(stepper.net, &run.ckpt.join("live.bpk"))?;
        stepper.ema = super::file::load_weights(stepper.ema, &run.ckpt.join("ema.safetensors"))?;
        stepper.optimizer = load_optimizer(stepper.optimizer, &run.ckpt.join("optimizer.bin"))?;
        Ok((stepper, Some(state)))
    }
}

impl Stepper for BurnStepper {
    fn step(&mut self, run: &Run<'_>, batch: HostBatch, step: usize) -> StepLosses {
        let (loss, rec, act) = batch_loss(
            &self.net,
            batch,
            &run.meta,
            run.config,
            &run.schedule,
            &self.train_device,
        );
        let grads = GradientsParams::from_grads(loss.backward(), &self.net);
        let total = scalar(loss);
        let net = self.net.clone();
        self.net = self
            .optimizer
            .step(learning_rate(run.config, step), net, grads);
        self.ema = ema_step(&self.net, self.ema.clone(), run.config, step);
        StepLosses {
            total,
            reconstruction: scalar(rec),
            act: scalar(act),
        }
    }

    fn validation(&self, windows: &[Window], run: &Run<'_>) -> f32 {
        validation_loss(
            &self.ema,
            windows,
            &run.meta,
            run.config,
            &run.schedule,
            &run.device,
        )
    }

    fn checkpoint(
        &self,
        run: &Run<'_>,
        step: usize,
        curve: &[CurvePoint],
    ) -> Result<(), DiffusionError> {
        let live = super::file::burnpack_bytes(&self.net, &run.ckpt.join("live.bpk"))?;
        let ema = super::file::weights_bytes(&self.ema, Default::default())?;
        let optimizer = self
            .optimizer
            .into_bytes()
            .map_err(|e| DiffusionError::Checkpoint {
                file: run.ckpt.join("optimizer.bin").display().to_string(),
                message: format!("{e:?}"),
            })?;
        write_checkpoint(run, &live, &ema, &optimizer, step, curve)
    }

    fn ema_model(&self, run: &Run<'_>) -> RapidMotion {
        RapidMotion::from_parts(
            run.meta.clone(),
            self.ema.valid().to_device(&run.device),
            run.device.clone(),
        )
    }
}

/// The reconstruction loss of fixed held-out windows at fixed noise.
fn validation_loss(
    net: &Denoiser,
    windows: &[Window],
    meta: &ModelMeta,
    config: &TrainConfig,
    schedule: &NoiseSchedule,
    device: &Device,
) -> f32 {
    let net = net.valid();
    let mut rng = Rng::new(config.seed ^ 0xFA11_DA7A);
    let mut total = 0.0;
    let mut batches = 0;
    for chunk in windows.chunks(config.batch.max(1)) {
        let batch = assemble(chunk, meta, schedule, StepDraw::Uniform, &mut rng, 0.0);
        let (_, rec, _) = batch_loss(&net, batch, meta, config, schedule, device);
        total += scalar(rec);
        batches += 1;
    }
    total / batches.max(1) as f32
}

/// Writes a checkpoint: the live network (burnpack), the EMA weights (safetensors), the
/// optimiser state (burn's AdamW record) and the run state, each file replaced atomically.
pub(crate) fn write_checkpoint(
    run: &Run<'_>,
    live: &[u8],
    ema: &[u8],
    optimizer: &[u8],
    step: usize,
    curve: &[CurvePoint],
) -> Result<(), DiffusionError> {
    let dir = &run.ckpt;
    let err = |file: &Path, message: String| DiffusionError::Checkpoint {
        file: file.display().to_string(),
        message,
    };
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e.to_string()))?;
    write_atomic(&dir.join("live.bpk"), live)?;
    write_atomic(&dir.join("ema.safetensors"), ema)?;
    write_atomic(&dir.join("optimizer.bin"), optimizer)?;
    let state = RunState {
        step,
        config: run.config.clone(),
        curve: curve.to_vec(),
    };
    let json = serde_json::to_vec_pretty(&state).map_err(|e| err(dir, e.to_string()))?;
    write_atomic(&dir.join("state.json"), &json)
}

fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, DiffusionError> {
    let err = |message: String| DiffusionError::Checkpoint {
        file: path.display().to_string(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| err(e.to_string()))
}

/// The fields on which two configs differ, as `name: a -> b`.
fn config_difference(a: &TrainConfig, b: &TrainConfig) -> String {
    super::file::field_differences(a, b)
        .iter()
        .map(|(k, a, b)| format!("{k}: {a} -> {b}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::diffusion::NetworkShape;
    use crate::diffusion::run::train;

    pub(crate) use crate::diffusion::testing::{tiny_config, toy_corpus};

    fn device() -> Device {
        Device::flex()
    }

    pub(crate) fn first_batch(
        corpus: &PackedCorpus,
        config: &TrainConfig,
        meta: &ModelMeta,
    ) -> HostBatch {
        let sampler = WindowSampler::new(corpus, config.length, config.seed_frames, 3).unwrap();
        let mut rng = Rng::new(11);
        let windows: Vec<Window> = (0..4).map(|_| sampler.draw(&mut rng)).collect();
        let schedule = NoiseSchedule::cosine(meta.config.network.diffusion_steps);
        assemble(&windows, meta, &schedule, StepDraw::Uniform, &mut rng, 0.0)
    }

    pub(crate) fn meta_for(corpus: &PackedCorpus, config: &TrainConfig) -> ModelMeta {
        let (m, s) = condition_statistics(corpus, &config.network);
        ModelMeta::new(config, corpus, m, s)
    }

    #[test]
    fn an_input_skip_starts_closed_and_opens_under_training() {
        let corpus = toy_corpus(4, 40);
        let mut config = tiny_config(Conditioning::Additive);
        let meta = meta_for(&corpus, &config);
        config.network.input_skip = true;
        let skip_meta = meta_for(&corpus, &config);
        let dev = device();
        let plain = Denoiser::seeded(&meta.config, 5, &dev).unwrap();
        let skipped = Denoiser::seeded(&skip_meta.config, 5, &dev).unwrap();
        let schedule = NoiseSchedule::cosine(100);
        let batch = first_batch(&corpus, &config, &meta);
        let loss = |net: &Denoiser, m: &ModelMeta| {
            let (_, reconstruction, _) =
                batch_loss(net, batch.clone(), m, &config, &schedule, &dev);
            scalar(reconstruction)
        };
        // Closed, the skip changes nothing: the other weights are those of the plain network.
        assert_eq!(loss(&plain, &meta), loss(&skipped, &skip_meta));
        // The loss pulls the gains open: the noisy motion predicts the clean motion.
        let dev = dev.autodiff();
        let net = Denoiser::seeded(&skip_meta.config, 5, &dev).unwrap();
        let (total, _, _) = batch_loss(&net, batch.clone(), &skip_meta, &config, &schedule, &dev);
        let grads = total.backward();
        let skip = net.input_skip.as_ref().unwrap();
        let g: Vec<f32> = skip
            .weight
            .val()
            .grad(&grads)
            .unwrap()
            .into_data()
            .try_to_vec()
            .unwrap();
        assert!(
            g.iter().any(|v| *v != 0.0),
            "no gradient reaches the closed skip"
        );
    }

    #[test]
    fn every_parameter_receives_a_gradient_in_every_mode() {
        let corpus = toy_corpus(4, 40);
        for (mode, head, input_skip, speech_window) in [
            (Conditioning::None, ActHead::Latent, false, 0),
            (Conditioning::Film, ActHead::Latent, false, 0),
            (Conditioning::Additive, ActHead::Latent, false, 0),
            (Conditioning::Additive, ActHead::Motion, false, 0),
            (Conditioning::Additive, ActHead::Latent, true, 0),
            (Conditioning::Additive, ActHead::Latent, false, 3),
        ] {
            let mut config = TrainConfig {
                lambda_act: 1.0,
                ..tiny_config(mode)
            };
            config.network.act_head = head;
            config.network.input_skip = input_skip;
            config.network.speech_window = speech_window;
            let meta = meta_for(&corpus, &config);
            let dev = device().autodiff();
            let net = Denoiser::seeded(&meta.config, 5, &dev).unwrap();
            let schedule = NoiseSchedule::cosine(100);
            let batch = first_batch(&corpus, &config, &meta);
            let (loss, _, _) = batch_loss(&net, batch, &meta, &config, &schedule, &dev);
            let grads = loss.backward();
            let mut params = Collect(Vec::new());
            net.visit(&mut params);
            struct Grads<'a>(&'a burn::tensor::Gradients, Vec<String>, usize);
            impl ModuleVisitor for Grads<'_> {
                fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                    self.2 += 1;
                    match param.val().grad(self.0) {
                        Some(g) => {
                            let g: Vec<f32> = g.into_data().try_to_vec().unwrap();
                            if g.iter().all(|v| *v == 0.0) || g.iter().any(|v| !v.is_finite()) {
                                self.1.push(format!("{:?} (zero or non-finite)", param.id));
                            }
                        }
                        None => self.1.push(format!("{:?} (none)", param.id)),
                    }
                }
            }
            let mut check = Grads(&grads, Vec::new(), 0);
            net.visit(&mut check);
            assert!(check.2 > 20, "{mode:?}: only {} parameters", check.2);
            assert!(
                check.1.is_empty(),
                "{mode:?}: no gradient for {:?}",
                check.1
            );
        }
    }

    #[test]
    fn only_a_motion_reading_act_head_sends_the_act_loss_through_the_motion() {
        let corpus = toy_corpus(4, 40);
        let schedule = NoiseSchedule::cosine(100);
        for head in [ActHead::Latent, ActHead::Motion] {
            let mut config = TrainConfig {
                lambda_act: 1.0,
                ..tiny_config(Conditioning::Additive)
            };
            config.network.act_head = head;
            config.network.prediction = Prediction::X0;
            let meta = meta_for(&corpus, &config);
            let dev = device().autodiff();
            let net = Denoiser::seeded(&meta.config, 5, &dev).unwrap();
            let batch = first_batch(&corpus, &config, &meta);
            let (_, _, act) = batch_loss(&net, batch, &meta, &config, &schedule, &dev);
            assert!(scalar(act.clone()) > 0.0, "{head:?}: no act loss");
            let grads = act.backward();
            let out_grad: Option<Vec<f32>> = net
                .out
                .weight
                .val()
                .grad(&grads)
                .map(|g| g.into_data().try_to_vec().unwrap());
            let moves_output = out_grad.is_some_and(|g| g.iter().any(|v| *v != 0.0));
            assert_eq!(
                moves_output,
                head == ActHead::Motion,
                "{head:?}: the act loss reaches the output layer: {moves_output}"
            );
        }
    }

    #[test]
    fn the_additive_model_with_zero_scales_equals_the_model_without_act_inputs() {
        let corpus = toy_corpus(4, 40);
        let config = tiny_config(Conditioning::Additive);
        let meta = meta_for(&corpus, &config);
        let dev = device();
        let net = Denoiser::seeded(&meta.config, 9, &dev).unwrap();
        let batch = first_batch(&corpus, &config, &meta);
        let (b, n, dm) = (batch.size, batch.frames, meta.config.gesture_dim);
        let run = |act: Option<ActInput>| -> Vec<f32> {
            net.forward(DenoiserInput {
                motion: tensor3(batch.motion.clone(), [b, n, dm], &dev),
                seed: tensor3(batch.seed.clone(), [b, n, dm + 1], &dev),
                condition: tensor3(batch.condition.clone(), [b, n, 7], &dev),
                steps: batch.steps.clone(),
                act,
                seed_frames: 4,
            })
            .prediction
            .into_data()
            .try_to_vec()
            .unwrap()
        };
        let act = |lc: f32, lf: f32| ActInput {
            clip: tensor2(batch.act_clip.clone(), [b, ACTS], &dev),
            frames: tensor3(batch.act_frames.clone(), [b, n, ACTS], &dev),
            keep: tensor2(vec![1.0; b], [b, 1], &dev),
            lambda_c: lc,
            lambda_f: lf,
        };
        let without = run(None);
        let zero = run(Some(act(0.0, 0.0)));
        let on = run(Some(act(1.0, 1.0)));
        assert_eq!(without.len(), b * n * dm);
        let worst = |a: &[f32], b: &[f32]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f32::max)
        };
        assert!(worst(&without, &zero) < 1e-6, "{}", worst(&without, &zero));
        // The act path does change the output when its scales are on.
        assert!(worst(&without, &on) > 1e-3, "{}", worst(&without, &on));
    }

    #[test]
    fn a_small_model_overfits_four_clips() {
        // The classic sanity check: one fixed batch (four clips, fixed noise and steps) is
        // fitted until the loss falls below 1% of its start.
        let corpus = toy_corpus(4, 24);
        let config = TrainConfig {
            network: NetworkShape {
                d_model: 64,
                ff: 128,
                ..NetworkShape::default()
            },
            learning_rate: 3e-3,
            warmup: 10,
            steps: 400,
            lambda_act: 0.0,
            ..tiny_config(Conditioning::Additive)
        };
        let meta = meta_for(&corpus, &config);
        let dev = device().autodiff();
        let mut net = Denoiser::seeded(&meta.config, 2, &dev).unwrap();
        let schedule = NoiseSchedule::cosine(100);
        let sampler = WindowSampler::new(&corpus, config.length, config.seed_frames, 3).unwrap();
        let windows: Vec<Window> = (0..4).map(|c| sampler.window(c, 0)).collect();
        let mut optimizer = AdamWConfig::new().with_weight_decay(0.0).init();
        let mut first = None;
        let mut last = f32::MAX;
        for step in 0..config.steps {
            let mut rng = Rng::new(77);
            let batch = assemble(&windows, &meta, &schedule, StepDraw::Uniform, &mut rng, 0.0);
            let (loss, _, _) = batch_loss(&net, batch, &meta, &config, &schedule, &dev);
            let value = scalar(loss.clone());
            first.get_or_insert(value);
            last = value;
            if value < first.unwrap() * 0.005 {
                break;
            }
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optimizer.step(learning_rate(&config, step), net, grads);
        }
        let first = first.unwrap();
        assert!(last < 0.01 * first, "loss {first} -> {last}");
    }

    #[test]
    fn a_snapshot_keeps_the_model_name_and_its_extension() {
        let at = |model: &str| snapshot_path(Path::new(model), 2000);
        assert_eq!(
            at("runs/long.safetensors"),
            Path::new("runs/long.step2000.safetensors")
        );
        assert_eq!(
            at("v1.2.safetensors"),
            Path::new("v1.2.step2000.safetensors")
        );
        assert_eq!(at("runs/model"), Path::new("runs/model.step2000"));
    }

    #[test]
    fn a_resumed_run_ends_where_the_uninterrupted_one_does() {
        let corpus = toy_corpus(8, 40);
        let config = tiny_config(Conditioning::Additive);
        let dir = tempfile::tempdir().unwrap();
        let straight = dir.path().join("straight.safetensors");
        let split = dir.path().join("split.safetensors");
        let dev = device();
        // A snapshot after every step, so that one written only at checkpoints (every 3 steps
        // here) would be missed.
        let snapshots = RunControl {
            snapshot_every: Some(1),
            ..RunControl::default()
        };
        let a = train(&corpus, &config, &straight, snapshots, &dev, &mut |_| {}).unwrap();
        let written: Vec<PathBuf> = (1..=6).map(|n| snapshot_path(&straight, n)).collect();
        assert_eq!(a.snapshots, written);
        assert!(written.iter().all(|p| p.exists()));
        let part = RunControl {
            stop_after: Some(3),
            ..RunControl::default()
        };
        let part = train(&corpus, &config, &split, part, &dev, &mut |_| {}).unwrap();
        assert_eq!(part.steps_run, 3);
        let weights = |path: &Path| -> Vec<f32> {
            let model = RapidMotion::load(path, &dev).unwrap();
            let mut c = Collect(Vec::new());
            model.net.visit(&mut c);
            c.0.into_iter()
                .flat_map(|(_, t)| t.into_data().try_to_vec::<f32>().unwrap())
                .collect()
        };
        // The straight run's snapshot after 3 steps is the model a run stopped there wrote.
        let snapshot = snapshot_path(&straight, 3);
        assert_eq!(snapshot, dir.path().join("straight.step3.safetensors"));
        assert_eq!(weights(&snapshot), weights(&split));
        assert_eq!(
            weights(&snapshot_path(&straight, 6)),
            weights(&straight),
            "the last snapshot is the final model"
        );
        let resume = RunControl {
            resume: true,
            ..RunControl::default()
        };
        let b = train(&corpus, &config, &split, resume, &dev, &mut |_| {}).unwrap();
        assert_eq!(b.steps_run, 3);
        let la: Vec<f32> = a.curve.iter().map(|p| p.train).collect();
        let lb: Vec<f32> = b.curve.iter().map(|p| p.train).collect();
        assert_eq!(la.len(), 2);
        assert_eq!(la, lb, "loss curves");
        let (wa, wb) = (weights(&straight), weights(&split));
        assert_eq!(wa.len(), wb.len());
        let worst = wa
            .iter()
            .zip(&wb)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1e-6, "EMA weights differ by {worst}");
        // A checkpoint made with another config is refused, naming the field.
        let mut other = config.clone();
        other.network.layers = 3;
        let err = train(&corpus, &other, &split, resume, &dev, &mut |_| {}).unwrap_err();
        assert!(err.to_string().contains("layers: 2 -> 3"), "{err}");
    }

    /// Mean squared difference over the frames after the seed.
    fn live_mse(a: &[f32], b: &[f32], batch: &HostBatch, seed: usize, dm: usize) -> f32 {
        let per = batch.frames * dm;
        let mut sum = 0.0;
        let mut count = 0;
        for k in 0..a.len() {
            if (k % per) / dm >= seed {
                sum += (a[k] - b[k]).powi(2);
                count += 1;
            }
        }
        sum / count as f32
    }

    #[test]
    fn a_student_learns_its_teachers_guided_prediction_in_one_call() {
        let corpus = toy_corpus(8, 40);
        let dir = tempfile::tempdir().unwrap();
        let device = Device::flex();
        let teacher_config = TrainConfig {
            steps: 60,
            act_dropout: 0.3,
            learning_rate: 3e-3,
            ..tiny_config(Conditioning::Additive)
        };
        let run = |config: &TrainConfig, file: &Path| {
            train(
                &corpus,
                config,
                file,
                RunControl::default(),
                &device,
                &mut |_| {},
            )
        };
        let teacher_file = dir.path().join("teacher.safetensors");
        let teacher = run(&teacher_config, &teacher_file).unwrap().model;
        let config = TrainConfig {
            teacher: teacher_file.display().to_string(),
            teacher_guidance: 3.0,
            steps: 150,
            act_dropout: 0.0,
            learning_rate: 1e-3,
            ..teacher_config.clone()
        };
        let student_file = dir.path().join("student.safetensors");
        let student = run(&config, &student_file).unwrap().model;
        assert!(student.meta.training.is_distillation());
        // Fresh windows: the teacher's guided targets, its own one-call prediction, the
        // student's one-call prediction.
        let guide = Teacher::load(&config, &student.meta, &device).unwrap();
        let sampler = WindowSampler::new(&corpus, config.length, config.seed_frames, 9).unwrap();
        let mut rng = Rng::new(123);
        let windows: Vec<_> = (0..8).map(|_| sampler.draw(&mut rng)).collect();
        let schedule = NoiseSchedule::cosine(config.network.diffusion_steps);
        let batch = assemble(
            &windows,
            &student.meta,
            &schedule,
            StepDraw::Uniform,
            &mut rng,
            0.0,
        );
        let target = guide.guided_target(&batch, &student.meta, &device);
        let one_call = |net: &Denoiser| -> Vec<f32> {
            let only = Teacher {
                net: net.clone(),
                guidance: 1.0,
                lambda_c: config.lambda_c,
                lambda_f: config.lambda_f,
            };
            only.guided_target(&batch, &student.meta, &device)
        };
        let (seed, dm) = (config.seed_frames, student.meta.config.gesture_dim);
        let before = live_mse(&one_call(&teacher.net), &target, &batch, seed, dm);
        let after = live_mse(&one_call(&student.net), &target, &batch, seed, dm);
        assert!(
            after < 0.5 * before,
            "distance to the guided prediction: teacher's one call {before:.5}, student's {after:.5}"
        );
        // A teacher of another corpus is refused, naming the teacher's file.
        let mut shifted = toy_corpus(8, 40);
        shifted.gesture_std = vec![0.5; shifted.gesture_std.len()];
        let err = train(
            &shifted,
            &config,
            &dir.path().join("x.safetensors"),
            RunControl::default(),
            &device,
            &mut |_| {},
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("teacher.safetensors") && err.contains("another corpus"),
            "{err}"
        );
    }
    /// With `guide_speech`, a window whose act is dropped also loses its speech (condition
    /// rows at the corpus mean, zero once normalised), and a kept one keeps it; without it,
    /// a dropped window keeps its speech. The draws are the same either way.
    #[test]
    fn a_window_whose_act_is_dropped_loses_its_speech_when_guided_on_it() {
        let corpus = toy_corpus(4, 40);
        let config = tiny_config(Conditioning::Additive);
        let mut meta = meta_for(&corpus, &config);
        let sampler = WindowSampler::new(&corpus, config.length, config.seed_frames, 3).unwrap();
        let windows: Vec<Window> = (0..4).map(|c| sampler.window(c, 0)).collect();
        let schedule = NoiseSchedule::cosine(100);
        let batch_of = |meta: &ModelMeta| {
            let mut rng = Rng::new(5);
            assemble(&windows, meta, &schedule, StepDraw::Uniform, &mut rng, 0.5)
        };
        let plain = batch_of(&meta);
        meta.config.network.guide_speech = true;
        let guided = batch_of(&meta);
        assert_eq!(plain.keep, guided.keep);
        assert_eq!(plain.motion, guided.motion);
        assert!(
            plain.keep.contains(&0.0) && plain.keep.contains(&1.0),
            "{:?}",
            plain.keep
        );
        let rows = plain.condition.len() / plain.size;
        for (i, &keep) in plain.keep.iter().enumerate() {
            let (p, g) = (
                &plain.condition[i * rows..(i + 1) * rows],
                &guided.condition[i * rows..(i + 1) * rows],
            );
            assert!(
                p.iter().any(|v| *v != 0.0),
                "window {i} has no speech to drop"
            );
            if keep == 0.0 {
                assert!(g.iter().all(|v| *v == 0.0), "window {i}: its speech stayed");
            } else {
                assert_eq!(p, g, "window {i}: a kept window's speech changed");
            }
        }
    }
}
