//! The procedural gesture corpus, written in the BEAT v0.2.1 layout so that the BEAT reader,
//! the packer and the models treat it exactly as they would treat BEAT.
//!
//! Each clip: a speaker (BEAT-named skeleton with its own proportions, voice pitch and pace),
//! a teaching turn from the template reasoner (the first act's utterances, often followed by
//! a second act, so the schedule changes mid-clip), espeak-ng speech with word timings, and a
//! gesture built from phases: preparation, a stroke on stressed words, a hold, a retraction
//! when the next stroke is far, over breathing and slow idle sway. Each act has a style shaped
//! by the paper's Table 1 and section 4.2: explain the largest and fastest, praise open and
//! smooth with a large range, challenge directive, checkin monitoring (palms up, head tilts),
//! neutral regular beats, unclear irregular and more variable, slow_down calm and low, hint
//! small and pointed.

use super::CorpusError;
use super::animate::{
    ArmPose, GestureRig, HandShape, IdleMotion, Key, act_rows, write_clip_files, write_frame,
};
use engine_core::acts::TeachingAct;
use engine_core::motion::{Clip, Proportions, Skeleton, beat_skeleton};
use engine_core::rng::Rng;
use engine_core::speech::{Tts, Word};
use engine_perception::reasoning::{
    MAX_WORDS, Plan, PlanSource, Reasoner, Request, TemplateReasoner, normalise_word,
};
use glam::{DQuat, DVec3};
use serde::Deserialize;
use std::path::Path;

/// Corpus settings.
#[derive(Debug, Clone)]
pub struct SynthConfig {
    /// Clips to write.
    pub clips: usize,
    /// Speakers the clips are spread over.
    pub speakers: usize,
    /// Motion frame rate of the BVH files (BEAT: 120).
    pub fps: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// The speech synthesiser.
    pub tts: Tts,
    /// The gesture style of each act.
    pub styles: GestureStyles,
    /// Fewest words a clip's speech has: a clip is a teaching turn, whose first act's
    /// utterance is continued with more of that act (any follow-up act staying last) until the
    /// turn is this long, so that every act has clips long enough for a training window (4 s
    /// plus a 1 s seed). At most the plan limit [`MAX_WORDS`]: `synthesize_corpus` refuses
    /// more.
    pub min_words: usize,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            clips: 64,
            speakers: 4,
            fps: 120.0,
            seed: 1,
            tts: Tts::default(),
            styles: GestureStyles::default(),
            min_words: 20,
        }
    }
}

/// What a synthesis wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSummary {
    /// Clips written.
    pub clips: usize,
    /// Seconds of speech and motion.
    pub seconds: f64,
}

const NAMES: [&str; 8] = [
    "wayne", "scott", "solomon", "lawrence", "carla", "sophie", "miranda", "kieks",
];
const TOPICS: [&str; 8] = [
    "fractions",
    "photosynthesis",
    "the water cycle",
    "long division",
    "grammar",
    "gravity",
    "decimals",
    "the solar system",
];

/// How an act gestures.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct Style {
    /// The gesture-space pose strokes start from.
    base: ArmPose,
    /// The stroke's set movement from the base pose (for example an opening sweep).
    sweep: ArmPose,
    /// Random offset of a stroke's target (degrees).
    amplitude: f64,
    /// Stroke duration (s) and its random spread (share).
    stroke: f64,
    stroke_spread: f64,
    /// Hold after a stroke (s).
    hold: f64,
    /// Preparation from rest (s).
    preparation: f64,
    /// Shortest time between strokes (s).
    interval: f64,
    /// Probability that both hands move (else the right one).
    both_hands: f64,
    /// Random timing shift of strokes (s).
    timing_jitter: f64,
    /// Fast tremor-like jitter on the arms (degrees).
    jitter: f64,
    /// Head nod on strokes (degrees) and sideways tilt while the act lasts.
    nod: f64,
    tilt: f64,
    /// Torso lean forward (degrees).
    lean: f64,
    /// Strokes on every word instead of stressed ones (regular beats).
    every_word: bool,
    /// Probability that a word that could carry a stroke gets none (irregular rhythm).
    skip: f64,
}

