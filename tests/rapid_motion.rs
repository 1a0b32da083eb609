//! The shipped RAPID-Motion model: it loads, continues a seed without a jump, cross-fades
//! windows smoothly, refuses conditioning and checkpoints that do not fit, and decodes to
//! BVH on the corpus skeleton.

use engine::acts::TeachingAct;
use engine::diffusion::sample::synthetic_conditions;
use engine::diffusion::{
    Conditioning, Conditions, DenoiserConfig, RapidMotion, SampleOptions, default_device,
};

fn conditions(model: &RapidMotion, frames: usize, act: TeachingAct) -> Conditions {
    synthetic_conditions(model, frames, act)
}

fn step(rows: &[f32], dim: usize, f: usize) -> f32 {
    (0..dim)
        .map(|k| (rows[f * dim + k] - rows[(f - 1) * dim + k]).powi(2))
        .sum::<f32>()
        .sqrt()
}

#[test]
fn the_default_model_continues_its_seed_and_its_windows_without_a_jump() {
    let model = RapidMotion::default_model(&default_device()).unwrap();
    let m = &model.meta;
    let dim = m.config.gesture_dim;
    assert!(m.frame_step_p95 > 0.0);
    let options = SampleOptions::default();
    // A first clip from the mean pose gives a realistic seed.
    let first = model
        .generate(
            &conditions(&model, m.length, TeachingAct::Explain),
            None,
            &options,
        )
        .unwrap();
    let seed = first[(m.length - m.seed_frames) * dim..].to_vec();
    let frames = 2 * m.length;
    let next = model
        .generate(
            &conditions(&model, frames, TeachingAct::Hint),
            Some(&seed),
            &options,
        )
        .unwrap();
    assert_eq!(next.len(), frames * dim);
    let mut joined = seed.clone();
    joined.extend_from_slice(&next);
    let seam = step(&joined, dim, m.seed_frames);
    assert!(
        seam <= m.frame_step_p95,
        "seed seam step {seam} above the corpus's 95th percentile {}",
        m.frame_step_p95
    );
    // Every step, the window seam included, stays within the corpus's range of motion.
    let worst = (1..frames).map(|f| step(&next, dim, f)).fold(0.0, f32::max);
    assert!(
        worst <= 3.0 * m.frame_step_p95,
        "largest step {worst}, corpus p95 {}",
        m.frame_step_p95
    );
    let clip = model.to_clip(&next).unwrap();
    assert_eq!(clip.frame_count(), frames);
    assert!((clip.fps() - m.representation.fps).abs() < 1e-9);
    let bvh = engine::motion::write_bvh(&clip);
    let back = engine::motion::parse_bvh(bvh.as_bytes(), "generated").unwrap();
    assert_eq!(back.frame_count(), frames);
}

#[test]
fn the_act_changes_the_motion_more_than_the_noise_seed_does() {
    let model = RapidMotion::default_model(&default_device()).unwrap();
    assert_eq!(
        model.meta.config.network.conditioning,
        Conditioning::Additive
    );
    let frames = model.meta.length;
    let run = |act: TeachingAct, seed: u64| {
        model
            .generate(
                &conditions(&model, frames, act),
                None,
                &SampleOptions {
                    seed,
                    ..SampleOptions::default()
                },
            )
            .unwrap()
    };
    let distance = |a: &[f32], b: &[f32]| {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f32>() / a.len() as f32).sqrt()
    };
    let praise = run(TeachingAct::Praise, 1);
    let praise_again = run(TeachingAct::Praise, 2);
    let explain = run(TeachingAct::Explain, 1);
    let same_act = distance(&praise, &praise_again);
    let other_act = distance(&praise, &explain);
    assert!(other_act > same_act, "acts {other_act}, seeds {same_act}");
}

