//! The conditioning ablation (paper 4.3, Table 1, Figure 4): what one model does with each
//! act, measured on world joint positions. For every act, clips are generated on held-out
//! speech with that act forced, and their motion statistics, act separation, act recognition
//! (clip-level and frame by frame on clips whose schedule switches act halfway) and realism
//! (velocity and acceleration histograms against the corpus, beat consistency with the
//! speech's onsets) are reported. The same measures on the corpus windows give the reference.

use engine_core::acts::TeachingAct;
use engine_core::motion::detect_family;
use engine_core::rng::Rng;
use engine_model::corpus::{PackedCorpus, Window, WindowSampler};
use engine_model::diffusion::RapidMotion;
use engine_model::diffusion::{Conditioning, DiffusionError, TrainConfig};
use engine_model::diffusion::{Conditions, SampleOptions};
use engine_model::metrics::realism::{
    beat_consistency, frame_accelerations, frame_speeds, hellinger_of, motion_beats,
};
use engine_model::metrics::separation::{between_within_ratio, normalise_columns, silhouette};
use engine_model::metrics::{
    ActRecogniser, MotionStats, gesture_trajectories, motion_stats, window_features,
};
use engine_perception::reasoning::{ACTS, main_act, one_hot};

/// Frames of the sliding window the per-frame recogniser looks at.
pub const FRAME_WINDOW: usize = 30;
/// Sigma of the beat consistency, seconds.
pub const BEAT_SIGMA: f64 = 0.3;

/// What to generate.
#[derive(Debug, Clone)]
pub struct AblationOptions {
    /// Clips per act.
    pub clips_per_act: usize,
    /// Scheduled (two-act) clips for the per-frame accuracy.
    pub scheduled_clips: usize,
    /// Corpus windows the recognisers are trained on.
    pub training_windows: usize,
    /// Sampling knobs (seeds are fixed per clip from `sample.seed`).
    pub sample: SampleOptions,
    /// Seed of the window draws.
    pub seed: u64,
    /// Frames at the start of every clip left out of the motion statistics: a generated clip
    /// continues the seed of a window of another act, and its first frames are the blend out
    /// of that act, not the act asked for. The corpus windows are trimmed alike.
    pub settle_frames: usize,
    /// Seconds generated per clip after the seed, window after window. The paper measures
    /// whole utterances; over a single 4-s model window the statistics of a style depend
    /// much on how many stressed words the window happens to hold (the default 5 s plus the
    /// 1-s seed fits 88% of the procedural corpus's clips).
    pub clip_seconds: f64,
    /// The split generated for (dev for tuning, test for the final report); the recognisers
    /// learn from train. A corpus without a split table has only dev, its held-out clips.
    pub split: engine_model::corpus::Split,
}

impl Default for AblationOptions {
    fn default() -> Self {
        AblationOptions {
            clips_per_act: 8,
            scheduled_clips: 16,
            training_windows: 800,
            sample: SampleOptions::default(),
            seed: 11,
            settle_frames: 15,
            clip_seconds: 5.0,
            split: engine_model::corpus::Split::Dev,
        }
    }
}

/// The statistics columns of the tables, in order.
pub const STAT_NAMES: [&str; 6] = [
    "amplitude",
    "velocity",
    "jerk",
    "average jerk",
    "energy",
    "range",
];

fn stat_row(s: &MotionStats) -> Vec<f64> {
    vec![
        s.amplitude,
        s.velocity,
        s.jerk,
        s.average_jerk,
        s.energy,
        s.range,
    ]
}

/// Frames of a clip of `seconds` at `fps`, at least the per-frame recogniser's window.
fn clip_frames(seconds: f64, fps: f64) -> usize {
    ((seconds * fps).round().max(0.0) as usize).max(FRAME_WINDOW)
}

/// What one model (or the corpus) does with the acts.
#[derive(Debug, Clone, PartialEq)]
pub struct ActReport {
    /// Mean statistics per act (rows in `TeachingAct::ALL` order, columns [`STAT_NAMES`]).
    pub per_act: Vec<Vec<f64>>,
    /// `per_act` divided by each column's maximum over the acts (Table 1's form).
    pub normalised: Vec<Vec<f64>>,
    /// Distances between acts on the normalised statistics.
    pub distances: Vec<Vec<f64>>,
    /// Between-act over within-act distance of the clips' normalised statistics (after the
    /// settle frames).
    pub separation: Option<f64>,
    /// The same ratio over the whole generated clip, the blend out of the seed included.
    pub separation_whole_clip: Option<f64>,
    /// Silhouette of the clips by act.
    pub silhouette: Option<f64>,
    /// Share of clips whose act the clip-level recogniser names (None for the corpus).
    pub accuracy: Option<f64>,
    /// `confusion[requested][recognised]`.
    pub confusion: Vec<Vec<usize>>,
    /// Share of frames of scheduled clips whose scheduled act the frame recogniser names.
    pub frame_accuracy: Option<f64>,
    /// Hellinger distance of the speed histogram to the corpus's.
    pub hellinger_velocity: f64,
    /// Hellinger distance of the acceleration histogram to the corpus's.
    pub hellinger_acceleration: f64,
    /// Beat consistency of motion beats with the speech's onsets.
    pub beat_consistency: f64,
    /// What each clip contributed, for figures pooled over training seeds.
    pub clips: ActClips,
}

