//! Forward kinematics: world positions and orientations of every joint, in file units.
//!
//! A joint's local transform is its offset (each axis replaced by a position channel where the
//! joint has one) and the product of its rotation channels in listed order. The world transform
//! is the parent's world transform times the local one.

use glam::{DQuat, DVec3};

use super::rotation::axis_rotation;
use super::skeleton::{Channel, Clip, Skeleton};

/// World positions and orientations of every joint in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// World position of each joint, in file units.
    pub positions: Vec<DVec3>,
    /// World orientation of each joint (`world_from_joint`).
    pub orientations: Vec<DQuat>,
}

impl Pose {
    /// World position of a joint's `End Site`, if it has one.
    pub fn end_site(&self, skeleton: &Skeleton, joint: usize) -> Option<DVec3> {
        let offset = skeleton.joints()[joint].end_site?;
        Some(self.positions[joint] + self.orientations[joint] * offset)
    }
}

/// The local translation and rotation of one joint for one frame's channel values.
pub fn local_transform(skeleton: &Skeleton, joint: usize, frame: &[f64]) -> (DVec3, DQuat) {
    let j = &skeleton.joints()[joint];
    let start = skeleton.channel_start(joint);
    let mut translation = j.offset;
    let mut rotation = DQuat::IDENTITY;
    for (k, &channel) in j.channels.iter().enumerate() {
        let value = frame[start + k];
        match channel {
            Channel::Xposition | Channel::Yposition | Channel::Zposition => {
                translation[channel.axis()] = value;
            }
            _ => rotation *= axis_rotation(channel.axis(), value.to_radians()),
        }
    }
    (translation, rotation)
}

/// Forward kinematics of one frame into caller-provided buffers (one entry per joint), so that
/// whole clips run without allocating per frame.
pub fn forward_kinematics_into(
    skeleton: &Skeleton,
    frame: &[f64],
    positions: &mut [DVec3],
    orientations: &mut [DQuat],
) {
    for (i, joint) in skeleton.joints().iter().enumerate() {
        let (t, r) = local_transform(skeleton, i, frame);
        match joint.parent {
            Some(p) => {
                let parent_rotation = orientations[p];
                positions[i] = positions[p] + parent_rotation * t;
                orientations[i] = (parent_rotation * r).normalize();
            }
            None => {
                positions[i] = t;
                orientations[i] = r;
            }
        }
    }
}

/// Forward kinematics of one frame.
pub fn forward_kinematics(skeleton: &Skeleton, frame: &[f64]) -> Pose {
    let n = skeleton.len();
    let mut pose = Pose {
        positions: vec![DVec3::ZERO; n],
        orientations: vec![DQuat::IDENTITY; n],
    };
    forward_kinematics_into(skeleton, frame, &mut pose.positions, &mut pose.orientations);
    pose
}

/// World joint positions of every frame of a clip, frame after frame (`frames * joints`).
pub fn clip_positions(clip: &Clip) -> Vec<DVec3> {
    let skeleton = clip.skeleton();
    let n = skeleton.len();
    let mut positions = vec![DVec3::ZERO; n * clip.frame_count()];
    let mut orientations = vec![DQuat::IDENTITY; n];
    for (frame, out) in clip.frames().zip(positions.chunks_exact_mut(n)) {
        forward_kinematics_into(skeleton, frame, out, &mut orientations);
    }
    positions
}

/// Forward kinematics of every frame of a clip.
pub fn clip_poses(clip: &Clip) -> Vec<Pose> {
    clip.frames()
        .map(|frame| forward_kinematics(clip.skeleton(), frame))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::Joint;

    fn arm() -> Skeleton {
        Skeleton::new(vec![
            Joint {
                name: "root".into(),
                parent: None,
                offset: DVec3::new(1.0, 2.0, 3.0),
                channels: vec![
                    Channel::Xposition,
                    Channel::Yposition,
                    Channel::Zposition,
                    Channel::Zrotation,
                    Channel::Xrotation,
                    Channel::Yrotation,
                ],
                end_site: None,
            },
            Joint {
                name: "elbow".into(),
                parent: Some(0),
                offset: DVec3::new(10.0, 0.0, 0.0),
                channels: vec![Channel::Zrotation],
                end_site: Some(DVec3::new(5.0, 0.0, 0.0)),
            },
        ])
        .unwrap()
    }

    #[test]
    fn position_channels_replace_the_offset_and_rotations_compose() {
        let s = arm();
        // Root at (0, 0, 0) turned 90 degrees about Z; elbow bent another 90 degrees about Z.
        let pose = forward_kinematics(&s, &[0.0, 0.0, 0.0, 90.0, 0.0, 0.0, 90.0]);
        assert!(pose.positions[0].length() < 1e-12);
        assert!((pose.positions[1] - DVec3::new(0.0, 10.0, 0.0)).length() < 1e-9);
        let tip = pose.end_site(&s, 1).unwrap();
        assert!((tip - DVec3::new(-5.0, 10.0, 0.0)).length() < 1e-9);
    }

    #[test]
    fn clip_positions_match_per_frame_kinematics() {
        let s = arm();
        let values = vec![
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, //
            1.0, 2.0, 3.0, 10.0, 20.0, 30.0, -45.0,
        ];
        let clip = Clip::new(s.clone(), 1.0 / 30.0, values).unwrap();
        let flat = clip_positions(&clip);
        let poses = clip_poses(&clip);
        assert_eq!(flat.len(), 4);
        assert_eq!(&flat[2..4], &poses[1].positions[..]);
        assert_eq!(poses[0].positions[1], DVec3::new(10.0, 0.0, 0.0));
    }
}