#[test]
fn bad_conditioning_and_mismatched_checkpoints_are_refused() {
    let device = default_device();
    let model = RapidMotion::default_model(&device).unwrap();
    let mut c = conditions(&model, 40, TeachingAct::Hint);
    c.audio.pop();
    let err = model
        .generate(&c, None, &SampleOptions::default())
        .unwrap_err();
    assert!(err.to_string().contains("audio conditioning"), "{err}");
    let c = conditions(&model, 40, TeachingAct::Hint);
    let err = model
        .generate(&c, Some(&[0.0; 5]), &SampleOptions::default())
        .unwrap_err();
    assert!(err.to_string().contains("seed"), "{err}");

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("model.safetensors");
    model.save(&path).unwrap();
    let mut expected: DenoiserConfig = model.meta.config.clone();
    expected.network.layers += 1;
    let err = RapidMotion::load_expecting(&path, &expected, &model.meta.representation, &device)
        .unwrap_err();
    assert!(err.to_string().contains("layers"), "{err}");
    let same = RapidMotion::load_expecting(
        &path,
        &model.meta.config,
        &model.meta.representation,
        &device,
    )
    .unwrap();
    assert_eq!(same.meta, model.meta);
    // A truncated file is an error that names it, not a panic.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let err = RapidMotion::load(&path, &device).unwrap_err();
    assert!(err.to_string().contains("model.safetensors"), "{err}");
    std::fs::write(&path, b"not a model").unwrap();
    assert!(RapidMotion::load(&path, &device).is_err());
}

#[test]
fn a_streamed_piece_does_not_depend_on_speech_after_its_window() {
    use std::ops::ControlFlow;
    let model = RapidMotion::default_model(&default_device()).unwrap();
    let m = &model.meta;
    let frames = 3 * m.length;
    let options = SampleOptions {
        steps: 4,
        ..SampleOptions::default()
    };
    let first_piece = |c: &Conditions| {
        let mut piece = None;
        model
            .generate_streaming(c, None, &options, &mut |start, rows| {
                piece = Some((start, rows.to_vec()));
                ControlFlow::Break(())
            })
            .unwrap();
        piece.unwrap()
    };
    let c = conditions(&model, frames, TeachingAct::Explain);
    let mut changed = c.clone();
    // Other speech and another act from the end of the first window on.
    let later = conditions(&model, frames, TeachingAct::Challenge);
    let (da, dt) = (m.config.audio_dim, m.config.text_dim);
    let cut = m.length;
    changed.audio[cut * da..].copy_from_slice(&later.audio[cut * da..]);
    changed.text[cut * dt..].copy_from_slice(&later.text[cut * dt..]);
    changed.act_frames[cut * 8..].copy_from_slice(&later.act_frames[cut * 8..]);
    let (start, piece) = first_piece(&c);
    let (_, piece_changed) = first_piece(&changed);
    assert_eq!(start, 0);
    let dim = m.config.gesture_dim;
    assert!(
        piece.len() / dim > m.length / 2,
        "{} frames",
        piece.len() / dim
    );
    assert!(piece.len() / dim < m.length);
    assert_eq!(
        piece, piece_changed,
        "the first piece saw speech after its window"
    );
    // ...and it is the start of the whole motion.
    let whole = model.generate(&changed, None, &options).unwrap();
    assert_eq!(&whole[..piece.len()], &piece[..]);
    assert_ne!(
        model.generate(&c, None, &options).unwrap(),
        whole,
        "the later speech must change the later motion"
    );
}

/// The default model file with its safetensors header changed by `edit` (header JSON in,
/// header JSON out), padded with spaces to keep the data aligned as the format asks.
fn with_header(edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let bytes = engine::diffusion::file::DEFAULT_MODEL;
    let len = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + len]).unwrap();
    edit(&mut header);
    let mut text = header.to_string();
    while !text.len().is_multiple_of(8) {
        text.push(' ');
    }
    let mut out = (text.len() as u64).to_le_bytes().to_vec();
    out.extend_from_slice(text.as_bytes());
    out.extend_from_slice(&bytes[8 + len..]);
    out
}

