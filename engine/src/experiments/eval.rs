//! How well a model does what it is asked: act controllability (a recogniser trained on the
//! corpus names the act of generated clips), smoothness (jerk against the corpus's) and
//! continuity at the seed seam (the first generated step against the corpus's
//! frame-to-frame steps).

use super::probe::{CONTROL_SHIFT, PROMINENCE_SIGMA, aligned_and_shifted, row_prominences};
use crate::corpus::{PackedCorpus, Split, WindowSampler};
use crate::diffusion::DiffusionError;
use crate::diffusion::RapidMotion;
use crate::diffusion::{Conditions, SampleOptions};
use crate::metrics::realism::{frame_speeds, motion_beats};
use crate::metrics::{ActRecogniser, gesture_trajectories, motion_stats, window_features};
use crate::motion::detect_family;
use crate::policy::TeachingAct;
use crate::reasoning::ACTS;
use crate::rng::Rng;

/// What to measure on.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Generated clips (spread evenly over the eight acts).
    pub clips: usize,
    /// Corpus windows the recogniser is trained on.
    pub training_windows: usize,
    /// Sampling knobs.
    pub sample: SampleOptions,
    /// Seed of the window draws.
    pub seed: u64,
    /// The split generation is measured on, for a corpus with a split table (the recogniser
    /// learns from train). Without a table the held-out clips of training are used, and only
    /// dev may be asked for.
    pub split: Split,
}

impl Default for EvalOptions {
    fn default() -> EvalOptions {
        EvalOptions {
            clips: 64,
            training_windows: 800,
            sample: SampleOptions::default(),
            seed: 7,
            split: Split::Dev,
        }
    }
}

/// The measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalReport {
    /// Share of generated clips recognised as the requested act.
    pub act_accuracy: f64,
    /// Per act: (clips, recognised).
    pub per_act: [(usize, usize); ACTS],
    /// Confusion counts: `confusion[requested][recognised]`.
    pub confusion: [[usize; ACTS]; ACTS],
    /// Recogniser accuracy on held-out corpus windows (its own ceiling).
    pub corpus_accuracy: f64,
    /// RMS jerk of generated clips (body sizes / s^3).
    pub jerk_generated: f64,
    /// RMS jerk of the corpus windows they continue.
    pub jerk_corpus: f64,
    /// Mean step at the seed seam (normalised units, L2 over the columns).
    pub seam_step: f64,
    /// Mean frame-to-frame step in the corpus (same units).
    pub corpus_step_mean: f64,
    /// 95th percentile of the corpus's frame-to-frame steps.
    pub corpus_step_p95: f64,
    /// Beat consistency of generated motion with the prosodic prominences of its speech,
    /// and with those prominences shifted by [`CONTROL_SHIFT`] (kernel [`PROMINENCE_SIGMA`]).
    pub beat_generated: (f64, f64),
    /// The same for the corpus windows whose speech was used.
    pub beat_corpus: (f64, f64),
}

