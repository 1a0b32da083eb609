//! Videos a person can watch and share: a clip and its NAO retargeting side by side, every
//! frame rendered offscreen and encoded by ffmpeg (run as a separate program), with the
//! speech mixed in so that one can judge whether a stroke lands on its word.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use engine::motion::Clip;
use engine::robot::{Nao, Retargeted};

use super::frames::frame_views;
use super::{Quality, Renderer};

/// What a preview video holds, once written.
#[derive(Debug, Clone, PartialEq)]
pub struct Preview {
    /// The MP4 file.
    pub path: PathBuf,
    /// Motion frames rendered.
    pub frames: usize,
    /// The video's length in seconds (the longer of the motion and the speech).
    pub seconds: f64,
    /// Whether an audio stream was mixed in.
    pub with_audio: bool,
}

/// Whether an `ffmpeg` program can be run.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// The line to print where a video was asked for and ffmpeg is missing.
pub const FFMPEG_MISSING: &str =
    "ffmpeg not found: no video written (install ffmpeg, e.g. `apt install ffmpeg`)";

/// A numbered PNG sequence to encode: `dir/frame_NNNNN.png` for `first..first + count`.
#[derive(Debug, Clone, Copy)]
pub struct FrameSequence<'a> {
    /// The folder of the PNG files.
    pub dir: &'a Path,
    /// The number of the first frame.
    pub first: usize,
    /// How many frames.
    pub count: usize,
    /// Frames per second.
    pub fps: f64,
}

/// Where ffmpeg reads the frames from.
enum FrameSource<'a> {
    /// A numbered PNG sequence.
    Pngs(FrameSequence<'a>),
    /// Raw RGBA frames of this size on standard input.
    Raw { width: u32, height: u32, fps: f64 },
}

/// The length of a video of `motion_seconds` of frames with `speech` (the longer of the two).
fn video_seconds(motion_seconds: f64, speech: Option<&Path>) -> Result<f64> {
    let speech_seconds = match speech {
        Some(path) => Some(
            engine::speech::read_wav(path)
                .with_context(|| format!("cannot read the speech {}", path.display()))?
                .duration(),
        ),
        None => None,
    };
    Ok(speech_seconds.map_or(motion_seconds, |s| s.max(motion_seconds)))
}

/// The partial file a video is encoded into before it is renamed into place.
fn partial_of(target: &Path) -> PathBuf {
    let file_name = target
        .file_name()
        .map_or_else(|| "video.mp4".into(), |n| n.to_string_lossy().into_owned());
    target.with_file_name(format!(".{file_name}.partial"))
}

/// The ffmpeg command encoding `source` (`motion_seconds` of it) with `speech` into `partial`
/// as H.264 and AAC, `seconds` long: short speech padded with silence, short motion holding
/// its last frame.
fn ffmpeg_command(
    source: &FrameSource<'_>,
    motion_seconds: f64,
    seconds: f64,
    speech: Option<&Path>,
    partial: &Path,
) -> Command {
    let mut command = Command::new("ffmpeg");
    command.args(["-y", "-loglevel", "error"]);
    match source {
        FrameSource::Pngs(frames) => {
            command
                .arg("-framerate")
                .arg(format!("{:.6}", frames.fps))
                .arg("-start_number")
                .arg(frames.first.to_string())
                .arg("-i")
                .arg(frames.dir.join("frame_%05d.png"));
        }
        FrameSource::Raw { width, height, fps } => {
            command
                .args(["-f", "rawvideo", "-pix_fmt", "rgba", "-s"])
                .arg(format!("{width}x{height}"))
                .arg("-framerate")
                .arg(format!("{fps:.6}"))
                .args(["-i", "pipe:0"]);
        }
    }
    if let Some(path) = speech {
        command.arg("-i").arg(path);
    }
    let mut video_filter = String::from("pad=ceil(iw/2)*2:ceil(ih/2)*2");
    let hold = seconds - motion_seconds;
    if hold > 0.0 {
        video_filter.push_str(&format!(",tpad=stop_mode=clone:stop_duration={hold:.6}"));
    }
    command.args(["-map", "0:v", "-vf", video_filter.as_str()]);
    command.args(["-c:v", "libx264", "-pix_fmt", "yuv420p"]);
    if matches!(source, FrameSource::Raw { .. }) {
        // A preview streamed as it is rendered: x264's veryfast preset takes about half the
        // default's time on this project's 2-core machine, at a file no larger.
        command.args(["-preset", "veryfast"]);
    }
    if speech.is_some() {
        command.args(["-map", "1:a", "-af", "apad", "-c:a", "aac", "-b:a", "128k"]);
    }
    command.arg("-t").arg(format!("{seconds:.6}"));
    command.args(["-f", "mp4"]).arg(partial);
    command
}

