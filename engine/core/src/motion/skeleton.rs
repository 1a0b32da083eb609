//! Skeletons and clips: the in-memory form of a BVH hierarchy and its motion.

use glam::DVec3;

use super::MotionError;

/// One animated degree of freedom of a joint, as named in BVH `CHANNELS` lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X, in file units.
    Xposition,
    /// Translation along Y, in file units.
    Yposition,
    /// Translation along Z, in file units.
    Zposition,
    /// Rotation about X, in degrees in the file and radians in the engine.
    Xrotation,
    /// Rotation about Y.
    Yrotation,
    /// Rotation about Z.
    Zrotation,
}

impl Channel {
    /// All channels, in the order used for parsing.
    pub const ALL: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ];

    /// The BVH spelling of the channel.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Parses a BVH channel name (case-insensitive, as written by common exporters).
    pub fn parse(token: &str) -> Option<Channel> {
        Channel::ALL
            .into_iter()
            .find(|c| c.name().eq_ignore_ascii_case(token))
    }

    /// True for the three rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            Channel::Xrotation | Channel::Yrotation | Channel::Zrotation
        )
    }

    /// The axis index (0 = X, 1 = Y, 2 = Z) the channel acts along.
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }
}

/// One joint of a skeleton.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Unique name, as in the file.
    pub name: String,
    /// Index of the parent joint; `None` for a root. Parents always precede children.
    pub parent: Option<usize>,
    /// Rest offset from the parent, in file units.
    pub offset: DVec3,
    /// Animated channels in file order; rotations compose in this order (intrinsic).
    pub channels: Vec<Channel>,
    /// Offset of the `End Site` below this joint, if the file gives one.
    pub end_site: Option<DVec3>,
}

/// A joint hierarchy with the layout of its per-frame channel values.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    joints: Vec<Joint>,
    channel_start: Vec<usize>,
    channel_count: usize,
}

impl Skeleton {
    /// Builds a skeleton, checking the invariants every other module relies on:
    /// at least one joint, unique names, parents before children, no repeated channel in a joint.
    pub fn new(joints: Vec<Joint>) -> Result<Skeleton, MotionError> {
        if joints.is_empty() {
            return Err(MotionError::InvalidSkeleton(
                "the skeleton has no joints".into(),
            ));
        }
        let mut seen = std::collections::HashSet::new();
        let mut channel_start = Vec::with_capacity(joints.len());
        let mut channel_count = 0;
        for (index, joint) in joints.iter().enumerate() {
            if joint.name.trim().is_empty() || joint.name.chars().any(char::is_whitespace) {
                return Err(MotionError::InvalidSkeleton(format!(
                    "joint {index} has the name {:?}; a name must be non-empty without white space",
                    joint.name
                )));
            }
            if !seen.insert(joint.name.as_str()) {
                return Err(MotionError::InvalidSkeleton(format!(
                    "joint name {:?} is used twice",
                    joint.name
                )));
            }
            if let Some(parent) = joint.parent
                && parent >= index
            {
                return Err(MotionError::InvalidSkeleton(format!(
                    "joint {:?} names parent {parent}, which does not precede it",
                    joint.name
                )));
            }
            for (i, c) in joint.channels.iter().enumerate() {
                if joint.channels[..i].contains(c) {
                    return Err(MotionError::InvalidSkeleton(format!(
                        "joint {:?} lists channel {} twice",
                        joint.name,
                        c.name()
                    )));
                }
            }
            let finite = |v: DVec3| v.is_finite();
            if !finite(joint.offset) || !joint.end_site.is_none_or(finite) {
                return Err(MotionError::InvalidSkeleton(format!(
                    "joint {:?} has a non-finite offset",
                    joint.name
                )));
            }
            channel_start.push(channel_count);
            channel_count += joint.channels.len();
        }
        Ok(Skeleton {
            joints,
            channel_start,
            channel_count,
        })
    }

    /// The joints, parents before children.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Always false: a skeleton has at least one joint.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Number of channel values in one frame.
    pub fn channel_count(&self) -> usize {
        self.channel_count
    }

    /// Index of the first value of `joint` within a frame.
    pub fn channel_start(&self, joint: usize) -> usize {
        self.channel_start[joint]
    }

