//! Guidance distillation (beyond the paper; Meng et al., "On distillation of guided diffusion
//! models", CVPR 2023, its first stage): a student starts from a guided teacher's weights and
//! learns to give, in one network call, the teacher's classifier-free-guided prediction
//! `u + w (c - u)`, so that sampling needs one call per step instead of two. The student is
//! trained on the teacher's own corpus, windows and noise levels (`train` with
//! `TrainConfig::teacher` set); this module holds the teacher and its targets.

use std::path::Path;

use burn::tensor::Device;

use super::DiffusionError;
use super::config::TrainConfig;
use super::file::{ModelMeta, RapidMotion};
use super::input::{HostBatch, tensor2, tensor3, unconditioned_rows};
use super::model::{ActInput, Denoiser, DenoiserInput};
use super::sample::guide;
use engine_perception::reasoning::ACTS;

/// The guided teacher of a distillation run.
pub(crate) struct Teacher {
    /// The teacher's network.
    pub(crate) net: Denoiser,
    /// Its guidance scale in the targets.
    pub(crate) guidance: f32,
    /// The act scales it is run at.
    pub(crate) lambda_c: f32,
    /// See `lambda_c`.
    pub(crate) lambda_f: f32,
}

impl Teacher {
    /// The teacher of `config` (`config.teacher`), checked against the student's metadata:
    /// the same network, representation and normalisation (the same corpus), so that its
    /// weights start the student and its predictions are targets in the student's units.
    pub(crate) fn load(
        config: &TrainConfig,
        student: &ModelMeta,
        device: &Device,
    ) -> Result<Teacher, DiffusionError> {
        let path = Path::new(&config.teacher);
        let model = RapidMotion::load(path, device)?;
        let mismatch = |message: String| DiffusionError::Mismatch {
            file: path.display().to_string(),
            message,
        };
        if model.meta.config != student.config {
            return Err(mismatch(format!(
                "the teacher's network is not the student's ({})",
                super::file::first_difference(&model.meta.config, &student.config)
                    .unwrap_or_default()
            )));
        }
        if model.meta.representation != student.representation
            || model.meta.gesture_mean != student.gesture_mean
            || model.meta.gesture_std != student.gesture_std
        {
            return Err(mismatch(
                "the teacher was trained on another corpus (its representation or gesture \
                 normalisation differs from this corpus's)"
                    .into(),
            ));
        }
        if model.meta.training.is_distillation() {
            return Err(mismatch(
                "the teacher is itself distilled: it has no unguided branch to guide".into(),
            ));
        }
        Ok(Teacher {
            net: model.net,
            guidance: config.teacher_guidance,
            lambda_c: config.lambda_c,
            lambda_f: config.lambda_f,
        })
    }

    /// The teacher's targets for a batch, `[B, N, gesture_dim]` flattened: its guided
    /// prediction (the act-conditioned and the unconditioned prediction, run as one batch,
    /// combined with the teacher's guidance scale), or the unconditioned one for a window
    /// whose act was dropped.
    pub(crate) fn guided_target(
        &self,
        batch: &HostBatch,
        meta: &ModelMeta,
        device: &Device,
    ) -> Vec<f32> {
        let c = &meta.config;
        let (b, n, dm) = (batch.size, batch.frames, c.gesture_dim);
        let twice = |v: &[f32]| [v, v].concat();
        let keep: Vec<f32> = (0..2 * b).map(|i| if i < b { 1.0 } else { 0.0 }).collect();
        let act = ActInput {
            clip: tensor2(twice(&batch.act_clip), [2 * b, ACTS], device),
            frames: tensor3(twice(&batch.act_frames), [2 * b, n, ACTS], device),
            keep: tensor2(keep, [2 * b, 1], device),
            lambda_c: self.lambda_c,
            lambda_f: self.lambda_f,
        };
        let output = self.net.forward(DenoiserInput {
            motion: tensor3(twice(&batch.motion), [2 * b, n, dm], device),
            seed: tensor3(twice(&batch.seed), [2 * b, n, dm + 1], device),
            condition: tensor3(
                [
                    &batch.condition[..],
                    &unconditioned_rows(&batch.condition, self.net.config.network.guide_speech),
                ]
                .concat(),
                [2 * b, n, c.condition_dim()],
                device,
            ),
            steps: [&batch.steps[..], &batch.steps[..]].concat(),
            act: Some(act),
            seed_frames: meta.seed_frames.min(n - 1),
        });
        let both = output
            .prediction
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        let (cond, uncond) = both.split_at(b * n * dm);
        // A window whose act was dropped learns the unconditioned prediction, so that the
        // student keeps an unguided branch.
        let window = n * dm;
        (0..b)
            .flat_map(|i| {
                let (c, u) = (
                    &cond[i * window..(i + 1) * window],
                    &uncond[i * window..(i + 1) * window],
                );
                if batch.keep[i] > 0.0 {
                    guide(c, u, (self.guidance, 0.0), dm)
                } else {
                    u.to_vec()
                }
            })
            .collect()
    }
}
