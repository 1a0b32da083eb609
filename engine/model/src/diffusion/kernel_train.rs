//! Training steps on the CPU kernel ([`super::backprop`]): the parameters, their EMA and
//! AdamW's moments as flat buffers, updated as burn's `AdamW` with per-tensor gradient-norm
//! clipping updates them, so that a run follows burn's loss curve. Checkpoints are written in
//! burn's own formats (the live network as a burnpack, the EMA weights as safetensors, the
//! optimiser state as burn's AdamW record), so that a run begun on either path resumes on the
//! other.

use burn::module::{Module, ModuleVisitor, Param, ParamId};
use burn::tensor::{Bytes, DType, Tensor};

use super::DiffusionError;
use super::backprop::{Layout, LossWeights, batch_gradient, batch_losses};
use super::file::RapidMotion;
use super::input::HostBatch;
use super::model::Denoiser;
use super::train::{
    CurvePoint, Run, RunState, StepLosses, Stepper, assemble, learning_rate, resumable_state,
    write_checkpoint,
};
use crate::corpus::Window;
use engine_core::rng::Rng;

/// burn's `AdamWConfig` defaults, which the burn path trains with.
const BETA_1: f32 = 0.9;
const BETA_2: f32 = 0.999;
const EPSILON: f32 = 1e-5;

/// Each parameter tensor's id and shape, in visiting order.
fn tensor_ids(net: &Denoiser) -> Vec<(ParamId, Vec<usize>)> {
    struct Ids(Vec<(ParamId, Vec<usize>)>);
    impl ModuleVisitor for Ids {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0.push((param.id, param.val().dims().to_vec()));
        }
    }
    let mut ids = Ids(Vec::new());
    net.visit(&mut ids);
    ids.0
}

/// AdamW's state: the moments of every parameter and each tensor's step count.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct AdamState {
    pub(crate) first: Vec<f32>,
    pub(crate) second: Vec<f32>,
    /// Steps taken, per tensor (burn counts them per parameter; 0 before the first).
    pub(crate) time: Vec<usize>,
}

impl AdamState {
    fn new(layout: &Layout) -> AdamState {
        AdamState {
            first: vec![0.0; layout.len()],
            second: vec![0.0; layout.len()],
            time: vec![0; layout.tensors().len()],
        }
    }

    /// The state as burn's AdamW record (a burnpack: `{id}.momentum.moment_1`, `moment_2`
    /// and the `time` scalar per parameter), which burn's `ModuleOptimizer::from_bytes` reads.
    pub(crate) fn to_burn_record(
        &self,
        layout: &Layout,
        ids: &[(ParamId, Vec<usize>)],
    ) -> Result<Vec<u8>, DiffusionError> {
        let mut tensors = Vec::new();
        let mut scalars = Vec::new();
        for ((range, (id, shape)), &time) in layout.tensors().iter().zip(ids).zip(&self.time) {
            if time == 0 {
                continue;
            }
            let id = id.val();
            for (name, values) in [("moment_1", &self.first), ("moment_2", &self.second)] {
                let bytes = Bytes::from_elems(values[range.clone()].to_vec());
                tensors.push(burn_pack::Tensor::new(
                    format!("{id}.momentum.{name}"),
                    DType::F32,
                    shape.clone(),
                    Some(id),
                    bytes,
                ));
            }
            scalars.push((format!("{id}.momentum.time"), burn_pack::Scalar::from(time)));
            scalars.push((format!("{id}.__rank"), burn_pack::Scalar::from(shape.len())));
        }
        let mut writer = burn_pack::Writer::new(tensors);
        for (key, value) in &scalars {
            writer = writer.with_scalar(key, *value);
        }
        writer
            .into_bytes()
            .map(|b| b.to_vec())
            .map_err(|e| record_error(format!("{e:?}")))
    }

