//! Benchmark of the studio's frame rate, headless (egui_kittest on wgpu): one frame is the UI
//! pass (including the 3D side-by-side draw) plus egui's paint to an image, measured idle and
//! while a retargeting job runs in the background (restarted whenever it finishes).

use std::path::Path;
use std::time::Instant;

use app::studio::Studio;
use egui_kittest::Harness;

fn frames_per_second(h: &mut Harness<'_, Studio>, frames: usize, regenerate: bool) -> f64 {
    let started = Instant::now();
    let mut jobs = 0;
    for _ in 0..frames {
        if regenerate && !h.state().busy() {
            h.state_mut().regenerate();
            jobs += 1;
        }
        h.step();
        h.render().expect("renders");
    }
    let fps = frames as f64 / started.elapsed().as_secs_f64();
    if regenerate {
        eprintln!("  ({jobs} regenerations during the run)");
    }
    fps
}

fn main() {
    let sample =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/motion/mocapbank_sample.bvh");
    let mut h = Harness::builder()
        .with_size([1280.0, 760.0])
        .wgpu()
        .build_eframe(move |cc| Studio::from_creation_context(cc, Some(sample)));
    h.state_mut().wait_for_job();
    h.state_mut().playing = true;
    // `cargo test --all-targets` runs benchmarks without `--bench`: one quick pass then.
    if !std::env::args().any(|a| a == "--bench") {
        frames_per_second(&mut h, 2, true);
        return;
    }
    frames_per_second(&mut h, 10, false);
    let idle = frames_per_second(&mut h, 60, false);
    println!("studio 1280x760, playing: {idle:.1} frames/s");
    let started = Instant::now();
    for _ in 0..30 {
        h.step();
    }
    println!(
        "  UI pass alone (with the 3D draw): {:.1} ms",
        started.elapsed().as_secs_f64() * 1000.0 / 30.0
    );
    let started = Instant::now();
    for _ in 0..30 {
        h.render().expect("renders");
    }
    println!(
        "  egui paint and read back alone: {:.1} ms",
        started.elapsed().as_secs_f64() * 1000.0 / 30.0
    );
    let (mut t_step, mut t_render) = (0.0, 0.0);
    for _ in 0..30 {
        let a = Instant::now();
        h.step();
        let b = Instant::now();
        h.render().expect("renders");
        t_step += (b - a).as_secs_f64();
        t_render += b.elapsed().as_secs_f64();
    }
    println!(
        "  interleaved: UI pass {:.1} ms, paint {:.1} ms",
        t_step * 1000.0 / 30.0,
        t_render * 1000.0 / 30.0
    );
    let busy = frames_per_second(&mut h, 60, true);
    println!("studio 1280x760, playing while retargeting runs: {busy:.1} frames/s");
    regeneration_latency(&mut h);
}

/// Control release to new motion on screen: a valence change that moves the act (the whole
/// pipeline after the affect: policy, reasoning, speech, features, motion, retargeting) and a
/// lambda_c change (motion and retargeting only), frames drawn while waiting.
fn regeneration_latency(h: &mut Harness<'_, Studio>) {
    let wait = |h: &mut Harness<'_, Studio>| {
        while h.state().generating() {
            h.step();
        }
        h.step();
        h.state()
            .last_regeneration
            .unwrap_or_default()
            .as_secs_f64()
            * 1000.0
    };
    h.state_mut().generation.use_sliders(true);
    h.state_mut().generation.set_sliders((0.0, 0.3));
    h.state_mut().request_generation();
    wait(h);
    let (mut act_change, mut lambda_change) = (Vec::new(), Vec::new());
    for i in 0..8 {
        h.state_mut()
            .generation
            .set_sliders(if i % 2 == 0 { (0.9, 0.3) } else { (-0.6, 0.8) });
        h.state_mut().request_generation();
        act_change.push(wait(h));
        h.state_mut().generation.settings.sample.lambda_c = Some(0.5 + 0.1 * i as f32);
        h.state_mut().request_generation();
        lambda_change.push(wait(h));
    }
    let clip = h.state().loaded.as_ref().map_or(0.0, |l| l.clip.duration());
    // A plan whose speech lasts about four seconds, edited by hand: lambda_c changes on it.
    let mut plan = h
        .state()
        .generated
        .as_ref()
        .expect("a generation")
        .plan
        .clone();
    plan.segments.truncate(1);
    plan.segments[0].text =
        "Let us take this one slowly and look at what the bottom number says.".into();
    plan.speech = plan.segments[0].text.clone();
    plan.act = plan.segments[0].act;
    h.state_mut().generation.settings.overrides.plan = Some(plan);
    h.state_mut().request_generation();
    wait(h);
    let long_clip = h.state().loaded.as_ref().map_or(0.0, |l| l.clip.duration());
    let mut long_lambda = Vec::new();
    for i in 0..8 {
        h.state_mut().generation.settings.sample.lambda_c = Some(1.0 + 0.1 * i as f32);
        h.state_mut().request_generation();
        long_lambda.push(wait(h));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "release to new motion on screen ({clip:.1} s clip, default 10 steps and guidance): valence moving the act {:.0} ms, lambda_c {:.0} ms (medians of 8)",
        median(&mut act_change),
        median(&mut lambda_change)
    );
    println!(
        "release to new motion on screen ({long_clip:.1} s clip): lambda_c {:.0} ms (median of 8)",
        median(&mut long_lambda)
    );
}
