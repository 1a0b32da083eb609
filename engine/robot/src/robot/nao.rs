//! NAO specifics: the embedded URDF, the 14 upper-body gesture joints, the head yaw/pitch
//! coupling table and the hands' open fraction.

use super::RobotError;
use super::collision::{CollisionModel, Contact, MAX_CLEARANCE};
use super::model::{JointLimits, RobotModel};

/// The project's NAO H25 V5/V6 URDF, embedded so the engine works with no files beside it.
pub const NAO_URDF: &str = include_str!("../../../../assets/nao/nao.urdf");

/// The joints a co-speech gesture drives, in the order of every NAO trajectory.
pub const UPPER_BODY: [&str; 14] = [
    "HeadYaw",
    "HeadPitch",
    "LShoulderPitch",
    "LShoulderRoll",
    "LElbowYaw",
    "LElbowRoll",
    "LWristYaw",
    "LHand",
    "RShoulderPitch",
    "RShoulderRoll",
    "RElbowYaw",
    "RElbowRoll",
    "RWristYaw",
    "RHand",
];

/// Index of each upper-body joint within [`UPPER_BODY`].
pub mod idx {
    /// HeadYaw.
    pub const HEAD_YAW: usize = 0;
    /// HeadPitch.
    pub const HEAD_PITCH: usize = 1;
    /// First joint of the left arm (LShoulderPitch); the arm is 6 joints.
    pub const LEFT_ARM: usize = 2;
    /// First joint of the right arm (RShoulderPitch).
    pub const RIGHT_ARM: usize = 8;
    /// Offsets within an arm.
    pub const SHOULDER_PITCH: usize = 0;
    /// Shoulder roll.
    pub const SHOULDER_ROLL: usize = 1;
    /// Elbow yaw.
    pub const ELBOW_YAW: usize = 2;
    /// Elbow roll.
    pub const ELBOW_ROLL: usize = 3;
    /// Wrist yaw.
    pub const WRIST_YAW: usize = 4;
    /// Hand open fraction.
    pub const HAND: usize = 5;
}

/// The head coupling table (degrees): |HeadYaw| and the HeadPitch range allowed there, because
/// the head shell collides with the shoulders. NAOqi interpolates linearly between rows.
const HEAD_COUPLING_DEG: [(f64, f64, f64); 7] = [
    (0.0, -38.50, 29.51),
    (27.85, -38.50, 24.18),
    (43.32, -31.40, 21.20),
    (51.74, -27.50, 18.91),
    (62.45, -24.64, 17.19),
    (87.49, -18.91, 11.46),
    (119.52, -25.73, 18.91),
];

/// The |HeadYaw| values (radians) of the coupling table's rows: the corners of its range.
pub fn head_coupling_corners() -> impl Iterator<Item = f64> {
    HEAD_COUPLING_DEG.iter().map(|row| row.0.to_radians())
}

/// The HeadPitch range (radians) allowed at a HeadYaw (radians).
pub fn head_pitch_range(yaw: f64) -> (f64, f64) {
    let y = yaw.abs().to_degrees();
    let table = &HEAD_COUPLING_DEG;
    let (lo, hi) = if y >= table[table.len() - 1].0 {
        let last = table[table.len() - 1];
        (last.1, last.2)
    } else {
        let k = table.windows(2).position(|w| y < w[1].0).unwrap_or(0);
        let (a, b) = (table[k], table[k + 1]);
        let t = (y - a.0) / (b.0 - a.0);
        (a.1 + t * (b.1 - a.1), a.2 + t * (b.2 - a.2))
    };
    (lo.to_radians(), hi.to_radians())
}

/// NAO's kinematic model with the indices and limits of the upper-body joints.
#[derive(Debug, Clone)]
pub struct Nao {
    /// The full model.
    pub model: RobotModel,
    /// Index in `model.joints` of each [`UPPER_BODY`] joint.
    pub joints: [usize; 14],
    /// Limits of each [`UPPER_BODY`] joint (hands: open fraction 0..1).
    pub limits: [JointLimits; 14],
    /// The self-collision model and the clearance every posture keeps.
    pub collision: CollisionModel,
}

