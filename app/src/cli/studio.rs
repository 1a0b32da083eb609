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
    /// A RAPID-Motion model file to generate with (added to the model menu beside the shipped
    /// ones; `rgvlmd motion train` writes them).
    #[arg(long = "gesture-model", visible_alias = "model")]
    pub model: Option<PathBuf>,
    /// A valence/arousal trace (the CSV `rgvlmd policy run` reads) to tune the thresholds on.
    #[arg(long)]
    pub trace: Option<PathBuf>,
    /// A folder with NAO's official meshes (the ROS `nao_meshes` package's `.dae` or `.stl`
    /// files, or the package folder itself) to draw NAO with instead of its procedural shapes.
    #[arg(long)]
    pub nao_meshes: Option<PathBuf>,
    /// Measure the frame rate for this many seconds (half idle, half while retargeting
    /// runs in the background), print it and close.
    #[arg(long)]
    pub measure: Option<f64>,
    #[command(flatten)]
    pub recording: super::shared::RecordingArgs,
}

/// Refuses: this build has no studio window.
#[cfg(not(feature = "studio"))]
pub fn run(_args: StudioArgs) -> Result<()> {
    anyhow::bail!(
        "this rgvlmd was built without the studio window (the lean build of scripts/demo.sh); \
         build the full one with `cargo build -p rgvlmd-app` and run `rgvlmd studio` from it"
    )
}

/// Runs `rgvlmd studio`.
#[cfg(feature = "studio")]
pub fn run(args: StudioArgs) -> Result<()> {
    // A model or trace that cannot be used is an error here, before a window opens.
    let model = args
        .model
        .as_deref()
        .map(crate::studio::models::ModelEntry::open)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let trace = args
        .trace
        .as_deref()
        .map(crate::studio::trace::Trace::open)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    crate::studio::run(crate::studio::Launch {
        file: args.file,
        urdf: args.urdf,
        model,
        trace,
        measure: args.measure,
        recording: args.recording.read()?,
        look: crate::render::nao_look::NaoLook::from_option(
            args.nao_meshes.as_deref(),
            &engine::robot::Nao::embedded()?,
        )?,
    })
}
