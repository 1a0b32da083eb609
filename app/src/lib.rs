//! RG-VLMD Studio application layer: the `rgvlmd` command line, the wgpu renderer, the egui
//! studio, robot delivery through qi, and small plots.

pub mod affect_cli;
pub mod cli;
pub mod corpus_cli;
pub mod demo;
pub mod eval_cli;
pub mod motion_cli;
pub mod play;
pub mod plot;
pub mod progress;
pub mod render;
pub mod rerun_log;
pub mod speech_cli;
pub mod studio;
