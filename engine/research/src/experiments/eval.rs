//! How well a model does what it is asked: act controllability (a recogniser trained on the
//! corpus names the act of generated clips), smoothness (jerk against the corpus's) and
//! continuity at the seed seam (the first generated step against the corpus's
//! frame-to-frame steps), each with a bootstrap interval over the clips, on either protocol
//! of the evaluation: the act crossed with the speech or matched to it.

use super::interval::{mean_interval, ratio_interval};
use super::nao_judge::NaoJudge;
use super::probe::{
    CONTROL_SHIFT, DEFAULT_PERTURBATIONS, PROMINENCE_SIGMA, Perturbation, aligned_and_shifted,
    moved_round, prosody_column, row_prominences,
};
use engine_core::acts::TeachingAct;
use engine_core::motion::detect_family;
use engine_core::rng::Rng;
use engine_model::corpus::{PackedCorpus, Split, Window, WindowSampler};
use engine_model::diffusion::DiffusionError;
use engine_model::diffusion::RapidMotion;
use engine_model::diffusion::{Conditions, SampleOptions};
use engine_model::metrics::frechet::{Gaussian, LinearEncoder, frechet_distance};
use engine_model::metrics::realism::{
    beat_consistency, frame_speeds, lagged_correlation, motion_beats,
};
use engine_model::metrics::recogniser_file::{
    RECOGNISER_FORMAT, RECOGNISER_VERSION, SavedRecogniser,
};
use engine_model::metrics::{
    ActRecogniser, dynamics_features, gesture_trajectories, motion_stats, window_features,
};
use engine_perception::reasoning::ACTS;

/// Which act a generated clip is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Protocol {
    /// The act is drawn independently of the speech (the eight acts in turn on random
    /// windows): control beyond what the words say, where a model that ignores the act
    /// request sits near chance.
    #[default]
    Crossed,
    /// The act is the speech's own (windows drawn per act, asked for their own main act): a
    /// model without act conditioning may still infer it from the words, which is the
    /// paper's baseline comparison.
    Matched,
}

impl Protocol {
    /// Parses `crossed` or `matched`.
    pub fn parse(text: &str) -> Option<Protocol> {
        match text {
            "crossed" => Some(Protocol::Crossed),
            "matched" => Some(Protocol::Matched),
            _ => None,
        }
    }

    /// The window of the `i`-th clip of an evaluation cycling through the acts, and the act
    /// it is asked for.
    fn draw(self, sampler: &WindowSampler<'_>, rng: &mut Rng, turn: usize) -> (Window, usize) {
        match self {
            Protocol::Crossed => (sampler.draw(rng), turn),
            Protocol::Matched => {
                let w = sampler.draw_with_act(rng, turn, 400);
                let own = w.main_act();
                (w, own)
            }
        }
    }

    /// The name `parse` reads.
    pub fn name(self) -> &'static str {
        match self {
            Protocol::Crossed => "crossed",
            Protocol::Matched => "matched",
        }
    }
}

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
    /// How the requested act relates to the speech.
    pub protocol: Protocol,
    /// Start each clip from its corpus window's own continuation noised to this fraction of
    /// the schedule ([`RapidMotion::vary`]) instead of from pure noise: sweeping it shows at
    /// which noise level the act (or the speech timing) is kept or lost. `None` is the
    /// ordinary evaluation.
    pub from_corpus: Option<f32>,
    /// Also generate each clip from another window's speech (the same seed prefix, act and
    /// noise) and from another noise draw, to tell how much the motion listens
    /// ([`SpeechSwap`]); three generations per clip instead of one.
    pub speech_swap: bool,
    /// Also judge each clip on the NAO joint angles its retargeting delivers, with a
    /// recogniser fitted on retargeted training windows ([`NaoScore`]).
    pub nao_judge: bool,
}

impl Default for EvalOptions {
    fn default() -> EvalOptions {
        EvalOptions {
            clips: 64,
            training_windows: 800,
            sample: SampleOptions::default(),
            seed: 7,
            split: Split::Dev,
            protocol: Protocol::Crossed,
            from_corpus: None,
            speech_swap: false,
            nao_judge: false,
        }
    }
}

/// The measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalReport {
    /// Share of generated clips recognised as the requested act.
    pub act_accuracy: f64,
    /// 95% bootstrap interval of `act_accuracy` over the clips.
    pub act_interval: (f64, f64),
    /// Share recognised as the requested act by the dynamics-only recogniser.
    pub dynamics_accuracy: f64,
    /// 95% bootstrap interval of `dynamics_accuracy`.
    pub dynamics_interval: (f64, f64),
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
    /// 95% bootstrap interval of the jerk ratio, generated over corpus (clips resampled
    /// with their corpus windows).
    pub jerk_ratio_interval: (f64, f64),
    /// Mean step at the seed seam (normalised units, L2 over the columns).
    pub seam_step: f64,
    /// Mean frame-to-frame step in the corpus (same units).
    pub corpus_step_mean: f64,
    /// 95th percentile of the corpus's frame-to-frame steps.
    pub corpus_step_p95: f64,
    /// Beat consistency of generated motion with the prosodic prominences of its speech,
    /// and with those prominences shifted by [`CONTROL_SHIFT`] (kernel [`PROMINENCE_SIGMA`]).
    pub beat_generated: (f64, f64),
    /// 95% bootstrap interval of the generated clips' mean margin, aligned minus shifted.
    pub beat_margin_interval: (f64, f64),
    /// The same for the corpus windows whose speech was used.
    pub beat_corpus: (f64, f64),
    /// Beat consistency of generated clips and corpus windows with the prominences moved by
    /// each of [`BEAT_LAGS`]: where the generated peak sits says whether the model's beats
    /// follow the speech late, early or not at all.
    pub beat_lags: Vec<BeatLag>,
    /// The gesture speed's correlation with the speech's energy: it reads the strokes, so a
    /// model that smooths the dips between them can still be seen to listen (none without
    /// clips).
    pub speed_energy: Option<SpeedEnergyReport>,
    /// How much the motion listens, when the evaluation was asked for it.
    pub speech_swap: Option<SpeechSwap>,
    /// Diversity: the mean per-frame distance between two generated clips (normalised
    /// units, over every pair), and the same over the corpus windows they continue.
    pub diversity: (f64, f64),
    /// The act as the NAO-angle judge reads it, when the evaluation was asked for it.
    pub nao: Option<NaoScore>,
    /// FGD of the generated clips against the corpus windows they continue, and the floor:
    /// the FGD between those corpus windows and as many others drawn from the same split
    /// (latents of a linear autoencoder fitted on training windows, [`FGD_LATENT`] wide).
    pub fgd: Option<(f64, f64)>,
}

