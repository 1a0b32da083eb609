//! Benchmark of RAPID-Motion sampling: a 4 s clip (120 frames after a 30-frame seed) with 5,
//! 10, 20 and 50 DDIM steps on the default model (or `-- --model FILE`), median of seven runs,
//! with the real-time factor, the build and vector instructions the kernel runs with, and its
//! GFLOP/s against a matrix-product peak measured here. Under `cargo test` (no `--bench`) it
//! runs each setting once as a smoke run. `rgvlmd motion bench` prints the same report.

use engine::diffusion::sample::sampling_report;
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
    print!("{}", sampling_report(&model, runs).expect("sampling"));
}
