//! RG-VLMD Studio application layer: the `rgvlmd` command line, the wgpu renderer, the egui
//! studio, robot delivery through qi, and small plots.

pub mod cli;
pub mod plot;
pub mod progress;
pub mod qi_runner;
pub mod render;
#[cfg(feature = "rerun")]
pub mod rerun_log;
#[cfg(not(feature = "rerun"))]
#[path = "no_rerun.rs"]
pub mod rerun_log;
#[cfg(feature = "studio")]
pub mod studio;
