//! `rgvlmd bvh ...`: a BVH file's shape and family, resampling, world joint positions.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Subcommand;
use engine::motion::{self, Clip, RoleMap};

/// `rgvlmd bvh ...` commands.
#[derive(Debug, Subcommand)]
pub enum BvhCommand {
    /// Joints, channels, frames, fps, duration and skeleton family of a BVH file.
    Info {
        /// The BVH file.
        file: PathBuf,
        /// A role mapping (TOML) for a skeleton of no known family.
        #[arg(long)]
        mapping: Option<PathBuf>,
    },
    /// Resample a BVH file to another frame rate (quaternion slerp).
    Resample {
        /// The input BVH file.
        input: PathBuf,
        /// Target frames per second.
        #[arg(long)]
        fps: f64,
        /// Where to write the resampled BVH.
        #[arg(long)]
        out: PathBuf,
    },
    /// Write world joint positions of every frame as CSV (file units).
    Positions {
        /// The input BVH file.
        input: PathBuf,
        /// Where to write the CSV.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs a `bvh` command.
pub fn run(command: BvhCommand) -> Result<()> {
    match command {
        BvhCommand::Info { file, mapping } => info(&file, mapping.as_deref()),
        BvhCommand::Resample { input, fps, out } => resample(&input, fps, &out),
        BvhCommand::Positions { input, out } => positions(&input, &out),
    }
}

/// `rgvlmd bvh info`.
fn info(file: &Path, mapping: Option<&Path>) -> Result<()> {
    let clip = motion::read_bvh_file(file)?;
    let roles = match mapping {
        Some(m) => Ok(motion::roles_from_mapping_file(clip.skeleton(), m)?),
        None => motion::detect_family(clip.skeleton()).map_err(|e| e.to_string()),
    };
    print!("{}", info_text(file, &clip, &roles));
    Ok(())
}

/// `rgvlmd bvh resample`.
fn resample(input: &Path, fps: f64, out: &Path) -> Result<()> {
    let clip = motion::read_bvh_file(input)?;
    let resampled = motion::resample(&clip, fps)?;
    motion::write_bvh_file(&resampled, out)?;
    println!(
        "{}: {} frames at {:.3} fps -> {}: {} frames at {:.3} fps",
        input.display(),
        clip.frame_count(),
        clip.fps(),
        out.display(),
        resampled.frame_count(),
        resampled.fps()
    );
    Ok(())
}

/// `rgvlmd bvh positions`.
fn positions(input: &Path, out: &Path) -> Result<()> {
    let clip = motion::read_bvh_file(input)?;
    engine::io::write_atomic(out, positions_csv(&clip).as_bytes())
        .with_context(|| format!("cannot write {}", out.display()))?;
    println!(
        "{}: {} frames x {} joints -> {}",
        input.display(),
        clip.frame_count(),
        clip.skeleton().len(),
        out.display()
    );
    Ok(())
}
/// The report printed by `rgvlmd bvh info`: the family line reads "unknown" with the reason
/// when detection fails, so the information is still shown.
fn info_text(file: &Path, clip: &Clip, roles: &Result<RoleMap, String>) -> String {
    let skeleton = clip.skeleton();
    let mut out = String::new();
    let _ = writeln!(out, "file:      {}", file.display());
    let _ = writeln!(out, "joints:    {}", skeleton.len());
    let _ = writeln!(out, "channels:  {}", skeleton.channel_count());
    let _ = writeln!(out, "frames:    {}", clip.frame_count());
    let _ = writeln!(out, "fps:       {:.3}", clip.fps());
    let _ = writeln!(out, "duration:  {:.3} s", clip.duration());
    match roles {
        Ok(map) => {
            let _ = writeln!(out, "family:    {}", map.family);
            for role in motion::Role::ALL {
                let _ = writeln!(
                    out,
                    "  {:<16} {}",
                    role.key(),
                    skeleton.joints()[map.joint(role)].name
                );
            }
        }
        Err(reason) => {
            let _ = writeln!(out, "family:    unknown ({reason})");
        }
    }
    let _ = writeln!(out, "hierarchy:");
    let depths = skeleton.depths();
    for (joint, depth) in skeleton.joints().iter().zip(depths) {
        let channels: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
        let _ = writeln!(
            out,
            "  {}{} [{}]",
            "  ".repeat(depth),
            joint.name,
            channels.join(" ")
        );
    }
    out
}

/// CSV of world joint positions: `frame,time,<joint>_x,<joint>_y,<joint>_z,...`.
fn positions_csv(clip: &Clip) -> String {
    let skeleton = clip.skeleton();
    let n = skeleton.len();
    let mut out = String::from("frame,time");
    for joint in skeleton.joints() {
        let _ = write!(out, ",{0}_x,{0}_y,{0}_z", joint.name);
    }
    out.push('\n');
    let positions = motion::clip_positions(clip);
    for (f, frame) in positions.chunks_exact(n).enumerate() {
        let _ = write!(out, "{f},{}", f as f64 * clip.frame_time());
        for p in frame {
            let _ = write!(out, ",{},{},{}", p.x, p.y, p.z);
        }
        out.push('\n');
    }
    out
}
