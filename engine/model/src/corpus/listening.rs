//! The second procedural corpus ("v2"), built so that a model has to listen to the speech and
//! learn each act's way of moving rather than a posture code. Speech is composed from the
//! lesson grammar and spoken by ten speakers with their own voices; strokes land on the
//! prosodic prominences measured from each clip's own audio, with sizes that follow their
//! strength, holds over pauses and retractions in long ones, in McNeill and Kendon's phases
//! (preparation, stroke, hold, retraction). Acts share each speaker's gesture space and
//! differ in their mixture of gesture kinds and in dynamics. Clips are split by speaker
//! (voice), topic and sentence frame, in BEAT's `train_test_split.csv`.

use super::CorpusError;
use super::animate::{
    ArmPose, GestureRig, HandShape, IdleMotion, Key, act_rows, write_clip_files, write_frame,
};
use super::lessons::{self, Topic};
use super::speakers::{Speaker, speaker_stem, speakers};
use super::split::{SPLIT_FILE, Split, format_split_table};
use engine_core::acts::TeachingAct;
use engine_core::motion::{Clip, Skeleton, beat_skeleton};
use engine_core::rng::Rng;
use engine_core::speech::{
    FeatureParams, Pause, ProsodicEvents, Tts, Word, features, prosodic_events,
};
use glam::{DQuat, DVec3};
use serde::Deserialize;
use std::path::Path;

/// Settings of the second corpus.
#[derive(Debug, Clone)]
pub struct ListeningConfig {
    /// Clips to write, spread evenly over the ten speakers.
    pub clips: usize,
    /// BVH frame rate (BEAT: 120).
    pub fps: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// The speech synthesiser (its voice, pace and pitch are the speaker's).
    pub tts: Tts,
    /// The acts' gesture styles.
    pub styles: ListeningStyles,
    /// Fewest words of a clip's main act (whole sentences are added until it has them).
    pub min_words: usize,
}

impl Default for ListeningConfig {
    fn default() -> Self {
        ListeningConfig {
            clips: 60,
            fps: 120.0,
            seed: 1,
            tts: Tts::default(),
            styles: ListeningStyles::default(),
            min_words: 18,
        }
    }
}

/// The kinds of gesture an act mixes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GestureKind {
    /// A small down flick.
    Beat,
    /// Pointing towards the listener.
    Deictic,
    /// Both hands shaping an object.
    Metaphoric,
    /// An open palm up, towards the listener.
    Offer,
    /// Both palms down, pressing.
    Calm,
    /// A fist with the thumb out.
    Thumbs,
    /// Palms up and out.
    Shrug,
}

/// How a gesture kind moves: its preparation and stroke poses as offsets from the gesture
/// space's centre, its base duration, hand shape and whether it takes both hands.
struct KindShape {
    preparation: ArmPose,
    stroke: ArmPose,
    duration: f64,
    hand: HandShape,
    two_handed: bool,
}

const fn pose(elevation: f64, azimuth: f64, elbow: f64, wrist: f64, twist: f64) -> ArmPose {
    ArmPose {
        elevation,
        azimuth,
        elbow,
        wrist,
        twist,
    }
}

impl GestureKind {
    const ALL: [GestureKind; 7] = [
        GestureKind::Beat,
        GestureKind::Deictic,
        GestureKind::Metaphoric,
        GestureKind::Offer,
        GestureKind::Calm,
        GestureKind::Thumbs,
        GestureKind::Shrug,
    ];

