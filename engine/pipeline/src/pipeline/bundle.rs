//! The export bundle: one folder holding a run's files, written one way whoever writes them
//! (`rgvlmd demo`, `rgvlmd lesson render`, the studio's export, `rgvlmd play --save`). Each file is written only when
//! its part is given, atomically, and with the same bytes as the module writer of its kind
//! (`speech::write_wav`, `motion::write_bvh_file`, `robot::export_file`); the plan is pretty
//! JSON. Pictures and delivery logs stay with the callers that make them.

use std::path::{Path, PathBuf};

use engine_core::motion::{Clip, write_bvh};
use engine_core::speech::{Audio, wav_bytes};
use engine_perception::reasoning::Plan;
use engine_robot::robot::{ExportFormat, Nao, NaoTrajectory, RobotError, export_text};

/// The plan's file: pretty JSON of [`Plan`].
pub const PLAN_FILE: &str = "plan.json";
/// The speech's file: 16-bit PCM WAV.
pub const SPEECH_FILE: &str = "speech.wav";
/// The gesture's file: BVH on the clip's skeleton.
pub const GESTURE_FILE: &str = "gesture.bvh";

/// The NAO exports every bundle holds: NAOqi `angleInterpolation` and Bezier JSON, and a qi
/// script.
pub const BUNDLE_FORMATS: [ExportFormat; 3] = [
    ExportFormat::Naoqi,
    ExportFormat::Bezier,
    ExportFormat::Python,
];

/// The file name of a NAO export in a bundle.
pub fn nao_file(format: ExportFormat) -> &'static str {
    match format {
        ExportFormat::Naoqi => "nao.json",
        ExportFormat::Bezier => "nao_bezier.json",
        ExportFormat::Python => "nao.py",
        ExportFormat::Csv => "nao.csv",
    }
}

/// The robot part of a bundle: the trajectory, the robot whose limits it is checked against
/// before it is exported, and the exports wanted (one file each, in this order).
#[derive(Debug, Clone, Copy)]
pub struct RobotParts<'a> {
    /// The robot (its limits refuse an unsafe trajectory).
    pub nao: &'a Nao,
    /// The NAO trajectory to export.
    pub trajectory: &'a NaoTrajectory,
    /// The exports to write.
    pub formats: &'a [ExportFormat],
}

/// What a bundle holds; every part is optional, so a caller that has its results at
/// different times (a delivery has the plan and speech before the motion) writes them in
/// several calls to the same folder.
#[derive(Debug, Clone, Copy, Default)]
pub struct BundleParts<'a> {
    /// The plan, as `plan.json`.
    pub plan: Option<&'a Plan>,
    /// The speech, as `speech.wav`.
    pub audio: Option<&'a Audio>,
    /// The gesture, as `gesture.bvh`.
    pub clip: Option<&'a Clip>,
    /// The NAO exports.
    pub robot: Option<RobotParts<'a>>,
    /// Also a Choregraphe project of the robot part (with the speech, when given) in
    /// `choregraphe/` (see [`engine_robot::robot::choregraphe`]).
    pub choregraphe: bool,
}

/// The folder of the Choregraphe project inside a bundle.
pub const CHOREGRAPHE_DIR: &str = "choregraphe";

