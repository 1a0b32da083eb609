//! Resampling a clip to another frame rate.
//!
//! Joints with three rotation channels are interpolated by quaternion slerp and converted back
//! to the joint's own Euler order, choosing the equivalent angles nearest to the source curve so
//! that the written channels stay continuous. Positions, and joints with fewer than three
//! rotation channels, are interpolated linearly. Where the new frame falls on a source frame
//! (120 to 30 fps, say) the source values are copied exactly.

use super::MotionError;
use super::rotation::{EulerOrder, euler_to_quat, nearest_equivalent_euler, quat_to_euler};
use super::skeleton::{Channel, Clip};

/// The clip resampled to `fps` frames per second over the same duration.
pub fn resample(clip: &Clip, fps: f64) -> Result<Clip, MotionError> {
    if !(fps.is_finite() && fps > 0.0 && fps <= 10_000.0) {
        return Err(MotionError::InvalidClip(format!(
            "target frame rate must be between 0 and 10000 fps, found {fps}"
        )));
    }
    let skeleton = clip.skeleton().clone();
    let stride = skeleton.channel_count();
    let source_frames = clip.frame_count();
    if source_frames == 0 {
        return Clip::new(skeleton, 1.0 / fps, Vec::new());
    }
    let ratio = clip.fps() / fps;
    // Frames at k / fps for every k that stays within the source duration (with a tolerance
    // for the rounding in frame times such as 0.0083333).
    let last = (source_frames - 1) as f64;
    let frames = ((last / ratio) + 1e-6).floor() as usize + 1;
    let groups = rotation_groups(clip);
    let mut values = Vec::with_capacity(frames * stride);
    for k in 0..frames {
        let position = (k as f64 * ratio).min(last);
        let nearest = position.round();
        let (i0, t) = if (position - nearest).abs() < 1e-9 {
            (nearest as usize, 0.0)
        } else {
            (position.floor() as usize, position - position.floor())
        };
        let a = clip.frame(i0).unwrap_or_default();
        if t == 0.0 {
            values.extend_from_slice(a);
            continue;
        }
        let b = clip.frame(i0 + 1).unwrap_or(a);
        let start = values.len();
        values.extend(a.iter().zip(b).map(|(x, y)| x + (y - x) * t));
        for &(first, order) in &groups {
            let angles = |f: &[f64]| [0, 1, 2].map(|i| f[first + i].to_radians());
            let (qa, qb) = (
                euler_to_quat(order, angles(a)),
                euler_to_quat(order, angles(b)),
            );
            let qb = if qa.dot(qb) < 0.0 { -qb } else { qb };
            let q = qa.slerp(qb, t);
            let linear = [0, 1, 2].map(|i| values[start + first + i].to_radians());
            let euler = nearest_equivalent_euler(order, quat_to_euler(order, q), linear);
            for i in 0..3 {
                values[start + first + i] = euler[i].to_degrees();
            }
        }
    }
    Clip::new(skeleton, 1.0 / fps, values)
}

/// For each joint whose rotation channels are three consecutive channels, the index of the first
/// within a frame and their Euler order.
fn rotation_groups(clip: &Clip) -> Vec<(usize, EulerOrder)> {
    let skeleton = clip.skeleton();
    let mut groups = Vec::new();
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let rotations: Vec<(usize, Channel)> = joint
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.is_rotation())
            .map(|(k, c)| (k, *c))
            .collect();
        if let [(k0, c0), (k1, c1), (k2, c2)] = rotations[..]
            && k1 == k0 + 1
            && k2 == k0 + 2
            && let Some(order) = EulerOrder::from_channels([c0, c1, c2])
        {
            groups.push((skeleton.channel_start(j) + k0, order));
        }
    }
    groups
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::fk::forward_kinematics;
    use crate::motion::skeleton::{Joint, Skeleton};
    use glam::DVec3;

    fn skeleton() -> Skeleton {
        Skeleton::new(vec![
            Joint {
                name: "root".into(),
                parent: None,
                offset: DVec3::ZERO,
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
                name: "arm".into(),
                parent: Some(0),
                offset: DVec3::new(10.0, 0.0, 0.0),
                channels: vec![Channel::Yrotation, Channel::Xrotation, Channel::Zrotation],
                end_site: Some(DVec3::new(5.0, 0.0, 0.0)),
            },
        ])
        .unwrap()
    }

    fn clip_120() -> Clip {
        let mut values = Vec::new();
        for f in 0..121 {
            let t = f as f64 / 120.0;
            values.extend([
                t * 3.0,
                1.0,
                0.0,
                170.0 + 40.0 * t,
                10.0 * t,
                -5.0,
                30.0 * t,
                0.0,
                80.0 * t,
            ]);
        }
        Clip::new(skeleton(), 1.0 / 120.0, values).unwrap()
    }

    #[test]
    fn integer_ratio_copies_source_frames_exactly() {
        let clip = clip_120();
        let out = resample(&clip, 30.0).unwrap();
        assert_eq!(out.frame_count(), 31);
        assert!((out.fps() - 30.0).abs() < 1e-12);
        for k in 0..31 {
            assert_eq!(out.frame(k).unwrap(), clip.frame(4 * k).unwrap());
        }
    }

    #[test]
    fn in_between_frames_slerp_and_stay_continuous_past_180_degrees() {
        let clip = clip_120();
        let out = resample(&clip, 50.0).unwrap();
        assert_eq!(out.frame_count(), 51);
        for k in 0..out.frame_count() {
            let t = k as f64 / 50.0;
            let frame = out.frame(k).unwrap();
            // Root Z rotation crosses 180 degrees; the resampled curve must not wrap to -180.
            assert!(
                (frame[3] - (170.0 + 40.0 * t)).abs() < 0.5,
                "frame {k}: {}",
                frame[3]
            );
            // The pose is close to the source pose at the same time.
            let source = clip.frame(((t * 120.0).round()) as usize).unwrap();
            let a = forward_kinematics(clip.skeleton(), frame);
            let b = forward_kinematics(clip.skeleton(), source);
            let tip = |p: &crate::motion::fk::Pose| p.end_site(clip.skeleton(), 1).unwrap();
            assert!((tip(&a) - tip(&b)).length() < 0.3);
        }
    }

    #[test]
    fn rounded_frame_times_are_their_common_rate() {
        // BEAT writes 120 fps as 0.008333: 121 frames to 30 fps keep the last one.
        let exact = clip_120();
        let rounded = Clip::new(skeleton(), 0.008333, exact.values().to_vec()).unwrap();
        let out = resample(&rounded, 30.0).unwrap();
        assert_eq!(out.frame_count(), 31);
        assert_eq!(out.frame(30).unwrap(), exact.frame(120).unwrap());
        // To its own (rounded) rate, a clip is copied frame for frame.
        let same = resample(&rounded, 120.0).unwrap();
        assert_eq!(same.values(), exact.values());
        // 29.97 fps (NTSC) is not rounded to 30.
        let ntsc = Clip::new(skeleton(), 1.0 / 29.97, exact.values().to_vec()).unwrap();
        assert!((ntsc.fps() - 29.97).abs() < 1e-9);
    }

    #[test]
    fn bad_rates_are_refused() {
        assert!(resample(&clip_120(), 0.0).is_err());
        assert!(resample(&clip_120(), f64::NAN).is_err());
    }
}
