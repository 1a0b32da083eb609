//! The robot: NAO's model from URDF, kinematics, retargeting of human clips, the safety layer
//! (joint, velocity, head-coupling and self-collision limits) and the exports NAOqi executes (paper 4.1).

pub mod choregraphe;
pub mod collision;
pub mod export;
pub mod limits;
pub mod model;
pub mod nao;
pub mod retarget;
pub mod trajectory;

pub use collision::{BodyPart, CollisionModel, Contact, DEFAULT_CLEARANCE};
pub use export::{
    AngleInterpolation, ExportFormat, angle_interpolation, ensure_safe_for, export_file,
    export_text, parse_export,
};
pub use limits::{
    LimitEnforcer, LimitEvent, LimitKind, LimitReport, Violation, check_continuation,
    check_trajectory, enforce_limits, lead_in,
};
pub use model::{JointKind, JointLimits, RobotModel, Shape, Transform};
pub use nao::{NAO_URDF, Nao, UPPER_BODY, head_pitch_range};
pub use retarget::{RetargetConfig, Retargeted, Retargeter};
pub use trajectory::NaoTrajectory;

/// Everything that can go wrong in the robot module.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A URDF that does not parse or describes no valid tree.
    #[error("{file}: {message}")]
    Urdf {
        /// The URDF file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A robot that lacks joints retargeting needs.
    #[error("robot `{robot}` lacks the joints {missing}")]
    MissingJoints {
        /// The robot's name.
        robot: String,
        /// The missing joint names.
        missing: String,
    },
    /// A skeleton whose rest pose cannot be calibrated.
    #[error("cannot calibrate the skeleton: {0}")]
    Calibration(String),
    /// Bad retargeting settings.
    #[error("retarget config: {0}")]
    Config(String),
    /// A trajectory with bad times or values.
    #[error("invalid trajectory: {0}")]
    Trajectory(String),
    /// A trajectory that would break a safety limit (never exported).
    #[error("refused unsafe trajectory: {0}")]
    Unsafe(String),
    /// The skeleton's family could not be mapped.
    #[error(transparent)]
    Motion(#[from] engine_core::motion::MotionError),
}
