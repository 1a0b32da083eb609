//! The inputs the denoiser is fed, shared by training and sampling: sinusoidal features of
//! positions and steps, the seed channel, the normalised speech condition rows, and host
//! buffers as burn tensors.

use std::borrow::Cow;

use burn::tensor::{Device, Tensor, TensorData};
use engine_core::speech::prosodic_events;

use super::NetworkShape;
use crate::corpus::pack::{ENERGY_COLUMN, PITCH_COLUMN};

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

/// The columns the condition derives from the speech beside its audio and text, as a
/// network's shape asks for them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct DerivedColumns {
    /// The [`word_phase`] columns.
    pub word_phase: bool,
    /// The [`prominence_phase`] columns.
    pub prominence_phase: bool,
}

impl DerivedColumns {
    /// The derived columns `network` reads.
    pub(crate) fn of(network: &NetworkShape) -> DerivedColumns {
        DerivedColumns {
            word_phase: network.word_phase,
            prominence_phase: network.prominence_phase,
        }
    }

    /// Columns they add to each frame.
    pub(crate) fn width(self) -> usize {
        let word = if self.word_phase {
            WORD_PHASE_COLUMNS
        } else {
            0
        };
        let prominence = if self.prominence_phase {
            PROMINENCE_PHASE_COLUMNS
        } else {
            0
        };
        word + prominence
    }
}

/// Whether audio rows of `width` columns hold the packed layout's pitch and energy (the
/// energy column follows the pitch).
pub(crate) fn holds_prosody(width: usize) -> bool {
    width > ENERGY_COLUMN
}

/// Columns [`prominence_phase`] adds to each frame.
pub(crate) const PROMINENCE_PHASE_COLUMNS: usize = 4;

/// Beat-aware positional columns from the audio's prosody (`frames` rows in the packed audio
/// layout, pitch and log energy at [`PITCH_COLUMN`] and [`ENERGY_COLUMN`]): the prosodic
/// prominences the corpus places its strokes on, found in these rows by
/// [`prosodic_events`], and for each frame `(1 + strength) / 2 * exp(-d / L)` for the frames
/// d since the latest prominence at or before it and until the next one after it, for each
/// decay L of the word-onset columns. Rows narrower than the packed layout give zeros.
pub(crate) fn prominence_phase(audio: &[f32], frames: usize) -> Vec<f32> {
    let da = audio.len() / frames.max(1);
    let mut out = vec![0.0; frames * PROMINENCE_PHASE_COLUMNS];
    if !holds_prosody(da) {
        return out;
    }
    let column = |c: usize| -> Vec<f64> { (0..frames).map(|f| audio[f * da + c] as f64).collect() };
    let events = prosodic_events(&column(PITCH_COLUMN), &column(ENERGY_COLUMN), PHASE_FPS);
    let mut strength = vec![None; frames];
    for p in &events.prominences {
        let f = (p.time * PHASE_FPS).round() as usize;
        if f < frames {
            strength[f] = Some(((1.0 + p.strength) / 2.0) as f32);
        }
    }
    let mut since: Option<(f32, f32)> = None;
    for f in 0..frames {
        since = match strength[f] {
            Some(s) => Some((0.0, s)),
            None => since.map(|(d, s)| (d + 1.0, s)),
        };
        for (k, decay) in WORD_PHASE_DECAYS.iter().enumerate() {
            out[f * PROMINENCE_PHASE_COLUMNS + k] =
                since.map_or(0.0, |(d, s)| s * (-d / decay).exp());
        }
    }
    let mut until: Option<(f32, f32)> = None;
    for f in (0..frames).rev() {
        until = match strength.get(f + 1).copied().flatten() {
            Some(s) => Some((1.0, s)),
            None => until.map(|(d, s)| (d + 1.0, s)),
        };
        for (k, decay) in WORD_PHASE_DECAYS.iter().enumerate() {
            out[f * PROMINENCE_PHASE_COLUMNS + 2 + k] =
                until.map_or(0.0, |(d, s)| s * (-d / decay).exp());
        }
    }
    out
}

/// Frame rate the derived columns count in: the packed corpus's and the model's.
const PHASE_FPS: f64 = 30.0;

/// `[a || t]` rows and the `derived` columns as they are, before normalisation: what the
/// model's statistics are computed over.
pub(crate) fn raw_condition_rows(
    audio: &[f32],
    text: &[f32],
    frames: usize,
    derived: DerivedColumns,
) -> Vec<f32> {
    let da = audio.len() / frames.max(1);
    let dt = text.len() / frames.max(1);
    let mut extra: Vec<Vec<f32>> = Vec::new();
    if derived.word_phase {
        extra.push(word_phase(text, frames));
    }
    if derived.prominence_phase {
        extra.push(prominence_phase(audio, frames));
    }
    let mut out = Vec::with_capacity(frames * (da + dt + derived.width()));
    for f in 0..frames {
        out.extend_from_slice(&audio[f * da..(f + 1) * da]);
        out.extend_from_slice(&text[f * dt..(f + 1) * dt]);
        for columns in &extra {
            let de = columns.len() / frames.max(1);
            out.extend_from_slice(&columns[f * de..(f + 1) * de]);
        }
    }
    out
}

