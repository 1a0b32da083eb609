//! Benchmark of retargeting: a 1,000-frame BEAT-named clip with varied arm motion (limits bind
//! on some frames) through calibration-free per-frame retargeting and the safety layer.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use engine::motion::{Clip, Proportions, beat_skeleton, detect_family};
use engine::robot::{Nao, RetargetConfig, Retargeter};

fn clip(frames: usize) -> Clip {
    let skeleton = beat_skeleton(Proportions::default());
    let mut values = Vec::with_capacity(frames * skeleton.channel_count());
    for f in 0..frames {
        for (j, joint) in skeleton.joints().iter().enumerate() {
            for (k, c) in joint.channels.iter().enumerate() {
                values.push(if c.is_rotation() {
                    (f as f64 * 0.07 + j as f64 * 0.9 + k as f64).sin() * 70.0
                } else {
                    joint.offset[c.axis()]
                });
            }
        }
    }
    Clip::new(skeleton, 1.0 / 30.0, values).expect("valid clip")
}

fn bench(c: &mut Criterion) {
    let clip = clip(1000);
    let roles = detect_family(clip.skeleton()).expect("BEAT family");
    let nao = Nao::embedded().expect("embedded NAO");
    let retargeter = Retargeter::new(nao, clip.skeleton(), roles, RetargetConfig::default())
        .expect("calibrates");
    let no_refine = RetargetConfig {
        refine: false,
        ..RetargetConfig::default()
    };
    let plain = Retargeter::new(
        Nao::embedded().expect("NAO"),
        clip.skeleton(),
        detect_family(clip.skeleton()).expect("BEAT"),
        no_refine,
    )
    .expect("calibrates");
    let mut group = c.benchmark_group("retarget");
    group.throughput(Throughput::Elements(clip.frame_count() as u64));
    group.bench_function("beat_69_joints_1000_frames_no_refinement", |b| {
        b.iter(|| plain.retarget(black_box(&clip)).expect("retargets"))
    });
    group.throughput(Throughput::Elements(clip.frame_count() as u64));
    group.bench_function("beat_69_joints_1000_frames", |b| {
        b.iter(|| retargeter.retarget(black_box(&clip)).expect("retargets"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
