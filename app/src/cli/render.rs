//! `rgvlmd render`: a clip and its NAO retargeting side by side, offscreen, as PNG files (a
//! frame, or a frame range with an MP4, the speech mixed in, when ffmpeg is installed).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use engine::motion;

use crate::render::frames::{frame_views, parse_size, retarget_for_display, save_png};
use crate::render::nao_look::NaoLook;
use crate::render::{Renderer, video};

/// Arguments of `rgvlmd render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The input BVH file.
    pub input: PathBuf,
    /// The frame to draw (0-based).
    #[arg(long, conflicts_with = "frames")]
    pub frame: Option<usize>,
    /// A frame range `A..B` (end excluded) to write as a PNG sequence into the `--out` folder.
    #[arg(long)]
    pub frames: Option<String>,
    /// The PNG file (or folder, with --frames).
    #[arg(long)]
    pub out: PathBuf,
    /// Image size `WIDTHxHEIGHT`.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// A role mapping (TOML) for a skeleton of no known family.
    #[arg(long)]
    pub mapping: Option<PathBuf>,
    /// A folder with NAO's official meshes (the ROS `nao_meshes` package's `.dae` or `.stl`
    /// files, or the package folder itself) to draw NAO with instead of its procedural shapes.
    #[arg(long)]
    pub nao_meshes: Option<PathBuf>,
    /// Speech (WAV) to mix into the MP4 of a frame range.
    #[arg(long, requires = "frames")]
    pub wav: Option<PathBuf>,
}

/// Runs `rgvlmd render`: `frame` (default 0) to the PNG `out`, or the range `frames` into
/// the folder `out` with an MP4 beside (with `wav` mixed in) when ffmpeg is installed.
pub fn run(args: RenderArgs) -> Result<()> {
    let RenderArgs {
        input,
        frame,
        frames,
        out,
        size,
        mapping,
        nao_meshes,
        wav,
    } = &args;
    let (input, frame, frames, out) = (input.as_path(), *frame, frames.as_deref(), out.as_path());
    let (mapping, nao_meshes, wav) = (mapping.as_deref(), nao_meshes.as_deref(), wav.as_deref());
    let (width, height) = parse_size(size)?;
    if let Some(path) = wav {
        engine::speech::read_wav(path)
            .with_context(|| format!("cannot read the speech {}", path.display()))?;
    }
    let clip = motion::read_bvh_file(input)?;
    if clip.frame_count() == 0 {
        bail!("{}: the clip has no frames to render", input.display());
    }
    let (nao, result) = retarget_for_display(&clip, mapping)?;
    let mut renderer = Renderer::new()?;
    let range = match frames {
        Some(text) => parse_range(text, clip.frame_count())?,
        None => {
            let f = frame.unwrap_or(0);
            if f >= clip.frame_count() {
                bail!(
                    "--frame {f} is past the clip's last frame {}",
                    clip.frame_count() - 1
                );
            }
            f..f + 1
        }
    };
    if frames.is_some() {
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    }
    renderer.set_nao_look(NaoLook::from_option(nao_meshes, &nao)?);
    let look = renderer.nao_look();
    for f in range.clone() {
        let views = frame_views(&clip, &nao, &result, f, &look);
        let image = renderer.render(&views, width, height)?;
        let path = if frames.is_some() {
            out.join(format!("frame_{f:05}.png"))
        } else {
            out.to_path_buf()
        };
        save_png(&image, &path)?;
    }
    println!(
        "{}: rendered {} frame(s) at {width}x{height} on {} -> {}",
        input.display(),
        range.len(),
        renderer.adapter(),
        out.display()
    );
    if frames.is_some() {
        if !video::ffmpeg_available() {
            println!("{}", video::FFMPEG_MISSING);
            return Ok(());
        }
        let target = out.join("clip.mp4");
        let sequence = video::FrameSequence {
            dir: out,
            first: range.start,
            count: range.len(),
            fps: clip.fps(),
        };
        video::encode(sequence, wav, &target)?;
        println!("video -> {}", target.display());
    }
    Ok(())
}

/// Parses `A..B` (end excluded).
pub fn parse_range(text: &str, frames: usize) -> Result<std::ops::Range<usize>> {
    let parsed = text
        .split_once("..")
        .and_then(|(a, b)| Some(a.trim().parse::<usize>().ok()?..b.trim().parse::<usize>().ok()?));
    match parsed {
        Some(r) if r.start < r.end && r.end <= frames => Ok(r),
        _ => bail!(
            "--frames must be A..B with A < B <= {frames} (the clip's frame count), found {text:?}"
        ),
    }
}
