//! What a gesture corpus gives away, measured before any model is trained on it: how well
//! the act of a window can be told from its posture alone, from posture and dynamics (the
//! evaluation's recogniser), and from dynamics alone; and whether its motion listens to its
//! speech (beat consistency of the motion's beats with the speech's own prosodic
//! prominences, against the same prominences shifted in time).

use crate::corpus::{CorpusError, PackedCorpus, Representation, Split, WindowSampler};
use crate::metrics::realism::{beat_consistency, frame_speeds, motion_beats};
use crate::metrics::{
    ActRecogniser, dynamics_features, gesture_trajectories, posture_features, window_features,
};
use crate::motion::{detect_family, gesture_joint_indices, parse_bvh};
use crate::reasoning::ACTS;
use crate::rng::Rng;
use crate::speech::prosodic_events;

/// The width (s) of the beat-consistency kernel against prosodic prominences: they come
/// about every half second, so the evaluation's 0.3 s kernel scores any motion beat near
/// one; 0.1 s tells an aligned beat from a shifted one.
pub const PROMINENCE_SIGMA: f64 = 0.1;
/// The time shift (s) of the control prominences.
pub const CONTROL_SHIFT: f64 = 1.0;

/// What to probe.
#[derive(Debug, Clone)]
pub struct ProbeOptions {
    /// The split whose windows are recognised and whose clips are scored (the recognisers
    /// learn from train).
    pub split: Split,
    /// Training windows for the recognisers.
    pub training_windows: usize,
    /// Windows recognised.
    pub windows: usize,
    /// Window length in frames (after a seed prefix of `seed_frames`, as the models see it).
    pub length: usize,
    /// Seed prefix frames skipped before each window.
    pub seed_frames: usize,
    /// Time shift of the control prominences (s).
    pub shift: f64,
    /// Width of the beat-consistency kernel (s), [`PROMINENCE_SIGMA`] by default.
    pub sigma: f64,
    /// Seed of the window draws.
    pub seed: u64,
}

impl Default for ProbeOptions {
    fn default() -> Self {
        ProbeOptions {
            split: Split::Test,
            training_windows: 1600,
            windows: 800,
            length: 120,
            seed_frames: 30,
            shift: CONTROL_SHIFT,
            sigma: PROMINENCE_SIGMA,
            seed: 5,
        }
    }
}

/// The probe's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeReport {
    /// The split probed.
    pub split: Split,
    /// Accuracy of the posture-only recogniser (column means).
    pub posture_accuracy: f64,
    /// Accuracy of the evaluation's recogniser (means, deviations and mean absolute change).
    pub full_accuracy: f64,
    /// Per act, the evaluation's recogniser's recall (share of the act's windows named right).
    pub full_recall: [f64; ACTS],
    /// Accuracy of the dynamics-only recogniser (deviations and mean absolute change).
    pub dynamics_accuracy: f64,
    /// Windows recognised.
    pub windows: usize,
    /// Clips whose beats were scored.
    pub clips: usize,
    /// Mean beat consistency against the clip's own prominences.
    pub beat_aligned: f64,
    /// Mean beat consistency against the prominences shifted by `shift` seconds (wrapping
    /// round the clip, so that their number and spacing stay the same).
    pub beat_shifted: f64,
    /// 95% interval of the mean per-clip margin, aligned minus shifted (normal
    /// approximation over clips).
    pub beat_margin: (f64, f64),
    /// The shift (s).
    pub shift: f64,
    /// The kernel width (s).
    pub sigma: f64,
    /// Mean prominences per second of speech.
    pub prominence_rate: f64,
}

impl ProbeReport {
    /// The report as text, one figure per line.
    pub fn text(&self) -> String {
        let recall: Vec<String> = crate::acts::TeachingAct::ALL
            .iter()
            .zip(&self.full_recall)
            .map(|(a, r)| format!("{} {:.0}%", a.name(), 100.0 * r))
            .collect();
        format!(
            "split {}: {} windows, chance {:.1}%\n\
             posture-only recogniser (column means)      {:.1}%\n\
             recogniser (means, deviations, change)      {:.1}% (per act: {})\n\
             dynamics-only recogniser (deviations, change) {:.1}%\n\
             beat consistency (sigma {} s) with the clip's own prominences {:.3}, shifted by {} s {:.3}; margin 95% interval [{:.3}, {:.3}] ({} clips, {:.2} prominences/s)\n",
            self.split,
            self.windows,
            100.0 / ACTS as f64,
            100.0 * self.posture_accuracy,
            100.0 * self.full_accuracy,
            recall.join(", "),
            100.0 * self.dynamics_accuracy,
            self.sigma,
            self.beat_aligned,
            self.shift,
            self.beat_shifted,
            self.beat_margin.0,
            self.beat_margin.1,
            self.clips,
            self.prominence_rate,
        )
    }
}

/// The times (s) of the prosodic prominences in rows of packed audio features (`frames x
/// audio_dim`), from their stored pitch and energy columns.
pub fn row_prominences(
    representation: &Representation,
    audio: &[f32],
) -> Result<Vec<f64>, CorpusError> {
    let mut offset = 0;
    let mut found = None;
    for (name, width) in &representation.audio {
        if name == "prosody" && *width >= 2 {
            found = Some(offset);
        }
        offset += width;
    }
    let at = found.ok_or_else(|| CorpusError::Layout {
        path: "packed corpus".into(),
        message: "the audio features have no prosody block (pitch, energy)".into(),
    })?;
    let da = representation.audio_dim();
    let column =
        |k: usize| -> Vec<f64> { audio.chunks(da).map(|row| row[at + k] as f64).collect() };
    let events = prosodic_events(&column(0), &column(1), representation.fps);
    Ok(events.prominences.iter().map(|p| p.time).collect())
}

