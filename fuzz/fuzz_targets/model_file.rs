//! Fuzzes the RAPID-Motion model file reader (safetensors with the model's metadata): a
//! header whose shapes, sizes or metadata lie gives an error, never a panic or a network the
//! file's bytes cannot fill.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let device = engine::diffusion::default_device();
    let _ = engine::diffusion::RapidMotion::from_bytes(data.to_vec(), "fuzz.safetensors", &device);
});