    /// The state of burn's AdamW record (see [`AdamState::to_burn_record`]); parameters the
    /// record does not hold start fresh, as burn's loader leaves them.
    pub(crate) fn from_burn_record(
        bytes: Vec<u8>,
        layout: &Layout,
        ids: &[(ParamId, Vec<usize>)],
    ) -> Result<AdamState, DiffusionError> {
        let reader = burn_pack::Reader::from_bytes(Bytes::from_bytes_vec(bytes))
            .map_err(|e| record_error(format!("not a burn optimiser record: {e:?}")))?;
        let scalars = reader.scalars().clone();
        let mut moments = std::collections::HashMap::new();
        for tensor in reader
            .into_tensors()
            .map_err(|e| record_error(format!("{e:?}")))?
        {
            let (name, dtype, _, _, bytes) = tensor
                .into_parts()
                .map_err(|e| record_error(format!("{e:?}")))?;
            if dtype != DType::F32 {
                return Err(record_error(format!("{name} is {dtype:?}, expected F32")));
            }
            let values: Vec<f32> = bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            moments.insert(name, values);
        }
        let mut state = AdamState::new(layout);
        for (i, (range, (id, _))) in layout.tensors().iter().zip(ids).enumerate() {
            let id = id.val();
            let time = scalars
                .get(&format!("{id}.momentum.time"))
                .and_then(|s| usize::try_from(*s).ok());
            let (Some(time), Some(m1), Some(m2)) = (
                time,
                moments.get(&format!("{id}.momentum.moment_1")),
                moments.get(&format!("{id}.momentum.moment_2")),
            ) else {
                continue;
            };
            if m1.len() != range.len() || m2.len() != range.len() {
                return Err(record_error(format!(
                    "parameter {id} has {} moments where the network has {} values",
                    m1.len(),
                    range.len()
                )));
            }
            state.first[range.clone()].copy_from_slice(m1);
            state.second[range.clone()].copy_from_slice(m2);
            state.time[i] = time;
        }
        Ok(state)
    }
}

/// One AdamW step as burn takes it: each tensor's gradient clipped to `clip` in norm (none at
/// 0), the moments updated and bias-corrected, the weights decayed by `lr x weight_decay` and
/// moved by `lr` times the update.
/// An optimiser record that cannot be written or read (the caller names the file).
fn record_error(message: String) -> DiffusionError {
    DiffusionError::Checkpoint {
        file: "optimiser record".into(),
        message,
    }
}

pub(crate) fn adamw_step(
    layout: &Layout,
    params: &mut [f32],
    gradient: &mut [f32],
    state: &mut AdamState,
    lr: f64,
    weight_decay: f32,
    clip: f32,
) {
    let decay = (1.0 - lr * weight_decay as f64) as f32;
    let lr32 = lr as f32;
    for (i, range) in layout.tensors().iter().enumerate() {
        let g = &mut gradient[range.clone()];
        if clip > 0.0 {
            let norm = g.iter().map(|v| v * v).sum::<f32>().sqrt();
            let coefficient = (clip / (norm + f32::MIN_POSITIVE)).min(1.0);
            for v in g.iter_mut() {
                *v *= coefficient;
            }
        }
        state.time[i] += 1;
        let t = state.time[i] as i32;
        let (c1, c2) = (1.0 - BETA_1.powi(t), 1.0 - BETA_2.powi(t));
        let p = &mut params[range.clone()];
        let m = &mut state.first[range.clone()];
        let v = &mut state.second[range.clone()];
        for k in 0..g.len() {
            m[k] = m[k] * BETA_1 + g[k] * (1.0 - BETA_1);
            v[k] = v[k] * BETA_2 + g[k] * g[k] * (1.0 - BETA_2);
            let update = (m[k] / c1) / ((v[k] / c2).sqrt() + EPSILON);
            let decayed = if weight_decay == 0.0 || lr == 0.0 {
                p[k]
            } else {
                p[k] * decay
            };
            p[k] = decayed - update * lr32;
        }
    }
}