/// The gesture style of every act (assets/config/gesture_styles.toml).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GestureStyles {
    praise: Style,
    hint: Style,
    explain: Style,
    checkin: Style,
    slow_down: Style,
    challenge: Style,
    neutral: Style,
    unclear: Style,
}

/// The embedded default styles.
pub const DEFAULT_STYLES_TOML: &str = include_str!("../../../../assets/config/gesture_styles.toml");

impl Default for GestureStyles {
    fn default() -> Self {
        GestureStyles::from_toml(DEFAULT_STYLES_TOML, "assets/config/gesture_styles.toml")
            .unwrap_or_else(|e| panic!("the embedded gesture styles are broken: {e}"))
    }
}

impl GestureStyles {
    /// Parses a styles file; every act and key is required, unknown keys are errors.
    pub fn from_toml(text: &str, source: &str) -> Result<GestureStyles, CorpusError> {
        toml::from_str(text).map_err(|e| CorpusError::Config {
            file: source.to_string(),
            message: e.to_string(),
        })
    }

    fn of(&self, act: TeachingAct) -> &Style {
        match act {
            TeachingAct::Praise => &self.praise,
            TeachingAct::Hint => &self.hint,
            TeachingAct::Explain => &self.explain,
            TeachingAct::Checkin => &self.checkin,
            TeachingAct::SlowDown => &self.slow_down,
            TeachingAct::Challenge => &self.challenge,
            TeachingAct::Neutral => &self.neutral,
            TeachingAct::Unclear => &self.unclear,
        }
    }
}

const STOPWORDS: [&str; 24] = [
    "a", "an", "the", "is", "it", "to", "of", "and", "or", "in", "on", "at", "we", "you", "i",
    "that", "this", "be", "are", "for", "with", "as", "so", "let",
];

/// Whether a word can carry a stroke: four letters or more and not a function word.
fn is_stressed(word: &str) -> bool {
    let key = normalise_word(word);
    key.len() >= 4 && !STOPWORDS.contains(&key.as_str())
}

/// A pause after which the arms retract to rest (s), and the retraction's duration.
const RETRACT_GAP: f64 = 1.6;
const RETRACTION: f64 = 0.7;

/// The keyframes of both arms and the head events of a clip.
struct Choreography {
    arms: [Vec<Key>; 2],
    nods: Vec<(f64, f64)>,
}

/// The keyframes of a clip's strokes: one for each stressed word its act's style lets
/// through, timed on the words, over the hands' start in the first act's gesture space and
/// their retraction at the end.
fn choreograph(
    styles: &GestureStyles,
    words: &[Word],
    acts: &[TeachingAct],
    duration: f64,
    rng: &mut Rng,
) -> Choreography {
    // A clip is cut from a continuing conversation (as BEAT's are): the hands start in the
    // first act's gesture space, not at rest.
    let start_pose = acts.first().map_or(ArmPose::REST, |&a| styles.of(a).base);
    let mut arms: [Vec<Key>; 2] = std::array::from_fn(|_| {
        vec![Key {
            time: 0.0,
            pose: start_pose,
        }]
    });
    let mut nods = Vec::new();
    let mut last_stroke = f64::NEG_INFINITY;
    let mut beat = 1.0;
    for (w, &act) in words.iter().zip(acts) {
        let s = *styles.of(act);
        let stressed = s.every_word || is_stressed(&w.text);
        let start = (w.start + (rng.unit() * 2.0 - 1.0) * s.timing_jitter).max(0.05);
        if !stressed || start - last_stroke < s.interval || rng.unit() < s.skip {
            continue;
        }
        last_stroke = start;
        let length = s.stroke * (1.0 + (rng.unit() * 2.0 - 1.0) * s.stroke_spread).max(0.3);
        let amplitude = s.amplitude
            * if s.stroke_spread > 0.3 {
                0.3 + 1.2 * rng.unit()
            } else {
                1.0
            };
        let both = rng.unit() < s.both_hands;
        beat = -beat;
        let target = stroke_target(&s, amplitude, beat, rng);
        // The stroke begins just before its word.
        let onset = (start - 0.1).max(0.05);
        for (side, keys) in arms.iter_mut().enumerate() {
            // side 0: right, 1: left. One-handed strokes use the right hand.
            if side == 1 && !both {
                continue;
            }
            let mirror = if side == 1 && !s.every_word {
                target.offset(rng, amplitude * 0.2)
            } else {
                target
            };
            add_stroke_keys(keys, &s, onset, length, mirror);
        }
        nods.push((start + length * 0.5, s.nod));
    }
    // The hands retract at the end when the clip leaves time for it.
    for keys in arms.iter_mut() {
        let last = keys.last().map_or(0.0, |k| k.time);
        if last + RETRACTION <= duration {
            keys.push(Key {
                time: last + RETRACTION,
                pose: ArmPose::REST,
            });
        }
    }
    Choreography { arms, nods }
}

