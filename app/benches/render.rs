//! Benchmark of the offscreen renderer: a 1280x720 side-by-side frame of the bundled capture and
//! its NAO retargeting, drawn with 4x MSAA and read back to the CPU (what `rgvlmd render` does
//! per frame), and drawn without readback (what the studio does per frame); and the preview
//! video's frame (480x270, the scene alone, then drawn and read back at full and preview
//! quality).

use std::hint::black_box;

use app::render::{Renderer, frames::frame_views, frames::retarget_for_display};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use engine::motion::read_bvh_file;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/motion/mocapbank_sample.bvh");
    let clip = read_bvh_file(&path).expect("bundled capture");
    let (nao, result) = retarget_for_display(&clip, None).expect("retargets");
    let mut renderer = Renderer::new().expect("graphics adapter");
    eprintln!("adapter: {}", renderer.adapter());
    let look = app::render::nao_look::NaoLook::Procedural;
    let mut frame = 0usize;
    let mut group = c.benchmark_group("render_1280x720_side_by_side");
    group.throughput(Throughput::Elements(1));
    group.sample_size(30);
    group.bench_function("draw_and_read_back", |b| {
        b.iter(|| {
            frame = (frame + 7) % clip.frame_count();
            let views = frame_views(&clip, &nao, &result, frame, &look);
            black_box(renderer.render(&views, 1280, 720).expect("renders"))
        })
    });
    group.bench_function("draw_only", |b| {
        b.iter(|| {
            frame = (frame + 7) % clip.frame_count();
            let views = frame_views(&clip, &nao, &result, frame, &look);
            renderer.draw(&views, 1280, 720).expect("draws");
            renderer.wait_idle();
        })
    });
    group.finish();
    // The preview video's frame: half the demo picture's size.
    let mut group = c.benchmark_group("preview_480x270");
    group.throughput(Throughput::Elements(1));
    group.sample_size(30);
    group.bench_function("scene_only", |b| {
        b.iter(|| {
            frame = (frame + 7) % clip.frame_count();
            black_box(frame_views(&clip, &nao, &result, frame, &look))
        })
    });
    for quality in [app::render::Quality::Full, app::render::Quality::Preview] {
        renderer.set_quality(quality);
        group.bench_function(format!("draw_and_read_back_{quality:?}"), |b| {
            b.iter(|| {
                frame = (frame + 7) % clip.frame_count();
                let views = frame_views(&clip, &nao, &result, frame, &look);
                black_box(renderer.render(&views, 480, 270).expect("renders"))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