/// The requested act read on the NAO joint angles that the retargeting delivers: what a
/// learner sees of the gesture.
#[derive(Debug, Clone, PartialEq)]
pub struct NaoScore {
    /// Share of generated clips whose delivered angles the judge reads as the requested act.
    pub accuracy: f64,
    /// 95% bootstrap interval of `accuracy` over the clips.
    pub interval: (f64, f64),
    /// Per act: (clips, recognised).
    pub per_act: [(usize, usize); ACTS],
    /// The judge's accuracy on the retargeted corpus windows whose speech was used (its own
    /// ceiling).
    pub corpus_accuracy: f64,
    /// The same by the windows' own act: (windows, recognised), the ceiling of each act's
    /// figure.
    pub corpus_per_act: [(usize, usize); ACTS],
    /// Its accuracy on the same windows under each of the probe's perturbations (the
    /// sampler's filters, small noise): a judge whose score a filter or jitter moves a lot
    /// could be scoring smoothness rather than the act.
    pub perturbed: Vec<(Perturbation, f64)>,
}

/// Mean over all pairs of clips of their mean per-frame L2 distance (normalised rows of
/// `dim` columns, equal lengths).
pub(crate) fn mean_pairwise_distance(clips: &[Vec<f32>], dim: usize) -> f64 {
    let (mut sum, mut pairs) = (0.0, 0usize);
    for (i, a) in clips.iter().enumerate() {
        for b in &clips[i + 1..] {
            sum += clip_distance(a, b, dim);
            pairs += 1;
        }
    }
    sum / pairs.max(1) as f64
}