/// Where a stroke of style `s` goes: for regular beats the same stroke each time, up and down
/// in turn (`beat` is +1 or -1); otherwise the style's sweep from its base pose, offset at
/// random by up to `amplitude`.
fn stroke_target(s: &Style, amplitude: f64, beat: f64, rng: &mut Rng) -> ArmPose {
    if s.every_word {
        ArmPose {
            elevation: s.base.elevation + beat * amplitude,
            elbow: s.base.elbow - beat * amplitude * 0.5,
            ..s.base
        }
    } else {
        ArmPose {
            elevation: s.base.elevation + s.sweep.elevation,
            azimuth: s.base.azimuth + s.sweep.azimuth,
            elbow: s.base.elbow + s.sweep.elbow,
            wrist: s.base.wrist + s.sweep.wrist,
            twist: s.base.twist + s.sweep.twist,
        }
        .offset(rng, amplitude)
    }
}

/// Appends one arm's keys for a stroke of `length` seconds to `pose` at `onset`: a
/// retraction to rest first after a long pause, a return to the base pose after an earlier
/// stroke, the preparation into the gesture space, the stroke and its hold.
fn add_stroke_keys(keys: &mut Vec<Key>, s: &Style, onset: f64, length: f64, pose: ArmPose) {
    let last = keys.last().map_or(0.0, |k| k.time);
    if onset - last > RETRACT_GAP + s.preparation {
        // A long pause: retract to rest, then prepare again.
        keys.push(Key {
            time: last + RETRACTION,
            pose: ArmPose::REST,
        });
    }
    let previous = keys.last().copied().unwrap_or(Key {
        time: 0.0,
        pose: ArmPose::REST,
    });
    // Moving into another gesture space takes the style's preparation time, even if the
    // stroke then comes a little after its word.
    let far = previous.pose.distance(s.base) > 10.0;
    // Back to the base pose after a stroke at the stroke's own pace, then wait there.
    let mut previous = previous;
    if !far && previous.pose != s.base && onset - previous.time > length + 0.05 {
        previous = Key {
            time: previous.time + length,
            pose: s.base,
        };
        keys.push(previous);
    }
    let ready = onset.max(previous.time + if far { s.preparation } else { 0.5 * length });
    keys.push(Key {
        time: ready,
        pose: s.base,
    });
    keys.push(Key {
        time: ready + length,
        pose,
    });
    keys.push(Key {
        time: ready + length + s.hold,
        pose,
    });
}

