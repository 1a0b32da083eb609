//! The gesture representation a motion model learns and generates: the 16 upper-body joints
//! (no fingers or legs, which NAO cannot show) as local 6D rotations plus the root position
//! relative to the first frame, one row per frame; the encoding of a clip into such rows and
//! the decoding of rows back into a clip; and [`Representation`], the description of a packed
//! corpus's arrays that a model keeps beside its weights.

use super::MotionError;
use super::fk::local_transform;
use super::rotation::{
    EulerOrder, nearest_equivalent_euler, quat_from_6d, quat_to_6d, quat_to_euler,
};
use super::{Clip, Skeleton};
use serde::{Deserialize, Serialize};

/// The upper-body joints a gesture is made of, parents before children (BEAT names).
pub const GESTURE_JOINTS: [&str; 16] = [
    "Hips",
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Neck1",
    "Head",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
];

/// Columns of a gesture row over `joints` joints: 6 per joint (the first two columns of its
/// local rotation matrix), then 3 for the root position.
pub fn gesture_columns(joints: usize) -> usize {
    joints * 6 + 3
}

/// What the gesture arrays hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Representation {
    /// Frames per second.
    pub fps: f64,
    /// Joints, in column order: 6 columns each (the first two columns of the local rotation
    /// matrix), then 3 root-position columns.
    pub joints: Vec<String>,
    /// Rotation encoding.
    pub rotation: String,
    /// Root motion encoding.
    pub root: String,
    /// Columns of `audio`, by block.
    pub audio: Vec<(String, usize)>,
    /// Columns of `text`, by block.
    pub text: Vec<(String, usize)>,
    /// Act order of `act_clip` and `act_frames`.
    pub acts: Vec<String>,
    /// Samples per second the audio columns were computed at: speech at another rate is
    /// resampled to it first. Files written before it was recorded were all at espeak-ng's
    /// 22,050 Hz.
    #[serde(default = "espeak_rate")]
    pub speech_rate: u32,
}

fn espeak_rate() -> u32 {
    crate::speech::FEATURE_RATE
}

impl Representation {
    /// Gesture columns.
    pub fn gesture_dim(&self) -> usize {
        gesture_columns(self.joints.len())
    }
    /// Audio columns.
    pub fn audio_dim(&self) -> usize {
        self.audio.iter().map(|b| b.1).sum()
    }
    /// Text columns.
    pub fn text_dim(&self) -> usize {
        self.text.iter().map(|b| b.1).sum()
    }
}

/// Indices of the gesture joints in a skeleton; an error names the first one missing.
pub fn gesture_joint_indices(skeleton: &Skeleton) -> Result<Vec<usize>, MotionError> {
    GESTURE_JOINTS
        .iter()
        .map(|n| {
            skeleton
                .find(n)
                .ok_or_else(|| MotionError::MissingGestureJoint(n.to_string()))
        })
        .collect()
}

/// The gesture rows of a clip: local 6D rotations of the gesture joints and the root position
/// relative to the first frame.
pub fn encode_gesture(clip: &Clip, joints: &[usize]) -> Vec<f32> {
    let skeleton = clip.skeleton();
    let root = joints.first().copied().unwrap_or(0);
    let origin = clip
        .frame(0)
        .map(|f| local_transform(skeleton, root, f).0)
        .unwrap_or_default();
    let mut out = Vec::with_capacity(clip.frame_count() * gesture_columns(joints.len()));
    for frame in clip.frames() {
        for &j in joints {
            let (_, q) = local_transform(skeleton, j, frame);
            out.extend(quat_to_6d(q).map(|v| v as f32));
        }
        let (p, _) = local_transform(skeleton, root, frame);
        out.extend((p - origin).to_array().map(|v| v as f32));
    }
    out
}

/// The inverse of [`encode_gesture`]: a clip on `skeleton` whose gesture joints take the
/// rotations of `rows` (`frames x (joints x 6 + 3)`, unnormalised) and whose root moves by the
/// last three columns; every other joint keeps its rest pose.
pub fn decode_gesture(
    skeleton: &Skeleton,
    joints: &[usize],
    rows: &[f32],
    frame_time: f64,
) -> Result<Clip, MotionError> {
    decode_gesture_after(skeleton, joints, rows, frame_time, None)
}