    /// Index of the joint with this exact name.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Indices of the direct children of `joint`.
    pub fn children(&self, joint: usize) -> impl Iterator<Item = usize> + '_ {
        self.joints
            .iter()
            .enumerate()
            .filter(move |(_, j)| j.parent == Some(joint))
            .map(|(i, _)| i)
    }

    /// The rest pose's channel values: rotations zero, position channels at the offsets.
    pub fn rest_frame(&self) -> Vec<f64> {
        let mut frame = vec![0.0; self.channel_count];
        for (j, joint) in self.joints.iter().enumerate() {
            for (k, c) in joint.channels.iter().enumerate() {
                if !c.is_rotation() {
                    frame[self.channel_start[j] + k] = joint.offset[c.axis()];
                }
            }
        }
        frame
    }

    /// Depth of each joint below its root (roots have depth 0).
    pub fn depths(&self) -> Vec<usize> {
        let mut depths = vec![0; self.joints.len()];
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(p) = j.parent {
                depths[i] = depths[p] + 1;
            }
        }
        depths
    }
}

/// A skeleton with a sequence of frames of channel values.
///
/// Rotation values are stored in degrees and positions in file units, exactly as in BVH,
/// so that a clip written back reproduces the file's numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct Clip {
    skeleton: Skeleton,
    frame_time: f64,
    values: Vec<f64>,
}

impl Clip {
    /// Builds a clip from row-major frames (`frame_count * skeleton.channel_count()` values).
    pub fn new(skeleton: Skeleton, frame_time: f64, values: Vec<f64>) -> Result<Clip, MotionError> {
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(MotionError::InvalidClip(format!(
                "frame time must be a positive number of seconds, found {frame_time}"
            )));
        }
        let stride = skeleton.channel_count();
        if stride == 0 && !values.is_empty() || stride != 0 && !values.len().is_multiple_of(stride)
        {
            return Err(MotionError::InvalidClip(format!(
                "{} values do not make whole frames of {stride} channels",
                values.len()
            )));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(MotionError::InvalidClip(format!(
                "value {i} is not finite ({})",
                values[i]
            )));
        }
        Ok(Clip {
            skeleton,
            frame_time,
            values,
        })
    }

    /// A clip of `frames` copies of the rest pose (all channels zero, positions at the offsets).
    pub fn rest(skeleton: Skeleton, frame_time: f64, frames: usize) -> Result<Clip, MotionError> {
        let values = skeleton.rest_frame().repeat(frames);
        Clip::new(skeleton, frame_time, values)
    }

    /// The hierarchy.
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// Seconds between frames.
    pub fn frame_time(&self) -> f64 {
        self.frame_time
    }

    /// Frames per second: a frame time within rounding of a common rate (0.033333 s, written
    /// for 30 fps to six decimals) counts as that rate, so resampling to it is the identity.
    pub fn fps(&self) -> f64 {
        nominal_rate(self.frame_time)
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        match self.skeleton.channel_count() {
            0 => 0,
            stride => self.values.len() / stride,
        }
    }

    /// Duration from the first to the last frame, in seconds.
    pub fn duration(&self) -> f64 {
        self.frame_count().saturating_sub(1) as f64 / self.fps()
    }

    /// Channel values of frame `index`, or `None` past the end.
    pub fn frame(&self, index: usize) -> Option<&[f64]> {
        let stride = self.skeleton.channel_count();
        self.values.get(index * stride..(index + 1) * stride)
    }

    /// All values, frame after frame.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Iterates over the frames.
    pub fn frames(&self) -> impl Iterator<Item = &[f64]> {
        self.values
            .chunks_exact(self.skeleton.channel_count().max(1))
    }
}

/// The frame rates capture and animation tools write, against which a rounded frame time is
/// matched.
const COMMON_RATES: [f64; 11] = [
    24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 72.0, 90.0, 100.0, 120.0, 240.0,
];

/// `1 / frame_time`, or the common rate it is within 0.02% of (BVH frame times are written
/// rounded: 0.033333 is 30 fps, 0.008333 is 120 fps; NTSC's 29.97 fps stays itself).
pub fn nominal_rate(frame_time: f64) -> f64 {
    let rate = 1.0 / frame_time;
    COMMON_RATES
        .into_iter()
        .find(|r| ((rate - r) / r).abs() < 2e-4)
        .unwrap_or(rate)
}
