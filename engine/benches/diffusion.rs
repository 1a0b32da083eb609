//! Benchmark of RAPID-Motion sampling: a 4 s clip (120 frames after a 30-frame seed) with 5,
//! 10, 20 and 50 DDIM steps on the default model (or `-- --model FILE`), median of seven runs,
//! with the real-time factor. Under `cargo test` (no `--bench`) it runs each setting once as a
//! smoke run. `rgvlmd motion bench` prints the same table.

use engine::diffusion::{RapidMotion, SampleOptions, default_device, sample::time_sampling};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let device = default_device();
    let model = match args
        .iter()
        .position(|a| a == "--model")
        .and_then(|i| args.get(i + 1))
    {
        Some(path) => RapidMotion::load(std::path::Path::new(path), &device),
        None => RapidMotion::default_model(&device),
    }
    .expect("model");
    let runs = if bench { 7 } else { 1 };
    let variants = [
        ("CPU kernel, default guidance", SampleOptions::default()),
        (
            "CPU kernel, guidance 1",
            SampleOptions {
                guidance: 1.0,
                ..SampleOptions::default()
            },
        ),
        (
            "burn, default guidance",
            SampleOptions {
                burn: true,
                ..SampleOptions::default()
            },
        ),
    ];
    for (name, base) in variants {
        let table = time_sampling(&model, &[5, 10, 20, 50], runs, &base).expect("sampling");
        println!(
            "RAPID-Motion, 4 s clip after a {}-frame seed, {name}",
            model.meta.seed_frames
        );
        println!("steps  median ms  real-time factor");
        for (steps, seconds) in table {
            println!(
                "{steps:>5}  {:>9.1}  {:>8.1}x",
                seconds * 1000.0,
                4.0 / seconds
            );
        }
    }
}
