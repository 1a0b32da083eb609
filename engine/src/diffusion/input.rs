//! The inputs the denoiser is fed, shared by training and sampling: sinusoidal features of
//! positions and steps, the seed channel, the normalised speech condition rows, and host
//! buffers as burn tensors.

use burn::tensor::{Device, Tensor, TensorData};

/// Sinusoidal features of positions or diffusion steps (first half sines, second half
/// cosines, rates 10000^(-i / half)), shared with the burn model.
pub(crate) fn sinusoid(values: &[f32], dim: usize) -> Vec<f32> {
    let half = dim / 2;
    let mut data = Vec::with_capacity(values.len() * dim);
    for &v in values {
        for i in 0..half {
            let rate = (-(10_000f32.ln()) * i as f32 / half as f32).exp();
            data.push((v * rate).sin());
        }
        for i in 0..half {
            let rate = (-(10_000f32.ln()) * i as f32 / half as f32).exp();
            data.push((v * rate).cos());
        }
    }
    data
}

/// Rows of the seed channel: the seed motion in place plus a flag column.
pub(crate) fn seed_channel(gesture: &[f32], dm: usize, frames: usize, seed: usize) -> Vec<f32> {
    let mut out = vec![0.0; frames * (dm + 1)];
    for f in 0..seed.min(frames) {
        out[f * (dm + 1)..f * (dm + 1) + dm].copy_from_slice(&gesture[f * dm..(f + 1) * dm]);
        out[f * (dm + 1) + dm] = 1.0;
    }
    out
}

/// `[a || t]` rows, normalised by the model's statistics.
pub(crate) fn condition_rows(
    audio: &[f32],
    text: &[f32],
    frames: usize,
    mean: &[f32],
    std: &[f32],
) -> Vec<f32> {
    let da = audio.len() / frames.max(1);
    let dt = text.len() / frames.max(1);
    let mut out = Vec::with_capacity(frames * (da + dt));
    for f in 0..frames {
        let row = audio[f * da..(f + 1) * da]
            .iter()
            .chain(&text[f * dt..(f + 1) * dt]);
        for (k, &v) in row.enumerate() {
            out.push((v - mean[k]) / std[k]);
        }
    }
    out
}

/// A rank-3 tensor of host values.
pub(crate) fn tensor3(data: Vec<f32>, shape: [usize; 3], device: &Device) -> Tensor<3> {
    Tensor::from_data(TensorData::new(data, shape), device)
}

/// A rank-2 tensor of host values.
pub(crate) fn tensor2(data: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
    Tensor::from_data(TensorData::new(data, shape), device)
}

/// A training batch assembled on the host: the noisy motion, seed, speech condition, steps,
/// act inputs and act-dropout weights of each window, its target and its clean motion.
#[derive(Clone)]
pub(crate) struct HostBatch {
    pub size: usize,
    pub frames: usize,
    pub motion: Vec<f32>,
    pub seed: Vec<f32>,
    pub condition: Vec<f32>,
    pub steps: Vec<usize>,
    pub act_clip: Vec<f32>,
    pub act_frames: Vec<f32>,
    pub keep: Vec<f32>,
    pub target: Vec<f32>,
    pub clean: Vec<f32>,
}
