//! Known poses map to known NAO angles on two skeleton families with different rest poses
//! (BEAT-named T-pose, mocapbank-named arms-down). Expected angles are derived by hand from
//! NAO's joint axes (pitch about Y, roll about Z, elbow yaw about X, elbow roll about Z, arm
//! along X at zero); a straight human arm asks for elbow roll 0, which NAO's range ends at -2.

mod common;

use engine::motion::{Clip, Proportions, Role, RoleMap, Skeleton, beat_skeleton, detect_family};
use engine::robot::{LimitKind, Nao, RetargetConfig, Retargeter, UPPER_BODY};
use glam::{DQuat, DVec3};

/// A pose: world directions (Y up, facing +Z, left +X) of the left upper arm and forearm (the
/// right arm mirrors them), and a head yaw in degrees.
struct PoseSpec {
    name: &'static str,
    upper: DVec3,
    fore: DVec3,
    head_yaw: f64,
    /// Head nod in degrees (positive: looking down).
    head_nod: f64,
    /// Expected left-arm [ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll] in degrees
    /// (None: not determined by the pose), and HeadYaw.
    expected: [Option<f64>; 4],
}

fn poses() -> Vec<PoseSpec> {
    let down = -DVec3::Y;
    let forward = DVec3::Z;
    vec![
        PoseSpec {
            name: "arms down",
            upper: down,
            fore: down,
            head_yaw: 0.0,
            head_nod: 0.0,
            expected: [Some(90.0), Some(0.0), None, Some(-2.0)],
        },
        PoseSpec {
            name: "T-pose",
            upper: DVec3::X,
            fore: DVec3::X,
            head_yaw: 0.0,
            head_nod: 0.0,
            expected: [Some(0.0), Some(76.0), None, Some(-2.0)],
        },
        PoseSpec {
            name: "arm straight forward",
            upper: forward,
            fore: forward,
            head_yaw: 0.0,
            head_nod: 0.0,
            expected: [Some(0.0), Some(0.0), None, Some(-2.0)],
        },
        PoseSpec {
            name: "elbow bent 90 in front",
            upper: down,
            fore: forward,
            head_yaw: 0.0,
            head_nod: 0.0,
            expected: [Some(90.0), Some(0.0), Some(-90.0), Some(-88.5)],
        },
        PoseSpec {
            name: "hand raised to the head",
            upper: DVec3::Y,
            fore: -DVec3::X,
            head_yaw: 0.0,
            head_nod: 0.0,
            expected: [Some(-90.0), Some(0.0), Some(0.0), Some(-90.0)],
        },
        PoseSpec {
            name: "head nods down 20",
            upper: down,
            fore: down,
            head_yaw: 0.0,
            head_nod: 20.0,
            expected: [Some(90.0), Some(0.0), None, Some(-2.0)],
        },
        PoseSpec {
            name: "head turned 45",
            upper: down,
            fore: down,
            head_yaw: 45.0,
            head_nod: 0.0,
            expected: [Some(90.0), Some(0.0), None, Some(-2.0)],
        },
    ]
}

/// The frame that puts the skeleton in `spec`.
fn posed(skeleton: &Skeleton, roles: &RoleMap, spec: &PoseSpec) -> Vec<f64> {
    let mut rotations = common::arm_rotations(skeleton, roles, spec.upper, spec.fore);
    // Turning left is about +Y (up); nodding down is about +X (the left axis).
    let head = DQuat::from_rotation_y(spec.head_yaw.to_radians())
        * DQuat::from_rotation_x(spec.head_nod.to_radians());
    rotations.push((roles.joint(Role::Head), head));
    common::frame_with_rotations(skeleton, &rotations)
}

fn check_family(skeleton: Skeleton) {
    let roles = detect_family(&skeleton).unwrap();
    let family = roles.family.clone();
    let retargeter = Retargeter::new(
        Nao::embedded().unwrap(),
        &skeleton,
        roles.clone(),
        RetargetConfig::default(),
    )
    .unwrap();
    for spec in poses() {
        let frame = posed(&skeleton, &roles, &spec);
        let clip = Clip::new(skeleton.clone(), 1.0 / 30.0, frame).unwrap();
        let result = retargeter.retarget(&clip).unwrap();
        // The retargeting's own angles, before the safety layer corrects any self-collision.
        let got = result.raw[0].map(f64::to_degrees);
        let nao = retargeter.nao();
        let delivered = nao.contact(&result.trajectory.angles()[0]);
        assert!(
            delivered.distance >= nao.collision.clearance,
            "{family} {}: the {} is {:.1} mm from the {}",
            spec.name,
            delivered.part.name(),
            delivered.distance * 1000.0,
            delivered.other.name()
        );
        if spec.name == "hand raised to the head" {
            // The human's hand touches the head: on NAO that is a collision, corrected.
            let raw = nao.contact(&result.raw[0]);
            assert!(raw.distance < 0.0, "{raw:?}");
            assert!(
                result
                    .report
                    .events
                    .iter()
                    .any(|e| e.kind == LimitKind::SelfCollision)
            );
        }
        let mut failures = Vec::new();
        for (k, expected) in spec.expected.iter().enumerate() {
            let Some(e) = expected else { continue };
            // Right arm: roll, elbow yaw and elbow roll change sign.
            let mirrored = if k == 0 { *e } else { -e };
            for (base, want) in [(2, *e), (8, mirrored)] {
                if (got[base + k] - want).abs() > 3.0 {
                    failures.push(format!(
                        "{} = {:.2}, expected {want:.2}",
                        UPPER_BODY[base + k],
                        got[base + k]
                    ));
                }
            }
        }
        if (got[0] - spec.head_yaw).abs() > 3.0 || (got[1] - spec.head_nod).abs() > 3.0 {
            failures.push(format!(
                "head yaw/pitch = {:.2}/{:.2}, expected {}/{}",
                got[0], got[1], spec.head_yaw, spec.head_nod
            ));
        }
        let shown: Vec<String> = got.iter().map(|a| format!("{a:7.2}")).collect();
        eprintln!("{family} {:<24} {}", spec.name, shown.join(" "));
        assert!(
            failures.is_empty(),
            "{family} {}: {}",
            spec.name,
            failures.join("; ")
        );
    }
}

#[test]
fn known_poses_on_a_beat_t_pose_skeleton() {
    check_family(beat_skeleton(Proportions::default()));
}

#[test]
fn known_poses_on_a_mocapbank_arms_down_skeleton() {
    check_family(common::mocapbank_arms_down());
}
