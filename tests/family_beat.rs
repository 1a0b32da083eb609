//! Family detection on the engine's BEAT-named skeleton (BEAT v0.2.1 / ZEGGS joint names).

use engine::motion::{Family, Proportions, Role, beat_skeleton, detect_family};

#[test]
fn beat_named_skeleton_maps_to_roles() {
    let skeleton = beat_skeleton(Proportions::default());
    assert_eq!(skeleton.len(), 69);
    let map = detect_family(&skeleton).unwrap();
    assert_eq!(map.family, Family::BeatZeggs);
    let name = |r| skeleton.joints()[map.joint(r)].name.as_str();
    let expected = [
        (Role::Pelvis, "Hips"),
        (Role::Spine, "Spine"),
        (Role::Chest, "Spine3"),
        (Role::Neck, "Neck"),
        (Role::Head, "Head"),
        (Role::LeftClavicle, "LeftShoulder"),
        (Role::LeftUpperArm, "LeftArm"),
        (Role::LeftForearm, "LeftForeArm"),
        (Role::LeftHand, "LeftHand"),
        (Role::RightClavicle, "RightShoulder"),
        (Role::RightUpperArm, "RightArm"),
        (Role::RightForearm, "RightForeArm"),
        (Role::RightHand, "RightHand"),
    ];
    for (role, joint) in expected {
        assert_eq!(name(role), joint, "{role}");
    }
}