/// Asks glibc's allocator to keep freed memory for reuse instead of handing it back: a
/// training step allocates and frees the same few hundred buffers of up to a few MiB each
/// time, and by default each large one is a fresh `mmap` whose pages are faulted in anew (on
/// this project's 2-core machine a third of a shipped-config step went to those faults).
fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        const MMAP_THRESHOLD: libc::c_int = 32 << 20;
        const TRIM_THRESHOLD: libc::c_int = 1 << 30;
        // SAFETY: mallopt only changes two allocator thresholds; it is safe to call at any
        // time, and a refused value (its return of 0) leaves the default in place.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
            libc::mallopt(libc::M_TRIM_THRESHOLD, TRIM_THRESHOLD);
        }
    }
}

/// The training run on the kernel: live weights, EMA weights and AdamW's state as buffers, the
/// seeded burn network kept as the template that names and shapes them for files.
pub(crate) struct KernelStepper {
    layout: Layout,
    template: Denoiser,
    ids: Vec<(ParamId, Vec<usize>)>,
    live: Vec<f32>,
    ema: Vec<f32>,
    adam: AdamState,
    threads: usize,
}

/// The loss settings of a run.
pub(crate) fn loss_weights(run: &Run<'_>) -> LossWeights {
    LossWeights {
        lambda_c: run.config.lambda_c,
        lambda_f: run.config.lambda_f,
        lambda_act: run.config.lambda_act,
        velocity_weight: run.config.velocity_weight,
        speed_weight: run.config.speed_weight,
        seed_frames: run.meta.seed_frames,
    }
}

impl KernelStepper {
    /// A fresh run from `net`'s weights, or the checkpoint's state (of either path) when
    /// resuming.
    pub(crate) fn start(
        net: Denoiser,
        run: &Run<'_>,
        resume: bool,
    ) -> Result<(KernelStepper, Option<RunState>), DiffusionError> {
        keep_freed_memory();
        let template = net.valid();
        let layout = Layout::new(template.config());
        let live = layout.flatten(&template)?;
        let mut stepper = KernelStepper {
            ids: tensor_ids(&template),
            ema: live.clone(),
            adam: AdamState::new(&layout),
            live,
            layout,
            template,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        if !resume {
            return Ok((stepper, None));
        }
        let state = resumable_state(&run.ckpt, run.config)?;
        let checkpoint_error =
            |file: &std::path::Path, e: DiffusionError| e.in_file(file.display().to_string());
        let live_file = run.ckpt.join("live.bpk");
        let live = super::file::load_burnpack(stepper.template.clone(), &live_file)?;
        stepper.live = stepper
            .layout
            .flatten(&live)
            .map_err(|m| checkpoint_error(&live_file, m))?;
        let ema_file = run.ckpt.join("ema.safetensors");
        let ema = super::file::load_weights(stepper.template.clone(), &ema_file)?;
        stepper.ema = stepper
            .layout
            .flatten(&ema)
            .map_err(|m| checkpoint_error(&ema_file, m))?;
        let optimizer_file = run.ckpt.join("optimizer.bin");
        let bytes = std::fs::read(&optimizer_file).map_err(|e| DiffusionError::Checkpoint {
            file: optimizer_file.display().to_string(),
            message: e.to_string(),
        })?;
        stepper.adam = AdamState::from_burn_record(bytes, &stepper.layout, &stepper.ids)
            .map_err(|m| checkpoint_error(&optimizer_file, m))?;
        Ok((stepper, Some(state)))
    }

    /// A burn network of weights `flat`.
    fn network(&self, flat: &[f32]) -> Denoiser {
        self.layout.unflatten(self.template.clone(), flat)
    }
}

impl Stepper for KernelStepper {
    fn step(&mut self, run: &Run<'_>, batch: HostBatch, step: usize) -> StepLosses {
        let weights = loss_weights(run);
        let (losses, mut gradient) = batch_gradient(
            &self.layout,
            &self.live,
            &batch,
            weights,
            &run.schedule,
            self.threads,
        );
        adamw_step(
            &self.layout,
            &mut self.live,
            &mut gradient,
            &mut self.adam,
            learning_rate(run.config, step),
            run.config.weight_decay,
            run.config.grad_clip,
        );
        let decay = run
            .config
            .ema_decay
            .min((1.0 + step as f32) / (10.0 + step as f32));
        for (e, l) in self.ema.iter_mut().zip(&self.live) {
            *e = *e * decay + l * (1.0 - decay);
        }
        StepLosses {
            total: losses.total,
            reconstruction: losses.reconstruction,
            act: losses.act,
        }
    }