/// The per-clip measurements behind an [`ActReport`], in clip order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ActClips {
    /// The act each clip was asked for (for the corpus: its own).
    pub acts: Vec<usize>,
    /// Each clip's statistics (columns [`STAT_NAMES`], after the settle frames).
    pub stats: Vec<Vec<f64>>,
    /// The same divided by the per-column maxima of the act means (what separation measures).
    pub normalised: Vec<Vec<f64>>,
    /// 1 where the clip-level recogniser named the act asked for, else 0 (empty for the
    /// corpus).
    pub recognised: Vec<f64>,
    /// Per scheduled clip: frames whose scheduled act the frame recogniser named, and frames
    /// looked at.
    pub frames: Vec<(f64, f64)>,
    /// Each clip's beat consistency with its speech's onsets.
    pub beats: Vec<f64>,
}

/// Onset times (s) of a window's speech: peaks of the onset-strength column (the last audio
/// column of the packed corpus) above its mean plus one standard deviation.
fn onsets(audio: &[f32], audio_dim: usize, fps: f64) -> Vec<f64> {
    let column: Vec<f64> = audio
        .chunks(audio_dim)
        .map(|row| row[audio_dim - 1] as f64)
        .collect();
    let n = column.len().max(1) as f64;
    let mean = column.iter().sum::<f64>() / n;
    let std = (column.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    (1..column.len().saturating_sub(1))
        .filter(|&i| {
            column[i] > mean + std && column[i] >= column[i - 1] && column[i] > column[i + 1]
        })
        .map(|i| i as f64 / fps)
        .collect()
}

/// Mean statistics per act (rows in `TeachingAct::ALL` order; NaN for an act without clips,
/// shown as "-").
fn act_means(stats: &[(usize, MotionStats)]) -> Vec<Vec<f64>> {
    per_act_means(stats.iter().map(|(act, s)| (*act, stat_row(s))))
}

/// Mean statistics rows per act of `(act, row)` pairs (columns [`STAT_NAMES`]; NaN for an
/// act without rows).
pub(crate) fn per_act_means<R: AsRef<[f64]>>(
    rows: impl IntoIterator<Item = (usize, R)>,
) -> Vec<Vec<f64>> {
    let mut per_act = vec![vec![0.0; STAT_NAMES.len()]; ACTS];
    let mut counts = [0usize; ACTS];
    for (act, row) in rows {
        for (p, v) in per_act[act].iter_mut().zip(row.as_ref()) {
            *p += v;
        }
        counts[act] += 1;
    }
    for (row, &n) in per_act.iter_mut().zip(&counts) {
        row.iter_mut()
            .for_each(|v| *v = if n == 0 { f64::NAN } else { *v / n as f64 });
    }
    per_act
}

/// Clip statistics divided by the per-column maxima of their act means (the act table's
/// scale), with the clips' acts.
fn normalised_clips(stats: &[(usize, MotionStats)]) -> (Vec<Vec<f64>>, Vec<usize>) {
    let per_act = act_means(stats);
    let max: Vec<f64> = (0..STAT_NAMES.len())
        .map(|k| {
            // f64::max passes over the NaN of an act without clips.
            per_act.iter().map(|r| r[k].abs()).fold(1e-12, f64::max)
        })
        .collect();
    let rows = stats
        .iter()
        .map(|(_, s)| stat_row(s).iter().zip(&max).map(|(v, m)| v / m).collect())
        .collect();
    (rows, stats.iter().map(|(a, _)| *a).collect())
}

/// Accumulates clips of one source (a model, or the corpus).
struct Collector {
    settle_frames: usize,
    stats: Vec<(usize, MotionStats)>,
    whole_clip: Vec<(usize, MotionStats)>,
    speeds: Vec<f64>,
    accelerations: Vec<f64>,
    beat_scores: Vec<f64>,
}

impl Collector {
    fn new(settle_frames: usize) -> Collector {
        Collector {
            settle_frames,
            stats: Vec::new(),
            whole_clip: Vec::new(),
            speeds: Vec::new(),
            accelerations: Vec::new(),
            beat_scores: Vec::new(),
        }
    }

    fn add(
        &mut self,
        model: &RapidMotion,
        rows: &[f32],
        act: usize,
        onset_times: &[f64],
    ) -> Result<(), DiffusionError> {
        let clip = model.to_clip(rows)?;
        let roles =
            detect_family(clip.skeleton()).map_err(|e| DiffusionError::Input(e.to_string()))?;
        let trajectories = gesture_trajectories(&clip, &roles);
        let fps = clip.fps();
        let speeds = frame_speeds(&trajectories, fps);
        self.beat_scores.push(beat_consistency(
            &motion_beats(&speeds, fps),
            onset_times,
            BEAT_SIGMA,
        ));
        self.speeds.extend(&speeds);
        self.accelerations
            .extend(frame_accelerations(&trajectories, fps));
        let settled = &trajectories[self.settle_frames.min(trajectories.len())..];
        self.stats.push((act, motion_stats(settled, fps)));
        self.whole_clip
            .push((act, motion_stats(&trajectories, fps)));
        Ok(())
    }

    fn report(
        &self,
        reference: Option<&Collector>,
        confusion: Vec<Vec<usize>>,
        recognised: Vec<f64>,
        frames: Vec<(f64, f64)>,
    ) -> ActReport {
        let accuracy = (!recognised.is_empty())
            .then(|| recognised.iter().sum::<f64>() / recognised.len() as f64);
        let seen: f64 = frames.iter().map(|f| f.1).sum();
        let frame_accuracy = (seen > 0.0).then(|| frames.iter().map(|f| f.0).sum::<f64>() / seen);
        let per_act = act_means(&self.stats);
        let normalised = normalise_columns(&per_act);
        let (clip_rows, labels) = normalised_clips(&self.stats);
        let (whole_rows, whole_labels) = normalised_clips(&self.whole_clip);
        let reference = reference.unwrap_or(self);
        ActReport {
            distances: engine_model::metrics::separation::distance_matrix(&normalised),
            per_act,
            normalised,
            separation: between_within_ratio(&clip_rows, &labels),
            separation_whole_clip: between_within_ratio(&whole_rows, &whole_labels),
            silhouette: silhouette(&clip_rows, &labels),
            accuracy,
            confusion,
            frame_accuracy,
            hellinger_velocity: hellinger_of(&self.speeds, &reference.speeds),
            hellinger_acceleration: hellinger_of(&self.accelerations, &reference.accelerations),
            beat_consistency: self.beat_scores.iter().sum::<f64>()
                / self.beat_scores.len().max(1) as f64,
            clips: ActClips {
                acts: labels,
                stats: self.stats.iter().map(|(_, s)| stat_row(s)).collect(),
                normalised: clip_rows,
                recognised,
                frames,
                beats: self.beat_scores.clone(),
            },
        }
    }
}

/// The corpus side, shared by every variant: the held-out windows, the recognisers and the
/// corpus's own report.
pub struct AblationReference {
    windows: Vec<Window>,
    recogniser: ActRecogniser,
    frame_recogniser: ActRecogniser,
    collector: Collector,
    /// The corpus windows' report.
    pub corpus: ActReport,
    /// Seed frames in front of every clip (the model's).
    pub seed_frames: usize,
}

impl AblationReference {
    /// Draws windows of the options' split (or, without a split table, training's held-out
    /// clips) and trains the recognisers on the training clips.
    /// `model` fixes the window shape and decodes rows; any variant trained on the corpus will
    /// do.
    pub fn new(
        model: &RapidMotion,
        corpus: &PackedCorpus,
        options: &AblationOptions,
    ) -> Result<AblationReference, DiffusionError> {
        let m = &model.meta;
        let dim = m.config.gesture_dim;
        let (train, test) =
            super::eval::evaluation_split(corpus, m.training.hold_out_every, options.split)?;
        let length = clip_frames(options.clip_seconds, m.representation.fps);
        let sampler = |part| {
            WindowSampler::new(part, length, m.seed_frames, options.seed).map_err(|e| {
                DiffusionError::Input(format!(
                    "ablation clips of {} s ({length} frames after a {}-frame seed): {e}; \
                     ask for shorter clips",
                    options.clip_seconds, m.seed_frames
                ))
            })
        };
        let (train_sampler, test_sampler) = (sampler(&train)?, sampler(&test)?);
        let mut rng = Rng::new(options.seed);
        let (mut features, mut labels, mut frame_features, mut frame_labels) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for _ in 0..options.training_windows.max(ACTS) {
            let w = train_sampler.draw(&mut rng);
            let t = w.generated_gesture(dim);
            features.push(window_features(t, dim));
            labels.push(w.main_act());
            let frames = t.len() / dim;
            let start = rng.below(frames.saturating_sub(FRAME_WINDOW).max(1));
            let end = (start + FRAME_WINDOW).min(frames);
            frame_features.push(window_features(&t[start * dim..end * dim], dim));
            frame_labels.push(main_act(
                &w.act_frames[(w.seed + start) * ACTS..(w.seed + end) * ACTS],
            ));
        }
        let recogniser = ActRecogniser::fit(&features, &labels, ACTS);
        let frame_recogniser = ActRecogniser::fit(&frame_features, &frame_labels, ACTS);
        // Generation continues windows drawn at random, so the act asked for is independent
        // of the window's own speech and seed (a model without act input then scores near
        // chance). The corpus's reference windows are drawn act by act instead (the acts are
        // unevenly common: neutral is 7.4% of the frames), so that every act has some.
        let per_act = options.clips_per_act * ACTS;
        let windows: Vec<Window> = (0..per_act + options.scheduled_clips)
            .map(|_| test_sampler.draw(&mut rng))
            .collect();
        let references: Vec<Window> = (0..per_act)
            .map(|i| test_sampler.draw_with_act(&mut rng, i % ACTS, 400))
            .collect();
        let mut collector = Collector::new(options.settle_frames);
        let fps = m.representation.fps;
        for w in &references {
            let act = w.main_act();
            let onset_times = onsets(
                &w.audio[w.seed * m.config.audio_dim..],
                m.config.audio_dim,
                fps,
            );
            collector.add(model, w.generated_gesture(dim), act, &onset_times)?;
        }
        let corpus_report = collector.report(None, Vec::new(), Vec::new(), Vec::new());
        Ok(AblationReference {
            windows,
            recogniser,
            frame_recogniser,
            collector,
            corpus: corpus_report,
            seed_frames: m.seed_frames,
        })
    }

    /// Measures one model on the reference's windows.
    pub fn measure(
        &self,
        model: &RapidMotion,
        options: &AblationOptions,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<ActReport, DiffusionError> {
        let m = &model.meta;
        let dim = m.config.gesture_dim;
        let da = m.config.audio_dim;
        let fps = m.representation.fps;
        let per_act = options.clips_per_act * ACTS;
        let total = self.windows.len();
        let mut collector = Collector::new(options.settle_frames);
        let mut confusion = vec![vec![0usize; ACTS]; ACTS];
        let mut recognised = Vec::with_capacity(per_act);
        for (i, w) in self.windows[..per_act].iter().enumerate() {
            let act = i % ACTS;
            let conditions = Conditions::continuing(w).with_act(TeachingAct::ALL[act]);
            let sample = SampleOptions {
                seed: options.sample.seed ^ i as u64,
                ..options.sample.clone()
            };
            let rows = model.generate(&conditions, Some(&w.gesture[..w.seed * dim]), &sample)?;
            let named = self.recogniser.predict(&window_features(&rows, dim));
            confusion[act][named] += 1;
            recognised.push(f64::from(u8::from(named == act)));
            let onset_times = onsets(&w.audio[w.seed * da..], da, fps);
            collector.add(model, &rows, act, &onset_times)?;
            progress(i + 1, total);
        }
        // Scheduled clips: the first half one act, the second another.
        let mut frames = Vec::with_capacity(self.windows.len() - per_act);
        for (k, w) in self.windows[per_act..].iter().enumerate() {
            let first = k % ACTS;
            let second = (k + 1 + k / ACTS) % ACTS;
            let second = if second == first {
                (first + 1) % ACTS
            } else {
                second
            };
            let mut conditions = Conditions::continuing(w);
            let n = conditions.frames;
            let schedule: Vec<usize> = (0..n)
                .map(|f| if f < n / 2 { first } else { second })
                .collect();
            conditions.act_clip = one_hot(TeachingAct::ALL[first]);
            conditions.act_frames = schedule
                .iter()
                .flat_map(|&a| one_hot(TeachingAct::ALL[a]))
                .collect();
            let sample = SampleOptions {
                seed: options.sample.seed ^ (per_act + k) as u64,
                ..options.sample.clone()
            };
            let rows = model.generate(&conditions, Some(&w.gesture[..w.seed * dim]), &sample)?;
            let half = FRAME_WINDOW / 2;
            let (mut right, mut frames_seen) = (0usize, 0usize);
            for f in (half..n.saturating_sub(half)).step_by(5) {
                let window = &rows[(f - half) * dim..(f + half) * dim];
                if self.frame_recogniser.predict(&window_features(window, dim)) == schedule[f] {
                    right += 1;
                }
                frames_seen += 1;
            }
            frames.push((right as f64, frames_seen as f64));
            progress(per_act + k + 1, total);
        }
        Ok(collector.report(Some(&self.collector), confusion, recognised, frames))
    }
}

/// The ablation's variants: name, what it is, and its training config.
pub fn variants(base: &TrainConfig) -> Vec<(&'static str, &'static str, TrainConfig)> {
    let with = |f: &dyn Fn(&mut TrainConfig)| {
        let mut c = base.clone();
        f(&mut c);
        c
    };
    vec![
        (
            "none",
            "baseline: no act signal (DiffuseStyleGesture+-style)",
            with(&|c| c.network.conditioning = Conditioning::None),
        ),
        (
            "film",
            "FiLM modulation by the act embeddings",
            with(&|c| c.network.conditioning = Conditioning::Film),
        ),
        (
            "additive",
            "additive latent conditioning (the paper)",
            with(&|c| c.network.conditioning = Conditioning::Additive),
        ),
        (
            "additive_no_schedule",
            "additive, clip act only (lambda_f = 0: no frame-level schedule)",
            with(&|c| {
                c.network.conditioning = Conditioning::Additive;
                c.lambda_f = 0.0;
            }),
        ),
        (
            "additive_no_head",
            "additive without the auxiliary act head (lambda_act = 0)",
            with(&|c| {
                c.network.conditioning = Conditioning::Additive;
                c.lambda_act = 0.0;
            }),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine_model::diffusion::default_device;

    #[test]
    fn the_settle_frames_are_left_out_of_the_statistics_but_not_of_the_whole_clip() {
        let model = RapidMotion::default_model(&default_device()).unwrap();
        let dim = model.meta.config.gesture_dim;
        // The pose moves for the first 15 frames, then stands still.
        let rows: Vec<f32> = (0..60)
            .flat_map(|f| (0..dim).map(move |_| 0.5 * (f.min(14) as f32 / 14.0)))
            .collect();
        let mut collector = Collector::new(15);
        collector.add(&model, &rows, 2, &[]).unwrap();
        let (settled, whole) = (collector.stats[0].1, collector.whole_clip[0].1);
        assert!(settled.velocity < 1e-9, "{settled:?}");
        assert!(whole.velocity > 1e-3, "{whole:?}");
        assert_eq!((settled.frames, whole.frames), (45, 60));
    }

    #[test]
    fn clip_lengths_are_whole_frames_and_at_least_a_recogniser_window() {
        assert_eq!(clip_frames(5.0, 30.0), 150);
        assert_eq!(clip_frames(4.99, 30.0), 150);
        assert_eq!(clip_frames(0.1, 30.0), FRAME_WINDOW);
    }

    #[test]
    fn clips_longer_than_every_corpus_clip_are_refused_with_their_length() {
        use engine_model::diffusion::testing::{tiny_config, toy_corpus};
        let corpus = toy_corpus(8, 40);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("tiny.safetensors");
        let config = tiny_config(engine_model::diffusion::Conditioning::Additive);
        let device = default_device();
        engine_model::diffusion::train(
            &corpus,
            &config,
            &path,
            engine_model::diffusion::RunControl::default(),
            &device,
            &mut |_| {},
        )
        .unwrap();
        let model = RapidMotion::load(&path, &device).unwrap();
        let options = AblationOptions {
            clip_seconds: 10.0,
            ..AblationOptions::default()
        };
        let err = AblationReference::new(&model, &corpus, &options)
            .err()
            .expect("no 40-frame clip holds a 10-s clip")
            .to_string();
        assert!(err.contains("10 s (300 frames"), "{err}");
    }

    #[test]
    fn clips_are_scaled_by_the_maxima_of_their_act_means() {
        let stats = |velocity: f64| MotionStats {
            velocity,
            ..MotionStats::default()
        };
        let clips = [(0, stats(1.0)), (0, stats(3.0)), (4, stats(8.0))];
        let means = act_means(&clips);
        assert_eq!(means[0][1], 2.0);
        assert!(means[1][1].is_nan(), "an act without clips has no mean");
        let (rows, labels) = normalised_clips(&clips);
        assert_eq!(labels, [0, 0, 4]);
        let velocities: Vec<f64> = rows.iter().map(|r| r[1]).collect();
        assert_eq!(velocities, [0.125, 0.375, 1.0]);
    }
}
