//! Animation shared by the procedural corpora: arm poses and their minimum-jerk keyframes,
//! the slow idle motions under every gesture, the joints of a BEAT-named rig, and the BVH
//! frames and act rows a clip is written as.

use engine_core::acts::TeachingAct;
use engine_core::motion::Skeleton;
use engine_core::motion::rotation::{EulerOrder, nearest_equivalent_euler, quat_to_euler};
use engine_core::rng::Rng;
use engine_core::speech::Word;
use glam::{DQuat, DVec3};
use serde::Deserialize;

/// An arm configuration: elevation from hanging down, azimuth from sideways towards forward,
/// elbow flexion and wrist flexion, in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ArmPose {
    pub(super) elevation: f64,
    pub(super) azimuth: f64,
    pub(super) elbow: f64,
    pub(super) wrist: f64,
    /// Forearm rotation about its own axis: positive turns the palm up (supination),
    /// negative down (pronation). The v1 styles leave it at 0.
    #[serde(default)]
    pub(super) twist: f64,
}

impl ArmPose {
    /// Arms hanging relaxed at the sides.
    pub(super) const REST: ArmPose = ArmPose {
        elevation: 8.0,
        azimuth: 20.0,
        elbow: 12.0,
        wrist: 0.0,
        twist: 0.0,
    };

    pub(super) fn lerp(self, o: ArmPose, s: f64) -> ArmPose {
        ArmPose {
            elevation: self.elevation + (o.elevation - self.elevation) * s,
            azimuth: self.azimuth + (o.azimuth - self.azimuth) * s,
            elbow: self.elbow + (o.elbow - self.elbow) * s,
            wrist: self.wrist + (o.wrist - self.wrist) * s,
            twist: self.twist + (o.twist - self.twist) * s,
        }
    }

    /// The largest difference of the four angles.
    pub(super) fn distance(self, o: ArmPose) -> f64 {
        [
            self.elevation - o.elevation,
            self.azimuth - o.azimuth,
            self.elbow - o.elbow,
            self.wrist - o.wrist,
        ]
        .iter()
        .fold(0.0f64, |m, d| m.max(d.abs()))
    }

    pub(super) fn offset(self, rng: &mut Rng, amplitude: f64) -> ArmPose {
        let mut r = || (rng.unit() * 2.0 - 1.0) * amplitude;
        ArmPose {
            elevation: (self.elevation + r()).clamp(0.0, 120.0),
            azimuth: (self.azimuth + r()).clamp(-10.0, 100.0),
            elbow: (self.elbow + r()).clamp(0.0, 130.0),
            wrist: (self.wrist + 0.5 * r()).clamp(-40.0, 40.0),
            twist: self.twist,
        }
    }
}

/// A keyframe of one arm: at `time` the arm reaches `pose`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Key {
    pub(super) time: f64,
    pub(super) pose: ArmPose,
}

/// Minimum-jerk interpolation of keyframes at time `t`.
pub(super) fn pose_at(keys: &[Key], t: f64) -> ArmPose {
    let i = keys.partition_point(|k| k.time <= t);
    if i == 0 {
        return keys[0].pose;
    }
    if i >= keys.len() {
        return keys[keys.len() - 1].pose;
    }
    let (a, b) = (keys[i - 1], keys[i]);
    let span = (b.time - a.time).max(1e-6);
    let x = ((t - a.time) / span).clamp(0.0, 1.0);
    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    a.pose.lerp(b.pose, s)
}

/// Smooth pseudo-random sway: a sum of slow sinusoids with random phases.
pub(super) struct Sway {
    terms: Vec<(f64, f64, f64)>,
}

impl Sway {
    pub(super) fn new(rng: &mut Rng, amplitude: f64, max_hz: f64) -> Sway {
        Sway {
            terms: (0..3)
                .map(|k| {
                    (
                        amplitude / (k + 1) as f64,
                        max_hz * (0.3 + 0.7 * rng.unit()) / (k + 1) as f64,
                        rng.unit() * std::f64::consts::TAU,
                    )
                })
                .collect(),
        }
    }

    pub(super) fn at(&self, t: f64) -> f64 {
        self.terms
            .iter()
            .map(|(a, f, p)| a * (std::f64::consts::TAU * f * t + p).sin())
            .sum()
    }
}

