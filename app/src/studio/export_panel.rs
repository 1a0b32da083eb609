//! Export of the motion on screen: the export bundle (the BVH, the NAO files within the
//! session's robot's limits, the Choregraphe project and, for a generated clip, its plan and
//! speech), its pictures and a screenshot of the view.

use std::path::{Path, PathBuf};

use engine::motion::Clip;
use engine::pipeline::bundle::{BUNDLE_FORMATS, BundleParts, RobotParts, write_bundle};
use engine::robot::{Nao, NaoTrajectory};

use super::state::State;
use crate::render::Renderer;
use crate::render::media::{PICTURE_FILE, PREVIEW_FILE, write_media};

/// Draws the export row: a folder and the button.
pub fn export_ui(state: &mut State, renderer: Option<&mut Renderer>, ui: &mut egui::Ui) {
    ui.horizontal(|ui| {
        let label = ui.label("export to");
        ui.add(egui::TextEdit::singleline(&mut state.export_dir).desired_width(120.0))
            .labelled_by(label.id);
        if ui.button("Export").clicked() {
            let dir = PathBuf::from(state.export_dir.trim());
            // With a renderer, the preview is missing from a successful export only when
            // ffmpeg is not installed (video::write_preview has checked).
            let renders = renderer.is_some();
            match export(state, renderer, &dir) {
                Ok(files) => {
                    let no_video = renders && !files.iter().any(|f| f.ends_with("preview.mp4"));
                    state.export_status = Some(format!(
                        "exported {} files to {}{}",
                        files.len(),
                        dir.display(),
                        if no_video {
                            " (no preview.mp4: ffmpeg not found)"
                        } else {
                            ""
                        }
                    ));
                }
                Err(e) => state.message = Some(e),
            }
        }
    });
    if ui
        .button("Save session (.rrd)")
        .on_hover_text("the A/B pair and the trace as a rerun recording, in the export folder")
        .clicked()
    {
        let path = PathBuf::from(state.export_dir.trim()).join("session.rrd");
        let saved = std::fs::create_dir_all(PathBuf::from(state.export_dir.trim()))
            .map_err(|e| e.to_string())
            .and_then(|()| state.record_session(&path));
        state.export_status = Some(match saved {
            Ok(()) => format!("recorded {}", path.display()),
            Err(e) => format!("not recorded: {e}"),
        });
    }
    if let Some(status) = &state.export_status {
        ui.small(status);
    }
}

/// Writes the motion on screen as the export bundle (the BVH, the NAO exports and the
/// Choregraphe project, with the plan and speech of a generated clip) and, with a renderer,
/// the bundle's pictures (the side-by-side picture at the gesture's peak, a preview video with
/// the speech) and a screenshot of the view as it is, into `dir`; returns the files written.
pub fn export(
    state: &mut State,
    renderer: Option<&mut Renderer>,
    dir: &Path,
) -> Result<Vec<PathBuf>, String> {
    let Some(l) = state.loaded.clone() else {
        return Err("nothing to export: open or generate a clip first".into());
    };
    let plan = match (&state.generated, l.generated) {
        (Some(g), true) => Some(g.plan.clone()),
        _ => None,
    };
    let parts = BundleParts {
        plan: plan.as_ref(),
        audio: l.speech.as_deref(),
        clip: Some(&l.clip),
        robot: Some(RobotParts {
            nao: state.nao(),
            trajectory: &l.result.trajectory,
            formats: &BUNDLE_FORMATS,
        }),
        choregraphe: true,
    };
    let mut written = write_bundle(dir, &parts).map_err(|e| format!("{e:#}"))?;
    let views = state.views();
    if let Some(renderer) = renderer {
        let image = renderer
            .render(&views, 1280, 720)
            .map_err(|e| e.to_string())?;
        let path = dir.join("screenshot.png");
        crate::render::frames::save_png(&image, &path).map_err(|e| format!("{e:#}"))?;
        written.push(path);
        let media = write_media(
            renderer,
            (&l.clip, &l.result),
            state.nao(),
            dir,
            (960, 540),
            true,
        )
        .map_err(|e| format!("{e:#}"))?;
        written.push(dir.join(PICTURE_FILE));
        if media.preview {
            written.push(dir.join(PREVIEW_FILE));
        }
    }
    Ok(written)
}

/// Writes a clip as BVH and its NAO trajectory as NAOqi, Bezier and qi-script files into `dir`;
/// returns the files written.
pub(super) fn write_motion(
    dir: &Path,
    clip: &Clip,
    nao: &Nao,
    trajectory: &NaoTrajectory,
) -> Result<Vec<PathBuf>, String> {
    let parts = BundleParts {
        clip: Some(clip),
        robot: Some(RobotParts {
            nao,
            trajectory,
            formats: &BUNDLE_FORMATS,
        }),
        ..BundleParts::default()
    };
    write_bundle(dir, &parts).map_err(|e| format!("{e:#}"))
}