/// Mean per-frame L2 distance between two clips of normalised rows of `dim` columns (over
/// the frames both have): what diversity averages.
pub(crate) fn clip_distance(a: &[f32], b: &[f32], dim: usize) -> f64 {
    let frames = a.len().min(b.len()) / dim.max(1);
    let d: f64 = (0..frames)
        .map(|f| {
            (0..dim)
                .map(|k| ((a[f * dim + k] - b[f * dim + k]) as f64).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum();
    d / frames.max(1) as f64
}

fn step_norm(rows: &[f32], dim: usize, f: usize) -> f64 {
    (0..dim)
        .map(|k| ((rows[f * dim + k] - rows[(f - 1) * dim + k]) as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The prominence shifts (s) of an evaluation's beat lag profile: a tenth of a second apart,
/// two seconds either way, which spans a stroke's preparation and retraction and also an
/// offset as long as the seed prefix (a model that follows the speech a second late shows its
/// peak there, not at 0).
pub const BEAT_LAGS: [f64; 41] = {
    let mut lags = [0.0; 41];
    let mut i = 0;
    while i < lags.len() {
        lags[i] = (i as f64 - 20.0) / 10.0;
        i += 1;
    }
    lags
};

/// The lag at which a profile peaks, for the generated clips and for the corpus (none for an
/// empty profile).
pub fn profile_peaks(profile: &[BeatLag]) -> Option<(f64, f64)> {
    let best = |value: fn(&BeatLag) -> f64| {
        profile
            .iter()
            .max_by(|a, b| value(a).total_cmp(&value(b)))
            .map(|b| b.lag)
    };
    Some((best(|b| b.generated)?, best(|b| b.corpus)?))
}

/// The timing a clip's beat measures read: its motion beats, those of the corpus window
/// whose speech it was given, and that speech's prosodic prominences (s from the first
/// generated frame).
#[derive(Debug, Clone, PartialEq)]
pub struct BeatTimes {
    /// Motion beats of the generated clip.
    pub generated: Vec<f64>,
    /// Motion beats of the corpus window.
    pub corpus: Vec<f64>,
    /// Prominences of the speech.
    pub prominences: Vec<f64>,
    /// Length of the generated clip (s), round which the prominences are moved.
    pub length: f64,
    /// Length of the corpus window (s), the same as the clip's when the model continues it
    /// for as many frames.
    pub corpus_length: f64,
}

/// A timing measure at one lag, the speech moved by it (the beat consistency with the
/// prominences, or the speed's correlation with the energy): a peak at a lag L says that the
/// motion follows the speech L seconds later (earlier when L is negative).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeatLag {
    /// The shift (s) added to the speech.
    pub lag: f64,
    /// The measure's mean over the generated clips.
    pub generated: f64,
    /// The same for the corpus windows whose speech was used.
    pub corpus: f64,
}

/// Mean beat consistency of the clips' beats with their prominences moved by each lag, round
/// each clip (so that the prominences' number and spacing stay).
pub fn beat_lag_profile(times: &[BeatTimes], lags: &[f64]) -> Vec<BeatLag> {
    let n = times.len().max(1) as f64;
    lags.iter()
        .map(|&lag| {
            let moved = |beats: &[f64], prominences: &[f64], length: f64| {
                beat_consistency(
                    beats,
                    &moved_round(prominences, length, lag),
                    PROMINENCE_SIGMA,
                )
            };
            let (generated, corpus) = times.iter().fold((0.0, 0.0), |sum, t| {
                (
                    sum.0 + moved(&t.generated, &t.prominences, t.length),
                    sum.1 + moved(&t.corpus, &t.prominences, t.corpus_length),
                )
            });
            BeatLag {
                lag,
                generated: generated / n,
                corpus: corpus / n,
            }
        })
        .collect()
}

/// What a clip's two twins measured: one generated from another window's speech (the same
/// seed prefix, act and noise), one from another noise draw (the same speech).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwapMeasure {
    /// Mean per-frame distance (normalised units) between the clip and its other-speech twin.
    pub other_speech: f64,
    /// The same between the clip and its other-noise twin.
    pub other_noise: f64,
    /// Beat consistency of the other-speech twin with the prominences of the speech it was
    /// given.
    pub own_beats: f64,
    /// Its beat consistency with the prominences of the clip's speech, which it was not given.
    pub foreign_beats: f64,
}

/// How much a model's motion listens to the speech, over an evaluation's clips: a model that
/// ignores the speech changes its motion less for another speech than for another noise draw,
/// and its beats follow the speech it was given no better than one it was not.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeechSwap {
    /// Mean distance between a clip and its other-speech twin (normalised units).
    pub other_speech: f64,
    /// Mean distance between a clip and its other-noise twin.
    pub other_noise: f64,
    /// Mean beat consistency of the other-speech twins with the speech they were given.
    pub own_beats: f64,
    /// The same with the speech they were not given.
    pub foreign_beats: f64,
    /// 95% bootstrap interval of the mean of own minus foreign, over the clips.
    pub listening_interval: (f64, f64),
}

impl SpeechSwap {
    /// The means of the clips' measures; none without any.
    pub fn of(measures: &[SwapMeasure], seed: u64) -> Option<SpeechSwap> {
        if measures.is_empty() {
            return None;
        }
        let n = measures.len() as f64;
        let mean = |pick: fn(&SwapMeasure) -> f64| measures.iter().map(pick).sum::<f64>() / n;
        let margins: Vec<f64> = measures
            .iter()
            .map(|m| m.own_beats - m.foreign_beats)
            .collect();
        Some(SpeechSwap {
            other_speech: mean(|m| m.other_speech),
            other_noise: mean(|m| m.other_noise),
            own_beats: mean(|m| m.own_beats),
            foreign_beats: mean(|m| m.foreign_beats),
            listening_interval: mean_interval(&margins, seed),
        })
    }
}

/// The seed of the windows whose speech the swap twins are given, apart from the
/// evaluation's own draws so that asking for the swap leaves every other figure as it was.
const SWAP_DRAWS: u64 = 0x5_3EEC;
/// Mixed into the seed of the noise the NAO judge's perturbed corpus windows get.
const PERTURBATION_DRAWS: u64 = 0x007E_270B;

/// A window of another clip than `w`'s (of any clip when the split has only one).
fn other_window(sampler: &WindowSampler<'_>, rng: &mut Rng, w: &Window, clips: usize) -> Window {
    loop {
        let other = sampler.draw(rng);
        if other.clip != w.clip || clips < 2 {
            return other;
        }
    }
}

/// The prosodic prominences (s) of the speech a window's generated part is given.
fn window_prominences(corpus: &PackedCorpus, w: &Window) -> Result<Vec<f64>, DiffusionError> {
    let da = corpus.representation.audio_dim();
    row_prominences(&corpus.representation, &w.audio[w.seed * da..])
        .map_err(|e| DiffusionError::Input(e.to_string()))
}

/// The speech energy of a window's generated frames.
fn window_energy(corpus: &PackedCorpus, w: &Window) -> Result<Vec<f64>, DiffusionError> {
    let da = corpus.representation.audio_dim();
    prosody_column(&corpus.representation, &w.audio[w.seed * da..], 1)
        .map_err(|e| DiffusionError::Input(e.to_string()))
}

/// A clip's [`SwapMeasure`]: `generated` was made for `w` (whose speech has the prominences
/// `own`) with `conditions` and `sample`; `other` is the window whose speech its twin is
/// given.
fn swap_measure(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    (w, own, other): (&Window, &[f64], &Window),
    (conditions, sample): (&Conditions, &SampleOptions),
    generated: &[f32],
) -> Result<SwapMeasure, DiffusionError> {
    let dim = model.meta.config.gesture_dim;
    let seed = Some(&w.gesture[..w.seed * dim]);
    let speech = Conditions::continuing(other);
    let twin = model.generate(
        &Conditions {
            audio: speech.audio,
            text: speech.text,
            ..conditions.clone()
        },
        seed,
        sample,
    )?;
    let reseeded = SampleOptions {
        seed: sample.seed ^ SWAP_DRAWS,
        ..sample.clone()
    };
    let redrawn = model.generate(conditions, seed, &reseeded)?;
    let beats = clip_motion(model, &twin)?.beats;
    Ok(SwapMeasure {
        other_speech: clip_distance(generated, &twin, dim),
        other_noise: clip_distance(generated, &redrawn, dim),
        own_beats: beat_consistency(
            &beats,
            &window_prominences(corpus, other)?,
            PROMINENCE_SIGMA,
        ),
        foreign_beats: beat_consistency(&beats, own, PROMINENCE_SIGMA),
    })
}

/// What the timing measures read of one clip's motion.
struct ClipMotion {
    /// RMS jerk.
    jerk: f64,
    /// Motion beats (s).
    beats: Vec<f64>,
    /// The clip's length (s).
    length: f64,
    /// The gesture joints' mean speed between each frame and the next.
    speeds: Vec<f64>,
}

/// What the timing measures read of normalised motion rows.
fn clip_motion(model: &RapidMotion, rows: &[f32]) -> Result<ClipMotion, DiffusionError> {
    let clip = model.to_clip(rows)?;
    let roles = detect_family(clip.skeleton()).map_err(|e| DiffusionError::Input(e.to_string()))?;
    let trajectories = gesture_trajectories(&clip, &roles);
    let fps = clip.fps();
    let speeds = frame_speeds(&trajectories, fps);
    Ok(ClipMotion {
        jerk: motion_stats(&trajectories, fps).jerk,
        beats: motion_beats(&speeds, fps),
        length: clip.frame_count() as f64 / fps,
        speeds,
    })
}

/// The correlation of the gesture speed with the speech's energy at each of [`BEAT_LAGS`]
/// (the motion that many seconds after the speech), for a clip, for the corpus window whose
/// speech it was given, and for the clip against another window's speech (the null): a
/// measure of listening that reads whole strokes, where the beat consistency reads the
/// shallow dips between them.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedEnergy {
    /// Pearson r of the generated clip's speed with the energy, one a lag.
    pub generated: Vec<f64>,
    /// The same for the corpus window.
    pub corpus: Vec<f64>,
    /// The generated clip's speed against the previous clip's speech (empty for the first).
    pub mismatched: Vec<f64>,
}

impl SpeedEnergy {
    /// The correlations of two speed curves with the same speech energy, and of the first
    /// with another speech's (frames at `fps`).
    fn of(
        (generated, corpus): (&[f64], &[f64]),
        (energy, other): (&[f64], Option<&[f64]>),
        fps: f64,
    ) -> SpeedEnergy {
        let profile = |speeds: &[f64], energy: &[f64]| {
            BEAT_LAGS
                .iter()
                .map(|lag| lagged_correlation(speeds, energy, (lag * fps).round() as isize))
                .collect()
        };
        SpeedEnergy {
            generated: profile(generated, energy),
            corpus: profile(corpus, energy),
            mismatched: other.map_or_else(Vec::new, |o| profile(generated, o)),
        }
    }
}

/// The index in [`BEAT_LAGS`] of the lag, within half a second of 0, where the corpus
/// windows' mean speed-energy correlation peaks: where every speed-energy figure is read, so
/// that the generated clips never choose it (none without clips).
pub(crate) fn corpus_peak_lag(clips: &[SpeedEnergy]) -> Option<usize> {
    if clips.is_empty() {
        return None;
    }
    let n = clips.len() as f64;
    let corpus_at = |k: usize| clips.iter().map(|c| c.corpus[k]).sum::<f64>() / n;
    (0..BEAT_LAGS.len())
        .filter(|&k| BEAT_LAGS[k].abs() <= 0.5 + 1e-9)
        .max_by(|&a, &b| corpus_at(a).total_cmp(&corpus_at(b)))
}

/// An evaluation's speed-energy figures: the profiles, and the correlations at the lag where
/// the corpus windows' profile peaks (within half a second of 0, the corpus's own timing, so
/// that the lag is never chosen by the generated clips).
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedEnergyReport {
    /// Mean r over clips at each of [`BEAT_LAGS`], generated and corpus.
    pub lags: Vec<BeatLag>,
    /// The lag (s) of the corpus profile's peak within +-0.5 s.
    pub corpus_lag: f64,
    /// Mean and 95% interval over clips of the generated clips' r at that lag.
    pub generated: (f64, (f64, f64)),
    /// The same for the corpus windows.
    pub corpus: (f64, (f64, f64)),
    /// The same for the generated clips against another clip's speech: what no listening
    /// gives.
    pub mismatched: (f64, (f64, f64)),
}

impl SpeedEnergyReport {
    /// The figures of an evaluation's clips (none without clips).
    fn of(clips: &[SpeedEnergy], seed: u64) -> Option<SpeedEnergyReport> {
        if clips.is_empty() {
            return None;
        }
        let n = clips.len() as f64;
        let lags: Vec<BeatLag> = BEAT_LAGS
            .iter()
            .enumerate()
            .map(|(k, &lag)| BeatLag {
                lag,
                generated: clips.iter().map(|c| c.generated[k]).sum::<f64>() / n,
                corpus: clips.iter().map(|c| c.corpus[k]).sum::<f64>() / n,
            })
            .collect();
        let k = corpus_peak_lag(clips)?;
        let at = |pick: fn(&SpeedEnergy) -> &Vec<f64>| {
            let values: Vec<f64> = clips
                .iter()
                .filter_map(|c| pick(c).get(k).copied())
                .collect();
            let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
            (mean, mean_interval(&values, seed))
        };
        Some(SpeedEnergyReport {
            corpus_lag: BEAT_LAGS[k],
            generated: at(|c| &c.generated),
            corpus: at(|c| &c.corpus),
            mismatched: at(|c| &c.mismatched),
            lags,
        })
    }
}

/// The mean and the 95th percentile of `values` (sorted in place); zeros for none.
fn mean_and_p95(values: &mut [f64]) -> (f64, f64) {
    values.sort_by(f64::total_cmp);
    let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
    let p95 = values
        .get((values.len() as f64 * 0.95) as usize)
        .copied()
        .unwrap_or(0.0);
    (mean, p95)
}

/// Aligned minus shifted, per clip.
fn margins(beats: &[(f64, f64)]) -> Vec<f64> {
    beats.iter().map(|b| b.0 - b.1).collect()
}

/// The mean of pairs, element by element.
fn mean_pair(pairs: &[(f64, f64)]) -> (f64, f64) {
    let n = pairs.len().max(1) as f64;
    let (a, b) = pairs.iter().fold((0.0, 0.0), |s, p| (s.0 + p.0, s.1 + p.1));
    (a / n, b / n)
}

/// The RMS jerk of a generated clip and of the corpus window whose speech it was given, the
/// timing of their beats and of that speech's prominences, and their speed's correlation
/// with the speech's energy.
fn generated_and_corpus_motion(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    (w, other_energy): (&Window, Option<&[f64]>),
    generated: &[f32],
) -> Result<((f64, f64), BeatTimes, SpeedEnergy), DiffusionError> {
    let prominences = window_prominences(corpus, w)?;
    let energy = window_energy(corpus, w)?;
    let dim = model.meta.config.gesture_dim;
    let made = clip_motion(model, generated)?;
    let own = clip_motion(model, w.generated_gesture(dim))?;
    let speed_energy = SpeedEnergy::of(
        (&made.speeds, &own.speeds),
        (&energy, other_energy),
        corpus.representation.fps,
    );
    Ok((
        (made.jerk, own.jerk),
        BeatTimes {
            generated: made.beats,
            corpus: own.beats,
            prominences,
            length: made.length,
            corpus_length: own.length,
        },
        speed_energy,
    ))
}

/// A clip's beat consistency with its prominences, aligned and shifted by [`CONTROL_SHIFT`]:
/// (generated, corpus).
fn aligned_and_control(t: &BeatTimes) -> ((f64, f64), (f64, f64)) {
    let score = |beats: &[f64], length: f64| {
        aligned_and_shifted(
            beats,
            &t.prominences,
            length,
            CONTROL_SHIFT,
            PROMINENCE_SIGMA,
        )
    };
    (
        score(&t.generated, t.length),
        score(&t.corpus, t.corpus_length),
    )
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
    Ok(engine_model::diffusion::train::hold_out(
        corpus,
        hold_out_every.max(2),
    ))
}

/// What generated clips are measured against, learnt from training windows.
struct Reference {
    /// The act recogniser on means, deviations and mean absolute change.
    full: ActRecogniser,
    /// The act recogniser on deviations and mean absolute change only (blind to a constant
    /// posture offset, so an act's mean posture alone cannot score).
    dynamics: ActRecogniser,
    /// Frame-to-frame steps of the training windows (the seam is compared with them).
    steps: Vec<f64>,
    /// The FGD encoder.
    encoder: Option<LinearEncoder>,
    /// The training windows (after their seed) and their acts, for the NAO-angle judge.
    windows: Vec<Vec<f32>>,
    labels: Vec<usize>,
}

/// Learns the reference from training windows, the same number of each act.
fn learn_reference(
    sampler: &WindowSampler<'_>,
    dim: usize,
    options: &EvalOptions,
    rng: &mut Rng,
) -> Reference {
    let mut windows = Vec::new();
    let mut features = Vec::new();
    let mut labels = Vec::new();
    let mut steps = Vec::new();
    // The recogniser learns every act from as many windows as it can find of each: the acts
    // are unevenly common (neutral is the main act of few 4 s windows), and a recogniser that
    // has barely seen an act could not name it in generated motion.
    for i in 0..options.training_windows.max(ACTS) {
        let w = sampler.draw_with_act(rng, i % ACTS, 400);
        let t = w.generated_gesture(dim);
        features.push(window_features(t, dim));
        labels.push(w.main_act());
        for f in 1..t.len() / dim {
            steps.push(step_norm(t, dim, f));
        }
        windows.push(t.to_vec());
    }
    let dynamics: Vec<Vec<f64>> = windows.iter().map(|t| dynamics_features(t, dim)).collect();
    Reference {
        full: ActRecogniser::fit(&features, &labels, ACTS),
        dynamics: ActRecogniser::fit(&dynamics, &labels, ACTS),
        steps,
        encoder: LinearEncoder::fit(&windows, FGD_LATENT.min(windows.len() - 1)),
        windows,
        labels,
    }
}

/// Fits the act recogniser [`evaluate`] uses on a corpus's training clips, as a file that
/// tools without the corpus can load: `windows` training windows of `length` frames (after a
/// `seed_frames` prefix, as a model generates them), the eight acts in turn, and its accuracy
/// on as many dev windows (a corpus without a split table holds every `hold_out_every`-th
/// clip out instead). `corpus_name` says in the file what it learnt from.
pub fn fit_recogniser(
    corpus: &PackedCorpus,
    corpus_name: &str,
    (length, seed_frames): (usize, usize),
    windows: usize,
    hold_out_every: usize,
    seed: u64,
) -> Result<SavedRecogniser, DiffusionError> {
    let (train, dev) = evaluation_split(corpus, hold_out_every, Split::Dev)?;
    let dim = corpus.representation.gesture_dim();
    let draw = |part: &PackedCorpus, rng_seed: u64| -> Result<_, DiffusionError> {
        let sampler = WindowSampler::new(part, length, seed_frames, rng_seed)?;
        let mut rng = Rng::new(rng_seed);
        let (mut features, mut labels) = (Vec::new(), Vec::new());
        for i in 0..windows.max(ACTS) {
            let w = sampler.draw_with_act(&mut rng, i % ACTS, 400);
            features.push(window_features(w.generated_gesture(dim), dim));
            labels.push(w.main_act());
        }
        Ok((features, labels))
    };
    let (features, labels) = draw(&train, seed)?;
    let recogniser = ActRecogniser::fit(&features, &labels, ACTS);
    let (dev_features, dev_labels) = draw(&dev, seed ^ 0xDE7)?;
    Ok(SavedRecogniser {
        format: RECOGNISER_FORMAT.into(),
        version: RECOGNISER_VERSION,
        corpus: format!(
            "{corpus_name}: {} training clips, accuracy on {} dev clips",
            train.clips.len(),
            dev.clips.len()
        ),
        joints: corpus.representation.joints.clone(),
        fps: corpus.representation.fps,
        window: length,
        windows: features.len(),
        held_out_accuracy: recogniser.accuracy(&dev_features, &dev_labels),
        recogniser,
    })
}

/// Latent width of the FGD encoder.
pub const FGD_LATENT: usize = 32;

/// The latents of an evaluation's clips under the FGD encoder: the generated clips, the
/// corpus windows they continue, and as many other windows of the same split (the floor).
#[derive(Debug, Clone, PartialEq)]
pub struct FgdCodes {
    /// Generated clips.
    pub generated: Vec<Vec<f64>>,
    /// The corpus windows the clips continue.
    pub corpus: Vec<Vec<f64>>,
    /// Other windows of the same split.
    pub others: Vec<Vec<f64>>,
}

/// FGD between two sets of latents (None when either cannot be fitted).
pub fn fgd_of(a: &[Vec<f64>], b: &[Vec<f64>]) -> Option<f64> {
    frechet_distance(&Gaussian::fit(a)?, &Gaussian::fit(b)?)
}

/// What an evaluation measured on each generated clip, in clip order: kept so that the
/// figures of several trained models (training seeds) can be pooled, with intervals over
/// clips and seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct EvalClips {
    /// Gesture columns of a row.
    pub dim: usize,
    /// The act each clip was asked for.
    pub requested: Vec<usize>,
    /// The act the recogniser on means, deviations and change named.
    pub recognised: Vec<usize>,
    /// The act the dynamics-only recogniser named.
    pub by_dynamics: Vec<usize>,
    /// The act the NAO-angle judge named (empty unless asked for).
    pub by_nao: Vec<usize>,
    /// The NAO-angle judge's accuracy on the corpus windows whose speech was used.
    pub nao_corpus_accuracy: f64,
    /// The same by the windows' own act: (windows, recognised).
    pub nao_corpus_per_act: [(usize, usize); ACTS],
    /// Its accuracy on them under each of [`DEFAULT_PERTURBATIONS`].
    pub nao_perturbed: Vec<(Perturbation, f64)>,
    /// The step at the seed seam (normalised units).
    pub seam_steps: Vec<f64>,
    /// RMS jerk of each generated clip and of the corpus window it continues.
    pub jerks: Vec<(f64, f64)>,
    /// Beat consistency with the prominences, aligned and shifted: generated clip.
    pub beats: Vec<(f64, f64)>,
    /// The same for the corpus window whose speech was used.
    pub corpus_beats: Vec<(f64, f64)>,
    /// The beats and prominences those figures were read from, for the lag profile.
    pub beat_times: Vec<BeatTimes>,
    /// Per clip, its speed's correlation with the speech's energy, and its corpus window's.
    pub speed_energy: Vec<SpeedEnergy>,
    /// Per clip, what its speech-swap twins measured (empty unless asked for).
    pub swaps: Vec<SwapMeasure>,
    /// Generated rows (normalised) of each clip.
    pub generated: Vec<Vec<f32>>,
    /// The corpus window each clip continues (normalised rows).
    pub corpus: Vec<Vec<f32>>,
    /// FGD latents (None when the encoder could not be fitted).
    pub codes: Option<FgdCodes>,
    /// Recogniser accuracy on the corpus windows whose speech was used.
    pub corpus_accuracy: f64,
    /// Mean and 95th percentile of the training windows' frame-to-frame steps.
    pub corpus_steps: (f64, f64),
}

/// The NAO judge on a corpus window, as it is (counted by the window's act) and under each
/// of [`DEFAULT_PERTURBATIONS`] (counted in `perturbed`).
fn judge_corpus_window(
    judge: &NaoJudge,
    model: &RapidMotion,
    w: &Window,
    per_act: &mut [(usize, usize); ACTS],
    (perturbed, rng): (&mut [usize], &mut Rng),
) -> Result<(), DiffusionError> {
    let dim = model.meta.config.gesture_dim;
    let own = w.main_act();
    let read = judge.predict(model, w.generated_gesture(dim))?;
    per_act[own].0 += 1;
    per_act[own].1 += usize::from(read == own);
    for (hits, p) in perturbed.iter_mut().zip(DEFAULT_PERTURBATIONS) {
        let rows = p.apply(&w.gesture, w.seed, dim, rng);
        *hits += usize::from(judge.predict(model, &rows)? == own);
    }
    Ok(())
}

/// Measures a model on a packed corpus (the one it was trained on: held-out clips are used
/// for generation, the others train the recogniser).
pub fn evaluate(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    options: &EvalOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalReport, DiffusionError> {
    Ok(EvalReport::of(
        &measure_clips(model, corpus, options, progress)?,
        options.seed,
    ))
}

/// Generates and measures every clip of an evaluation ([`evaluate`] summarises them).
pub fn measure_clips(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    options: &EvalOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<EvalClips, DiffusionError> {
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
    let mut swap_rng = Rng::new(options.seed ^ SWAP_DRAWS);
    let Reference {
        full: recogniser,
        dynamics,
        mut steps,
        encoder,
        windows: nao_windows,
        labels: nao_labels,
    } = learn_reference(&train_sampler, dim, options, &mut rng);
    let clips = options.clips.max(1);
    let mut out = EvalClips::empty(dim, clips, mean_and_p95(&mut steps));
    let judge = (options.nao_judge)
        .then(|| NaoJudge::fit(model, &nao_windows, &nao_labels))
        .transpose()?;
    let mut nao_perturbed_hits = [0usize; DEFAULT_PERTURBATIONS.len()];
    let mut perturb_rng = Rng::new(options.seed ^ PERTURBATION_DRAWS);
    let (mut corpus_features, mut corpus_labels) = (Vec::new(), Vec::new());
    let mut last_energy: Option<Vec<f64>> = None;
    for i in 0..clips {
        let (w, k) = options.protocol.draw(&test_sampler, &mut rng, i % ACTS);
        corpus_features.push(window_features(w.generated_gesture(dim), dim));
        corpus_labels.push(w.main_act());
        let s = w.seed;
        let conditions = Conditions::continuing(&w).with_act(TeachingAct::ALL[k]);
        let sample = SampleOptions {
            seed: options.sample.seed ^ i as u64,
            ..options.sample.clone()
        };
        let generated = generate_clip(model, options, &w, &conditions, &sample)?;
        out.requested.push(k);
        out.recognised
            .push(recogniser.predict(&window_features(&generated, dim)));
        out.by_dynamics
            .push(dynamics.predict(&dynamics_features(&generated, dim)));
        if let Some(judge) = &judge {
            out.by_nao.push(judge.predict(model, &generated)?);
            let perturbed = (&mut nao_perturbed_hits[..], &mut perturb_rng);
            judge_corpus_window(judge, model, &w, &mut out.nao_corpus_per_act, perturbed)?;
        }
        let mut joined = w.gesture[..s * dim].to_vec();
        joined.extend_from_slice(&generated);
        out.seam_steps.push(step_norm(&joined, dim, s));
        let (jerks, times, speed_energy) =
            generated_and_corpus_motion(model, corpus, (&w, last_energy.as_deref()), &generated)?;
        out.speed_energy.push(speed_energy);
        last_energy = Some(window_energy(corpus, &w)?);
        let (beat, beat_c) = aligned_and_control(&times);
        out.jerks.push(jerks);
        out.beats.push(beat);
        out.corpus_beats.push(beat_c);
        if options.speech_swap {
            let other = other_window(&test_sampler, &mut swap_rng, &w, test.clips.len());
            out.swaps.push(swap_measure(
                model,
                corpus,
                (&w, &times.prominences, &other),
                (&conditions, &sample),
                &generated,
            )?);
        }
        out.beat_times.push(times);
        out.corpus.push(w.generated_gesture(dim).to_vec());
        out.generated.push(generated);
        progress(i + 1, clips);
    }
    out.corpus_accuracy = recogniser.accuracy(&corpus_features, &corpus_labels);
    out.nao_corpus_accuracy =
        out.nao_corpus_per_act.iter().map(|a| a.1).sum::<usize>() as f64 / clips as f64;
    if judge.is_some() {
        out.nao_perturbed = DEFAULT_PERTURBATIONS
            .into_iter()
            .zip(nao_perturbed_hits)
            .map(|(p, hits)| (p, hits as f64 / clips as f64))
            .collect();
    }
    out.codes = encoder.map(|e| fgd_codes(&e, &test_sampler, dim, &out, options.seed));
    Ok(out)
}

/// One evaluation clip: generated from noise, or from its corpus window noised as far as
/// the options say.
fn generate_clip(
    model: &RapidMotion,
    options: &EvalOptions,
    w: &Window,
    conditions: &Conditions,
    sample: &SampleOptions,
) -> Result<Vec<f32>, DiffusionError> {
    let dim = model.meta.config.gesture_dim;
    let seed = Some(&w.gesture[..w.seed * dim]);
    match options.from_corpus {
        Some(strength) => model.vary(conditions, seed, w.generated_gesture(dim), strength, sample),
        None => model.generate(conditions, seed, sample),
    }
}

/// The FGD latents of an evaluation's clips, with as many other windows of the split drawn
/// for the floor.
fn fgd_codes(
    encoder: &LinearEncoder,
    sampler: &WindowSampler<'_>,
    dim: usize,
    clips: &EvalClips,
    seed: u64,
) -> FgdCodes {
    let mut rng = Rng::new(seed ^ 0x0F6D);
    let encode = |rows: &[Vec<f32>]| rows.iter().map(|r| encoder.encode(r)).collect();
    FgdCodes {
        generated: encode(&clips.generated),
        corpus: encode(&clips.corpus),
        others: (0..clips.corpus.len())
            .map(|_| encoder.encode(sampler.draw(&mut rng).generated_gesture(dim)))
            .collect(),
    }
}

impl EvalClips {
    /// No clips yet, room for `clips`.
    fn empty(dim: usize, clips: usize, corpus_steps: (f64, f64)) -> EvalClips {
        EvalClips {
            dim,
            requested: Vec::with_capacity(clips),
            recognised: Vec::with_capacity(clips),
            by_dynamics: Vec::with_capacity(clips),
            by_nao: Vec::new(),
            nao_corpus_accuracy: 0.0,
            nao_corpus_per_act: [(0, 0); ACTS],
            nao_perturbed: Vec::new(),
            seam_steps: Vec::with_capacity(clips),
            jerks: Vec::with_capacity(clips),
            beats: Vec::with_capacity(clips),
            corpus_beats: Vec::with_capacity(clips),
            beat_times: Vec::with_capacity(clips),
            speed_energy: Vec::with_capacity(clips),
            swaps: Vec::new(),
            generated: Vec::with_capacity(clips),
            corpus: Vec::with_capacity(clips),
            codes: None,
            corpus_accuracy: 0.0,
            corpus_steps,
        }
    }

    /// 1 for each clip whose act `named` (one per clip) is the requested one, else 0.
    pub fn hits(&self, named: &[usize]) -> Vec<f64> {
        named
            .iter()
            .zip(&self.requested)
            .map(|(a, b)| f64::from(u8::from(a == b)))
            .collect()
    }

    /// Counts of `[requested][recognised]` (the recogniser on means, deviations and change).
    pub fn confusion(&self) -> [[usize; ACTS]; ACTS] {
        self.confusion_of(&self.recognised)
    }

    /// Counts of `[requested][named]` for the acts a judge named, one per clip.
    pub(crate) fn confusion_of(&self, named: &[usize]) -> [[usize; ACTS]; ACTS] {
        let mut confusion = [[0usize; ACTS]; ACTS];
        for (&k, &r) in self.requested.iter().zip(named) {
            confusion[k][r] += 1;
        }
        confusion
    }
}

/// Per act, (clips asked for it, clips recognised as it), from a confusion table.
fn per_act(confusion: &[[usize; ACTS]; ACTS]) -> [(usize, usize); ACTS] {
    std::array::from_fn(|k| (confusion[k].iter().sum(), confusion[k][k]))
}

impl NaoScore {
    /// The judge's figures of an evaluation's clips (None when it was not asked for).
    fn of(clips: &EvalClips, seed: u64) -> Option<NaoScore> {
        if clips.by_nao.is_empty() {
            return None;
        }
        let hits = clips.hits(&clips.by_nao);
        Some(NaoScore {
            accuracy: hits.iter().sum::<f64>() / hits.len() as f64,
            interval: mean_interval(&hits, seed),
            per_act: per_act(&clips.confusion_of(&clips.by_nao)),
            corpus_accuracy: clips.nao_corpus_accuracy,
            corpus_per_act: clips.nao_corpus_per_act,
            perturbed: clips.nao_perturbed.clone(),
        })
    }
}

impl EvalReport {
    /// Generated RMS jerk over the corpus's (1 is the corpus's own).
    pub fn jerk_ratio(&self) -> f64 {
        self.jerk_generated / self.jerk_corpus.max(1e-12)
    }

    /// The figures of one evaluation's clips, intervals bootstrapped over the clips.
    pub fn of(clips: &EvalClips, seed: u64) -> EvalReport {
        let n = clips.requested.len().max(1) as f64;
        let (full, dynamic) = (
            clips.hits(&clips.recognised),
            clips.hits(&clips.by_dynamics),
        );
        let confusion = clips.confusion();
        let jerks: Vec<f64> = clips.jerks.iter().map(|j| j.0).collect();
        let corpus_jerks: Vec<f64> = clips.jerks.iter().map(|j| j.1).collect();
        let dim = clips.dim;
        EvalReport {
            act_accuracy: full.iter().sum::<f64>() / n,
            act_interval: mean_interval(&full, seed),
            dynamics_accuracy: dynamic.iter().sum::<f64>() / n,
            dynamics_interval: mean_interval(&dynamic, seed),
            per_act: per_act(&confusion),
            confusion,
            corpus_accuracy: clips.corpus_accuracy,
            jerk_generated: jerks.iter().sum::<f64>() / n,
            jerk_corpus: corpus_jerks.iter().sum::<f64>() / n,
            jerk_ratio_interval: ratio_interval(&jerks, &corpus_jerks, seed),
            seam_step: clips.seam_steps.iter().sum::<f64>() / n,
            corpus_step_mean: clips.corpus_steps.0,
            corpus_step_p95: clips.corpus_steps.1,
            beat_generated: mean_pair(&clips.beats),
            beat_margin_interval: mean_interval(&margins(&clips.beats), seed),
            beat_corpus: mean_pair(&clips.corpus_beats),
            beat_lags: beat_lag_profile(&clips.beat_times, &BEAT_LAGS),
            speed_energy: SpeedEnergyReport::of(&clips.speed_energy, seed),
            speech_swap: SpeechSwap::of(&clips.swaps, seed),
            nao: NaoScore::of(clips, seed),
            diversity: (
                mean_pairwise_distance(&clips.generated, dim),
                mean_pairwise_distance(&clips.corpus, dim),
            ),
            fgd: clips.codes.as_ref().and_then(|c| {
                Some((
                    fgd_of(&c.generated, &c.corpus)?,
                    fgd_of(&c.corpus, &c.others)?,
                ))
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lag_profile_peaks_where_the_beats_follow_the_prominences() {
        let prominences = vec![0.5, 1.3, 2.2, 3.1];
        let late: Vec<f64> = prominences.iter().map(|p| p + 0.2).collect();
        let times = vec![BeatTimes {
            generated: late,
            corpus: prominences.clone(),
            prominences,
            length: 4.0,
            corpus_length: 4.0,
        }];
        let profile = beat_lag_profile(&times, &BEAT_LAGS);
        assert_eq!(profile.len(), BEAT_LAGS.len());
        let (generated, corpus) = profile_peaks(&profile).unwrap();
        assert!((generated - 0.2).abs() < 1e-9);
        assert!(corpus.abs() < 1e-9);
        let at = |lag: f64| profile.iter().find(|b| (b.lag - lag).abs() < 1e-9).unwrap();
        assert!((at(0.2).generated - 1.0).abs() < 1e-9);
        assert!(at(0.0).generated < 0.2);
    }

    /// A speech energy curve of `frames` frames: bursts of different heights at irregular
    /// times, different for each `clip`.
    fn energy(clip: usize, frames: usize) -> Vec<f64> {
        let mut rng = Rng::new(clip as u64 + 1);
        let mut e = vec![0.0; frames];
        let mut f = 0;
        while f < frames {
            let (len, height) = (3 + rng.below(6), 1.0 + rng.unit());
            for v in e.iter_mut().skip(f).take(len) {
                *v = height;
            }
            f += len + 2 + rng.below(10);
        }
        e
    }

    /// `e` moved by `frames` (later when positive), the ends filled with zeros.
    fn moved(e: &[f64], frames: isize) -> Vec<f64> {
        (0..e.len() as isize)
            .map(|i| {
                let j = i - frames;
                if j >= 0 && (j as usize) < e.len() {
                    e[j as usize]
                } else {
                    0.0
                }
            })
            .collect()
    }

    #[test]
    fn the_speed_energy_figures_see_motion_that_follows_the_speech_and_not_motion_that_ignores_it()
    {
        let (fps, frames) = (30.0, 120);
        // The corpus moves 0.1 s before the energy. A model on time moves as the corpus does,
        // a late one a second after the energy, a deaf one to another speech.
        let clips = |model: Option<isize>| -> Vec<SpeedEnergy> {
            let mut last: Option<Vec<f64>> = None;
            (0..48)
                .map(|c| {
                    let e = energy(c, frames);
                    let corpus = moved(&e, -3);
                    let generated = match model {
                        Some(shift) => moved(&e, shift),
                        None => moved(&energy(c + 1000, frames), -3),
                    };
                    let m = SpeedEnergy::of((&generated, &corpus), (&e, last.as_deref()), fps);
                    last = Some(e);
                    m
                })
                .collect()
        };
        let on_time = SpeedEnergyReport::of(&clips(Some(-3)), 1).unwrap();
        assert!(
            (on_time.corpus_lag + 0.1).abs() < 1e-9,
            "{}",
            on_time.corpus_lag
        );
        assert!(on_time.corpus.0 > 0.9, "{:?}", on_time.corpus);
        assert!(on_time.generated.1.0 > 0.9, "{:?}", on_time.generated);
        assert!(on_time.mismatched.1.0 < 0.2 && on_time.mismatched.1.1 > -0.2);
        let late = SpeedEnergyReport::of(&clips(Some(30)), 1).unwrap();
        let (peak, corpus_peak) = profile_peaks(&late.lags).unwrap();
        assert!((peak - 1.0).abs() < 1e-9 && (corpus_peak + 0.1).abs() < 1e-9);
        assert!(late.generated.1.1 < 0.2, "{:?}", late.generated);
        let deaf = SpeedEnergyReport::of(&clips(None), 1).unwrap();
        assert!(deaf.generated.1.0 < 0.1, "{:?}", deaf.generated);
        assert!(SpeedEnergyReport::of(&[], 1).is_none());
    }

    #[test]
    fn the_lag_profile_sees_beats_a_second_late() {
        // Beats that follow the speech by a seed prefix's length (1 s) peak at +1 s, which a
        // profile of half a second either way could not show.
        let prominences = vec![0.4, 1.2, 2.1];
        let times = vec![BeatTimes {
            generated: prominences.iter().map(|p| p + 1.0).collect(),
            corpus: prominences.clone(),
            prominences,
            length: 4.0,
            corpus_length: 4.0,
        }];
        assert_eq!(BEAT_LAGS[0], -2.0);
        assert_eq!(BEAT_LAGS[40], 2.0);
        let (generated, corpus) = profile_peaks(&beat_lag_profile(&times, &BEAT_LAGS)).unwrap();
        assert!((generated - 1.0).abs() < 1e-9, "{generated}");
        assert!(corpus.abs() < 1e-9);
        assert_eq!(profile_peaks(&[]), None);
    }

    #[test]
    fn the_speech_swap_summary_means_its_clips_and_brackets_their_listening() {
        assert_eq!(SpeechSwap::of(&[], 1), None);
        let measure = |i: usize| SwapMeasure {
            other_speech: 1.0 + i as f64,
            other_noise: 2.0,
            own_beats: 0.6,
            foreign_beats: 0.4 + 0.01 * (i % 3) as f64,
        };
        let measures: Vec<SwapMeasure> = (0..30).map(measure).collect();
        let swap = SpeechSwap::of(&measures, 3).unwrap();
        assert!((swap.other_speech - 15.5).abs() < 1e-9);
        assert!((swap.other_noise - 2.0).abs() < 1e-9);
        assert!((swap.own_beats - 0.6).abs() < 1e-9);
        assert!((swap.foreign_beats - 0.41).abs() < 1e-9);
        // Own minus foreign is 0.2, 0.19 or 0.18 for every clip: the interval lies within.
        let (lo, hi) = swap.listening_interval;
        assert!(
            (0.18..=0.19).contains(&lo) && (0.19..=0.2).contains(&hi),
            "{lo} {hi}"
        );
    }

    #[test]
    fn no_clips_give_a_zero_profile() {
        let profile = beat_lag_profile(&[], &[0.0, 0.1]);
        assert_eq!(profile.len(), 2);
        assert_eq!(
            profile.iter().map(|b| b.generated + b.corpus).sum::<f64>(),
            0.0
        );
    }
}