/// Local rotations of an arm: upper arm, forearm, hand. `sign` is +1 for the left arm
/// (resting along +X), -1 for the right.
pub(super) fn arm_rotations(p: ArmPose, sign: f64) -> [DQuat; 3] {
    let (e, a) = (p.elevation.to_radians(), p.azimuth.to_radians());
    let rest = DVec3::new(sign, 0.0, 0.0);
    let dir = DVec3::new(sign * e.sin() * a.cos(), -e.cos(), e.sin() * a.sin()).normalize();
    let upper = DQuat::from_rotation_arc(rest, dir);
    let forearm = DQuat::from_rotation_y(-sign * p.elbow.to_radians());
    let hand = DQuat::from_rotation_x(sign * p.twist.to_radians())
        * DQuat::from_rotation_z(sign * p.wrist.to_radians());
    [upper, forearm, hand]
}

/// Writes the channels of a frame: positions equal to the offsets (the root's to its place),
/// rotations as Euler degrees continuous with the previous frame.
pub(super) fn write_frame(
    skeleton: &Skeleton,
    rotations: &[DQuat],
    root: DVec3,
    previous: Option<&[f64]>,
    out: &mut Vec<f64>,
) {
    let start = out.len();
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let base = skeleton.channel_start(j);
        let position = if joint.parent.is_none() {
            root
        } else {
            joint.offset
        };
        // BEAT's six channels: X/Y/Z position, then Y X Z rotation.
        let order =
            EulerOrder::from_channels([joint.channels[3], joint.channels[4], joint.channels[5]])
                .expect("the BEAT skeleton has rotation channels");
        let mut angles = quat_to_euler(order, rotations[j]);
        if let Some(prev) = previous {
            let reference = [3, 4, 5].map(|k| prev[base + k].to_radians());
            angles = nearest_equivalent_euler(order, angles, reference);
        }
        let round = |v: f64| (v * 1e4).round() / 1e4;
        out.extend([position.x, position.y, position.z].map(round));
        out.extend(angles.map(|a| round(a.to_degrees())));
    }
    debug_assert_eq!(out.len() - start, skeleton.channel_count());
}

/// The joints a procedural gesture moves, by index in a BEAT-named skeleton.
pub(super) struct GestureRig {
    spine: usize,
    spine2: usize,
    neck: usize,
    head: usize,
    /// Upper arm, forearm and hand; right arm first.
    arms: [[usize; 3]; 2],
    /// Every finger joint: its index, side (0 right, 1 left) and finger.
    fingers: Vec<(usize, usize, Finger)>,
}

impl GestureRig {
    /// The rig of a skeleton built by `beat_skeleton` (which has every joint named here).
    pub(super) fn of(skeleton: &Skeleton) -> GestureRig {
        let joint = |name: &str| skeleton.find(name).expect("BEAT joint names");
        let fingers = skeleton
            .joints()
            .iter()
            .enumerate()
            .filter(|(_, j)| j.name.contains("Hand") && j.name.ends_with(char::is_numeric))
            .map(|(i, j)| {
                let side = usize::from(j.name.starts_with("Left"));
                let finger = if j.name.contains("Index") {
                    Finger::Index
                } else if j.name.contains("Thumb") {
                    Finger::Thumb
                } else {
                    Finger::Other
                };
                (i, side, finger)
            })
            .collect();
        GestureRig {
            spine: joint("Spine"),
            spine2: joint("Spine2"),
            neck: joint("Neck"),
            head: joint("Head"),
            arms: [
                [joint("RightArm"), joint("RightForeArm"), joint("RightHand")],
                [joint("LeftArm"), joint("LeftForeArm"), joint("LeftHand")],
            ],
            fingers,
        }
    }

    /// Torso (breathing, lean, slow sway) and head (nods on strokes, the act's tilt, slow
    /// sway) at time `t`.
    pub(super) fn pose_body(
        &self,
        rotations: &mut [DQuat],
        idle: &IdleMotion,
        nods: &[(f64, f64)],
        t: f64,
        lean: f64,
        tilt: f64,
    ) {
        rotations[self.spine] =
            DQuat::from_rotation_x((idle.breathing.at(t) + lean * 0.5).to_radians());
        rotations[self.spine2] = DQuat::from_rotation_y(idle.root.at(t).to_radians())
            * DQuat::from_rotation_x((lean * 0.5).to_radians());
        let nod: f64 = nods
            .iter()
            .map(|&(at, amp)| {
                let x = (t - at) / 0.18;
                amp * (-x * x).exp()
            })
            .sum();
        rotations[self.neck] = DQuat::from_rotation_x((nod * 0.5).to_radians());
        rotations[self.head] = DQuat::from_rotation_x((nod + idle.head.at(t) * 0.5).to_radians())
            * DQuat::from_rotation_z(tilt.to_radians())
            * DQuat::from_rotation_y(idle.head.at(t + 7.0).to_radians());
    }

