//! `rgvlmd render`: a clip and its NAO retargeting side by side, offscreen, as PNG files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use engine::motion::{self, Clip};
use engine::robot::{Nao, RetargetConfig, Retargeted, Retargeter};

use super::{Renderer, scene};

/// Parses `WIDTHxHEIGHT`.
pub fn parse_size(text: &str) -> Result<(u32, u32)> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)));
    match parsed {
        Some((w, h)) if (1..=8192).contains(&w) && (1..=8192).contains(&h) => Ok((w, h)),
        _ => bail!("--size must be WIDTHxHEIGHT with sides from 1 to 8192, found {text:?}"),
    }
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

/// Retargets a clip for display, with the joints the safety layer changed at each frame.
pub fn retarget_for_display(clip: &Clip, mapping: Option<&Path>) -> Result<(Nao, Retargeted)> {
    let roles = match mapping {
        Some(m) => motion::roles_from_mapping_file(clip.skeleton(), m)?,
        None => motion::detect_family(clip.skeleton())?,
    };
    let nao = Nao::embedded()?;
    let retargeter = Retargeter::new(
        nao.clone(),
        clip.skeleton(),
        roles,
        RetargetConfig::default(),
    )?;
    Ok((nao, retargeter.retarget(clip)?))
}

/// Joints (indices in UPPER_BODY) the safety layer changed at `frame`.
pub fn warned_at(result: &Retargeted, frame: usize) -> Vec<usize> {
    let mut joints: Vec<usize> = result
        .report
        .events
        .iter()
        .filter(|e| e.frame == frame)
        .map(|e| e.joint)
        .collect();
    joints.dedup();
    joints
}

/// The side-by-side views of `frame`: the clip, and NAO at that frame of the retargeting with
/// the links the safety layer changed highlighted.
pub fn frame_views(clip: &Clip, nao: &Nao, result: &Retargeted, frame: usize) -> Vec<super::View> {
    scene::side_by_side(
        clip,
        frame,
        nao,
        &result.trajectory.angles()[frame],
        &warned_at(result, frame),
    )
}

/// Runs `rgvlmd render`.
pub fn render_command(
    input: &Path,
    frame: Option<usize>,
    frames: Option<&str>,
    out: &Path,
    size: &str,
    mapping: Option<&Path>,
) -> Result<()> {
    let (width, height) = parse_size(size)?;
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
    for f in range.clone() {
        let views = frame_views(&clip, &nao, &result, f);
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
        encode_mp4(out, range.start, clip.fps())?;
    }
    Ok(())
}

/// Encodes `DIR/frame_NNNNN.png` from `first` on into `DIR/clip.mp4` when ffmpeg is installed.
fn encode_mp4(dir: &Path, first: usize, fps: f64) -> Result<()> {
    let has_ffmpeg = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_ffmpeg {
        println!("ffmpeg not found: PNG frames only (install ffmpeg for clip.mp4)");
        return Ok(());
    }
    let target = dir.join("clip.mp4");
    let partial = dir.join(".clip.partial.mp4");
    let out = std::process::Command::new("ffmpeg")
        .args([
            "-y",
            "-loglevel",
            "error",
            "-framerate",
            &format!("{fps:.6}"),
            "-start_number",
            &first.to_string(),
            "-i",
        ])
        .arg(dir.join("frame_%05d.png"))
        .args([
            "-c:v",
            "libx264",
            "-pix_fmt",
            "yuv420p",
            "-vf",
            "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            "-f",
            "mp4",
        ])
        .arg(&partial)
        .output()
        .context("cannot run ffmpeg")?;
    if !out.status.success() {
        let _ = std::fs::remove_file(&partial);
        bail!(
            "ffmpeg failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    std::fs::rename(&partial, &target)
        .with_context(|| format!("cannot write {}", target.display()))?;
    println!("video -> {}", target.display());
    Ok(())
}

/// Writes a PNG atomically.
pub fn save_png(image: &image::RgbaImage, path: &Path) -> Result<()> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .context("cannot encode PNG")?;
    engine::io::write_atomic(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}
