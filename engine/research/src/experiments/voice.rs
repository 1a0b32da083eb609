//! Does a teacher's recorded voice drive the gesture as well as the project's TTS? Two
//! measures: the beat consistency of the generated motion with the speech's word onsets and
//! prosodic prominences (each beside a time-shifted control, so that a score that any motion
//! would get is visible), over several noise seeds; and how far the speech features of one
//! recording at two rates and layouts lie apart, in units of the model's feature spread.

use std::path::Path;

use engine_core::motion::detect_family;
use engine_core::speech::{
    FeatureParams, Recording, Tts, Utterance, WordVectors, encoded_wav_bytes, features,
    format_textgrid, prosodic_events, read_recording, resample,
};
use engine_model::diffusion::{Conditions, DiffusionError, RapidMotion, SampleOptions};
use engine_model::metrics::gesture_trajectories;
use engine_model::metrics::realism::{frame_speeds, motion_beats};
use engine_perception::reasoning::Plan;

use super::probe::{CONTROL_SHIFT, PROMINENCE_SIGMA, aligned_and_shifted};

/// Beat consistency (kernel [`PROMINENCE_SIGMA`]) of one utterance's gestures, one value per
/// noise seed; the controls shift the events by [`CONTROL_SHIFT`] round the utterance.
#[derive(Debug, Clone, PartialEq)]
pub struct BeatAlignment {
    /// With the words' onsets.
    pub words: Vec<f64>,
    /// With the word onsets shifted.
    pub words_shifted: Vec<f64>,
    /// With the prosodic prominences measured from the audio.
    pub prominences: Vec<f64>,
    /// With the prominences shifted.
    pub prominences_shifted: Vec<f64>,
    /// Motion beats per second of speech, per seed.
    pub beat_rate: Vec<f64>,
}

/// The prosodic prominences of an utterance's audio, at the feature rate the model reads.
pub fn prominence_times(
    utterance: &Utterance,
    fps: f64,
    rate: u32,
) -> Result<Vec<f64>, DiffusionError> {
    let audio =
        resample(&utterance.audio, rate).map_err(|e| DiffusionError::Input(e.to_string()))?;
    let params = FeatureParams {
        fps,
        ..FeatureParams::default()
    };
    let f = features(&audio, &params, None).map_err(|e| DiffusionError::Input(e.to_string()))?;
    let pitch: Vec<f64> = f.prosody.iter().map(|p| p[0]).collect();
    let energy: Vec<f64> = f.prosody.iter().map(|p| p[1]).collect();
    Ok(prosodic_events(&pitch, &energy, fps)
        .prominences
        .iter()
        .map(|p| p.time)
        .collect())
}

/// Generates the gesture of `plan` spoken as `utterance` once per seed (the options' other
/// settings kept) and scores each against the speech's events.
pub fn beat_alignment(
    model: &RapidMotion,
    plan: &Plan,
    utterance: &Utterance,
    vectors: &WordVectors,
    options: &SampleOptions,
    seeds: &[u64],
) -> Result<BeatAlignment, DiffusionError> {
    let rep = &model.meta.representation;
    let conditions = Conditions::from_plan(plan, utterance, vectors, rep)?;
    let duration = utterance.audio.duration();
    let onsets: Vec<f64> = utterance.words.iter().map(|w| w.start).collect();
    let prominences = prominence_times(utterance, rep.fps, rep.speech_rate)?;
    let mut out = BeatAlignment {
        words: Vec::new(),
        words_shifted: Vec::new(),
        prominences: Vec::new(),
        prominences_shifted: Vec::new(),
        beat_rate: Vec::new(),
    };
    for &seed in seeds {
        let rows = model.generate(
            &conditions,
            None,
            &SampleOptions {
                seed,
                ..options.clone()
            },
        )?;
        let clip = model.to_clip(&rows)?;
        let roles =
            detect_family(clip.skeleton()).map_err(|e| DiffusionError::Input(e.to_string()))?;
        let fps = clip.fps();
        let beats = motion_beats(
            &frame_speeds(&gesture_trajectories(&clip, &roles), fps),
            fps,
        );
        let score = |events: &[f64]| {
            aligned_and_shifted(&beats, events, duration, CONTROL_SHIFT, PROMINENCE_SIGMA)
        };
        let (words, words_shifted) = score(&onsets);
        out.words.push(words);
        out.words_shifted.push(words_shifted);
        let (aligned, moved) = score(&prominences);
        out.prominences.push(aligned);
        out.prominences_shifted.push(moved);
        out.beat_rate.push(beats.len() as f64 / duration.max(1e-9));
    }
    Ok(out)
}

/// How far apart two renditions' speech features lie, block by block, in the model's units
/// (each column divided by its training spread).
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureAgreement {
    /// Per audio block (name, columns): the mean and the 95th percentile of |difference|
    /// over frames and columns.
    pub blocks: Vec<(String, usize, f64, f64)>,
    /// Frames compared.
    pub frames: usize,
}

