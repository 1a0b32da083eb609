//! The ten procedural speakers of the second corpus: each with a voice of its own (espeak-ng
//! voice and variant, rate, pitch), body proportions, handedness, gesture space, tempo, rest
//! posture and expressiveness, and a split (seven train, one development, two test), so that
//! test clips come from speakers and voices no model was trained on.

use super::animate::ArmPose;
use super::split::Split;
use engine_core::motion::Proportions;
use engine_core::rng::Rng;

/// A procedural speaker.
#[derive(Debug, Clone, PartialEq)]
pub struct Speaker {
    /// BEAT speaker id, 1-based.
    pub id: usize,
    /// BEAT-style name in the file stems.
    pub name: &'static str,
    /// The split every clip of this speaker is in.
    pub split: Split,
    /// The espeak-ng voice and variant.
    pub voice: &'static str,
    /// Words per minute.
    pub rate: u32,
    /// espeak-ng pitch, 0 to 99.
    pub pitch: u32,
    /// Body proportions of the skeleton.
    pub proportions: Proportions,
    /// Probability that a one-handed gesture uses the right hand.
    pub right_handed: f64,
    /// Scale of every gesture's excursion from the centre of the gesture space.
    pub space: f64,
    /// Scale of every phase's duration (above 1: slower).
    pub tempo: f64,
    /// Scale of how many prominences get a stroke.
    pub expressiveness: f64,
    /// The centre of the gesture space, where the hands wait between strokes.
    pub(super) centre: ArmPose,
    /// Where the hands hang after a long pause.
    pub(super) rest: ArmPose,
}

/// Name, voice, split and the share of one-handed gestures made with the right hand: four
/// right-handed, two left-handed and one ambidextrous training speaker, so that every
/// handedness a held-out speaker has was seen in training.
const TABLE: [(&str, &str, Split, f64); 10] = [
    ("wayne", "en-us+m3", Split::Train, 0.85),
    ("scott", "en-gb+m1", Split::Train, 0.15),
    ("solomon", "en-gb-scotland+m2", Split::Train, 0.85),
    ("lawrence", "en-gb-x-rp+m4", Split::Train, 0.5),
    ("carla", "en-us+f2", Split::Train, 0.85),
    ("sophie", "en-gb+f3", Split::Train, 0.15),
    ("miranda", "en-gb-x-gbclan+f1", Split::Train, 0.85),
    ("kieks", "en-029+f4", Split::Dev, 0.85),
    ("nidal", "en-gb-x-gbcwmd+m6", Split::Test, 0.85),
    ("zhao", "en-us-nyc+f5", Split::Test, 0.5),
];

/// The speakers of the second corpus, drawn from `seed` (voices and splits are fixed).
pub fn speakers(seed: u64) -> Vec<Speaker> {
    TABLE
        .iter()
        .enumerate()
        .map(|(k, &(name, voice, split, right_handed))| {
            let mut rng = Rng::new(seed ^ (0x5BEA_0000 + k as u64));
            let mut between = |lo: f64, hi: f64| lo + (hi - lo) * rng.unit();
            let proportions = Proportions {
                height: between(0.9, 1.1),
                arm: between(0.93, 1.07),
                shoulders: between(0.9, 1.1),
            };
            let centre = ArmPose {
                elevation: between(20.0, 50.0),
                azimuth: between(35.0, 80.0),
                elbow: between(45.0, 90.0),
                wrist: between(-12.0, 12.0),
                twist: between(-30.0, 30.0),
            };
            let rest = ArmPose {
                elevation: between(4.0, 14.0),
                azimuth: between(10.0, 45.0),
                elbow: between(8.0, 40.0),
                wrist: 0.0,
                twist: 0.0,
            };
            Speaker {
                id: k + 1,
                name,
                split,
                voice,
                rate: between(140.0, 185.0).round() as u32,
                pitch: between(30.0, 70.0).round() as u32,
                proportions,
                right_handed,
                space: between(0.85, 1.15),
                tempo: between(0.9, 1.1),
                expressiveness: between(0.9, 1.1),
                centre,
                rest,
            }
        })
        .collect()
}

impl Speaker {
    /// The speaker in another turn of the conversation: people shift where they gesture
    /// from turn to turn, so each clip moves the centre of the gesture space a little.
    pub(super) fn in_a_new_turn(&self, rng: &mut Rng) -> Speaker {
        let mut shift = |amplitude: f64| (rng.unit() * 2.0 - 1.0) * amplitude;
        let c = self.centre;
        Speaker {
            centre: ArmPose {
                elevation: c.elevation + shift(10.0),
                azimuth: c.azimuth + shift(12.0),
                elbow: c.elbow + shift(12.0),
                wrist: c.wrist + shift(6.0),
                twist: c.twist + shift(15.0),
            },
            ..self.clone()
        }
    }
}

/// BEAT file stem of clip `i` of a speaker: `<id>_<name>_0_<i>_<i>`.
pub fn speaker_stem(speaker: &Speaker, i: usize) -> String {
    format!("{}_{}_0_{}_{}", speaker.id, speaker.name, i + 1, i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn test_speakers_and_voices_are_unseen_in_training() {
        let all = speakers(1);
        assert!(all.len() >= 8);
        let of = |s: Split| all.iter().filter(move |p| p.split == s);
        assert!(of(Split::Test).count() >= 2 && of(Split::Dev).count() >= 1);
        let base = |v: &str| v.split('+').next().unwrap().to_string();
        let train_voices: HashSet<String> = of(Split::Train).map(|p| base(p.voice)).collect();
        for p in of(Split::Test).chain(of(Split::Dev)) {
            assert!(!train_voices.contains(&base(p.voice)), "{}", p.voice);
        }
        let distinct: HashSet<String> = all.iter().map(|p| format!("{:?}", p.centre)).collect();
        assert_eq!(
            distinct.len(),
            all.len(),
            "each speaker has its own gesture space"
        );
        assert_eq!(speakers(1), all, "drawn from the seed alone");
        assert_ne!(speakers(2)[0].centre, all[0].centre);
    }
}
