//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared reference folder when `RGVLMD_SHARED` points at it; `None` otherwise.
/// When the variable is set, a missing file is a test failure, not a skip.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(std::env::var_os("RGVLMD_SHARED")?);
    assert!(
        dir.is_dir(),
        "RGVLMD_SHARED={} is not a directory",
        dir.display()
    );
    Some(dir)
}

/// A file under the shared folder, which must exist.
pub fn shared_file(relative: &str) -> Option<PathBuf> {
    let path = shared_dir()?.join(relative);
    assert!(path.is_file(), "missing shared file {}", path.display());
    Some(path)
}

/// An external program a test needs: the path in `env_var` if set, else `default` when it runs.
/// Under CI (`CI` set) a missing program fails the test, so interop is never skipped silently.
pub fn external_tool(env_var: &str, default: &str, probe: &[&str]) -> Option<PathBuf> {
    let program = std::env::var_os(env_var)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(default));
    let works = std::process::Command::new(&program)
        .args(probe)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if works {
        return Some(program);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{} ({env_var}) is needed for this test under CI and does not run",
        program.display()
    );
    eprintln!(
        "{} not available: interop check skipped outside CI",
        program.display()
    );
    None
}

/// A BEAT-named clip with varied rotations on every joint, for interop checks.
pub fn moving_beat_clip(frames: usize) -> engine::motion::Clip {
    let skeleton = engine::motion::beat_skeleton(engine::motion::Proportions::default());
    let mut values = Vec::new();
    for f in 0..frames {
        for (j, joint) in skeleton.joints().iter().enumerate() {
            for (k, c) in joint.channels.iter().enumerate() {
                let phase = f as f64 * 0.3 + j as f64 * 0.7 + k as f64;
                values.push(if c.is_rotation() {
                    (phase.sin() * 40.0 * 1e4).round() / 1e4
                } else if j == 0 {
                    joint.offset[c.axis()] + phase.cos() * 5.0
                } else {
                    joint.offset[c.axis()]
                });
            }
        }
    }
    engine::motion::Clip::new(skeleton, 1.0 / 30.0, values).unwrap()
}

/// A mocapbank-named skeleton (Chest, LeftCollar, LeftShoulder, LeftElbow, LeftWrist) whose
/// rest pose has the arms hanging down, Y up, facing +Z, ZXY rotation channels.
pub fn mocapbank_arms_down() -> engine::motion::Skeleton {
    use engine::motion::{Channel, Joint};
    use glam::DVec3;
    let rot = vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let mut joints: Vec<Joint> = Vec::new();
    let mut add = |name: &str, parent: Option<&str>, offset: DVec3, end: Option<DVec3>| {
        let parent = parent.map(|p| joints.iter().position(|j| j.name == p).unwrap());
        let mut channels = rot.clone();
        if parent.is_none() {
            channels = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
            channels.extend(rot.iter().copied());
        }
        joints.push(Joint {
            name: name.into(),
            parent,
            offset,
            channels,
            end_site: end,
        });
    };
    let v = DVec3::new;
    add("Hips", None, v(0.0, 95.0, 0.0), None);
    add("Chest", Some("Hips"), v(0.0, 10.0, 0.0), None);
    add("Chest2", Some("Chest"), v(0.0, 16.0, -1.0), None);
    add("Neck", Some("Chest2"), v(0.0, 16.0, 0.0), None);
    add(
        "Head",
        Some("Neck"),
        v(0.0, 8.0, 1.0),
        Some(v(0.0, 16.0, 0.0)),
    );
    for (side, s) in [("Left", 1.0), ("Right", -1.0)] {
        let n = |x: &str| format!("{side}{x}");
        add(&n("Collar"), Some("Chest2"), v(s * 3.0, 13.0, 0.0), None);
        add(
            &n("Shoulder"),
            Some(&n("Collar")),
            v(s * 13.0, 0.0, 0.0),
            None,
        );
        add(&n("Elbow"), Some(&n("Shoulder")), v(0.0, -27.0, 0.0), None);
        add(
            &n("Wrist"),
            Some(&n("Elbow")),
            v(0.0, -24.0, 0.0),
            Some(v(0.0, -8.0, 0.0)),
        );
    }
    for (side, s) in [("Left", 1.0), ("Right", -1.0)] {
        let n = |x: &str| format!("{side}{x}");
        add(&n("Hip"), Some("Hips"), v(s * 9.0, -4.0, 0.0), None);
        add(&n("Knee"), Some(&n("Hip")), v(0.0, -42.0, 0.0), None);
        add(
            &n("Ankle"),
            Some(&n("Knee")),
            v(0.0, -41.0, 0.0),
            Some(v(0.0, -6.0, 12.0)),
        );
    }
    engine::motion::Skeleton::new(joints).unwrap()
}