/// Beat consistency of motion beats with prominences, and with the prominences shifted by
/// `shift` seconds round a clip of `length` seconds (so that their number and spacing stay).
pub fn aligned_and_shifted(
    beats: &[f64],
    prominences: &[f64],
    length: f64,
    shift: f64,
    sigma: f64,
) -> (f64, f64) {
    let moved: Vec<f64> = prominences
        .iter()
        .map(|t| (t + shift).rem_euclid(length))
        .collect();
    (
        beat_consistency(beats, prominences, sigma),
        beat_consistency(beats, &moved, sigma),
    )
}

/// Probes a packed corpus.
pub fn probe(corpus: &PackedCorpus, options: &ProbeOptions) -> Result<ProbeReport, CorpusError> {
    let train = corpus.only(Split::Train);
    let probed = if corpus.has_splits() {
        corpus.only(options.split)
    } else {
        corpus.clone()
    };
    if probed.clips.is_empty() {
        return Err(CorpusError::Layout {
            path: "packed corpus".into(),
            message: format!("no {} clips", options.split),
        });
    }
    let dim = corpus.representation.gesture_dim();
    let draw =
        |c: &PackedCorpus, n: usize, seed: u64| -> Result<Vec<(Vec<f32>, usize)>, CorpusError> {
            let sampler = WindowSampler::new(c, options.length, options.seed_frames, seed)?;
            let mut rng = Rng::new(seed);
            Ok((0..n.max(ACTS))
                .map(|i| {
                    let w = sampler.draw_with_act(&mut rng, i % ACTS, 400);
                    (w.generated_gesture(dim).to_vec(), w.main_act())
                })
                .collect())
        };
    let learn = draw(&train, options.training_windows, options.seed)?;
    let test = draw(&probed, options.windows, options.seed ^ 0xA5A5)?;
    let labels: Vec<usize> = learn.iter().map(|w| w.1).collect();
    let test_labels: Vec<usize> = test.iter().map(|w| w.1).collect();
    let recall = |f: &dyn Fn(&[f32], usize) -> Vec<f64>| {
        let features: Vec<Vec<f64>> = learn.iter().map(|w| f(&w.0, dim)).collect();
        let recogniser = ActRecogniser::fit(&features, &labels, ACTS);
        let mut per_act = [(0usize, 0usize); ACTS];
        for (w, &label) in test.iter().zip(&test_labels) {
            per_act[label].0 += 1;
            if recogniser.predict(&f(&w.0, dim)) == label {
                per_act[label].1 += 1;
            }
        }
        let right: usize = per_act.iter().map(|p| p.1).sum();
        (
            right as f64 / test.len() as f64,
            per_act.map(|(n, r)| r as f64 / n.max(1) as f64),
        )
    };
    let (full_accuracy, full_recall) = recall(&window_features);
    let beats = beat_alignment(corpus, &probed, options.shift, options.sigma)?;
    Ok(ProbeReport {
        split: options.split,
        posture_accuracy: recall(&posture_features).0,
        full_accuracy,
        full_recall,
        dynamics_accuracy: recall(&dynamics_features).0,
        windows: test.len(),
        clips: probed.clips.len(),
        beat_aligned: beats.aligned,
        beat_shifted: beats.shifted,
        beat_margin: beats.margin,
        shift: options.shift,
        sigma: options.sigma,
        prominence_rate: beats.prominence_rate,
    })
}

/// Beat consistency of a corpus's motion with its speech.
struct BeatAlignment {
    aligned: f64,
    shifted: f64,
    margin: (f64, f64),
    prominence_rate: f64,
}

/// Mean beat consistency of the clips' motion with their own prominences and with the
/// prominences shifted by `shift` seconds round the clip.
fn beat_alignment(
    corpus: &PackedCorpus,
    probed: &PackedCorpus,
    shift: f64,
    sigma: f64,
) -> Result<BeatAlignment, CorpusError> {
    let header = parse_bvh(corpus.skeleton_bvh.as_bytes(), "the corpus skeleton")?;
    let skeleton = header.skeleton();
    let joints = gesture_joint_indices(skeleton).map_err(|name| CorpusError::Layout {
        path: "packed corpus".into(),
        message: format!("the corpus skeleton has no {name} joint"),
    })?;
    let roles = detect_family(skeleton)?;
    let fps = corpus.representation.fps;
    let (mut aligned, mut shifted, mut count, mut seconds) = (0.0, 0.0, 0, 0.0);
    let mut margins = Vec::with_capacity(probed.clips.len());
    for clip in &probed.clips {
        let motion = crate::corpus::decode_gesture(skeleton, &joints, &clip.gesture, 1.0 / fps)?;
        let speeds = frame_speeds(&gesture_trajectories(&motion, &roles), fps);
        let beats = motion_beats(&speeds, fps);
        let prominences = row_prominences(&corpus.representation, &clip.audio)?;
        let length = clip.frames as f64 / fps;
        let (a, s) = aligned_and_shifted(&beats, &prominences, length, shift, sigma);
        count += prominences.len();
        seconds += length;
        aligned += a;
        shifted += s;
        margins.push(a - s);
    }
    let n = probed.clips.len() as f64;
    let mean = margins.iter().sum::<f64>() / n;
    let sd = (margins.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    let half = 1.96 * sd / n.sqrt();
    Ok(BeatAlignment {
        aligned: aligned / n,
        shifted: shifted / n,
        margin: (mean - half, mean + half),
        prominence_rate: count as f64 / seconds.max(1e-9),
    })
}
