//! `NaoTrajectory`: timed keys of NAO's 14 upper-body joints. The limits check it and the
//! exports (`export`) write it.

use super::RobotError;
use super::nao::UPPER_BODY;

/// Timed keys of the upper-body joints; times in seconds from the start of the call, strictly
/// increasing and positive, as NAOqi requires.
#[derive(Debug, Clone, PartialEq)]
pub struct NaoTrajectory {
    pub(super) times: Vec<f64>,
    pub(super) angles: Vec<[f64; 14]>,
    speed_fraction: f64,
}

impl NaoTrajectory {
    /// Builds a trajectory, refusing non-increasing or non-positive times and non-finite angles.
    pub fn new(
        times: Vec<f64>,
        angles: Vec<[f64; 14]>,
        speed_fraction: f64,
    ) -> Result<NaoTrajectory, RobotError> {
        if times.len() != angles.len() {
            return Err(RobotError::Trajectory(format!(
                "{} times for {} keys",
                times.len(),
                angles.len()
            )));
        }
        if times.is_empty() {
            return Err(RobotError::Trajectory("the trajectory has no keys".into()));
        }
        for (k, &t) in times.iter().enumerate() {
            let previous = if k == 0 { 0.0 } else { times[k - 1] };
            if !(t.is_finite() && t > previous) {
                return Err(RobotError::Trajectory(format!(
                    "key {k}: time {t} must be finite and after {previous} (times strictly increase from 0)"
                )));
            }
        }
        if let Some((k, j)) = angles
            .iter()
            .enumerate()
            .find_map(|(k, a)| a.iter().position(|v| !v.is_finite()).map(|j| (k, j)))
        {
            return Err(RobotError::Trajectory(format!(
                "key {k}: {} is not finite",
                UPPER_BODY[j]
            )));
        }
        Ok(NaoTrajectory {
            times,
            angles,
            speed_fraction,
        })
    }

    /// Key times, seconds.
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Key angles, one row of 14 per key in [`UPPER_BODY`] order.
    pub fn angles(&self) -> &[[f64; 14]] {
        &self.angles
    }

    /// The fraction of the velocity limits it was made for.
    pub fn speed_fraction(&self) -> f64 {
        self.speed_fraction
    }

    /// Duration to the last key.
    pub fn duration(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }

    pub(super) fn column(&self, j: usize) -> Vec<f64> {
        self.angles.iter().map(|a| a[j]).collect()
    }
}