/// Compares the audio conditions `a` and `b` (rows as `Conditions` holds them, the same
/// utterance) after the model's normalisation.
pub fn feature_agreement(model: &RapidMotion, a: &Conditions, b: &Conditions) -> FeatureAgreement {
    let rep = &model.meta.representation;
    let width = rep.audio_dim();
    let frames = a.frames.min(b.frames);
    let mut blocks = Vec::new();
    let mut first = 0;
    for (name, columns) in &rep.audio {
        let mut diffs: Vec<f64> = Vec::with_capacity(frames * columns);
        for f in 0..frames {
            for c in first..first + columns {
                let std = model
                    .meta
                    .condition_std
                    .get(c)
                    .copied()
                    .unwrap_or(1.0)
                    .max(1e-6);
                let d = (a.audio[f * width + c] - b.audio[f * width + c]) / std;
                diffs.push(d.abs() as f64);
            }
        }
        diffs.sort_by(f64::total_cmp);
        let mean = diffs.iter().sum::<f64>() / diffs.len().max(1) as f64;
        let p95 = diffs
            .get(((diffs.len() as f64 * 0.95) as usize).min(diffs.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0);
        blocks.push((name.clone(), *columns, mean, p95));
        first += columns;
    }
    FeatureAgreement { blocks, frames }
}

/// One version of the speech and its gestures' scores.
#[derive(Debug, Clone, PartialEq)]
pub struct VoiceVersion {
    /// What it is.
    pub name: String,
    /// Its speech.
    pub utterance: Utterance,
    /// The scores of its gestures.
    pub scores: BeatAlignment,
}

/// The comparison of a recording with the TTS saying its words.
#[derive(Debug, Clone, PartialEq)]
pub struct VoiceComparison {
    /// The recording at 44.1 kHz stereo 24-bit with a TextGrid, the recording at 16 kHz mono
    /// 16-bit, and espeak-ng's rendition, in that order.
    pub versions: Vec<VoiceVersion>,
    /// Words read back from the TextGrid.
    pub textgrid_words: usize,
    /// Channels read back from the 44.1 kHz file.
    pub channels: u16,
    /// The speech features of the two encodings against each other.
    pub agreement: FeatureAgreement,
}

fn encode(
    path: &Path,
    audio: &engine_core::speech::Audio,
    rate: u32,
    channels: u16,
    bits: u16,
) -> Result<(), DiffusionError> {
    let input = |e: String| DiffusionError::Input(format!("{}: {e}", path.display()));
    let audio = resample(audio, rate).map_err(|e| input(e.to_string()))?;
    let bytes = encoded_wav_bytes(&audio, channels, bits).map_err(|e| input(e.to_string()))?;
    engine_core::io::write_atomic(path, &bytes).map_err(|e| input(e.to_string()))
}

/// Re-encodes an aligned recording as a recorder would write it (44.1 kHz stereo 24-bit, its
/// alignment as a Praat TextGrid) and at 16 kHz mono 16-bit, in `scratch`, reads both back
/// through the recording readers, has espeak-ng say the same words, and scores every
/// version's gestures in `act` over `seeds`.
pub fn compare_voices(
    model: &RapidMotion,
    original: &Recording,
    act: engine_core::acts::TeachingAct,
    options: &SampleOptions,
    seeds: &[u64],
    scratch: &Path,
) -> Result<VoiceComparison, DiffusionError> {
    let input = |e: String| DiffusionError::Input(e);
    let words = original
        .words
        .clone()
        .ok_or_else(|| input(format!("{} has no word alignment", original.path.display())))?;
    let grid = scratch.join("recording.TextGrid");
    engine_core::io::write_atomic(
        &grid,
        format_textgrid(&words, original.audio.duration()).as_bytes(),
    )
    .map_err(|e| input(e.to_string()))?;
    let hi = scratch.join("recording_44k1_stereo_24bit.wav");
    encode(&hi, &original.audio, 44_100, 2, 24)?;
    let lo = scratch.join("recording_16k_mono_16bit.wav");
    encode(&lo, &original.audio, 16_000, 1, 16)?;
    let hi = read_recording(&hi, Some(&grid)).map_err(|e| input(e.to_string()))?;
    let lo = read_recording(&lo, Some(&grid)).map_err(|e| input(e.to_string()))?;
    let plan = Plan::of_recording(act, &hi).map_err(|e| input(e.to_string()))?;
    let tts = Tts::default()
        .synthesize(&plan.speech)
        .map_err(|e| input(e.to_string()))?;
    let vectors = WordVectors::embedded();
    let mut versions = Vec::new();
    for (name, utterance) in [
        (
            "recording, 44.1 kHz stereo 24-bit, TextGrid",
            hi.utterance(),
        ),
        ("recording, 16 kHz mono 16-bit, TextGrid", lo.utterance()),
        ("espeak-ng, the same words", tts),
    ] {
        let scores = beat_alignment(model, &plan, &utterance, &vectors, options, seeds)?;
        versions.push(VoiceVersion {
            name: name.into(),
            utterance,
            scores,
        });
    }
    let rep = &model.meta.representation;
    let agreement = feature_agreement(
        model,
        &Conditions::from_plan(&plan, &versions[0].utterance, &vectors, rep)?,
        &Conditions::from_plan(&plan, &versions[1].utterance, &vectors, rep)?,
    );
    Ok(VoiceComparison {
        versions,
        textgrid_words: hi.words.as_ref().map_or(0, Vec::len),
        channels: hi.channels,
        agreement,
    })
}