/// Moves a finished encoding into place, or removes it and reports ffmpeg's message.
fn finish(out: std::process::Output, partial: &Path, target: &Path) -> Result<()> {
    if !out.status.success() {
        let _ = std::fs::remove_file(partial);
        bail!(
            "ffmpeg could not encode {}: {}",
            target.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    std::fs::rename(partial, target).with_context(|| format!("cannot write {}", target.display()))
}

/// Encodes a PNG sequence as H.264 MP4 at `target`, with `speech` (a WAV file) as an AAC
/// stream when given. The video lasts as long as the longer of the two: short speech is
/// padded with silence, short motion holds its last frame. The file appears only complete.
/// Returns the video's length in seconds.
pub fn encode(frames: FrameSequence<'_>, speech: Option<&Path>, target: &Path) -> Result<f64> {
    if frames.count == 0 || !(frames.fps.is_finite() && frames.fps > 0.0) {
        bail!(
            "{}: nothing to encode ({} frames at {} fps)",
            target.display(),
            frames.count,
            frames.fps
        );
    }
    let motion_seconds = frames.count as f64 / frames.fps;
    let seconds = video_seconds(motion_seconds, speech)?;
    let partial = partial_of(target);
    let out = ffmpeg_command(
        &FrameSource::Pngs(frames),
        motion_seconds,
        seconds,
        speech,
        &partial,
    )
    .output()
    .context("cannot run ffmpeg (is it installed?)")?;
    finish(out, &partial, target)?;
    Ok(seconds)
}

/// Renders every frame of `clip` beside its retargeting and streams the pictures to ffmpeg
/// (raw, no intermediate files), with `speech` mixed in, as `target`. `None` when ffmpeg is
/// not installed (nothing is written then).
pub fn write_preview(
    renderer: &mut Renderer,
    clip: &Clip,
    nao: &Nao,
    result: &Retargeted,
    speech: Option<&Path>,
    (width, height): (u32, u32),
    target: &Path,
) -> Result<Option<Preview>> {
    if !ffmpeg_available() {
        return Ok(None);
    }
    let frames = clip.frame_count();
    if frames == 0 {
        bail!("{}: the clip has no frames to show", target.display());
    }
    let fps = clip.fps();
    let motion_seconds = frames as f64 / fps;
    let seconds = video_seconds(motion_seconds, speech)?;
    let partial = partial_of(target);
    let source = FrameSource::Raw { width, height, fps };
    let mut child = ffmpeg_command(&source, motion_seconds, seconds, speech, &partial)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .context("cannot run ffmpeg (is it installed?)")?;
    let mut stdin = child
        .stdin
        .take()
        .context("cannot write to ffmpeg's standard input")?;
    let quality = renderer.quality();
    renderer.set_quality(Quality::Preview);
    let streamed = (|| -> Result<()> {
        let look = renderer.nao_look();
        for f in 0..frames {
            let views = frame_views(clip, nao, result, f, &look);
            let image = renderer.render(&views, width, height)?;
            stdin.write_all(image.as_raw()).with_context(|| {
                format!("cannot stream the frames of {} to ffmpeg", target.display())
            })?;
        }
        Ok(())
    })();
    renderer.set_quality(quality);
    drop(stdin);
    let out = child.wait_with_output().context("ffmpeg did not finish")?;
    // ffmpeg's own message explains a failure better than the broken pipe it caused.
    if let (Err(e), true) = (streamed, out.status.success()) {
        let _ = std::fs::remove_file(&partial);
        return Err(e);
    }
    finish(out, &partial, target)?;
    Ok(Some(Preview {
        path: target.to_path_buf(),
        frames,
        seconds,
        with_audio: speech.is_some(),
    }))
}