/// The gesture of one utterance on a speaker's skeleton.
fn gesture(
    styles: &GestureStyles,
    skeleton: &Skeleton,
    words: &[Word],
    acts: &[TeachingAct],
    duration: f64,
    fps: f64,
    rng: &mut Rng,
) -> Result<Clip, CorpusError> {
    let plan = choreograph(styles, words, acts, duration, rng);
    let frames = ((duration * fps).round() as usize).max(2);
    let rig = GestureRig::of(skeleton);
    let idle = IdleMotion::new(rng);
    let rest_height = skeleton.joints()[0].offset.y;
    let word_act = |t: f64| -> TeachingAct {
        let i = words.partition_point(|w| w.start <= t);
        acts[i.saturating_sub(1).min(acts.len().saturating_sub(1))]
    };
    let mut values = Vec::with_capacity(frames * skeleton.channel_count());
    let mut rotations = vec![DQuat::IDENTITY; skeleton.len()];
    // The clip starts in its first act's posture (it is cut from a continuing conversation).
    let first_act = acts.first().copied().unwrap_or(TeachingAct::Neutral);
    let (mut tilt, mut lean) = (0.0, styles.of(first_act).lean);
    // Posture changes between acts (lean, head tilt) are eased over about 0.4 s: the body
    // never jumps when the act does.
    let ease = (1.0 / (0.4 * fps)).min(1.0);
    for f in 0..frames {
        let t = f as f64 / fps;
        let act = if acts.is_empty() {
            TeachingAct::Neutral
        } else {
            word_act(t)
        };
        let s = *styles.of(act);
        lean += (s.lean - lean) * ease;
        tilt += (s.tilt - tilt) * ease;
        rotations.fill(DQuat::IDENTITY);
        rig.pose_body(&mut rotations, &idle, &plan.nods, t, lean, tilt);
        rig.pose_arms(&mut rotations, &idle, &plan.arms, t, s.jitter);
        let pointing = matches!(act, TeachingAct::Hint | TeachingAct::Challenge);
        let right = if pointing {
            HandShape::Point
        } else {
            HandShape::Relaxed
        };
        rig.pose_fingers(&mut rotations, [right, HandShape::Relaxed]);
        let root = DVec3::new(
            idle.root.at(t + 5.0) * 0.6,
            rest_height + idle.breathing.at(t + 1.0) * 0.1,
            0.0,
        );
        let previous = if f > 0 {
            let n = skeleton.channel_count();
            Some(values[(f - 1) * n..f * n].to_vec())
        } else {
            None
        };
        write_frame(skeleton, &rotations, root, previous.as_deref(), &mut values);
    }
    Ok(Clip::new(skeleton.clone(), 1.0 / fps, values)?)
}

/// Proportions, voice pitch and pace of speaker `k`.
fn speaker(k: usize, seed: u64) -> (Proportions, u32, u32) {
    let mut rng = Rng::new(seed ^ (0x5EED_0000 + k as u64));
    let p = Proportions {
        height: 0.9 + 0.2 * rng.unit(),
        arm: 0.93 + 0.14 * rng.unit(),
        shoulders: 0.9 + 0.2 * rng.unit(),
    };
    (p, 35 + rng.below(40) as u32, 145 + rng.below(40) as u32)
}

/// BEAT file stem of clip `i` of speaker `k`: `<k>_<name>_0_<i>_<i>`.
pub fn clip_stem(k: usize, i: usize) -> String {
    format!("{}_{}_0_{}_{}", k + 1, NAMES[k % NAMES.len()], i + 1, i + 1)
}

/// Semantic-gesture rows (BEAT `.txt`: name, start, end, duration, score, keywords) for the
/// stressed words of each act.
fn semantic_rows(words: &[Word], acts: &[TeachingAct]) -> String {
    let mut out = String::new();
    for (w, a) in words.iter().zip(acts) {
        if !is_stressed(&w.text) {
            continue;
        }
        let key = normalise_word(&w.text);
        let kind = match a {
            TeachingAct::Hint | TeachingAct::Challenge => "deictic",
            TeachingAct::Explain => "metaphoric",
            TeachingAct::Praise | TeachingAct::Checkin => "iconic",
            _ => "beat",
        };
        out.push_str(&format!(
            "{kind}\t{:.3}\t{:.3}\t{:.3}\t1.0\t{key}\n",
            w.start,
            w.end,
            w.end - w.start
        ));
    }
    out
}