/// [`decode_gesture`] of frames that continue `previous` (the last decoded BVH frame, channel
/// values): Euler angles stay on the branch nearest the previous frame's, so decoding a motion
/// piece by piece gives the same clip as decoding it whole.
pub fn decode_gesture_after(
    skeleton: &Skeleton,
    joints: &[usize],
    rows: &[f32],
    frame_time: f64,
    previous: Option<&[f64]>,
) -> Result<Clip, MotionError> {
    let dm = gesture_columns(joints.len());
    if rows.is_empty() || !rows.len().is_multiple_of(dm) {
        return Err(MotionError::Gesture {
            what: "generated motion".into(),
            message: format!("{} values are not whole frames of {dm} columns", rows.len()),
        });
    }
    let rotation_channels = joints
        .iter()
        .map(|&j| RotationChannels::of(skeleton, j))
        .collect::<Result<Vec<_>, _>>()?;
    let rest = skeleton.rest_frame();
    let root = joints.first().copied().unwrap_or(0);
    let origin = local_transform(skeleton, root, &rest).0;
    let mut values: Vec<f64> = Vec::with_capacity(rows.len() / dm * rest.len());
    let mut previous: Option<Vec<f64>> = previous.map(<[f64]>::to_vec);
    for row in rows.chunks(dm) {
        let mut frame = rest.clone();
        for (g, channels) in rotation_channels.iter().enumerate() {
            let v: [f64; 6] = std::array::from_fn(|k| row[g * 6 + k] as f64);
            channels.set(&mut frame, quat_from_6d(v), previous.as_deref());
        }
        let delta = glam::DVec3::new(row[dm - 3] as f64, row[dm - 2] as f64, row[dm - 1] as f64);
        let root_joint = &skeleton.joints()[root];
        let start = skeleton.channel_start(root);
        for (k, c) in root_joint.channels.iter().enumerate() {
            if !c.is_rotation() {
                frame[start + k] = origin[c.axis()] + delta[c.axis()];
            }
        }
        values.extend_from_slice(&frame);
        previous = Some(frame);
    }
    Clip::new(skeleton.clone(), frame_time, values)
}

/// Where a joint's three rotation channels sit in a BVH frame, and their Euler order.
struct RotationChannels {
    /// Frame index of each rotation channel, in channel order.
    slots: [usize; 3],
    /// The order the channels apply their rotations in.
    order: EulerOrder,
}

impl RotationChannels {
    /// The rotation channels of joint `j`; an error unless it has exactly three, on distinct
    /// axes.
    fn of(skeleton: &Skeleton, j: usize) -> Result<RotationChannels, MotionError> {
        let joint = &skeleton.joints()[j];
        let start = skeleton.channel_start(j);
        let rotations: Vec<usize> = (0..joint.channels.len())
            .filter(|&k| joint.channels[k].is_rotation())
            .collect();
        if rotations.len() != 3 {
            return Err(MotionError::Gesture {
                what: "skeleton".into(),
                message: format!(
                    "joint {} has {} rotation channels, decoding needs 3",
                    joint.name,
                    rotations.len()
                ),
            });
        }
        let order = EulerOrder::from_channels([0, 1, 2].map(|k| joint.channels[rotations[k]]))
            .ok_or_else(|| MotionError::Gesture {
                what: "skeleton".into(),
                message: format!("joint {} has repeated rotation axes", joint.name),
            })?;
        Ok(RotationChannels {
            slots: [0, 1, 2].map(|k| start + rotations[k]),
            order,
        })
    }

    /// Writes rotation `q` into `frame` as Euler angles in degrees, on the branch nearest the
    /// `previous` frame's angles when there is one.
    fn set(&self, frame: &mut [f64], q: glam::DQuat, previous: Option<&[f64]>) {
        let mut angles = quat_to_euler(self.order, q);
        if let Some(prev) = previous {
            let reference = self.slots.map(|slot| prev[slot].to_radians());
            angles = nearest_equivalent_euler(self.order, angles, reference);
        }
        for (slot, angle) in self.slots.iter().zip(angles) {
            frame[*slot] = angle.to_degrees();
        }
    }
}
