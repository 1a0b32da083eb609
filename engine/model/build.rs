//! Records the profile the engine is compiled with, so that `rgvlmd motion bench` can say
//! which build it timed.
fn main() {
    for key in ["PROFILE", "OPT_LEVEL"] {
        let value = std::env::var(key).unwrap_or_else(|_| "unknown".into());
        println!("cargo:rustc-env=RGVLMD_BUILD_{key}={value}");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