/// The speech of one clip: the reasoner's plan for the act, its first segment continued with
/// further utterances of that act (any follow-up act stays last) while it has fewer than
/// `min_words` words and the plan rules allow more.
fn teaching_turn(reasoner: &mut TemplateReasoner, request: Request, min_words: usize) -> Plan {
    let mut plan = reasoner.plan(&request);
    let multi_act = reasoner.multi_act;
    reasoner.multi_act = 0.0;
    while plan.words().len() < min_words {
        let more = reasoner.plan(&request);
        debug_assert_eq!(more.segments.len(), 1, "multi_act 0 gives one segment");
        let mut segments = plan.segments.clone();
        segments[0].text.push(' ');
        segments[0].text.push_str(&more.segments[0].text);
        match Plan::from_segments(request.act, segments, PlanSource::Template) {
            Ok(longer) => plan = longer,
            Err(_) => break,
        }
    }
    reasoner.multi_act = multi_act;
    plan
}

/// Writes the procedural corpus into `dir` in the BEAT layout; `progress` is told after each
/// clip.
pub fn synthesize_corpus(
    dir: &Path,
    config: &SynthConfig,
    progress: &mut dyn FnMut(usize),
) -> Result<SynthSummary, CorpusError> {
    if config.min_words > MAX_WORDS {
        return Err(CorpusError::Config {
            file: "corpus settings".into(),
            message: format!(
                "min_words {} is above the plan limit of {MAX_WORDS} words",
                config.min_words
            ),
        });
    }
    let io = |p: &Path, e: std::io::Error| CorpusError::layout(p, e.to_string());
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let speakers = config.speakers.clamp(1, NAMES.len());
    let mut seconds = 0.0;
    for i in 0..config.clips {
        let k = i % speakers;
        let (proportions, pitch, speed) = speaker(k, config.seed);
        let skeleton = beat_skeleton(proportions);
        let mut rng = Rng::new(config.seed.wrapping_mul(0x9E37_79B9).wrapping_add(i as u64));
        let act = TeachingAct::ALL[(i + rng.below(8)) % 8];
        let mut reasoner = TemplateReasoner::for_corpus_v1(rng.next_u64());
        reasoner.multi_act = 0.7;
        let plan = teaching_turn(
            &mut reasoner,
            Request {
                act,
                learner_text: "I think I added the two parts".into(),
                topic: TOPICS[rng.below(TOPICS.len())].into(),
                valence: 0.0,
                arousal: 0.5,
            },
            config.min_words,
        );
        let tts = Tts {
            pitch,
            speed,
            ..config.tts.clone()
        };
        let utterance = tts.synthesize(&plan.speech)?;
        let acts: Vec<TeachingAct> = plan.words().iter().map(|w| w.act).collect();
        if acts.len() != utterance.words.len() {
            return Err(CorpusError::layout(
                dir,
                format!(
                    "clip {}: {} plan words but {} spoken words",
                    i + 1,
                    acts.len(),
                    utterance.words.len()
                ),
            ));
        }
        let duration = utterance.audio.duration();
        let clip = gesture(
            &config.styles,
            &skeleton,
            &utterance.words,
            &acts,
            duration,
            config.fps,
            &mut rng,
        )?;
        let stem = clip_stem(k, i);
        write_clip_files(
            &dir.join((k + 1).to_string()),
            &stem,
            (&clip, &utterance),
            semantic_rows(&utterance.words, &acts),
            act_rows(&utterance.words, &acts),
        )?;
        seconds += duration;
        progress(i + 1);
    }
    Ok(SynthSummary {
        clips: config.clips,
        seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_words_per_turn_are_refused_before_anything_is_written() {
        let dir = std::env::temp_dir().join(format!("rgvlmd-min-words-{}", std::process::id()));
        let config = SynthConfig {
            min_words: MAX_WORDS + 1,
            ..SynthConfig::default()
        };
        let err = synthesize_corpus(&dir, &config, &mut |_| {}).unwrap_err();
        assert!(err.to_string().contains("min_words 41"), "{err}");
        assert!(!dir.exists(), "nothing written");
    }

    #[test]
    fn a_short_utterance_is_continued_in_its_act_with_the_follow_up_last() {
        let request = |act| Request {
            act,
            learner_text: "I added the parts".into(),
            topic: "fractions".into(),
            valence: 0.0,
            arousal: 0.5,
        };
        let mut reasoner = TemplateReasoner::for_corpus_v1(3);
        reasoner.multi_act = 1.0;
        let short = reasoner.clone().plan(&request(TeachingAct::Neutral));
        assert!(short.words().len() < 12, "{}", short.speech);
        for seed in 0..20 {
            let mut r = TemplateReasoner::for_corpus_v1(seed);
            r.multi_act = 1.0;
            let neutral = teaching_turn(&mut r, request(TeachingAct::Neutral), 20);
            assert!(neutral.words().len() >= 20, "{}", neutral.speech);
            assert!(
                neutral
                    .segments
                    .iter()
                    .all(|s| s.act == TeachingAct::Neutral)
            );
            assert_eq!(r.multi_act, 1.0, "the reasoner's setting is restored");
            let unchanged = r.clone().plan(&request(TeachingAct::Hint));
            assert_eq!(
                teaching_turn(&mut r.clone(), request(TeachingAct::Hint), 0),
                unchanged
            );
            let longest = teaching_turn(&mut r.clone(), request(TeachingAct::Explain), 1000);
            assert!(longest.validate().is_ok() && longest.words().len() <= MAX_WORDS);
            assert!(longest.words().len() > 20, "{}", longest.speech);
            let hint = teaching_turn(&mut r, request(TeachingAct::Hint), 20);
            let acts: Vec<TeachingAct> = hint.segments.iter().map(|s| s.act).collect();
            assert_eq!(
                acts,
                [TeachingAct::Hint, TeachingAct::Checkin],
                "{}",
                hint.speech
            );
            assert!(hint.words().len() >= 20 && hint.validate().is_ok());
        }
    }

    #[test]
    fn the_torso_eases_into_a_new_acts_lean_instead_of_jumping() {
        let mut styles = GestureStyles::default();
        styles.praise.lean = -10.0;
        styles.explain.lean = 20.0;
        let skeleton = beat_skeleton(Proportions::default());
        // Function words carry no strokes, so only the posture changes.
        let words: Vec<Word> = (0..6)
            .map(|i| Word {
                text: "the".into(),
                start: 0.5 * i as f64,
                end: 0.5 * i as f64 + 0.3,
            })
            .collect();
        use TeachingAct::*;
        let acts = [Praise, Praise, Praise, Explain, Explain, Explain];
        let fps = 120.0;
        let clip = gesture(
            &styles,
            &skeleton,
            &words,
            &acts,
            3.0,
            fps,
            &mut Rng::new(4),
        )
        .unwrap();
        let spine = skeleton.channel_start(skeleton.find("Spine").unwrap());
        // Y X Z rotation channels after the positions: the lean is about X.
        let pitch: Vec<f64> = clip.frames().map(|frame| frame[spine + 4]).collect();
        let largest_step = pitch
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max);
        // A jump would be half the 30 degree lean change in one frame.
        assert!(largest_step < 0.5, "largest step {largest_step} degrees");
        let (before, after) = (pitch[(1.2 * fps) as usize], pitch[pitch.len() - 1]);
        assert!(
            after - before > 12.0,
            "the lean still changes: {before} -> {after}"
        );
    }
}