    /// The BEAT semantic-file name of the kind.
    pub fn name(self) -> &'static str {
        match self {
            GestureKind::Beat => "beat",
            GestureKind::Deictic => "deictic",
            GestureKind::Metaphoric => "metaphoric",
            GestureKind::Offer => "offer",
            GestureKind::Calm => "calm",
            GestureKind::Thumbs => "thumbs",
            GestureKind::Shrug => "shrug",
        }
    }

    fn shape(self) -> KindShape {
        let (preparation, stroke, duration, hand, two_handed) = match self {
            GestureKind::Beat => (
                pose(7.0, 0.0, 12.0, -8.0, 0.0),
                pose(-5.0, 0.0, -4.0, 12.0, 0.0),
                0.35,
                HandShape::Relaxed,
                false,
            ),
            GestureKind::Deictic => (
                pose(-3.0, 0.0, 12.0, 0.0, 0.0),
                pose(14.0, 20.0, -32.0, 0.0, -5.0),
                0.55,
                HandShape::Point,
                false,
            ),
            GestureKind::Metaphoric => (
                pose(0.0, 20.0, 5.0, 0.0, 15.0),
                pose(8.0, -28.0, -15.0, 5.0, 20.0),
                0.6,
                HandShape::Open,
                true,
            ),
            GestureKind::Offer => (
                pose(-5.0, -5.0, 12.0, 0.0, 15.0),
                pose(8.0, 18.0, -24.0, -10.0, 30.0),
                0.65,
                HandShape::Open,
                false,
            ),
            GestureKind::Calm => (
                pose(8.0, 10.0, 0.0, 15.0, -20.0),
                pose(-10.0, 10.0, -8.0, 20.0, -28.0),
                0.8,
                HandShape::Open,
                true,
            ),
            GestureKind::Thumbs => (
                pose(-8.0, 0.0, -5.0, 0.0, 5.0),
                pose(12.0, 12.0, 25.0, 0.0, 20.0),
                0.6,
                HandShape::Thumb,
                false,
            ),
            GestureKind::Shrug => (
                pose(-2.0, 0.0, 5.0, 0.0, 10.0),
                pose(-6.0, -30.0, 15.0, -10.0, 30.0),
                0.45,
                HandShape::Open,
                true,
            ),
        };
        KindShape {
            preparation,
            stroke,
            duration,
            hand,
            two_handed,
        }
    }
}

/// Weights of the gesture kinds in an act's mixture.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct KindMix {
    beat: f64,
    deictic: f64,
    metaphoric: f64,
    offer: f64,
    calm: f64,
    thumbs: f64,
    shrug: f64,
}

impl KindMix {
    fn weights(&self) -> [f64; 7] {
        [
            self.beat,
            self.deictic,
            self.metaphoric,
            self.offer,
            self.calm,
            self.thumbs,
            self.shrug,
        ]
    }

    fn draw(&self, rng: &mut Rng) -> GestureKind {
        let w = self.weights();
        let mut x = rng.unit() * w.iter().sum::<f64>();
        for (k, &wk) in w.iter().enumerate() {
            if x < wk {
                return GestureKind::ALL[k];
            }
            x -= wk;
        }
        GestureKind::Beat
    }
}

/// How an act moves in the second corpus.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActStyle {
    kinds: KindMix,
    take: f64,
    size: f64,
    pace: f64,
    hold: f64,
    both_hands: f64,
    irregularity: f64,
    tremor: f64,
    nod: f64,
    tilt: f64,
}

/// The gesture styles of the second corpus (assets/config/gesture_styles_v2.toml).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListeningStyles {
    version: u32,
    praise: ActStyle,
    hint: ActStyle,
    explain: ActStyle,
    checkin: ActStyle,
    slow_down: ActStyle,
    challenge: ActStyle,
    neutral: ActStyle,
    unclear: ActStyle,
}

/// The embedded default styles of the second corpus.
pub const DEFAULT_LISTENING_STYLES_TOML: &str =
    include_str!("../../../../assets/config/gesture_styles_v2.toml");

impl Default for ListeningStyles {
    fn default() -> Self {
        ListeningStyles::from_toml(
            DEFAULT_LISTENING_STYLES_TOML,
            "assets/config/gesture_styles_v2.toml",
        )
        .unwrap_or_else(|e| panic!("the embedded v2 gesture styles are broken: {e}"))
    }
}