/// Edits the model metadata (the JSON string under `rgvlmd.model`).
fn with_meta(edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    with_header(|h| {
        let meta = &mut h["__metadata__"]["rgvlmd.model"];
        let mut value: serde_json::Value = serde_json::from_str(meta.as_str().unwrap()).unwrap();
        edit(&mut value);
        *meta = serde_json::Value::String(value.to_string());
    })
}

#[test]
fn a_model_file_whose_header_lies_is_refused_with_the_reason() {
    let device = default_device();
    let load = |bytes: Vec<u8>| {
        RapidMotion::from_bytes(bytes, "lying.safetensors", &device)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    // The unchanged header loads (so each refusal below is the edit's doing).
    assert_eq!(load(with_header(|_| {})), "");
    // A width that would need gigabytes of weights the file does not hold.
    let err = load(with_meta(|m| m["config"]["d_model"] = 60_000.into()));
    assert!(
        err.contains("lying.safetensors") && err.contains("weights"),
        "{err}"
    );
    // Sizes beyond any model.
    let err = load(with_meta(|m| {
        m["config"]["layers"] = 1_000_000_000_000u64.into()
    }));
    assert!(err.contains("layers") && err.contains("more than"), "{err}");
    let err = load(with_meta(|m| {
        m["config"]["diffusion_steps"] = u64::MAX.into()
    }));
    assert!(err.contains("diffusion_steps"), "{err}");
    // Wrong metadata: another format, a missing field.
    let err = load(with_meta(|m| m["format"] = "someone-else".into()));
    assert!(err.contains("someone-else"), "{err}");
    let err = load(with_meta(|m| {
        m.as_object_mut().unwrap().remove("config");
    }));
    assert!(err.contains("metadata"), "{err}");
    // A tensor whose declared shape disagrees with the network, and one whose data run past
    // the end of the file.
    let first_tensor = |h: &serde_json::Value| {
        h.as_object()
            .unwrap()
            .keys()
            .find(|k| *k != "__metadata__")
            .unwrap()
            .clone()
    };
    let err = load(with_header(|h| {
        let name = first_tensor(h);
        h[&name]["shape"] = serde_json::json!([3, 5]);
    }));
    assert!(err.contains("lying.safetensors"), "{err}");
    let err = load(with_header(|h| {
        let name = first_tensor(h);
        h[&name]["data_offsets"] = serde_json::json!([0, u64::MAX / 2]);
    }));
    assert!(err.contains("lying.safetensors"), "{err}");
    // A header length far beyond the file.
    let mut huge = engine::diffusion::file::DEFAULT_MODEL.to_vec();
    huge[..8].copy_from_slice(&(u64::MAX / 4).to_le_bytes());
    let err = load(huge);
    assert!(err.contains("lying.safetensors"), "{err}");
}

#[test]
fn the_shipped_models_are_the_default_models_corpus_with_the_conditioning_their_names_say() {
    use engine::diffusion::{Conditioning, RapidMotion, SHIPPED_MODELS, default_device};
    let device = default_device();
    let default = RapidMotion::default_model(&device).unwrap();
    let modes: Vec<Conditioning> = SHIPPED_MODELS
        .iter()
        .map(|(name, bytes)| {
            // The speech rate is written in the file, not filled in by the reader.
            let metadata = engine::diffusion::file::safetensors_metadata(bytes, name).unwrap();
            let written: serde_json::Value =
                serde_json::from_str(&metadata[engine::diffusion::file::META_KEY]).unwrap();
            assert_eq!(written["representation"]["speech_rate"], 22_050, "{name}");
            let m = RapidMotion::from_bytes(bytes.to_vec(), name, &device).unwrap();
            assert_eq!(m.meta.representation, default.meta.representation, "{name}");
            assert_eq!(
                m.meta.gesture_mean, default.meta.gesture_mean,
                "{name}: trained on the default model's corpus"
            );
            if m.meta.training.is_distillation() {
                // A student of the default model: its teacher is the default's file.
                assert!(
                    m.meta
                        .training
                        .teacher
                        .ends_with("rapid-motion.safetensors"),
                    "{name}: {}",
                    m.meta.training.teacher
                );
                assert_eq!(m.meta.config, default.meta.config, "{name}");
            } else {
                assert_eq!(m.meta.training.seed, default.meta.training.seed, "{name}");
            }
            m.meta.config.network.conditioning
        })
        .collect();
    assert_eq!(
        modes,
        [
            Conditioning::Additive,
            Conditioning::Film,
            Conditioning::None,
            Conditioning::Additive
        ]
    );
}

#[test]
fn the_distilled_model_samples_one_call_per_step_whatever_guidance_is_asked() {
    use engine::diffusion::sample::synthetic_conditions;
    use engine::diffusion::{RapidMotion, SHIPPED_MODELS, SampleOptions, default_device};
    let device = default_device();
    let (name, bytes) = SHIPPED_MODELS[3];
    let student = RapidMotion::from_bytes(bytes.to_vec(), name, &device).unwrap();
    assert!(student.meta.training.is_distillation(), "{name}");
    let conditions = synthetic_conditions(&student, 60, engine::acts::TeachingAct::Praise);
    let seed = vec![0.0f32; student.meta.seed_frames * student.meta.config.gesture_dim];
    let sample = |model: &RapidMotion, guidance: f32| {
        let options = SampleOptions {
            steps: 4,
            guidance,
            ..SampleOptions::default()
        };
        model.generate(&conditions, Some(&seed), &options).unwrap()
    };
    assert_eq!(
        sample(&student, 2.5),
        sample(&student, 1.0),
        "the guidance is the student's own"
    );
    // The teacher guides with a second call: its guided and plain samples differ.
    let teacher = RapidMotion::default_model(&device).unwrap();
    assert_ne!(sample(&teacher, 2.5), sample(&teacher, 1.0));
}

#[test]
fn the_velocity_model_was_trained_with_its_committed_config_on_the_v2_models_corpus() {
    use engine::diffusion::TrainConfig;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let device = default_device();
    let load = |name: &str| RapidMotion::load(&root.join("assets/models/v2").join(name), &device);
    let velocity = load("velocity.safetensors").unwrap();
    let additive = load("additive.safetensors").unwrap();
    let config =
        TrainConfig::from_toml_file(&root.join("assets/config/rapid_motion_velocity.toml"))
            .unwrap();
    assert_eq!(velocity.meta.training, config);
    assert_eq!((config.velocity_weight, config.steps), (20.0, 4000));
    let shipped =
        TrainConfig::from_toml_file(&root.join("assets/config/rapid_motion.toml")).unwrap();
    assert_eq!(
        TrainConfig {
            velocity_weight: shipped.velocity_weight,
            steps: shipped.steps,
            ..config
        },
        shipped,
        "only the velocity weight and the steps differ from the shipped config"
    );
    assert_eq!(velocity.meta.representation, additive.meta.representation);
    assert_eq!(velocity.meta.config, additive.meta.config);
}

#[test]
fn the_speech_path_configs_change_only_the_speech_window() {
    use engine::diffusion::{NetworkShape, TrainConfig};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/config");
    let read = |name: &str| TrainConfig::from_toml_file(&root.join(name)).unwrap();
    for (with_speech, base) in [
        ("rapid_motion_speech.toml", "rapid_motion.toml"),
        (
            "rapid_motion_velocity_speech.toml",
            "rapid_motion_velocity.toml",
        ),
    ] {
        let (speech, base) = (read(with_speech), read(base));
        assert_eq!(speech.network.speech_window, 10, "{with_speech}");
        assert_eq!(base.network.speech_window, 0);
        assert_eq!(
            TrainConfig {
                network: NetworkShape {
                    speech_window: 0,
                    ..speech.network.clone()
                },
                ..speech
            },
            base,
            "{with_speech}: only speech_window differs"
        );
    }
}