    fn validation(&self, windows: &[Window], run: &Run<'_>) -> f32 {
        let weights = loss_weights(run);
        let mut rng = Rng::new(run.config.seed ^ 0xFA11_DA7A);
        let mut total = 0.0;
        let mut batches = 0;
        for chunk in windows.chunks(run.config.batch.max(1)) {
            let draw = super::schedule::StepDraw::Uniform;
            let batch = assemble(chunk, &run.meta, &run.schedule, draw, &mut rng, 0.0);
            total += batch_losses(&self.layout, &self.ema, &batch, weights, &run.schedule)
                .reconstruction;
            batches += 1;
        }
        total / batches.max(1) as f32
    }

    fn checkpoint(
        &self,
        run: &Run<'_>,
        step: usize,
        curve: &[CurvePoint],
    ) -> Result<(), DiffusionError> {
        let live =
            super::file::burnpack_bytes(&self.network(&self.live), &run.ckpt.join("live.bpk"))?;
        let ema = super::file::weights_bytes(&self.network(&self.ema), Default::default())?;
        let optimizer = self
            .adam
            .to_burn_record(&self.layout, &self.ids)
            .map_err(|e| e.in_file(run.ckpt.join("optimizer.bin").display().to_string()))?;
        write_checkpoint(run, &live, &ema, &optimizer, step, curve)
    }

