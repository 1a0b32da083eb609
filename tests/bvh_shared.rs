//! Interop with the real BVH files in ../shared/data/bvh (run when RGVLMD_SHARED is set).

mod common;

use engine::motion::{
    Family, Role, clip_positions, detect_family, parse_bvh, read_bvh_file, write_bvh,
};

const FILES: [&str; 2] = ["data/bvh/test_freebvh.bvh", "data/bvh/test_mocapbank.bvh"];

#[test]
fn shared_files_round_trip_in_hierarchy_values_and_kinematics() {
    let Some(_) = common::shared_dir() else {
        eprintln!("RGVLMD_SHARED not set: shared-file interop not checked");
        return;
    };
    for relative in FILES {
        let path = common::shared_file(relative).unwrap();
        let clip = read_bvh_file(&path).unwrap();
        assert!(clip.frame_count() > 10, "{relative}");
        let again = parse_bvh(write_bvh(&clip).as_bytes(), "rewritten").unwrap();
        assert_eq!(
            clip.skeleton(),
            again.skeleton(),
            "{relative}: hierarchy differs"
        );
        assert!((clip.frame_time() - again.frame_time()).abs() < 1e-12);
        let value_diff = clip
            .values()
            .iter()
            .zip(again.values())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            value_diff <= 1e-4,
            "{relative}: channel values differ by {value_diff}"
        );
        let (pa, pb) = (clip_positions(&clip), clip_positions(&again));
        assert_eq!(pa.len(), pb.len());
        let worst = pa
            .iter()
            .zip(&pb)
            .map(|(a, b)| (*a - *b).abs().max_element())
            .fold(0.0, f64::max);
        assert!(
            worst <= 1e-4,
            "{relative}: forward kinematics differ by {worst}"
        );
        eprintln!(
            "{relative}: {} joints, {} frames; largest channel difference {value_diff:e}, largest FK difference {worst:e}",
            clip.skeleton().len(),
            clip.frame_count()
        );
    }
}

#[test]
fn shared_files_have_the_documented_shape() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let free = read_bvh_file(&common::shared_file(FILES[0]).unwrap()).unwrap();
    assert_eq!((free.skeleton().len(), free.frame_count()), (55, 69));
    let bank = read_bvh_file(&common::shared_file(FILES[1]).unwrap()).unwrap();
    assert_eq!((bank.skeleton().len(), bank.frame_count()), (19, 455));
    assert_eq!(bank.skeleton().channel_count(), 6 + 18 * 3);
}

#[test]
fn families_of_the_shared_files_map_to_roles() {
    let Some(_) = common::shared_dir() else {
        return;
    };
    let free = read_bvh_file(&common::shared_file(FILES[0]).unwrap()).unwrap();
    let map = detect_family(free.skeleton()).unwrap();
    assert_eq!(map.family, Family::Mixamo);
    let name = |r| free.skeleton().joints()[map.joint(r)].name.as_str();
    assert_eq!(name(Role::LeftUpperArm), "mixamorig:LeftArm");
    assert_eq!(name(Role::Chest), "mixamorig:Spine2");
    assert_eq!(name(Role::RightHand), "mixamorig:RightHand");

    let bank = read_bvh_file(&common::shared_file(FILES[1]).unwrap()).unwrap();
    let map = detect_family(bank.skeleton()).unwrap();
    assert_eq!(map.family, Family::Mocapbank);
    let name = |r| bank.skeleton().joints()[map.joint(r)].name.as_str();
    assert_eq!(name(Role::LeftClavicle), "LeftCollar");
    assert_eq!(name(Role::LeftUpperArm), "LeftShoulder");
    assert_eq!(name(Role::LeftForearm), "LeftElbow");
    assert_eq!(name(Role::RightHand), "RightWrist");
    assert_eq!(name(Role::Chest), "Chest2");
    assert_eq!(name(Role::Spine), "Chest");
}
