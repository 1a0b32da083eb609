//! The inputs the denoiser is fed, shared by training and sampling: sinusoidal features of
//! positions and steps, the seed channel, the normalised speech condition rows, and host
//! buffers as burn tensors.

use std::borrow::Cow;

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

/// Columns [`word_phase`] adds to each frame.
pub(crate) const WORD_PHASE_COLUMNS: usize = 4;

/// Decay lengths (frames at 30 fps) of the word-onset columns: 0.1 s and 0.33 s.
const WORD_PHASE_DECAYS: [f32; 2] = [3.0, 10.0];

/// Beat-aware positional columns from the text features (`frames` rows whose last column is
/// the no-word flag): for each frame, exp(-d / L) for the frames d since the latest word onset
/// at or before it and until the next one after it, for each decay L. A word begins where
/// speech starts after silence or where the word vector changes. Onsets outside the frames
/// given count as infinitely far.
pub(crate) fn word_phase(text: &[f32], frames: usize) -> Vec<f32> {
    let dt = text.len() / frames.max(1);
    let mut out = vec![0.0; frames * WORD_PHASE_COLUMNS];
    if dt == 0 {
        return out;
    }
    let row = |f: usize| &text[f * dt..(f + 1) * dt];
    let speaking = |f: usize| row(f)[dt - 1] < 0.5;
    let onset: Vec<bool> = (0..frames)
        .map(|f| speaking(f) && f > 0 && (!speaking(f - 1) || row(f) != row(f - 1)))
        .collect();
    let mut since = f32::INFINITY;
    for f in 0..frames {
        since = if onset[f] { 0.0 } else { since + 1.0 };
        for (k, decay) in WORD_PHASE_DECAYS.iter().enumerate() {
            out[f * WORD_PHASE_COLUMNS + k] = (-since / decay).exp();
        }
    }
    let mut until = f32::INFINITY;
    for f in (0..frames).rev() {
        until = if f + 1 < frames && onset[f + 1] {
            1.0
        } else {
            until + 1.0
        };
        for (k, decay) in WORD_PHASE_DECAYS.iter().enumerate() {
            out[f * WORD_PHASE_COLUMNS + 2 + k] = (-until / decay).exp();
        }
    }
    out
}

/// `[a || t]` rows (and the [`word_phase`] columns when `phase`) as they are, before
/// normalisation: what the model's statistics are computed over.
pub(crate) fn raw_condition_rows(
    audio: &[f32],
    text: &[f32],
    frames: usize,
    phase: bool,
) -> Vec<f32> {
    let da = audio.len() / frames.max(1);
    let dt = text.len() / frames.max(1);
    let extra = if phase {
        word_phase(text, frames)
    } else {
        Vec::new()
    };
    let de = extra.len() / frames.max(1);
    let mut out = Vec::with_capacity(frames * (da + dt + de));
    for f in 0..frames {
        out.extend_from_slice(&audio[f * da..(f + 1) * da]);
        out.extend_from_slice(&text[f * dt..(f + 1) * dt]);
        out.extend_from_slice(&extra[f * de..(f + 1) * de]);
    }
    out
}

/// `[a || t]` rows (and the [`word_phase`] columns when `phase`), normalised by the model's
/// statistics.
pub(crate) fn condition_rows(
    audio: &[f32],
    text: &[f32],
    frames: usize,
    (mean, std): (&[f32], &[f32]),
    phase: bool,
) -> Vec<f32> {
    let mut rows = raw_condition_rows(audio, text, frames, phase);
    let width = (rows.len() / frames.max(1)).max(1);
    for row in rows.chunks_mut(width) {
        for ((v, m), s) in row.iter_mut().zip(mean).zip(std) {
            *v = (*v - m) / s;
        }
    }
    rows
}

/// The condition rows that guidance's unconditioned branch reads for `condition`: none (every
/// row at the corpus mean, zero once normalised) for a model guided on the speech, else the
/// conditioned branch's own. Training drops a window's speech the same way with its act.
pub(crate) fn unconditioned_rows(condition: &[f32], guide_speech: bool) -> Cow<'_, [f32]> {
    if guide_speech {
        Cow::Owned(vec![0.0; condition.len()])
    } else {
        Cow::Borrowed(condition)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Text rows of two columns (a one-value word vector and the no-word flag).
    fn text(words: &[Option<f32>]) -> Vec<f32> {
        words
            .iter()
            .flat_map(|w| match w {
                Some(v) => [*v, 0.0],
                None => [0.0, 1.0],
            })
            .collect()
    }

    #[test]
    fn word_phase_peaks_on_each_words_first_frame() {
        // silence, word A (frames 1-3), word B (4-5), silence, word B again after silence (7).
        let rows = text(&[
            None,
            Some(1.0),
            Some(1.0),
            Some(1.0),
            Some(2.0),
            Some(2.0),
            None,
            Some(2.0),
        ]);
        let phase = word_phase(&rows, 8);
        let since = |f: usize| phase[f * WORD_PHASE_COLUMNS];
        let until = |f: usize| phase[f * WORD_PHASE_COLUMNS + 2];
        for onset in [1, 4, 7] {
            assert_eq!(since(onset), 1.0, "frame {onset} begins a word");
            assert!((until(onset - 1) - (-1.0f32 / 3.0).exp()).abs() < 1e-6);
        }
        assert!(
            (since(3) - (-2.0f32 / 3.0).exp()).abs() < 1e-6,
            "two frames after the onset"
        );
        assert!(
            (since(6) - (-2.0f32 / 3.0).exp()).abs() < 1e-6,
            "silence keeps counting"
        );
        assert_eq!(since(0), 0.0, "no onset seen yet: infinitely far");
        assert_eq!(until(7), 0.0, "no onset after the last frame");
        // The slower column decays over 10 frames.
        assert!((phase[3 * WORD_PHASE_COLUMNS + 1] - (-2.0f32 / 10.0).exp()).abs() < 1e-6);
    }

    #[test]
    fn condition_rows_append_the_phase_columns_normalised() {
        let rows = text(&[None, Some(1.0), Some(1.0)]);
        let audio = vec![5.0; 3];
        let (mean, std) = (
            vec![1.0; 1 + 2 + WORD_PHASE_COLUMNS],
            vec![2.0; 1 + 2 + WORD_PHASE_COLUMNS],
        );
        let without = condition_rows(&audio, &rows, 3, (&mean, &std), false);
        let with = condition_rows(&audio, &rows, 3, (&mean, &std), true);
        assert_eq!(without.len(), 3 * 3);
        assert_eq!(with.len(), 3 * (3 + WORD_PHASE_COLUMNS));
        let width = 3 + WORD_PHASE_COLUMNS;
        assert_eq!(with[0], 2.0, "audio (5 - 1) / 2");
        assert_eq!(with[width + 3], 0.0, "frame 1's onset column: (1 - 1) / 2");
    }
}