    /// Adds a nod of `degrees` (positive: down) to the neck and head.
    pub(super) fn nod_head(&self, rotations: &mut [DQuat], degrees: f64) {
        rotations[self.neck] *= DQuat::from_rotation_x((degrees * 0.5).to_radians());
        rotations[self.head] = DQuat::from_rotation_x(degrees.to_radians()) * rotations[self.head];
    }

    /// Both arms at time `t`: the keyframed strokes over the idle sway, with the style's
    /// tremor-like `jitter` (degrees).
    pub(super) fn pose_arms(
        &self,
        rotations: &mut [DQuat],
        idle: &IdleMotion,
        keys: &[Vec<Key>; 2],
        t: f64,
        jitter: f64,
    ) {
        for (side, joints) in self.arms.iter().enumerate() {
            let mut p = pose_at(&keys[side], t);
            p.elevation += idle.sway[side].at(t);
            p.elbow += idle.sway[side].at(t + 3.0);
            if jitter > 0.0 {
                p.elevation += jitter * idle.shiver.at(t + side as f64);
                p.azimuth += jitter * idle.shiver.at(t + 11.0 + side as f64);
            }
            let sign = if side == 0 { -1.0 } else { 1.0 };
            let [upper, forearm, hand] = arm_rotations(p, sign);
            rotations[joints[0]] = upper;
            rotations[joints[1]] = forearm;
            rotations[joints[2]] = hand;
        }
    }

    /// Both hands' finger shapes (right first).
    pub(super) fn pose_fingers(&self, rotations: &mut [DQuat], shapes: [HandShape; 2]) {
        self.pose_finger_curls(rotations, shapes.map(HandShape::curls));
    }

    /// Both hands' finger curls (right first), degrees per joint of the thumb, the index and
    /// the other fingers.
    pub(super) fn pose_finger_curls(&self, rotations: &mut [DQuat], curls: [[f64; 3]; 2]) {
        for &(j, side, finger) in &self.fingers {
            let sign = if side == 1 { 1.0 } else { -1.0 };
            let curl = curls[side][finger as usize];
            rotations[j] = DQuat::from_rotation_z(-sign * curl.to_radians());
        }
    }
}

/// Which finger a joint belongs to, as far as hand shapes tell them apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Finger {
    Thumb = 0,
    Index = 1,
    Other = 2,
}

/// A hand shape of a gesture kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum HandShape {
    /// Fingers loosely curled.
    Relaxed,
    /// Index straight, the others curled (deictic).
    Point,
    /// Every finger straight (open palm).
    Open,
    /// A fist with the thumb out (the praise emblem).
    Thumb,
}

impl HandShape {
    /// Curl of each joint of the thumb, the index and the other fingers, degrees.
    pub(super) fn curls(self) -> [f64; 3] {
        match self {
            HandShape::Relaxed => [18.0, 18.0, 18.0],
            HandShape::Point => [18.0, 2.0, 18.0],
            HandShape::Open => [4.0, 4.0, 4.0],
            HandShape::Thumb => [0.0, 75.0, 75.0],
        }
    }
}

/// The slow motions under the gestures, drawn once per clip: breathing, arm sway, head sway,
/// root sway and a fast shiver for styles with jitter.
pub(super) struct IdleMotion {
    pub(super) breathing: Sway,
    pub(super) sway: [Sway; 2],
    pub(super) head: Sway,
    pub(super) root: Sway,
    pub(super) shiver: Sway,
}

impl IdleMotion {
    pub(super) fn new(rng: &mut Rng) -> IdleMotion {
        let breathing = Sway::new(rng, 1.2, 0.3);
        let sway = [Sway::new(rng, 2.0, 0.25), Sway::new(rng, 2.0, 0.25)];
        let head = Sway::new(rng, 2.5, 0.2);
        let root = Sway::new(rng, 1.0, 0.15);
        let shiver = Sway::new(rng, 1.0, 6.0);
        IdleMotion {
            breathing,
            sway,
            head,
            root,
            shiver,
        }
    }
}

