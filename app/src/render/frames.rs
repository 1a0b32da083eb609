//! A clip's frames as pictures, for `rgvlmd render`, `rgvlmd demo`, the studio and the
//! golden tests: the retargeting shown beside the clip, the side-by-side views of a frame,
//! picture sizes and PNG files.

use std::path::Path;

use anyhow::{Context, Result, bail};
use engine::motion::{self, Clip};
use engine::robot::{Nao, RetargetConfig, Retargeted, Retargeter};

use super::nao_look::NaoLook;
use super::{View, scene};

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
/// the links the safety layer changed highlighted, NAO drawn in `look`.
pub fn frame_views(
    clip: &Clip,
    nao: &Nao,
    result: &Retargeted,
    frame: usize,
    look: &NaoLook,
) -> Vec<View> {
    scene::side_by_side(
        clip,
        frame,
        nao,
        &result.trajectory.angles()[frame],
        &warned_at(result, frame),
        look,
    )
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
