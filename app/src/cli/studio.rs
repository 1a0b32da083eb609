//! `rgvlmd studio`: opens the studio window.

use std::path::PathBuf;

use anyhow::Result;

/// Arguments of `rgvlmd studio`.
#[derive(Debug, clap::Args)]
pub struct StudioArgs {
    /// A BVH file to open.
    pub file: Option<PathBuf>,
    /// A robot URDF to use instead of the embedded NAO.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// Measure the frame rate for this many seconds (half idle, half while retargeting
    /// runs in the background), print it and close.
    #[arg(long)]
    pub measure: Option<f64>,
}

/// Runs `rgvlmd studio`.
pub fn run(args: StudioArgs) -> Result<()> {
    crate::studio::run(args.file.as_deref(), args.urdf.as_deref(), args.measure)
}