fn step_norm(rows: &[f32], dim: usize, f: usize) -> f64 {
    (0..dim)
        .map(|k| ((rows[f * dim + k] - rows[(f - 1) * dim + k]) as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// RMS jerk of normalised motion rows, and its beat consistency with `prominences` aligned
/// and shifted.
fn clip_motion(
    model: &RapidMotion,
    rows: &[f32],
    prominences: &[f64],
) -> Result<(f64, (f64, f64)), DiffusionError> {
    let clip = model.to_clip(rows)?;
    let roles = detect_family(clip.skeleton()).map_err(|e| DiffusionError::Input(e.to_string()))?;
    let trajectories = gesture_trajectories(&clip, &roles);
    let fps = clip.fps();
    let beats = motion_beats(&frame_speeds(&trajectories, fps), fps);
    let length = clip.frame_count() as f64 / fps;
    let beat = aligned_and_shifted(&beats, prominences, length, CONTROL_SHIFT, PROMINENCE_SIGMA);
    Ok((motion_stats(&trajectories, fps).jerk, beat))
}

/// The (recogniser training, generation) clips of an evaluation on `split`.
pub fn evaluation_split(
    corpus: &PackedCorpus,
    hold_out_every: usize,
    split: Split,
) -> Result<(PackedCorpus, PackedCorpus), DiffusionError> {
    if corpus.has_splits() {
        let chosen = corpus.only(split);
        if chosen.clips.is_empty() || split == Split::Train {
            return Err(DiffusionError::Input(format!(
                "the corpus has no {split} clips to evaluate on (dev or test)"
            )));
        }
        return Ok((corpus.only(Split::Train), chosen));
    }
    if split != Split::Dev {
        return Err(DiffusionError::Input(format!(
            "the corpus has no split table, so it has no {split} split: only dev (its held-out clips) can be evaluated"
        )));
    }
    Ok(crate::diffusion::train::hold_out(
        corpus,
        hold_out_every.max(2),
    ))
}

/// Measures a model on a packed corpus (the one it was trained on: held-out clips are used
/// for generation, the others train the recogniser).
pub fn evaluate(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    options: &EvalOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, DiffusionError> {
    let m = &model.meta;
    let dim = m.config.gesture_dim;
    if corpus.representation != m.representation {
        return Err(DiffusionError::Mismatch {
            file: "corpus".into(),
            message: "the corpus representation differs from the model's".into(),
        });
    }
    let (train, test) = evaluation_split(corpus, m.training.hold_out_every, options.split)?;
    let train_sampler = WindowSampler::new(&train, m.length, m.seed_frames, options.seed)?;
    let test_sampler = WindowSampler::new(&test, m.length, m.seed_frames, options.seed)?;
    let mut rng = Rng::new(options.seed);
    let mut features = Vec::new();
    let mut labels = Vec::new();
    let mut steps = Vec::new();
    // The recogniser learns every act from as many windows as it can find of each: the acts
    // are unevenly common (neutral is the main act of few 4 s windows), and a recogniser that
    // has barely seen an act could not name it in generated motion.
    for i in 0..options.training_windows.max(ACTS) {
        let w = train_sampler.draw_with_act(&mut rng, i % ACTS, 400);
        let t = w.generated_gesture(dim);
        features.push(window_features(t, dim));
        labels.push(w.main_act());
        for f in 1..t.len() / dim {
            steps.push(step_norm(t, dim, f));
        }
    }
    let recogniser = ActRecogniser::fit(&features, &labels, ACTS);
    let mut corpus_features = Vec::new();
    let mut corpus_labels = Vec::new();
    let mut per_act = [(0usize, 0usize); ACTS];
    let mut confusion = [[0usize; ACTS]; ACTS];
    let (mut jerk_gen, mut jerk_corpus, mut seam) = (0.0, 0.0, 0.0);
    let (mut beat_gen, mut beat_corpus) = ((0.0, 0.0), (0.0, 0.0));
    let clips = options.clips.max(1);
    for i in 0..clips {
        let w = test_sampler.draw(&mut rng);
        corpus_features.push(window_features(w.generated_gesture(dim), dim));
        corpus_labels.push(w.main_act());
        let act = TeachingAct::ALL[i % ACTS];
        let s = w.seed;
        let conditions = Conditions::continuing(&w).with_act(act);
        let sample = SampleOptions {
            seed: options.sample.seed ^ i as u64,
            ..options.sample.clone()
        };
        let generated = model.generate(&conditions, Some(&w.gesture[..s * dim]), &sample)?;
        let k = i % ACTS;
        let recognised = recogniser.predict(&window_features(&generated, dim));
        per_act[k].0 += 1;
        confusion[k][recognised] += 1;
        if recognised == k {
            per_act[k].1 += 1;
        }
        let mut joined = w.gesture[..s * dim].to_vec();
        joined.extend_from_slice(&generated);
        seam += step_norm(&joined, dim, s);
        let da = corpus.representation.audio_dim();
        let prominences = row_prominences(&corpus.representation, &w.audio[s * da..])
            .map_err(|e| DiffusionError::Input(e.to_string()))?;
        let (jerk, beat) = clip_motion(model, &generated, &prominences)?;
        jerk_gen += jerk;
        beat_gen = (beat_gen.0 + beat.0, beat_gen.1 + beat.1);
        let (jerk, beat) = clip_motion(model, w.generated_gesture(dim), &prominences)?;
        jerk_corpus += jerk;
        beat_corpus = (beat_corpus.0 + beat.0, beat_corpus.1 + beat.1);
        progress(i + 1, clips);
    }
    steps.sort_by(f64::total_cmp);
    let n = clips as f64;
    let right: usize = per_act.iter().map(|p| p.1).sum();
    Ok(EvalReport {
        act_accuracy: right as f64 / clips as f64,
        per_act,
        confusion,
        corpus_accuracy: recogniser.accuracy(&corpus_features, &corpus_labels),
        jerk_generated: jerk_gen / clips as f64,
        jerk_corpus: jerk_corpus / clips as f64,
        seam_step: seam / clips as f64,
        corpus_step_mean: steps.iter().sum::<f64>() / steps.len().max(1) as f64,
        corpus_step_p95: steps
            .get((steps.len() as f64 * 0.95) as usize)
            .copied()
            .unwrap_or(0.0),
        beat_generated: (beat_gen.0 / n, beat_gen.1 / n),
        beat_corpus: (beat_corpus.0 / n, beat_corpus.1 / n),
    })
}
