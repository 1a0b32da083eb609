//! RG-VLMD Studio application layer: the `rgvlmd` command line.

pub mod affect_cli;
pub mod cli;
pub mod play;
pub mod plot;
pub mod render;
pub mod studio;
