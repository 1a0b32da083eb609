//! RG-VLMD Studio application layer: the `rgvlmd` command line, the wgpu renderer, the egui
//! studio, robot delivery through qi, and small plots.

pub mod cli;
pub mod plot;
pub mod progress;
pub mod qi_runner;
pub mod render;
pub mod rerun_log;
pub mod studio;