impl Nao {
    /// NAO from the embedded URDF.
    pub fn embedded() -> Result<Nao, RobotError> {
        Nao::from_model(RobotModel::from_urdf_str(
            NAO_URDF,
            "assets/nao/nao.urdf (embedded)",
        )?)
    }

    /// NAO from a URDF model that has every upper-body joint.
    pub fn from_model(model: RobotModel) -> Result<Nao, RobotError> {
        let found = model.require_joints(&UPPER_BODY)?;
        let mut joints = [0; 14];
        joints.copy_from_slice(&found);
        let limits = joints.map(|j| model.joints[j].limits);
        for (name, l) in UPPER_BODY.iter().zip(&limits) {
            if !(l.lower.is_finite() && l.upper.is_finite() && l.velocity.is_finite()) {
                return Err(RobotError::Urdf {
                    file: model.name.clone(),
                    message: format!("joint `{name}` needs finite position and velocity limits"),
                });
            }
        }
        let collision = CollisionModel::new(&model, &joints)?;
        Ok(Nao {
            model,
            joints,
            limits,
            collision,
        })
    }

    /// Keeps `clearance` metres between body parts from now on (at least 0, at most
    /// [`MAX_CLEARANCE`]); a value out of range is refused and the clearance stays as it was.
    pub fn set_clearance(&mut self, clearance: f64) -> Result<(), RobotError> {
        if !(clearance.is_finite() && (0.0..=MAX_CLEARANCE).contains(&clearance)) {
            return Err(RobotError::Config(format!(
                "clearance must be between 0 and {MAX_CLEARANCE} m, found {clearance}"
            )));
        }
        self.collision.clearance = clearance;
        Ok(())
    }

    /// The closest pair of body parts in an upper-body posture.
    pub fn contact(&self, posture: &[f64; 14]) -> Contact {
        self.collision.contact(posture)
    }

    /// True when the straight joint-space path from `from` to `to` keeps `clearance` metres
    /// between every checked pair of body parts ([`CollisionModel::path_clear`]).
    pub fn path_clear(&self, from: &[f64; 14], to: &[f64; 14], clearance: f64) -> bool {
        self.collision.path_clear(from, to, clearance)
    }

    /// The in-range posture near `posture` that keeps `target` metres of clearance with the
    /// least change of the arms' directions ([`CollisionModel::resolve`]).
    pub fn resolve_collision(&self, posture: &[f64; 14], target: f64) -> Option<[f64; 14]> {
        self.collision.resolve(&self.limits, posture, target)
    }

    /// Full joint vector of the model for one upper-body posture (other joints at zero).
    pub fn full_configuration(&self, upper: &[f64; 14]) -> Vec<f64> {
        let mut q = vec![0.0; self.model.joints.len()];
        for (k, &j) in self.joints.iter().enumerate() {
            q[j] = upper[k];
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coupling_table_interpolates_between_rows() {
        let (lo, hi) = head_pitch_range(0.0);
        assert!((lo.to_degrees() + 38.5).abs() < 1e-9 && (hi.to_degrees() - 29.51).abs() < 1e-9);
        let mid: f64 = (27.85 + 43.32) / 2.0;
        let (lo, hi) = head_pitch_range(-mid.to_radians());
        assert!((lo.to_degrees() - (-38.5 - 31.4) / 2.0).abs() < 1e-9);
        assert!((hi.to_degrees() - (24.18 + 21.2) / 2.0).abs() < 1e-9);
        let (lo, hi) = head_pitch_range(2.2);
        assert!((lo.to_degrees() + 25.73).abs() < 1e-9 && (hi.to_degrees() - 18.91).abs() < 1e-9);
    }

    #[test]
    fn embedded_nao_has_the_published_limits() {
        let nao = Nao::embedded().unwrap();
        let l = nao.limits[idx::LEFT_ARM + idx::ELBOW_ROLL];
        assert_eq!(
            (l.lower, l.upper, l.velocity),
            (-1.54462, -0.0349066, 7.19407)
        );
        assert_eq!(nao.limits[idx::RIGHT_ARM + idx::HAND].upper, 1.0);
        assert_eq!(
            nao.model
                .joints
                .iter()
                .filter(|j| j.kind != super::super::model::JointKind::Fixed)
                .count(),
            26
        );
    }
}
