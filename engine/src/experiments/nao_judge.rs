//! The second judge of a generated gesture: the act recognised on the NAO joint angles that
//! the retargeting and its safety layer deliver. A learner sees the robot, not the 99 gesture
//! columns, so an act that the gesture-space recogniser reads but the robot cannot show does
//! not count here.

use crate::diffusion::{DiffusionError, RapidMotion};
use crate::metrics::{ActRecogniser, window_features};
use crate::motion::detect_family;
use crate::reasoning::ACTS;
use crate::robot::{Nao, RetargetConfig, Retargeter};

/// Columns of a NAO angle row (both arms, head, hands).
const NAO_COLUMNS: usize = 14;

/// A recogniser of acts on retargeted NAO angles, with the retargeter it reads them through.
pub(crate) struct NaoJudge {
    retargeter: Retargeter,
    recogniser: ActRecogniser,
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
            .ok_or_else(|| DiffusionError::Input("no windows to fit the NAO judge on".into()))?;
        let clip = model.to_clip(first)?;
        let robot = |e: crate::robot::RobotError| DiffusionError::Input(format!("NAO judge: {e}"));
        let roles = detect_family(clip.skeleton())
            .map_err(|e| DiffusionError::Input(format!("NAO judge: {e}")))?;
        let config = RetargetConfig::from_toml(
            crate::robot::retarget::DEFAULT_CONFIG_TOML,
            "assets/config/retarget.toml",
        )
        .map_err(robot)?;
        let nao = Nao::embedded().map_err(robot)?;
        let retargeter = Retargeter::new(nao, clip.skeleton(), roles, config).map_err(robot)?;
        let mut judge = NaoJudge {
            retargeter,
            recogniser: ActRecogniser::fit(&[], &[], ACTS),
        };
        let features = windows
            .iter()
            .map(|w| judge.features(model, w))
            .collect::<Result<Vec<_>, _>>()?;
        judge.recogniser = ActRecogniser::fit(&features, labels, ACTS);
        Ok(judge)
    }

    /// The window features of a gesture's delivered NAO angles.
    fn features(&self, model: &RapidMotion, rows: &[f32]) -> Result<Vec<f64>, DiffusionError> {
        let clip = model.to_clip(rows)?;
        let delivered = self
            .retargeter
            .retarget(&clip)
            .map_err(|e| DiffusionError::Input(format!("NAO judge: {e}")))?;
        let angles: Vec<f32> = delivered
            .trajectory
            .angles()
            .iter()
            .flat_map(|row| row.iter().map(|&a| a as f32))
            .collect();
        Ok(window_features(&angles, NAO_COLUMNS))
    }

    /// The act the judge reads in a gesture (normalised rows).
    pub(crate) fn predict(
        &self,
        model: &RapidMotion,
        rows: &[f32],
    ) -> Result<usize, DiffusionError> {
        Ok(self.recogniser.predict(&self.features(model, rows)?))
    }
}
