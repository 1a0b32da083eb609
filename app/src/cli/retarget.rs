//! `rgvlmd retarget`: a BVH clip retargeted to NAO's upper body within its limits, exported.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use engine::motion::{self, Clip};
use engine::robot::{ExportFormat, Nao, RetargetConfig, Retargeter, RobotModel};

/// Arguments of `rgvlmd retarget`.
#[derive(Debug, clap::Args)]
pub struct RetargetArgs {
    /// The input BVH file.
    pub input: PathBuf,
    /// Where to write the export.
    #[arg(long)]
    pub out: PathBuf,
    /// Export format.
    #[arg(long, value_enum, default_value = "naoqi")]
    pub format: Format,
    /// A role mapping (TOML) for a skeleton of no known family.
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// Retargeting settings (TOML; defaults in assets/config/retarget.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A robot URDF to retarget to instead of the embedded NAO.
    #[arg(long)]
    pub urdf: Option<PathBuf>,
}

/// Export formats of `rgvlmd retarget`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// NAOqi angleInterpolation JSON.
    Naoqi,
    /// NAOqi angleInterpolationBezier JSON (Choregraphe keys).
    Bezier,
    /// A Python script for the qi SDK.
    Python,
    /// CSV, one column per joint.
    Csv,
}

impl From<Format> for ExportFormat {
    fn from(f: Format) -> ExportFormat {
        match f {
            Format::Naoqi => ExportFormat::Naoqi,
            Format::Bezier => ExportFormat::Bezier,
            Format::Python => ExportFormat::Python,
            Format::Csv => ExportFormat::Csv,
        }
    }
}

/// Runs `rgvlmd retarget`.
pub fn run(args: RetargetArgs) -> Result<()> {
    let RetargetArgs {
        input,
        out,
        format,
        mapping,
        config,
        urdf,
    } = args;
    let clip = motion::read_bvh_file(&input)?;
    let roles = match &mapping {
        Some(m) => motion::roles_from_mapping_file(clip.skeleton(), m)?,
        None => motion::detect_family(clip.skeleton())?,
    };
    let config = retarget_config(config.as_deref())?;
    let nao = match &urdf {
        Some(path) => Nao::from_model(RobotModel::from_urdf_file(path)?)?,
        None => Nao::embedded()?,
    };
    let retargeter = Retargeter::new(nao, clip.skeleton(), roles, config)?;
    let result = retargeter.retarget(&clip)?;
    engine::robot::export_file(retargeter.nao(), &result.trajectory, format.into(), &out)?;
    println!(
        "{}: {} frames ({}) -> {} ({format:?}), {} keys over {:.2} s",
        input.display(),
        clip.frame_count(),
        retargeter_family(&clip, &mapping),
        out.display(),
        result.trajectory.times().len(),
        result.trajectory.duration()
    );
    print!("{}", result.report);
    Ok(())
}

/// The retargeting settings of a TOML file, or the defaults.
fn retarget_config(path: Option<&Path>) -> Result<RetargetConfig> {
    Ok(match path {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            RetargetConfig::from_toml(&text, &path.display().to_string())?
        }
        None => RetargetConfig::default(),
    })
}

/// Where the roles came from, for the summary line: the mapping file or the detected family.
fn retargeter_family(clip: &Clip, mapping: &Option<PathBuf>) -> String {
    match mapping {
        Some(m) => format!("roles from {}", m.display()),
        None => motion::detect_family(clip.skeleton())
            .map(|m| m.family.to_string())
            .unwrap_or_default(),
    }
}
