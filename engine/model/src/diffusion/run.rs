//! The training loop both paths share (the CPU kernel and burn's autodiff, behind
//! [`Stepper`]): batches, the curve, validation, checkpoints, snapshots and progress.

use std::path::Path;

use burn::tensor::Device;

use super::DiffusionError;
use super::config::TrainConfig;
use super::file::ModelMeta;
use super::kernel_train::KernelStepper;
use super::schedule::NoiseSchedule;
use super::train::{
    BurnStepper, CurvePoint, Run, RunControl, RunState, Stepper, TrainOutcome, TrainPath,
    TrainProgress, checkpoint_dir, condition_statistics, hold_out, initial_network, snapshot_path,
    training_batch, validation_windows,
};
use crate::corpus::{PackedCorpus, WindowSampler};

/// Trains a model on a packed corpus and writes it to `out` (safetensors, EMA weights), the
/// call run as `control` says.
pub fn train(
    corpus: &PackedCorpus,
    config: &TrainConfig,
    out: &Path,
    control: RunControl,
    device: &Device,
    progress: &mut dyn FnMut(&TrainProgress),
) -> Result<TrainOutcome, DiffusionError> {
    config.check()?;
    let (train_set, valid_set) = hold_out(corpus, config.hold_out_every);
    let sampler = WindowSampler::new(&train_set, config.length, config.seed_frames, config.seed)?;
    let valid_sampler =
        WindowSampler::new(&valid_set, config.length, config.seed_frames, config.seed)?;
    let (condition_mean, condition_std) = condition_statistics(corpus, &config.network);
    let run = Run {
        config,
        meta: ModelMeta::new(config, corpus, condition_mean, condition_std),
        schedule: NoiseSchedule::cosine(config.network.diffusion_steps),
        device: device.clone(),
        ckpt: checkpoint_dir(out),
    };
    let (net, teacher) = initial_network(config, &run.meta, device, &device.clone().autodiff())?;
    let (mut stepper, resumed): (Box<dyn Stepper>, Option<RunState>) = match control.path {
        TrainPath::Burn => {
            let (stepper, state) = BurnStepper::start(net, &run, control.resume)?;
            (Box::new(stepper), state)
        }
        TrainPath::Kernel => {
            let (stepper, state) = KernelStepper::start(net, &run, control.resume)?;
            (Box::new(stepper), state)
        }
    };
    let (start, mut curve) = resumed.map_or((0, Vec::new()), |s| (s.step, s.curve));
    // Validation windows, noise and steps are fixed for the whole run.
    let valid_windows = validation_windows(&valid_sampler, config);
    let mut validation = curve.iter().rev().find_map(|p: &CurvePoint| p.validation);
    let end = control
        .stop_after
        .map_or(config.steps, |s| (start + s).min(config.steps));
    let mut snapshots = Vec::new();
    let (mut sum, mut sum_rec, mut sum_act, mut count) = (0.0f32, 0.0f32, 0.0f32, 0usize);
    for step in start..end {
        let mut batch = training_batch(&sampler, &run.meta, &run.schedule, config, step);
        if let Some(teacher) = &teacher {
            batch.target = teacher.guided_target(&batch, &run.meta, device);
        }
        let losses = stepper.step(&run, batch, step);
        sum += losses.total;
        sum_rec += losses.reconstruction;
        sum_act += losses.act;
        count += 1;
        let done = step + 1;
        let measured = done % config.validate_every == 0 || done == config.steps;
        if measured || done == end {
            if measured {
                validation = Some(stepper.validation(&valid_windows, &run));
            }
            let n = count as f32;
            curve.push(CurvePoint {
                step: done,
                train: sum / n,
                reconstruction: sum_rec / n,
                act: sum_act / n,
                validation: if measured { validation } else { None },
            });
            (sum, sum_rec, sum_act, count) = (0.0, 0.0, 0.0, 0);
            stepper.checkpoint(&run, done, &curve)?;
        }
        if control.snapshot_due(done) {
            let path = snapshot_path(out, done);
            stepper.ema_model(&run).save(&path)?;
            snapshots.push(path);
        }
        progress(&TrainProgress {
            step: done,
            steps: config.steps,
            loss: losses.total,
            validation,
        });
    }
    let model = stepper.ema_model(&run);
    model.save(out)?;
    Ok(TrainOutcome {
        model,
        curve,
        steps_run: end - start,
        snapshots,
    })
}