/// The act-tagged stretches of timed words, as `act,start,end` CSV rows.
pub(super) fn act_rows(words: &[Word], acts: &[TeachingAct]) -> String {
    let mut out = String::from("act,start,end\n");
    let mut i = 0;
    while i < words.len() {
        let mut j = i;
        while j + 1 < words.len() && acts[j + 1] == acts[i] {
            j += 1;
        }
        out.push_str(&format!(
            "{},{:.3},{:.3}\n",
            acts[i].name(),
            words[i].start,
            words[j].end
        ));
        i = j + 1;
    }
    out
}

/// Writes one corpus clip in the BEAT layout, each file atomically:
/// `<dir>/<stem>.{bvh,wav,TextGrid,txt,acts.csv}`. `semantic` is the `.txt` file's rows (each
/// generator writes its own annotation there) and `acts` the `.acts.csv` rows.
pub(super) fn write_clip_files(
    dir: &std::path::Path,
    stem: &str,
    (clip, utterance): (&engine_core::motion::Clip, &engine_core::speech::Utterance),
    semantic: String,
    acts: String,
) -> Result<(), super::CorpusError> {
    let io = |p: &std::path::Path, e: std::io::Error| super::CorpusError::layout(p, e.to_string());
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let path = |ext: &str| dir.join(format!("{stem}.{ext}"));
    engine_core::motion::write_bvh_file(clip, &path("bvh"))?;
    engine_core::speech::write_wav(&path("wav"), &utterance.audio)?;
    let duration = utterance.audio.duration();
    for (ext, text) in [
        (
            "TextGrid",
            engine_core::speech::format_textgrid(&utterance.words, duration),
        ),
        ("txt", semantic),
        ("acts.csv", acts),
    ] {
        let p = path(ext);
        engine_core::io::write_atomic(&p, text.as_bytes()).map_err(|e| io(&p, e))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_jerk_keys_are_reached_and_held() {
        let a = ArmPose::REST;
        let b = ArmPose {
            elevation: 60.0,
            ..a
        };
        let keys = [Key { time: 0.0, pose: a }, Key { time: 1.0, pose: b }];
        assert_eq!(pose_at(&keys, -1.0), a);
        assert_eq!(pose_at(&keys, 2.0), b);
        let mid = pose_at(&keys, 0.5).elevation;
        assert!((mid - (a.elevation + b.elevation) / 2.0).abs() < 1e-9);
        let early = pose_at(&keys, 0.1).elevation - a.elevation;
        assert!(early < 0.01 * 52.0, "slow start: {early}");
    }

    #[test]
    fn arm_poses_point_where_they_say() {
        let down = arm_rotations(
            ArmPose {
                elevation: 0.0,
                azimuth: 0.0,
                elbow: 0.0,
                wrist: 0.0,
                twist: 0.0,
            },
            1.0,
        );
        assert!((down[0] * DVec3::X - DVec3::NEG_Y).length() < 1e-9);
        let forward = arm_rotations(
            ArmPose {
                elevation: 90.0,
                azimuth: 90.0,
                elbow: 0.0,
                wrist: 0.0,
                twist: 0.0,
            },
            -1.0,
        );
        assert!((forward[0] * DVec3::NEG_X - DVec3::Z).length() < 1e-9);
        // Elbow flexion of a hanging arm brings the hand forward.
        let bent = arm_rotations(
            ArmPose {
                elevation: 0.0,
                azimuth: 0.0,
                elbow: 90.0,
                wrist: 0.0,
                twist: 0.0,
            },
            1.0,
        );
        let hand_dir = bent[0] * (bent[1] * DVec3::X);
        assert!(hand_dir.z > 0.99, "{hand_dir}");
        let bent_r = arm_rotations(
            ArmPose {
                elevation: 0.0,
                azimuth: 0.0,
                elbow: 90.0,
                wrist: 0.0,
                twist: 0.0,
            },
            -1.0,
        );
        assert!((bent_r[0] * (bent_r[1] * DVec3::NEG_X)).z > 0.99);
    }

    #[test]
    fn act_rows_group_consecutive_words() {
        let w = |t: &str, s: f64| Word {
            text: t.into(),
            start: s,
            end: s + 0.2,
        };
        let words = [
            w("Well", 0.0),
            w("done.", 0.3),
            w("Now", 1.0),
            w("try.", 1.3),
        ];
        use TeachingAct::*;
        let rows = act_rows(&words, &[Praise, Praise, Challenge, Challenge]);
        assert_eq!(
            rows,
            "act,start,end\npraise,0.000,0.500\nchallenge,1.000,1.500\n"
        );
    }
}