impl ListeningStyles {
    /// Parses a v2 styles file (`version = 2`); every act and key is required, unknown keys
    /// and kind weights that are negative or all zero are errors.
    pub fn from_toml(text: &str, source: &str) -> Result<ListeningStyles, CorpusError> {
        let bad = |message: String| CorpusError::Config {
            file: source.to_string(),
            message,
        };
        let styles: ListeningStyles = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        if styles.version != 2 {
            return Err(bad(format!(
                "version {}: this is the v2 styles reader (version = 2)",
                styles.version
            )));
        }
        for act in TeachingAct::ALL {
            let w = styles.of(act).kinds.weights();
            if w.iter().any(|&v| v.is_nan() || v < 0.0) || w.iter().sum::<f64>() <= 0.0 {
                return Err(bad(format!(
                    "[{}] kinds: weights must be non-negative and not all zero",
                    act.name()
                )));
            }
        }
        Ok(styles)
    }

    fn of(&self, act: TeachingAct) -> &ActStyle {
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

/// A planned stroke: the gesture phases of one kind around the stroke's apex.
#[derive(Debug, Clone, Copy)]
struct Stroke {
    apex: f64,
    kind: GestureKind,
    size: f64,
    duration: f64,
    hold_end: f64,
    hands: [bool; 2],
    nod: f64,
    tilt: f64,
}

impl Stroke {
    /// When the preparation starts.
    fn begin(&self) -> f64 {
        self.apex - self.duration
    }
}

/// The act spoken at time `t`: the act of the last word started by then.
fn act_at(words: &[Word], acts: &[TeachingAct], t: f64) -> TeachingAct {
    let i = words.partition_point(|w| w.start <= t);
    acts[i.saturating_sub(1).min(acts.len() - 1)]
}

/// Chooses the strokes of a clip: prominences, strongest first, each taken with a chance
/// that grows with its strength and its act's and speaker's eagerness, where its phases fit
/// between the strokes already chosen.
fn plan_strokes(
    events: &ProsodicEvents,
    words: &[Word],
    acts: &[TeachingAct],
    styles: &ListeningStyles,
    speaker: &Speaker,
    duration: f64,
    rng: &mut Rng,
) -> Vec<Stroke> {
    let mut order: Vec<_> = events.prominences.clone();
    order.sort_by(|a, b| b.strength.total_cmp(&a.strength));
    let mut strokes: Vec<Stroke> = Vec::new();
    for p in order {
        let s = styles.of(act_at(words, acts, p.time));
        let chance = s.take * speaker.expressiveness * (0.5 + p.strength);
        if rng.unit() >= chance {
            continue;
        }
        let kind = s.kinds.draw(rng);
        let shape = kind.shape();
        let apex = p.time + (rng.unit() * 2.0 - 1.0) * s.irregularity;
        let stroke_duration = shape.duration * s.pace * speaker.tempo;
        let spread = 1.0 + (rng.unit() * 2.0 - 1.0) * (s.irregularity * 2.0).min(0.6);
        let mut stroke = Stroke {
            apex,
            kind,
            size: s.size * speaker.space * (0.6 + 0.6 * p.strength) * spread,
            duration: stroke_duration,
            hold_end: apex + s.hold * speaker.tempo,
            hands: [true, true],
            nod: s.nod,
            tilt: s.tilt * if rng.unit() < 0.5 { -1.0 } else { 1.0 },
        };
        stroke.hold_end = held_over_pause(&events.pauses, stroke.hold_end);
        if stroke.begin() < 0.05 || stroke.hold_end > duration {
            continue;
        }
        let clear = strokes
            .iter()
            .all(|o| stroke.hold_end + 0.1 < o.begin() || o.hold_end + 0.1 < stroke.begin());
        if !clear {
            continue;
        }
        let both = shape.two_handed || rng.unit() < s.both_hands;
        let right = rng.unit() < speaker.right_handed;
        stroke.hands = [both || right, both || !right];
        strokes.push(stroke);
    }
    strokes.sort_by(|a, b| a.apex.total_cmp(&b.apex));
    strokes
}

/// A hold that ends at or just after the start of a pause lasts into the pause (up to 0.6 s
/// of it): the hands stay where the stroke left them while the speaker is silent.
fn held_over_pause(pauses: &[Pause], hold_end: f64) -> f64 {
    pauses
        .iter()
        .find(|p| p.start >= hold_end - 0.1 && p.start <= hold_end + 0.3)
        .map_or(hold_end, |p| {
            hold_end.max(p.start + (p.end - p.start).min(0.6))
        })
}

/// A pose `size` times `offset` away from the gesture space's centre, kept in reach.
fn displaced(centre: ArmPose, offset: ArmPose, size: f64) -> ArmPose {
    ArmPose {
        elevation: (centre.elevation + size * offset.elevation).clamp(0.0, 120.0),
        azimuth: (centre.azimuth + size * offset.azimuth).clamp(-10.0, 100.0),
        elbow: (centre.elbow + size * offset.elbow).clamp(0.0, 140.0),
        wrist: (centre.wrist + size * offset.wrist).clamp(-50.0, 50.0),
        twist: (centre.twist + size * offset.twist).clamp(-90.0, 90.0),
    }
}

/// Share of the way back to the centre a hold relaxes by its end.
const HOLD_RELAXATION: f64 = 0.35;
/// Seconds a retraction to rest takes.
const RETRACTION: f64 = 0.8;
/// A pause of the speech at least this long (s) sends the hands to rest.
const RETRACT_PAUSE: f64 = 0.45;

/// The keys of one arm (`side` 0 right, 1 left) through a clip's strokes, and its hand
/// shape changes as (time, shape) pairs. For a stroke the other hand makes, this hand rises
/// into the gesture space and waits there, so that where the hands are does not tell
/// one-handed acts from two-handed ones. Both hands retract to rest in pauses of the speech
/// long enough for it (and at the end), whatever the act; elsewhere they come back to the
/// centre of the gesture space between strokes.
fn arm_keys(
    strokes: &[Stroke],
    side: usize,
    speaker: &Speaker,
    plan: (&[Pause], f64),
    rng: &mut Rng,
) -> (Vec<Key>, Vec<(f64, HandShape)>) {
    let (pauses, duration) = plan;
    let centre = speaker.centre;
    let mut keys = vec![Key {
        time: 0.0,
        pose: centre,
    }];
    let mut hands = vec![(0.0, HandShape::Relaxed)];
    let after = |keys: &[Key], gap: f64| keys.last().map_or(0.0, |k| k.time) + gap;
    for (i, s) in strokes.iter().enumerate() {
        let active = s.hands[side];
        let shape = s.kind.shape();
        let jitter = if side == 1 { 0.08 } else { 0.0 };
        let size = s.size * (1.0 + jitter * (rng.unit() * 2.0 - 1.0));
        let last = keys.last().copied().expect("keys start with the centre");
        // The preparation: wait, then move into the preparation pose.
        if s.begin() > last.time + 0.05 {
            keys.push(Key {
                time: s.begin(),
                pose: last.pose,
            });
        }
        let (preparation, apex_pose) = if active {
            hands.push((s.begin(), shape.hand));
            (
                displaced(centre, shape.preparation, size),
                displaced(centre, shape.stroke, size),
            )
        } else {
            (centre, centre)
        };
        keys.push(Key {
            time: (s.apex - 0.35 * s.duration).max(after(&keys, 0.05)),
            pose: preparation,
        });
        keys.push(Key {
            time: s.apex.max(after(&keys, 0.05)),
            pose: apex_pose,
        });
        // The post-stroke hold relaxes a third of the way back towards the centre.
        keys.push(Key {
            time: s.hold_end.max(after(&keys, 0.02)),
            pose: apex_pose.lerp(centre, HOLD_RELAXATION),
        });
        let held = after(&keys, 0.0);
        let next = strokes.get(i + 1).map_or(duration, |n| n.begin());
        let retract = RETRACTION * speaker.tempo;
        let pause = pauses
            .iter()
            .find(|p| p.end - p.start >= RETRACT_PAUSE && p.end > held && p.start < next - retract);
        let back = 0.8 * s.duration;
        if (pause.is_some() || i + 1 == strokes.len()) && held + retract <= next.min(duration) {
            let at = pause.map_or(held, |p| p.start.max(held)) + retract;
            if at <= next.min(duration) {
                keys.push(Key {
                    time: at,
                    pose: speaker.rest,
                });
                hands.push((at, HandShape::Relaxed));
                continue;
            }
        }
        if next - held > back + 0.1 && held + back <= duration {
            keys.push(Key {
                time: held + back,
                pose: centre,
            });
            hands.push((held + back, HandShape::Relaxed));
        }
    }
    (keys, hands)
}

/// The hand shape curls at `t`, blended over 0.15 s after each change.
fn hand_curls(changes: &[(f64, HandShape)], t: f64) -> [f64; 3] {
    let i = changes.partition_point(|c| c.0 <= t).max(1);
    let (at, shape) = changes[i - 1];
    let previous = if i >= 2 {
        changes[i - 2].1
    } else {
        HandShape::Relaxed
    };
    let s = ((t - at) / 0.15).clamp(0.0, 1.0);
    let (a, b) = (previous.curls(), shape.curls());
    std::array::from_fn(|k| a[k] + (b[k] - a[k]) * s)
}

/// What a clip is spoken and gestured with.
struct ClipPlan<'a> {
    speaker: &'a Speaker,
    words: &'a [Word],
    acts: &'a [TeachingAct],
    events: &'a ProsodicEvents,
    duration: f64,
}

/// The motion of one clip on its speaker's skeleton, and its strokes (for the semantic file).
fn gesture(
    styles: &ListeningStyles,
    skeleton: &Skeleton,
    plan: &ClipPlan,
    fps: f64,
    rng: &mut Rng,
) -> Result<(Clip, Vec<Stroke>), CorpusError> {
    let strokes = plan_strokes(
        plan.events,
        plan.words,
        plan.acts,
        styles,
        plan.speaker,
        plan.duration,
        rng,
    );
    let timing = (plan.events.pauses.as_slice(), plan.duration);
    let (right, right_hand) = arm_keys(&strokes, 0, plan.speaker, timing, rng);
    let (left, left_hand) = arm_keys(&strokes, 1, plan.speaker, timing, rng);
    let arms = [right, left];
    let nods: Vec<(f64, f64)> = strokes.iter().map(|s| (s.apex, s.nod * s.size)).collect();
    let nod_at = |t: f64| -> f64 {
        // A nod goes down and comes back up: it leaves the head's mean pitch where it was.
        nods.iter()
            .map(|&(at, amp)| {
                let x = (t - at) / 0.18;
                amp * 1.6 * x * (-x * x).exp()
            })
            .sum()
    };
    let frames = ((plan.duration * fps).round() as usize).max(2);
    let rig = GestureRig::of(skeleton);
    let idle = IdleMotion::new(rng);
    let rest_height = skeleton.joints()[0].offset.y;
    let n = skeleton.channel_count();
    let mut values = Vec::with_capacity(frames * n);
    let mut rotations = vec![DQuat::IDENTITY; skeleton.len()];
    for f in 0..frames {
        let t = f as f64 / fps;
        let tremor = styles.of(act_at(plan.words, plan.acts, t)).tremor;
        rotations.fill(DQuat::IDENTITY);
        // A head tilt rises and falls around its stroke over about a second.
        let tilt: f64 = strokes
            .iter()
            .map(|s| s.tilt * s.size.min(1.0) * (-((t - s.apex) / 0.45).powi(2)).exp())
            .sum();
        rig.pose_body(&mut rotations, &idle, &[], t, 0.0, tilt);
        rig.nod_head(&mut rotations, nod_at(t));
        rig.pose_arms(&mut rotations, &idle, &arms, t, tremor);
        rig.pose_finger_curls(
            &mut rotations,
            [hand_curls(&right_hand, t), hand_curls(&left_hand, t)],
        );
        let root = DVec3::new(
            idle.root.at(t + 5.0) * 0.6,
            rest_height + idle.breathing.at(t + 1.0) * 0.1,
            0.0,
        );
        let previous = (f > 0).then(|| values[(f - 1) * n..f * n].to_vec());
        write_frame(skeleton, &rotations, root, previous.as_deref(), &mut values);
    }
    Ok((Clip::new(skeleton.clone(), 1.0 / fps, values)?, strokes))
}

/// A clip's speech: whole sentences of `act` until it has `min_words` words, then, half the
/// time, one sentence of another act; with each word's act.
fn teaching_turn(
    act: TeachingAct,
    topic: &Topic,
    split: Split,
    min_words: usize,
    rng: &mut Rng,
) -> (String, Vec<TeachingAct>) {
    let mut text = String::new();
    let mut acts = Vec::new();
    let add = |act: TeachingAct, rng: &mut Rng, text: &mut String, acts: &mut Vec<TeachingAct>| {
        let s = lessons::sentence(act, topic, split, rng);
        let words = s
            .text
            .split_whitespace()
            .filter(|w| w.chars().any(char::is_alphanumeric))
            .count();
        acts.extend(std::iter::repeat_n(act, words));
        if !text.is_empty() {
            text.push(' ');
        }
        text.push_str(&s.text);
    };
    while acts.len() < min_words {
        add(act, rng, &mut text, &mut acts);
    }
    if rng.unit() < 0.5 {
        let other = TeachingAct::ALL[(act.index() + 1 + rng.below(7)) % 8];
        add(other, rng, &mut text, &mut acts);
    }
    (text, acts)
}

/// The prosodic events of synthesised speech, from its contours at 100 frames per second.
pub fn audio_events(audio: &engine_core::speech::Audio) -> Result<ProsodicEvents, CorpusError> {
    let params = FeatureParams {
        fps: 100.0,
        ..FeatureParams::default()
    };
    let f = features(audio, &params, None)?;
    let pitch: Vec<f64> = f.prosody.iter().map(|p| p[0]).collect();
    let energy: Vec<f64> = f.prosody.iter().map(|p| p[1]).collect();
    Ok(prosodic_events(&pitch, &energy, params.fps))
}

/// BEAT semantic rows (name, start, end, duration, score, keyword) of a clip's strokes.
fn stroke_rows(strokes: &[Stroke], words: &[Word]) -> String {
    let mut out = String::new();
    for s in strokes {
        let word = words
            .iter()
            .find(|w| w.start <= s.apex && s.apex < w.end + 0.1)
            .map_or("", |w| w.text.as_str());
        out.push_str(&format!(
            "{}\t{:.3}\t{:.3}\t{:.3}\t1.0\t{}\n",
            s.kind.name(),
            s.begin(),
            s.hold_end,
            s.hold_end - s.begin(),
            engine_perception::reasoning::normalise_word(word)
        ));
    }
    out
}

/// Writes the second corpus into `dir` in the BEAT layout with its split table; `progress`
/// is told after each clip. Returns the clips and seconds written.
pub fn synthesize_listening_corpus(
    dir: &Path,
    config: &ListeningConfig,
    progress: &mut dyn FnMut(usize),
) -> Result<super::synth::SynthSummary, CorpusError> {
    let io = |p: &Path, e: std::io::Error| CorpusError::layout(p, e.to_string());
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let cast = speakers(config.seed);
    let mut seconds = 0.0;
    let mut splits = Vec::with_capacity(config.clips);
    for i in 0..config.clips {
        let speaker = &cast[i % cast.len()];
        let mut rng = Rng::new(config.seed.wrapping_mul(0x51ED_2701).wrapping_add(i as u64));
        let act = TeachingAct::ALL[rng.below(8)];
        let topics = lessons::split_topics(speaker.split);
        let topic = topics[rng.below(topics.len())];
        let (text, acts) = teaching_turn(act, topic, speaker.split, config.min_words, &mut rng);
        let speaker = &speaker.in_a_new_turn(&mut rng);
        let tts = Tts {
            voice: speaker.voice.to_string(),
            speed: (speaker.rate as f64 * (0.92 + 0.16 * rng.unit())).round() as u32,
            pitch: (speaker.pitch + rng.below(11) as u32).saturating_sub(5),
            ..config.tts.clone()
        };
        let utterance = tts.synthesize(&text)?;
        if acts.len() != utterance.words.len() {
            return Err(CorpusError::layout(
                dir,
                format!(
                    "clip {}: {} written words but {} spoken words in {text:?}",
                    i + 1,
                    acts.len(),
                    utterance.words.len()
                ),
            ));
        }
        let duration = utterance.audio.duration();
        let events = audio_events(&utterance.audio)?;
        let plan = ClipPlan {
            speaker,
            words: &utterance.words,
            acts: &acts,
            events: &events,
            duration,
        };
        let skeleton = beat_skeleton(speaker.proportions);
        let (clip, strokes) = gesture(&config.styles, &skeleton, &plan, config.fps, &mut rng)?;
        let stem = speaker_stem(speaker, i);
        write_clip_files(
            &dir.join(speaker.id.to_string()),
            &stem,
            (&clip, &utterance),
            stroke_rows(&strokes, &utterance.words),
            act_rows(&utterance.words, &acts),
        )?;
        splits.push((stem, speaker.split));
        seconds += duration;
        progress(i + 1);
    }
    let table = dir.join(SPLIT_FILE);
    engine_core::io::write_atomic(&table, format_split_table(&splits).as_bytes())
        .map_err(|e| io(&table, e))?;
    Ok(super::synth::SynthSummary {
        clips: config.clips,
        seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine_core::speech::Prominence;

    fn words(n: usize, act: TeachingAct) -> (Vec<Word>, Vec<TeachingAct>) {
        let words = (0..n)
            .map(|i| Word {
                text: "word".into(),
                start: 0.4 * i as f64,
                end: 0.4 * i as f64 + 0.3,
            })
            .collect();
        (words, vec![act; n])
    }

    #[test]
    fn strokes_land_on_prominences_with_sizes_that_follow_their_strength() {
        let styles = ListeningStyles::default();
        let speaker = &speakers(1)[0];
        let (w, acts) = words(30, TeachingAct::Challenge);
        let events = ProsodicEvents {
            prominences: (0..10)
                .map(|i| Prominence {
                    time: 1.0 + 1.1 * i as f64,
                    strength: if i % 2 == 0 { 1.0 } else { 0.1 },
                })
                .collect(),
            pauses: Vec::new(),
        };
        let strokes = plan_strokes(&events, &w, &acts, &styles, speaker, 12.0, &mut Rng::new(2));
        assert!(strokes.len() >= 6, "{} strokes", strokes.len());
        let irregularity = styles.of(TeachingAct::Challenge).irregularity;
        for s in &strokes {
            let nearest = events
                .prominences
                .iter()
                .min_by(|a, b| (a.time - s.apex).abs().total_cmp(&(b.time - s.apex).abs()))
                .unwrap();
            assert!(
                (nearest.time - s.apex).abs() <= irregularity + 1e-9,
                "{s:?}"
            );
            let strong = strokes
                .iter()
                .filter(|o| {
                    let p = events
                        .prominences
                        .iter()
                        .find(|p| (p.time - o.apex).abs() <= irregularity + 1e-9)
                        .unwrap();
                    p.strength > 0.5
                })
                .map(|o| o.size)
                .fold(f64::INFINITY, f64::min);
            if nearest.strength < 0.5 {
                assert!(s.size < strong, "weak {} vs strong {strong}", s.size);
            }
        }
        let shifted = ProsodicEvents {
            prominences: events
                .prominences
                .iter()
                .map(|p| Prominence {
                    time: p.time + 0.3,
                    ..*p
                })
                .collect(),
            pauses: Vec::new(),
        };
        let moved = plan_strokes(
            &shifted,
            &w,
            &acts,
            &styles,
            speaker,
            12.0,
            &mut Rng::new(2),
        );
        assert!(moved.iter().all(|m| {
            shifted
                .prominences
                .iter()
                .any(|p| (p.time - m.apex).abs() <= irregularity + 1e-9)
        }));
    }

    #[test]
    fn a_hold_lasts_into_the_pause_that_follows_it() {
        let pauses = [Pause {
            start: 2.0,
            end: 3.0,
        }];
        assert!((held_over_pause(&pauses, 1.9) - 2.6).abs() < 1e-9);
        assert_eq!(held_over_pause(&pauses, 1.0), 1.0, "no pause right after");
        let short = [Pause {
            start: 2.0,
            end: 2.2,
        }];
        assert!((held_over_pause(&short, 1.9) - 2.2).abs() < 1e-9);
    }

    #[test]
    fn paired_acts_share_their_gesture_kinds_and_differ_in_dynamics() {
        let styles = ListeningStyles::default();
        let (hint, challenge) = (
            styles.of(TeachingAct::Hint),
            styles.of(TeachingAct::Challenge),
        );
        assert_eq!(hint.kinds, challenge.kinds);
        assert!(challenge.pace < hint.pace && challenge.take > hint.take);
        let (neutral, unclear) = (
            styles.of(TeachingAct::Neutral),
            styles.of(TeachingAct::Unclear),
        );
        assert!(neutral.kinds.beat > 0.0 && unclear.kinds.beat >= 0.8);
        assert!(unclear.irregularity > neutral.irregularity && unclear.tremor > neutral.tremor);
    }

    #[test]
    fn styles_files_must_declare_version_2_and_usable_kind_weights() {
        let err = ListeningStyles::from_toml(
            &DEFAULT_LISTENING_STYLES_TOML.replace("version = 2", "version = 1"),
            "s.toml",
        )
        .unwrap_err();
        assert!(err.to_string().contains("version 1"), "{err}");
        let err = ListeningStyles::from_toml(
            &DEFAULT_LISTENING_STYLES_TOML.replace("kinds = { beat = 1.0 }", "kinds = { }"),
            "s.toml",
        )
        .unwrap_err();
        assert!(err.to_string().contains("[neutral] kinds"), "{err}");
        let err = ListeningStyles::from_toml(
            &DEFAULT_LISTENING_STYLES_TOML.replace("tremor = 2.5", "tremble = 2.5"),
            "s.toml",
        )
        .unwrap_err();
        assert!(err.to_string().contains("tremble"), "{err}");
    }

    #[test]
    fn hands_start_in_the_gesture_space_and_retract_to_rest_in_pauses_of_the_speech() {
        let speaker = &speakers(1)[0];
        let stroke = |apex: f64| Stroke {
            apex,
            kind: GestureKind::Beat,
            size: 1.0,
            duration: 0.4,
            hold_end: apex + 0.1,
            hands: [true, false],
            nod: 0.0,
            tilt: 0.0,
        };
        let strokes = [stroke(1.0), stroke(1.6), stroke(5.0), stroke(5.8)];
        let pauses = [Pause {
            start: 2.5,
            end: 3.5,
        }];
        let (keys, _) = arm_keys(&strokes, 0, speaker, (&pauses, 8.0), &mut Rng::new(1));
        assert_eq!(keys[0].pose, speaker.centre);
        assert!(keys.windows(2).all(|k| k[1].time > k[0].time), "{keys:?}");
        let arrivals = |keys: &[Key]| -> Vec<f64> {
            keys.windows(2)
                .filter(|k| k[1].pose == speaker.rest && k[0].pose != speaker.rest)
                .map(|k| k[1].time)
                .collect()
        };
        let rests = arrivals(&keys);
        assert_eq!(rests.len(), 2, "in the pause and at the end: {keys:?}");
        assert!(rests[0] > 2.5 && rests[0] < 4.6, "{rests:?}");
        assert!(rests[1] > 5.9, "{rests:?}");
        let without_pause = arm_keys(&strokes, 0, speaker, (&[], 8.0), &mut Rng::new(1)).0;
        let rests = without_pause
            .iter()
            .filter(|k| k.pose == speaker.rest)
            .count();
        assert_eq!(
            rests, 1,
            "a gap in the strokes is no pause: {without_pause:?}"
        );
        let (left, _) = arm_keys(&strokes, 1, speaker, (&pauses, 8.0), &mut Rng::new(1));
        assert!(
            left.iter()
                .any(|k| k.pose == speaker.centre && k.time > 4.0),
            "the idle hand waits in the gesture space: {left:?}"
        );
        assert!(left.iter().all(|k| k.pose == speaker.centre
            || k.pose == speaker.rest
            || k.pose == speaker.centre.lerp(speaker.centre, HOLD_RELAXATION)));
    }
}