    fn ema_model(&self, run: &Run<'_>) -> RapidMotion {
        let net = self.network(&self.ema).to_device(&run.device);
        RapidMotion::from_parts(run.meta.clone(), net, run.device.clone())
    }
}

/// The training bench's network shapes: the shipped config and two wider ones (name, width,
/// heads, blocks, feed-forward width).
pub const BENCH_SHAPES: [(&str, usize, usize, usize, usize); 3] = [
    ("shipped (d 64)", 64, 4, 4, 256),
    ("d 128", 128, 8, 6, 512),
    ("d 256", 256, 8, 8, 1024),
];

/// A training batch of random values in the layout of `meta`'s corpus.
fn bench_batch(meta: &super::ModelMeta, config: &super::TrainConfig, rng: &mut Rng) -> HostBatch {
    let c = &meta.config;
    let (b, n, dm) = (
        config.batch,
        config.length + config.seed_frames,
        c.gesture_dim,
    );
    let normal =
        |rng: &mut Rng, len: usize| -> Vec<f32> { (0..len).map(|_| rng.normal() as f32).collect() };
    let motion = normal(rng, b * n * dm);
    let mut seed = Vec::new();
    let mut act_clip = Vec::new();
    let mut act_frames = Vec::new();
    for s in 0..b {
        let sample = &motion[s * n * dm..(s + 1) * n * dm];
        seed.extend(super::input::seed_channel(
            sample,
            dm,
            n,
            config.seed_frames,
        ));
        let act = engine_perception::reasoning::one_hot(
            engine_core::acts::TeachingAct::ALL[s % engine_perception::reasoning::ACTS],
        );
        for _ in 0..n {
            act_frames.extend_from_slice(&act);
        }
        act_clip.extend(act);
    }
    HostBatch {
        size: b,
        frames: n,
        seed,
        condition: normal(rng, b * n * c.condition_dim()),
        steps: (0..b).map(|_| 1 + (rng.unit() * 999.0) as usize).collect(),
        act_clip,
        act_frames,
        keep: vec![1.0; b],
        target: normal(rng, b * n * dm),
        clean: normal(rng, b * n * dm),
        motion,
    }
}

/// Median seconds of `runs` training steps of `stepper` (after one untimed step).
fn time_steps(stepper: &mut dyn Stepper, run: &Run<'_>, batch: &HostBatch, runs: usize) -> f64 {
    stepper.step(run, batch.clone(), 0);
    let mut times: Vec<f64> = (0..runs.max(1))
        .map(|i| {
            let batch = batch.clone();
            let started = std::time::Instant::now();
            stepper.step(run, batch, i + 1);
            started.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// The training benchmark as text: for the shipped config and the wider shapes of
/// [`BENCH_SHAPES`], the median step of the CPU kernel (and of burn where `burn_runs` > 0),
/// the matrix-product work of a step, its GFLOP/s and its share of the machine's
/// matrix-product peak. The batches are random values in the shipped corpus's layout. `widths`
/// picks shapes by width (empty: all of them).
pub fn training_report(
    runs: usize,
    burn_runs: usize,
    widths: &[usize],
) -> Result<String, DiffusionError> {
    if let Some(w) = widths
        .iter()
        .find(|w| !BENCH_SHAPES.iter().any(|s| s.1 == **w))
    {
        return Err(DiffusionError::Input(format!(
            "no bench shape of width {w}; the widths are {}",
            BENCH_SHAPES.map(|s| s.1.to_string()).join(", ")
        )));
    }
    let device = burn::tensor::Device::flex();
    let shipped = RapidMotion::default_model(&device)?;
    let text = include_str!("../../../../assets/config/rapid_motion.toml");
    let base = super::TrainConfig::from_toml_str(text)
        .map_err(|e| e.in_file("assets/config/rapid_motion.toml"))?;
    let peak = super::sample::matmul_peak_gflops(2, 0.5);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut out = format!(
        "RAPID-Motion training step: batch {} windows of {}+{} frames, AdamW, EMA; median of {runs} (burn: {burn_runs})\n\
         build: {}\n\
         kernel threads: {threads}; matrix-product peak (faer, 384-square f32, 2 threads): {peak:.1} GFLOP/s\n\
         shape            parameters  kernel ms  burn ms  speed-up  GFLOP/step  GFLOP/s  of peak\n",
        base.batch,
        base.seed_frames,
        base.length,
        super::fast::kernel_build(),
    );
    let chosen = BENCH_SHAPES
        .into_iter()
        .filter(|s| widths.is_empty() || widths.contains(&s.1));
    for (name, d, heads, layers, ff) in chosen {
        let mut config = base.clone();
        (
            config.network.d_model,
            config.network.heads,
            config.network.layers,
            config.network.ff,
        ) = (d, heads, layers, ff);
        let mut meta = shipped.meta.clone();
        meta.config.network = config.network.clone();
        let run = Run {
            config: &config,
            meta,
            schedule: super::NoiseSchedule::cosine(config.network.diffusion_steps),
            device: device.clone(),
            ckpt: std::path::PathBuf::from("bench.ckpt"),
        };
        let batch = bench_batch(&run.meta, &config, &mut Rng::new(9));
        let net = Denoiser::seeded(&run.meta.config, 1, &device.clone().autodiff())
            .map_err(|e| e.in_file(name))?;
        let (mut kernel, _) = KernelStepper::start(net.clone(), &run, false)?;
        let before = super::fast::matmul_flops();
        kernel.step(&run, batch.clone(), 0);
        let gflop = (super::fast::matmul_flops() - before) as f64 / 1e9;
        let kernel_s = time_steps(&mut kernel, &run, &batch, runs);
        let burn_s = (burn_runs > 0)
            .then(|| {
                let (mut burn, _) = super::train::BurnStepper::start(net, &run, false).ok()?;
                Some(time_steps(&mut burn, &run, &batch, burn_runs))
            })
            .flatten();
        let rate = gflop / kernel_s;
        out.push_str(&format!(
            "{name:<16} {:>10} {:>10.1} {:>8} {:>9} {gflop:>11.2} {rate:>8.1} {:>7.0}%\n",
            kernel.layout.len(),
            kernel_s * 1e3,
            burn_s.map_or("-".into(), |s| format!("{:.1}", s * 1e3)),
            burn_s.map_or("-".into(), |s| format!("{:.1}x", s / kernel_s)),
            100.0 * rate / peak,
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::run::train;
    use crate::diffusion::train::tests::{tiny_config, toy_corpus};
    use crate::diffusion::train::{RunControl, TrainPath};
    use crate::diffusion::{Conditioning, TrainConfig};
    use burn::tensor::Device;
    use std::path::Path;

    fn control(path: TrainPath, resume: bool, stop_after: Option<usize>) -> RunControl {
        RunControl {
            path,
            resume,
            stop_after,
            ..RunControl::default()
        }
    }

    fn weights(path: &Path) -> Vec<f32> {
        let model = RapidMotion::load(path, &Device::flex()).unwrap();
        Layout::new(model.net.config()).flatten(&model.net).unwrap()
    }

    fn relative_difference(a: &[f32], b: &[f32]) -> f32 {
        let error: f32 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f32>()
            .sqrt();
        error / b.iter().map(|y| y * y).sum::<f32>().sqrt().max(1e-12)
    }

    #[test]
    fn a_run_on_the_kernel_follows_burns_loss_curve_for_200_steps() {
        let corpus = toy_corpus(8, 40);
        let config = TrainConfig {
            steps: 200,
            validate_every: 25,
            velocity_weight: 1.0,
            ..tiny_config(Conditioning::Additive)
        };
        let dir = tempfile::tempdir().unwrap();
        let (on_burn, on_kernel) = (
            dir.path().join("burn.safetensors"),
            dir.path().join("kernel.safetensors"),
        );
        let device = Device::flex();
        let a = train(
            &corpus,
            &config,
            &on_burn,
            control(TrainPath::Burn, false, None),
            &device,
            &mut |_| {},
        )
        .unwrap();
        let b = train(
            &corpus,
            &config,
            &on_kernel,
            control(TrainPath::Kernel, false, None),
            &device,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(a.curve.len(), 8);
        assert_eq!(a.curve.len(), b.curve.len());
        let first = a.curve[0].train;
        let last = a.curve[7].train;
        assert!(last < 0.8 * first, "the run learns: {first} -> {last}");
        for (pa, pb) in a.curve.iter().zip(&b.curve) {
            for (x, y) in [
                (pa.train, pb.train),
                (pa.validation.unwrap(), pb.validation.unwrap()),
            ] {
                assert!(
                    (x - y).abs() <= 0.01 * x.abs(),
                    "step {}: burn {x}, kernel {y}",
                    pa.step
                );
            }
        }
        let drift = relative_difference(&weights(&on_kernel), &weights(&on_burn));
        assert!(drift < 0.01, "EMA weights drift apart by {drift}");
    }

    #[test]
    fn a_run_begun_on_either_path_resumes_on_the_other() {
        let corpus = toy_corpus(8, 40);
        let config = TrainConfig {
            lambda_act: 0.5,
            ..tiny_config(Conditioning::Film)
        };
        let dir = tempfile::tempdir().unwrap();
        let device = Device::flex();
        let straight = dir.path().join("straight.safetensors");
        let whole = train(
            &corpus,
            &config,
            &straight,
            control(TrainPath::Burn, false, None),
            &device,
            &mut |_| {},
        )
        .unwrap();
        for (first, second) in [
            (TrainPath::Burn, TrainPath::Kernel),
            (TrainPath::Kernel, TrainPath::Burn),
        ] {
            let out = dir.path().join(format!("{first:?}-{second:?}.safetensors"));
            train(
                &corpus,
                &config,
                &out,
                control(first, false, Some(3)),
                &device,
                &mut |_| {},
            )
            .unwrap();
            let rest = train(
                &corpus,
                &config,
                &out,
                control(second, true, None),
                &device,
                &mut |_| {},
            )
            .unwrap();
            assert_eq!(rest.steps_run, 3);
            let (x, y) = (
                whole.curve.last().unwrap().train,
                rest.curve.last().unwrap().train,
            );
            assert!(
                (x - y).abs() < 1e-4 * x,
                "{first:?} then {second:?}: {y} against {x}"
            );
            let drift = relative_difference(&weights(&out), &weights(&straight));
            assert!(
                drift < 1e-4,
                "{first:?} then {second:?}: weights drift by {drift}"
            );
        }
    }

    /// The GPU path: one step of the tiny config through burn's `wgpu` backend (in CI, on
    /// Mesa's software Vulkan driver) gives the loss and validation of the CPU kernel's step.
    #[cfg(feature = "wgpu")]
    #[test]
    fn a_training_step_on_burns_wgpu_backend_matches_the_cpu_kernel() {
        let corpus = toy_corpus(8, 40);
        let config = TrainConfig {
            steps: 1,
            validate_every: 1,
            ..tiny_config(Conditioning::Additive)
        };
        let dir = tempfile::tempdir().unwrap();
        let gpu = Device::wgpu(burn::tensor::DeviceKind::DefaultDevice);
        let on_gpu = train(
            &corpus,
            &config,
            &dir.path().join("gpu.safetensors"),
            control(TrainPath::Burn, false, None),
            &gpu,
            &mut |_| {},
        )
        .unwrap();
        let on_cpu = train(
            &corpus,
            &config,
            &dir.path().join("cpu.safetensors"),
            control(TrainPath::Kernel, false, None),
            &Device::flex(),
            &mut |_| {},
        )
        .unwrap();
        let (a, b) = (on_gpu.curve[0], on_cpu.curve[0]);
        for (x, y) in [
            (a.train, b.train),
            (a.validation.unwrap(), b.validation.unwrap()),
        ] {
            assert!((x - y).abs() <= 1e-3 * y.abs(), "wgpu {x}, CPU kernel {y}");
        }
    }

    #[test]
    fn a_fresh_optimiser_state_round_trips_through_burns_record() {
        let config = tiny_config(Conditioning::Additive);
        let corpus = toy_corpus(4, 40);
        let meta = crate::diffusion::train::tests::meta_for(&corpus, &config);
        let net = Denoiser::seeded(&meta.config, 2, &Device::flex()).unwrap();
        let layout = Layout::new(&meta.config);
        let ids = tensor_ids(&net);
        let mut state = AdamState::new(&layout);
        let mut rng = Rng::new(4);
        for (i, v) in state.first.iter_mut().enumerate() {
            *v = rng.normal() as f32;
            state.second[i] = rng.unit() as f32;
        }
        state.time.iter_mut().for_each(|t| *t = 7);
        let bytes = state.to_burn_record(&layout, &ids).unwrap();
        let back = AdamState::from_burn_record(bytes.clone(), &layout, &ids).unwrap();
        assert_eq!(back, state);
        // burn reads the record: its optimiser loads it without dropping a parameter.
        let burn = crate::diffusion::train::new_optimizer(&config)
            .from_bytes(Bytes::from_bytes_vec(bytes))
            .unwrap();
        let again = AdamState::from_burn_record(burn.into_bytes().unwrap().to_vec(), &layout, &ids)
            .unwrap();
        assert_eq!(again, state);
        let error = AdamState::from_burn_record(vec![1, 2, 3], &layout, &ids)
            .unwrap_err()
            .to_string();
        assert!(error.contains("not a burn optimiser record"), "{error}");
    }
}
