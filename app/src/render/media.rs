//! The pictures of an export bundle: the side-by-side picture at the gesture's peak and the
//! preview video with the speech, as the demo, `rgvlmd lesson render` and the studio's
//! export add them to the files of `engine::pipeline::write_bundle`.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Result;
use engine::motion::Clip;
use engine::pipeline::bundle::SPEECH_FILE;
use engine::robot::{Nao, Retargeted};

use super::Renderer;
use super::frames::{frame_views, save_png};
use super::video;

/// The side-by-side picture's file.
pub const PICTURE_FILE: &str = "side_by_side.png";
/// The preview video's file.
pub const PREVIEW_FILE: &str = "preview.mp4";

/// The frame where NAO is farthest from its first pose: the gesture's peak, for the picture.
pub fn peak_frame(result: &Retargeted) -> usize {
    let angles = result.trajectory.angles();
    let Some(first) = angles.first() else {
        return 0;
    };
    angles
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let d: f64 = a.iter().zip(first).map(|(x, y)| (x - y).abs()).sum();
            (i, d)
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(i, _)| i)
}

/// The pictures written, and what they took.
pub struct Media {
    /// The frame of the side-by-side picture (the gesture's peak).
    pub frame: usize,
    /// Time of the picture.
    pub picture: Duration,
    /// Time of the preview video (zero when none was asked for or ffmpeg is missing).
    pub video: Duration,
    /// Whether the preview video was written (at [`preview_size`] of the picture's).
    pub preview: bool,
}

/// The preview video's frame size for a picture of `size`: half as wide and half as high
/// (even, for H.264's 4:2:0, and at least 320 x 180). A preview is watched to check a gesture,
/// not printed; a quarter of the pixels is most of the time a teacher waits for a bundle
/// (the renderer's fill and the encoder both scale with them).
pub fn preview_size((width, height): (u32, u32)) -> (u32, u32) {
    let half = |v: u32, least: u32| ((v / 2).max(least.min(v)) + 1) & !1;
    (half(width, 320), half(height, 180))
}

/// Writes the side-by-side picture (the gesture's peak frame, human and NAO) and, when
/// `video` is asked for and ffmpeg is installed, the preview video with the bundle's speech
/// mixed in (when it has one), into the bundle folder `out`.
pub fn write_media(
    renderer: &mut Renderer,
    (clip, result): (&Clip, &Retargeted),
    nao: &Nao,
    out: &Path,
    size: (u32, u32),
    video: bool,
) -> Result<Media> {
    let started = Instant::now();
    let frame = peak_frame(result);
    let views = frame_views(clip, nao, result, frame, &renderer.nao_look());
    let image = renderer.render(&views, size.0, size.1)?;
    save_png(&image, &out.join(PICTURE_FILE))?;
    let picture = started.elapsed();
    let started = Instant::now();
    let speech = out.join(SPEECH_FILE);
    let preview = video
        && video::write_preview(
            renderer,
            clip,
            nao,
            result,
            speech.is_file().then_some(speech.as_path()),
            preview_size(size),
            &out.join(PREVIEW_FILE),
        )?
        .is_some();
    Ok(Media {
        frame,
        picture,
        video: started.elapsed(),
        preview,
    })
}

#[cfg(test)]
mod tests {
    use super::preview_size;

    #[test]
    fn the_preview_is_half_the_picture_even_and_not_tiny() {
        assert_eq!(preview_size((960, 540)), (480, 270));
        assert_eq!(preview_size((1920, 1080)), (960, 540));
        assert_eq!(preview_size((1001, 501)), (500, 250));
        assert_eq!(
            preview_size((480, 270)),
            (320, 180),
            "never below 320 x 180"
        );
        assert_eq!(
            preview_size((301, 99)),
            (302, 100),
            "a small picture keeps its size, made even"
        );
    }
}
