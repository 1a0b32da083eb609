//! Small fixtures for tests of the model and of the tiers above it: a toy corpus and a tiny
//! training configuration that trains in a fraction of a second. Compiled for the model's own
//! tests and, through the `testing` feature, for the research tier's.

use engine_core::acts::TeachingAct;
use engine_perception::reasoning::{ACTS, one_hot};

use crate::corpus::{PackedClip, PackedCorpus, Representation};
use crate::diffusion::{Conditioning, NetworkShape, TrainConfig};

/// A small corpus of smooth synthetic clips (two joints, four audio and three text
/// columns), each clip with its own act and speech.
pub fn toy_corpus(clips: usize, frames: usize) -> PackedCorpus {
    let representation = Representation {
        fps: 30.0,
        joints: vec!["Spine".into(), "Head".into()],
        rotation: "6d".into(),
        root: "root".into(),
        audio: vec![("mfcc".into(), 4)],
        text: vec![("word_vector".into(), 3)],
        acts: TeachingAct::ALL
            .iter()
            .map(|a| a.name().to_string())
            .collect(),
        speech_rate: engine_core::speech::FEATURE_RATE,
    };
    let dm = representation.gesture_dim();
    let clips = (0..clips)
        .map(|c| {
            let act = TeachingAct::ALL[c % ACTS];
            let mut gesture = Vec::new();
            let mut audio = Vec::new();
            let mut text = Vec::new();
            for f in 0..frames {
                let t = f as f32 / 30.0;
                for k in 0..dm {
                    gesture.push((t * (1.0 + c as f32) + k as f32 * 0.7).sin() * 0.5);
                }
                for k in 0..4 {
                    audio.push((t * 3.0 + c as f32 + k as f32).cos() * 2.0 + 5.0);
                }
                text.extend([c as f32 * 0.1, (t * 2.0).sin(), 1.0]);
            }
            PackedClip {
                stem: format!("clip{c}"),
                speaker_id: 1,
                frames,
                gesture,
                audio,
                text,
                act_clip: one_hot(act),
                act_frames: (0..frames).flat_map(|_| one_hot(act)).collect(),
                split: crate::corpus::Split::Train,
            }
        })
        .collect::<Vec<_>>();
    let total = (clips.len() * frames) as f32;
    let mut mean = vec![0.0f32; dm];
    for c in &clips {
        for (i, v) in c.gesture.iter().enumerate() {
            mean[i % dm] += v / total;
        }
    }
    PackedCorpus {
        representation,
        skeleton_bvh: String::new(),
        gesture_mean: mean,
        gesture_std: vec![0.35; dm],
        clips,
    }
}

/// A training configuration small enough for a test: a 32-wide, two-block denoiser on
/// 4 + 12-frame windows, six steps.
pub fn tiny_config(conditioning: Conditioning) -> TrainConfig {
    TrainConfig {
        network: NetworkShape {
            d_model: 32,
            heads: 2,
            layers: 2,
            ff: 64,
            window: 3,
            conditioning,
            diffusion_steps: 100,
            ..NetworkShape::default()
        },
        length: 12,
        seed_frames: 4,
        steps: 6,
        batch: 4,
        warmup: 2,
        validate_every: 3,
        validation_windows: 4,
        hold_out_every: 4,
        ..TrainConfig::default()
    }
}
