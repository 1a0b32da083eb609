//! Benchmarks of the motion core: BVH parse throughput and forward kinematics.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use engine::motion::{
    Clip, Joint, Proportions, beat_skeleton, clip_positions, parse_bvh, write_bvh,
};
use glam::DVec3;

/// The BEAT-named skeleton grown to 75 joints (six end joints on the finger tips), six channels
/// each: the size the acceptance figures are quoted for.
fn skeleton_75() -> engine::motion::Skeleton {
    let base = beat_skeleton(Proportions::default());
    let mut joints: Vec<Joint> = base.joints().to_vec();
    for (k, tip) in [
        "RightHandIndex4",
        "RightHandMiddle4",
        "RightHandThumb4",
        "LeftHandIndex4",
        "LeftHandMiddle4",
        "LeftHandThumb4",
    ]
    .iter()
    .enumerate()
    {
        let parent = base.find(tip).expect("finger tip");
        joints.push(Joint {
            name: format!("{tip}End{k}"),
            parent: Some(parent),
            offset: DVec3::new(1.0, 0.0, 0.0),
            channels: joints[0].channels.clone(),
            end_site: None,
        });
    }
    engine::motion::Skeleton::new(joints).expect("valid")
}

/// A clip of `frames` frames with motion-capture-like values (two decimals, as BEAT writes).
fn clip(frames: usize) -> Clip {
    let skeleton = skeleton_75();
    let n = skeleton.channel_count();
    let mut values = Vec::with_capacity(frames * n);
    for f in 0..frames {
        for c in 0..n {
            let v = ((f as f64 * 0.05 + c as f64).sin() * 90.0 * 1e4).round() / 1e4;
            values.push(v);
        }
    }
    Clip::new(skeleton, 1.0 / 120.0, values).expect("valid")
}

fn bench(c: &mut Criterion) {
    let text = write_bvh(&clip(2000));
    let mut group = c.benchmark_group("bvh_parse");
    group.throughput(Throughput::Bytes(text.len() as u64));
    group.bench_function("75_joints_2000_frames", |b| {
        b.iter(|| parse_bvh(black_box(text.as_bytes()), "bench").expect("parses"))
    });
    if let Some(dir) = std::env::var_os("RGVLMD_SHARED") {
        let path = std::path::Path::new(&dir).join("data/bvh/test_mocapbank.bvh");
        if let Ok(bytes) = std::fs::read(&path) {
            group.throughput(Throughput::Bytes(bytes.len() as u64));
            group.bench_function("shared_mocapbank", |b| {
                b.iter(|| parse_bvh(black_box(&bytes), "bench").expect("parses"))
            });
        }
    }
    group.finish();

    let long = clip(1000);
    let mut group = c.benchmark_group("forward_kinematics");
    group.throughput(Throughput::Elements(long.frame_count() as u64));
    group.bench_function("75_joints_1000_frames", |b| {
        b.iter(|| clip_positions(black_box(&long)))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
