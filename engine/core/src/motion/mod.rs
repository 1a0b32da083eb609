//! Motion core: skeletons, BVH reading and writing, forward kinematics, rotation
//! representations, resampling, skeleton families and the gesture representation models
//! learn (paper 3.4.2, 3.5).

pub mod beat;
pub mod bvh;
pub mod family;
pub mod fk;
pub mod gesture;
pub mod resample;
pub mod rotation;
pub mod skeleton;

pub use beat::{Proportions, beat_skeleton};
pub use bvh::{parse_bvh, read_bvh_file, write_bvh, write_bvh_file};
pub use family::{
    Family, Role, RoleMap, detect_family, roles_from_mapping, roles_from_mapping_file,
};
pub use fk::{Pose, clip_poses, clip_positions, forward_kinematics, forward_kinematics_into};
pub use gesture::{
    GESTURE_JOINTS, Representation, decode_gesture, decode_gesture_after, encode_gesture,
    gesture_joint_indices,
};
pub use resample::resample;
pub use skeleton::{Channel, Clip, Joint, Skeleton};

/// Everything that can go wrong in the motion core, with what the user needs to fix the input.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// Malformed BVH text.
    #[error("{file}: line {line}: {message}")]
    Parse {
        /// The file (or input) name.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A skeleton that breaks an invariant (duplicate names, bad parents, repeated channels).
    #[error("invalid skeleton: {0}")]
    InvalidSkeleton(String),
    /// A clip whose values do not fit its skeleton or frame time.
    #[error("invalid clip: {0}")]
    InvalidClip(String),
    /// No built-in family matches the skeleton.
    #[error(
        "the skeleton matches no known family (BEAT/ZEGGS, Mixamo, mocapbank); {report}. Supply a role mapping file (TOML, [roles] with one joint name per role)"
    )]
    UnknownFamily {
        /// Per family, the roles not found and the names looked for.
        report: String,
    },
    /// Gesture rows that are not whole frames, or a skeleton they cannot be decoded on.
    #[error("{what}: {message}")]
    Gesture {
        /// What holds the problem ("generated motion", "skeleton").
        what: String,
        /// What is wrong.
        message: String,
    },
    /// A skeleton without one of the gesture representation's joints (not BEAT-named).
    #[error("the skeleton has no {0} joint (not BEAT-named)")]
    MissingGestureJoint(String),
    /// A role mapping file that does not parse or names joints the skeleton lacks.
    #[error("{file}: {message}")]
    Mapping {
        /// The mapping file.
        file: String,
        /// What is wrong.
        message: String,
    },
}