/// Channel values of a frame in which the named joints take the given local rotations (all
/// other joints at rest); each joint's three rotation channels receive the rotation in their
/// own Euler order.
pub fn frame_with_rotations(
    skeleton: &engine::motion::Skeleton,
    rotations: &[(usize, glam::DQuat)],
) -> Vec<f64> {
    use engine::motion::rotation::{EulerOrder, quat_to_euler};
    let mut frame = skeleton.rest_frame();
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let start = skeleton.channel_start(j);
        if let Some((_, q)) = rotations.iter().find(|(r, _)| *r == j) {
            let slots: Vec<usize> = (0..joint.channels.len())
                .filter(|&k| joint.channels[k].is_rotation())
                .collect();
            let order = EulerOrder::from_channels([
                joint.channels[slots[0]],
                joint.channels[slots[1]],
                joint.channels[slots[2]],
            ])
            .unwrap();
            let angles = quat_to_euler(order, *q);
            for (slot, a) in slots.iter().zip(angles) {
                frame[start + slot] = a.to_degrees();
            }
        }
    }
    frame
}

/// espeak-ng text to speech when the program runs (`RGVLMD_ESPEAK` names another); under CI a
/// missing program fails the test.
pub fn espeak_tts() -> Option<engine::speech::Tts> {
    let program = external_tool("RGVLMD_ESPEAK", "espeak-ng", &["--version"])?;
    Some(engine::speech::Tts {
        program,
        ..engine::speech::Tts::default()
    })
}

/// The shoulder and elbow rotations that point a skeleton's left upper arm along `upper` and
/// its forearm along `fore` (world directions), the right arm mirrored left to right (the
/// skeleton's left is +X). For skeletons whose joints have the identity as rest world
/// orientation: world swings are then local rotations of the shoulder, the elbow's relative.
pub fn arm_rotations(
    skeleton: &engine::motion::Skeleton,
    roles: &engine::motion::RoleMap,
    upper: glam::DVec3,
    fore: glam::DVec3,
) -> Vec<(usize, glam::DQuat)> {
    use engine::motion::Role;
    use glam::{DQuat, DVec3};
    let rest = engine::motion::forward_kinematics(skeleton, &frame_with_rotations(skeleton, &[]));
    let p = |r: Role| rest.positions[roles.joint(r)];
    let mirror = |v: DVec3| DVec3::new(-v.x, v.y, v.z);
    let mut rotations = Vec::new();
    for (shoulder, elbow, wrist, mirrored) in [
        (Role::LeftUpperArm, Role::LeftForearm, Role::LeftHand, false),
        (
            Role::RightUpperArm,
            Role::RightForearm,
            Role::RightHand,
            true,
        ),
    ] {
        let (u, f) = if mirrored {
            (mirror(upper), mirror(fore))
        } else {
            (upper, fore)
        };
        let rest_u = (p(elbow) - p(shoulder)).normalize();
        let rest_f = (p(wrist) - p(elbow)).normalize();
        let r_u = DQuat::from_rotation_arc(rest_u, u.normalize());
        let world_f = DQuat::from_rotation_arc(r_u * rest_f, f.normalize()) * r_u;
        rotations.push((roles.joint(shoulder), r_u));
        rotations.push((roles.joint(elbow), r_u.inverse() * world_f));
    }
    rotations
}
