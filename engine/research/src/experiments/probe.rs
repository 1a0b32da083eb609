//! What a gesture corpus gives away, measured before any model is trained on it: how well
//! the act of a window can be told from its posture alone, from posture and dynamics (the
//! evaluation's recogniser), and from dynamics alone; and whether its motion listens to its
//! speech (beat consistency of the motion's beats with the speech's own prosodic
//! prominences, against the same prominences shifted in time). It also says how much of the
//! recogniser's accuracy survives what a generator does to motion without changing its act:
//! the sampler's temporal filter, and jitter.

use engine_core::motion::{Clip, RoleMap, detect_family, gesture_joint_indices, parse_bvh};
use engine_core::rng::Rng;
use engine_core::speech::prosodic_events;
use engine_model::corpus::{
    CorpusError, PackedClip, PackedCorpus, Representation, Split, WindowSampler,
};
use engine_model::diffusion::sample::smooth_range;
use engine_model::metrics::realism::{beat_consistency, frame_speeds, motion_beats};
use engine_model::metrics::{
    ActRecogniser, dynamics_features, gesture_trajectories, posture_features, window_features,
};
use engine_perception::reasoning::ACTS;
use glam::DVec3;

use super::interval::normal_mean_interval;

/// The width (s) of the beat-consistency kernel against prosodic prominences: they come
/// about every half second, so the evaluation's 0.3 s kernel scores any motion beat near
/// one; 0.1 s tells an aligned beat from a shifted one.
pub const PROMINENCE_SIGMA: f64 = 0.1;
/// The time shift (s) of the control prominences.
pub const CONTROL_SHIFT: f64 = 1.0;

/// What is done to a probed window before the evaluation's recogniser reads it, to tell how
/// much of its accuracy rests on detail a generator is likely to change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Perturbation {
    /// The sampler's Gaussian filter along time, of this standard deviation in frames (read
    /// over the seed prefix too, as the sampler reads it at the seam).
    Filter(f32),
    /// Independent Gaussian noise of this standard deviation (normalised units) on every
    /// value after the seed prefix.
    Noise(f32),
}

impl std::fmt::Display for Perturbation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Perturbation::Filter(sigma) => write!(f, "filtered (sigma {sigma} frames)"),
            Perturbation::Noise(sd) => write!(f, "with noise of sd {sd}"),
        }
    }
}

impl Perturbation {
    /// The window's rows after the seed prefix, perturbed; `rng` draws the noise.
    pub(crate) fn apply(
        self,
        window: &[f32],
        seed_frames: usize,
        dim: usize,
        rng: &mut Rng,
    ) -> Vec<f32> {
        let frames = window.len() / dim;
        match self {
            Perturbation::Filter(sigma) => smooth_range(window, dim, sigma, seed_frames, frames),
            Perturbation::Noise(sd) => window[seed_frames * dim..]
                .iter()
                .map(|v| v + sd * rng.normal() as f32)
                .collect(),
        }
    }
}

/// The perturbations a probe reports by default: the sampler's filters of the dev sweeps
/// (0.7 frames, and 1.4, the shipped default), and noise about the size of what the x0
/// denoiser is handed at 2% and 10% of the schedule.
pub const DEFAULT_PERTURBATIONS: [Perturbation; 4] = [
    Perturbation::Filter(0.7),
    Perturbation::Filter(1.4),
    Perturbation::Noise(0.025),
    Perturbation::Noise(0.1),
];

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
    /// What the evaluation's recogniser is also measured under, on the same windows.
    pub perturbations: Vec<Perturbation>,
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
            perturbations: DEFAULT_PERTURBATIONS.to_vec(),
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
    /// Accuracy of the evaluation's recogniser on the same windows perturbed, per
    /// perturbation asked for.
    pub perturbed_accuracy: Vec<(Perturbation, f64)>,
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
        let recall: Vec<String> = engine_core::acts::TeachingAct::ALL
            .iter()
            .zip(&self.full_recall)
            .map(|(a, r)| format!("{} {:.0}%", a.name(), 100.0 * r))
            .collect();
        let perturbed = if self.perturbed_accuracy.is_empty() {
            String::new()
        } else {
            let each: Vec<String> = self
                .perturbed_accuracy
                .iter()
                .map(|(p, a)| format!("{p} {:.1}%", 100.0 * a))
                .collect();
            format!("recogniser on the same windows {}\n", each.join(", "))
        };
        format!(
            "split {}: {} windows, chance {:.1}%\n\
             posture-only recogniser (column means)      {:.1}%\n\
             recogniser (means, deviations, change)      {:.1}% (per act: {})\n\
             dynamics-only recogniser (deviations, change) {:.1}%\n\
             {}\
             beat consistency (sigma {} s) with the clip's own prominences {:.3}, shifted by {} s {:.3}; margin 95% interval [{:.3}, {:.3}] ({} clips, {:.2} prominences/s)\n",
            self.split,
            self.windows,
            100.0 / ACTS as f64,
            100.0 * self.posture_accuracy,
            100.0 * self.full_accuracy,
            recall.join(", "),
            100.0 * self.dynamics_accuracy,
            perturbed,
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
    let events = prosodic_events(
        &prosody_column(representation, audio, 0)?,
        &prosody_column(representation, audio, 1)?,
        representation.fps,
    );
    Ok(events.prominences.iter().map(|p| p.time).collect())
}

