//! RG-VLMD Studio application layer: the `rgvlmd` command line.

pub mod cli;
pub mod play;
pub mod render;
pub mod studio;