/// A bundle that could not be written, with the file (or folder) it failed on.
#[derive(Debug, thiserror::Error)]
pub enum BundleError {
    /// The folder could not be created.
    #[error("cannot create {}: {source}", dir.display())]
    Folder {
        /// The folder.
        dir: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file could not be made or written.
    #[error("{}: {source}", file.display())]
    File {
        /// The file.
        file: PathBuf,
        /// Why.
        source: BundleFileError,
    },
    /// A session asked to write its results had none up to date.
    #[error("nothing to write: the session has no up-to-date results (run it first)")]
    NoResults,
}

/// Why one file of a bundle could not be made or written.
#[derive(Debug, thiserror::Error)]
pub enum BundleFileError {
    /// The plan could not be serialised.
    #[error("cannot write the plan as JSON: {0}")]
    Plan(#[source] serde_json::Error),
    /// The speech could not be encoded.
    #[error("cannot encode the speech as WAV: {0}")]
    Speech(#[source] hound::Error),
    /// The robot refused the trajectory (a limit it breaks).
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The file could not be written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Writes the given parts into `dir` (created if missing) and returns the files written, in
/// the order plan.json, speech.wav, gesture.bvh, then the NAO exports in `robot.formats`
/// order (`nao.json`, `nao_bezier.json`, `nao.py`, `nao.csv`, see [`nao_file`]), then, when
/// asked, the Choregraphe project's files under `choregraphe/`.
///
/// Every file's bytes are made before the first is written, so a part that cannot be encoded
/// (a trajectory beyond the robot's limits) leaves the folder as it was; each file is then
/// written atomically. The bytes are those of `serde_json::to_string_pretty` of the plan,
/// [`engine_core::speech::write_wav`], [`engine_core::motion::write_bvh_file`] and
/// [`engine_robot::robot::export_file`].
///
/// Callers:
/// - `rgvlmd demo`: the outcome's plan, speech audio, clip, and its trajectory on the
///   session's robot as `[Naoqi, Python]` (its picture and report it writes itself);
/// - the studio's export: the clip on screen and its trajectory on the session's robot as
///   `[Naoqi, Bezier, Python]` and a Choregraphe project, with the plan and audio of a
///   generated clip (the screenshot and the preview video stay in the studio);
/// - `rgvlmd play --save`: the plan and the audio once prepared (before the motion), then,
///   in a second call, the whole delivered trajectory as `[Naoqi]` (`windows.json` stays in
///   `play`).
pub fn write_bundle(dir: &Path, parts: &BundleParts<'_>) -> Result<Vec<PathBuf>, BundleError> {
    let files = encode(dir, parts)?;
    std::fs::create_dir_all(dir).map_err(|source| BundleError::Folder {
        dir: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::with_capacity(files.len());
    for (file, bytes) in files {
        if let Some(parent) = file.parent().filter(|p| *p != dir) {
            std::fs::create_dir_all(parent).map_err(|source| BundleError::Folder {
                dir: parent.to_path_buf(),
                source,
            })?;
        }
        engine_core::io::write_atomic(&file, &bytes).map_err(|e| BundleError::File {
            file: file.clone(),
            source: e.into(),
        })?;
        written.push(file);
    }
    Ok(written)
}

/// Every file of the bundle with its bytes, in writing order.
fn encode(dir: &Path, parts: &BundleParts<'_>) -> Result<Vec<(PathBuf, Vec<u8>)>, BundleError> {
    let failed = |name: &str| {
        let file = dir.join(name);
        move |source: BundleFileError| BundleError::File { file, source }
    };
    let mut files = Vec::new();
    if let Some(plan) = parts.plan {
        let text = serde_json::to_string_pretty(plan)
            .map_err(|e| failed(PLAN_FILE)(BundleFileError::Plan(e)))?;
        files.push((dir.join(PLAN_FILE), text.into_bytes()));
    }
    let mut speech = None;
    if let Some(audio) = parts.audio {
        let bytes =
            wav_bytes(audio).map_err(|e| failed(SPEECH_FILE)(BundleFileError::Speech(e)))?;
        speech = Some(bytes.clone());
        files.push((dir.join(SPEECH_FILE), bytes));
    }
    if let Some(clip) = parts.clip {
        files.push((dir.join(GESTURE_FILE), write_bvh(clip).into_bytes()));
    }
    if let Some(robot) = parts.robot {
        for &format in robot.formats {
            let name = nao_file(format);
            let text = export_text(robot.nao, robot.trajectory, format)
                .map_err(|e| failed(name)(e.into()))?;
            files.push((dir.join(name), text.into_bytes()));
        }
        if parts.choregraphe {
            let project = dir.join(CHOREGRAPHE_DIR);
            let made = engine_robot::robot::choregraphe::project_files(
                "gesture",
                robot.nao,
                robot.trajectory,
                speech.as_deref(),
            )
            .map_err(|e| failed(CHOREGRAPHE_DIR)(e.into()))?;
            files.extend(
                made.into_iter()
                    .map(|(path, bytes)| (project.join(path), bytes)),
            );
        }
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine_core::speech::Audio;

    #[test]
    fn a_part_that_cannot_be_encoded_leaves_the_folder_as_it_was() {
        let nao = Nao::embedded().unwrap();
        // A key far beyond every joint's range, a second after a neutral one.
        let trajectory =
            NaoTrajectory::new(vec![0.5, 1.0], vec![[0.0; 14], [9.0; 14]], 0.6).unwrap();
        let audio = Audio {
            sample_rate: 16_000,
            samples: vec![0.0, 0.5, -0.5],
        };
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("bundle");
        let parts = BundleParts {
            audio: Some(&audio),
            robot: Some(RobotParts {
                nao: &nao,
                trajectory: &trajectory,
                formats: &[ExportFormat::Naoqi],
            }),
            ..BundleParts::default()
        };
        let e = write_bundle(&dir, &parts).unwrap_err();
        assert!(e.to_string().contains("nao.json"), "{e}");
        assert!(!dir.exists(), "nothing is written, not even the folder");
        let speech_only = BundleParts {
            audio: Some(&audio),
            ..BundleParts::default()
        };
        let written = write_bundle(&dir, &speech_only).unwrap();
        assert_eq!(written, [dir.join(SPEECH_FILE)]);
        assert_eq!(
            std::fs::read(dir.join(SPEECH_FILE)).unwrap(),
            wav_bytes(&audio).unwrap()
        );
    }
}
