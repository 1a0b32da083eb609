//! The second judge of a generated gesture: the act recognised on the NAO joint angles that
//! the retargeting and its safety layer deliver. A learner sees the robot, not the 99 gesture
//! columns, so an act that the gesture-space recogniser reads but the robot cannot show does
//! not count here.

use engine_core::motion::detect_family;
use engine_model::diffusion::{DiffusionError, RapidMotion};
use engine_model::metrics::{ActRecogniser, window_features};
use engine_perception::reasoning::ACTS;
use engine_robot::robot::{Nao, RetargetConfig, Retargeter};

/// Columns of a NAO angle row (both arms, head, hands).
const NAO_COLUMNS: usize = 14;

/// A recogniser of acts on retargeted NAO angles, with the retargeter it reads them through.
pub(crate) struct NaoJudge {
    retargeter: Retargeter,
    recogniser: ActRecogniser,
}

/// A failure of the judge's decoding or retargeting, as an evaluation reports it.
fn judge_error(e: impl std::fmt::Display) -> DiffusionError {
    DiffusionError::Input(format!("NAO judge: {e}"))
}

/// The window features of a gesture's delivered NAO angles (normalised rows decoded by
/// `model`, retargeted by `retargeter`).
fn delivered_features(
    retargeter: &Retargeter,
    model: &RapidMotion,
    rows: &[f32],
) -> Result<Vec<f64>, DiffusionError> {
    let clip = model.to_clip(rows)?;
    let delivered = retargeter.retarget(&clip).map_err(judge_error)?;
    let angles: Vec<f32> = delivered
        .trajectory
        .angles()
        .iter()
        .flat_map(|row| row.iter().map(|&a| a as f32))
        .collect();
    Ok(window_features(&angles, NAO_COLUMNS))
}

impl NaoJudge {
    /// Fits the judge on windows of normalised gesture rows (after their seed) and their
    /// acts, each decoded by `model` and retargeted to the embedded NAO with the shipped
    /// settings.
    pub(crate) fn fit(
        model: &RapidMotion,
        windows: &[Vec<f32>],
        labels: &[usize],
    ) -> Result<NaoJudge, DiffusionError> {
        let first = windows
            .first()
            .ok_or_else(|| judge_error("no windows to fit on"))?;
        let clip = model.to_clip(first)?;
        let roles = detect_family(clip.skeleton()).map_err(judge_error)?;
        let nao = Nao::embedded().map_err(judge_error)?;
        let retargeter = Retargeter::new(nao, clip.skeleton(), roles, RetargetConfig::default())
            .map_err(judge_error)?;
        let features = windows
            .iter()
            .map(|w| delivered_features(&retargeter, model, w))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(NaoJudge {
            recogniser: ActRecogniser::fit(&features, labels, ACTS),
            retargeter,
        })
    }

    /// The act the judge reads in a gesture (normalised rows).
    pub(crate) fn predict(
        &self,
        model: &RapidMotion,
        rows: &[f32],
    ) -> Result<usize, DiffusionError> {
        let features = delivered_features(&self.retargeter, model, rows)?;
        Ok(self.recogniser.predict(&features))
    }
}