/// Column `k` of the stored prosody block (0 pitch, 1 energy) of packed audio rows (`frames x
/// audio_dim`), one value a frame.
pub fn prosody_column(
    representation: &Representation,
    audio: &[f32],
    k: usize,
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
    Ok(audio.chunks(da).map(|row| row[at + k] as f64).collect())
}

/// The prominences shifted by `shift` seconds round a clip of `length` seconds, so that their
/// number and spacing stay.
pub fn moved_round(prominences: &[f64], length: f64, shift: f64) -> Vec<f64> {
    prominences
        .iter()
        .map(|t| (t + shift).rem_euclid(length))
        .collect()
}

/// Beat consistency of motion beats with prominences, and with the prominences shifted by
/// `shift` seconds round a clip of `length` seconds ([`moved_round`]).
pub fn aligned_and_shifted(
    beats: &[f64],
    prominences: &[f64],
    length: f64,
    shift: f64,
    sigma: f64,
) -> (f64, f64) {
    (
        beat_consistency(beats, prominences, sigma),
        beat_consistency(beats, &moved_round(prominences, length, shift), sigma),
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
                    let act = w.main_act();
                    (w.gesture, act)
                })
                .collect())
        };
    let learn = draw(&train, options.training_windows, options.seed)?;
    let test = draw(&probed, options.windows, options.seed ^ 0xA5A5)?;
    let seed_frames = options.seed_frames;
    let generated = |w: &[f32]| w[seed_frames * dim..].to_vec();
    let labels: Vec<usize> = learn.iter().map(|w| w.1).collect();
    let test_labels: Vec<usize> = test.iter().map(|w| w.1).collect();
    let learn_rows: Vec<Vec<f32>> = learn.iter().map(|w| generated(&w.0)).collect();
    let fit = |f: &dyn Fn(&[f32], usize) -> Vec<f64>| {
        let features: Vec<Vec<f64>> = learn_rows.iter().map(|rows| f(rows, dim)).collect();
        ActRecogniser::fit(&features, &labels, ACTS)
    };
    let score = |recogniser: &ActRecogniser,
                 f: &dyn Fn(&[f32], usize) -> Vec<f64>,
                 windows: &[Vec<f32>]| {
        let mut per_act = [(0usize, 0usize); ACTS];
        for (rows, &label) in windows.iter().zip(&test_labels) {
            per_act[label].0 += 1;
            if recogniser.predict(&f(rows, dim)) == label {
                per_act[label].1 += 1;
            }
        }
        let right: usize = per_act.iter().map(|p| p.1).sum();
        (
            right as f64 / windows.len() as f64,
            per_act.map(|(n, r)| r as f64 / n.max(1) as f64),
        )
    };
    let plain: Vec<Vec<f32>> = test.iter().map(|w| generated(&w.0)).collect();
    let accuracy = |f: &dyn Fn(&[f32], usize) -> Vec<f64>| score(&fit(f), f, &plain).0;
    let full = fit(&window_features);
    let (full_accuracy, full_recall) = score(&full, &window_features, &plain);
    let mut rng = Rng::new(options.seed ^ 0x5A5A);
    let perturbed_accuracy = options
        .perturbations
        .iter()
        .map(|&p| {
            let windows: Vec<Vec<f32>> = test
                .iter()
                .map(|w| p.apply(&w.0, seed_frames, dim, &mut rng))
                .collect();
            (p, score(&full, &window_features, &windows).0)
        })
        .collect();
    let beats = beat_alignment(corpus, &probed, options.shift, options.sigma)?;
    Ok(ProbeReport {
        split: options.split,
        posture_accuracy: accuracy(&posture_features),
        full_accuracy,
        full_recall,
        dynamics_accuracy: accuracy(&dynamics_features),
        perturbed_accuracy,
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

/// A packed corpus's motion decoded on its own skeleton: the trajectories of the gesture
/// joints (in body sizes) the motion measures read, clip by clip.
pub(crate) struct CorpusMotion {
    header: Clip,
    joints: Vec<usize>,
    roles: RoleMap,
    frame_time: f64,
}

impl CorpusMotion {
    /// The decoder of `corpus`'s clips; an error when its skeleton lacks the gesture joints.
    pub(crate) fn of(corpus: &PackedCorpus) -> Result<CorpusMotion, CorpusError> {
        let header = parse_bvh(corpus.skeleton_bvh.as_bytes(), "the corpus skeleton")?;
        let skeleton = header.skeleton();
        let joints = gesture_joint_indices(skeleton).map_err(|e| CorpusError::Layout {
            path: "packed corpus".into(),
            message: format!("the corpus skeleton: {e}"),
        })?;
        let roles = detect_family(skeleton)?;
        Ok(CorpusMotion {
            header,
            joints,
            roles,
            frame_time: 1.0 / corpus.representation.fps,
        })
    }

    /// One clip's gesture-joint trajectories, frame by frame.
    pub(crate) fn trajectories(&self, clip: &PackedClip) -> Result<Vec<Vec<DVec3>>, CorpusError> {
        let skeleton = self.header.skeleton();
        let motion = engine_model::corpus::decode_gesture(
            skeleton,
            &self.joints,
            &clip.gesture,
            self.frame_time,
        )?;
        Ok(gesture_trajectories(&motion, &self.roles))
    }
}

/// Mean beat consistency of the clips' motion with their own prominences and with the
/// prominences shifted by `shift` seconds round the clip.
fn beat_alignment(
    corpus: &PackedCorpus,
    probed: &PackedCorpus,
    shift: f64,
    sigma: f64,
) -> Result<BeatAlignment, CorpusError> {
    let decoder = CorpusMotion::of(corpus)?;
    let fps = corpus.representation.fps;
    let (mut aligned, mut shifted, mut count, mut seconds) = (0.0, 0.0, 0, 0.0);
    let mut margins = Vec::with_capacity(probed.clips.len());
    for clip in &probed.clips {
        let speeds = frame_speeds(&decoder.trajectories(clip)?, fps);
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
    Ok(BeatAlignment {
        aligned: aligned / n,
        shifted: shifted / n,
        margin: normal_mean_interval(&margins),
        prominence_rate: count as f64 / seconds.max(1e-9),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two columns over 10 frames: a constant, and an alternation of +-1.
    fn window() -> Vec<f32> {
        (0..10)
            .flat_map(|f| [2.0, if f % 2 == 0 { 1.0 } else { -1.0 }])
            .collect()
    }

    #[test]
    fn perturbations_return_the_frames_after_the_seed_changed_as_named() {
        let rows = window();
        let mut rng = Rng::new(3);
        for quiet in [Perturbation::Filter(0.0), Perturbation::Noise(0.0)] {
            assert_eq!(quiet.apply(&rows, 4, 2, &mut rng), rows[8..].to_vec());
        }
        let filtered = Perturbation::Filter(1.0).apply(&rows, 4, 2, &mut rng);
        assert_eq!(filtered.len(), 12);
        // Away from the held last edge the alternation is all but gone, the constant kept.
        for f in 0..3 {
            assert!((filtered[2 * f] - 2.0).abs() < 1e-5, "{filtered:?}");
            assert!(filtered[2 * f + 1].abs() < 0.05, "{filtered:?}");
        }
        let long: Vec<f32> = vec![0.0; 2 * 5000];
        let noisy = Perturbation::Noise(0.1).apply(&long, 0, 2, &mut rng);
        let sd = (noisy.iter().map(|v| (v * v) as f64).sum::<f64>() / noisy.len() as f64).sqrt();
        assert!((sd - 0.1).abs() < 0.005, "{sd}");
        assert_ne!(
            Perturbation::Noise(0.1).apply(&long, 0, 2, &mut rng),
            noisy,
            "each call draws fresh noise"
        );
    }

    #[test]
    fn perturbations_name_their_size() {
        assert_eq!(
            Perturbation::Filter(0.7).to_string(),
            "filtered (sigma 0.7 frames)"
        );
        assert_eq!(
            Perturbation::Noise(0.025).to_string(),
            "with noise of sd 0.025"
        );
    }
}
