//! Benchmark of RAPID-Motion sampling: a 4 s clip (120 frames after a 30-frame seed) with 5,
//! 10, 20 and 50 DDIM steps on the default model (or `-- --model FILE`), median of seven runs,
//! with the real-time factor. Under `cargo test` (no `--bench`) it runs each setting once as a
//! smoke run. `rgvlmd motion bench` prints the same table.

use engine::diffusion::sample::{TIMED_STEPS, time_sampling, timed_settings, timing_table};
use engine::diffusion::{RapidMotion, default_device};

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
    for (name, base) in timed_settings() {
        let table = time_sampling(&model, &TIMED_STEPS, runs, &base).expect("sampling");
        println!(
            "RAPID-Motion, 4 s clip after a {}-frame seed, {name}",
            model.meta.seed_frames
        );
        print!("{}", timing_table(&table));
    }
}