/// `[a || t]` rows and the `derived` columns, normalised by the model's statistics.
pub(crate) fn condition_rows(
    audio: &[f32],
    text: &[f32],
    frames: usize,
    (mean, std): (&[f32], &[f32]),
    derived: DerivedColumns,
) -> Vec<f32> {
    let mut rows = raw_condition_rows(audio, text, frames, derived);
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
        let without = condition_rows(&audio, &rows, 3, (&mean, &std), DerivedColumns::default());
        let with = condition_rows(
            &audio,
            &rows,
            3,
            (&mean, &std),
            DerivedColumns {
                word_phase: true,
                prominence_phase: false,
            },
        );
        assert_eq!(without.len(), 3 * 3);
        assert_eq!(with.len(), 3 * (3 + WORD_PHASE_COLUMNS));
        let width = 3 + WORD_PHASE_COLUMNS;
        assert_eq!(with[0], 2.0, "audio (5 - 1) / 2");
        assert_eq!(with[width + 3], 0.0, "frame 1's onset column: (1 - 1) / 2");
    }

    /// Audio rows of the packed layout (zeros but the prosody) with a steady voiced pitch and
    /// a log energy that is flat but for one loud bump centred on `peak`.
    fn audio_with_bump(frames: usize, peak: usize) -> Vec<f32> {
        let width = ENERGY_COLUMN + 4;
        let mut rows = vec![0.0; frames * width];
        for f in 0..frames {
            let d = f as f32 - peak as f32;
            rows[f * width + PITCH_COLUMN] = 120.0;
            rows[f * width + ENERGY_COLUMN] = 10.0 + 3.0 * (-d * d / 8.0).exp();
        }
        rows
    }

    #[test]
    fn the_pitch_and_energy_columns_are_where_speech_rows_writes_them() {
        let params = engine_core::speech::FeatureParams::default();
        assert_eq!(
            PITCH_COLUMN,
            params.mfcc + params.mels,
            "prosody follows MFCC and log-mel"
        );
        assert_eq!(ENERGY_COLUMN, PITCH_COLUMN + 1, "energy follows pitch");
    }

    #[test]
    fn prominence_phase_peaks_on_the_energy_bump_and_decays_either_side() {
        let (frames, peak) = (60, 30);
        let phase = prominence_phase(&audio_with_bump(frames, peak), frames);
        let since = |f: usize| phase[f * PROMINENCE_PHASE_COLUMNS];
        let until = |f: usize| phase[f * PROMINENCE_PHASE_COLUMNS + 2];
        let top = since(peak);
        assert!(
            top > 0.5 && top <= 1.0,
            "a prominence's weight is (1 + strength) / 2: {top}"
        );
        assert_eq!(since(peak - 1), 0.0, "no prominence before the bump");
        assert!(
            (since(peak + 3) - top * (-1.0f32).exp()).abs() < 1e-6,
            "3 frames after"
        );
        assert!(
            (until(peak - 1) - top * (-1.0f32 / 3.0).exp()).abs() < 1e-6,
            "1 frame before"
        );
        assert_eq!(until(peak), 0.0, "no prominence after the bump");
        let slow = phase[(peak + 10) * PROMINENCE_PHASE_COLUMNS + 1];
        assert!(
            (slow - top * (-1.0f32).exp()).abs() < 1e-6,
            "10 frames on the 0.33 s decay"
        );
    }

    #[test]
    fn prominence_phase_moves_with_the_prominence_and_is_zero_without_prosody() {
        let frames = 60;
        let first = prominence_phase(&audio_with_bump(frames, 20), frames);
        let later = prominence_phase(&audio_with_bump(frames, 40), frames);
        let peak_of = |phase: &[f32]| {
            (0..frames)
                .max_by(|&a, &b| {
                    phase[a * PROMINENCE_PHASE_COLUMNS]
                        .total_cmp(&phase[b * PROMINENCE_PHASE_COLUMNS])
                })
                .unwrap()
        };
        assert_eq!(peak_of(&first), 20);
        assert_eq!(peak_of(&later), 40);
        let narrow = vec![1.0; frames * 5];
        assert!(prominence_phase(&narrow, frames).iter().all(|&v| v == 0.0));
    }

    #[test]
    fn both_derived_blocks_follow_the_text_in_order() {
        let frames = 60;
        let audio = audio_with_bump(frames, 30);
        let da = audio.len() / frames;
        let words: Vec<Option<f32>> = (0..frames).map(|f| (f >= 10).then_some(1.0)).collect();
        let text = text(&words);
        let derived = DerivedColumns {
            word_phase: true,
            prominence_phase: true,
        };
        let rows = raw_condition_rows(&audio, &text, frames, derived);
        let width = da + 2 + WORD_PHASE_COLUMNS + PROMINENCE_PHASE_COLUMNS;
        assert_eq!(
            derived.width(),
            WORD_PHASE_COLUMNS + PROMINENCE_PHASE_COLUMNS
        );
        assert_eq!(rows.len(), frames * width);
        assert_eq!(rows[10 * width + da + 2], 1.0, "the word onset at frame 10");
        let prominence = prominence_phase(&audio, frames);
        assert_eq!(
            rows[30 * width + da + 2 + WORD_PHASE_COLUMNS],
            prominence[30 * PROMINENCE_PHASE_COLUMNS],
            "the prominence block after the word block"
        );
    }
}
