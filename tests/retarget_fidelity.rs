//! Direction fidelity on the real shared BVH files: where no limit binds, NAO's upper-arm and
//! forearm directions (its bicep and forearm link axes, from the URDF's forward kinematics)
//! follow the human's in the torso frame within 5 degrees.

mod common;

use engine::motion::{detect_family, read_bvh_file};
use engine::robot::{Nao, RetargetConfig, Retargeter};
use glam::DVec3;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[test]
fn arm_directions_follow_the_human_where_no_limit_binds() {
    if common::shared_dir().is_none() {
        eprintln!("RGVLMD_SHARED not set: direction fidelity not measured");
        return;
    }
    let nao = Nao::embedded().unwrap();
    let links =
        ["LBicep", "LForeArm", "RBicep", "RForeArm"].map(|l| nao.model.link_index(l).unwrap());
    for file in ["data/bvh/test_mocapbank.bvh", "data/bvh/test_freebvh.bvh"] {
        let clip = read_bvh_file(&common::shared_file(file).unwrap()).unwrap();
        let roles = detect_family(clip.skeleton()).unwrap();
        let retargeter = Retargeter::new(
            nao.clone(),
            clip.skeleton(),
            roles,
            RetargetConfig::default(),
        )
        .unwrap();
        let raw = retargeter.raw_angles(&clip);
        let human = retargeter.human_arm_directions(&clip);
        let mut errors = Vec::new();
        let mut binding = 0;
        for (angles, dirs) in raw.iter().zip(&human) {
            let world = nao
                .model
                .forward_kinematics(&nao.full_configuration(angles));
            for (arm, base) in [(0, 2), (1, 8)] {
                let free = (0..4).all(|k| {
                    let l = nao.limits[base + k];
                    angles[base + k] >= l.lower && angles[base + k] <= l.upper
                });
                if !free {
                    binding += 1;
                    continue;
                }
                for seg in 0..2 {
                    let robot = world[links[2 * arm + seg]].rotation * DVec3::X;
                    errors.push(robot.angle_between(dirs[2 * arm + seg]).to_degrees());
                }
            }
        }
        errors.sort_by(f64::total_cmp);
        assert!(!errors.is_empty(), "{file}: every frame binds a limit");
        let (median, p95, max) = (
            percentile(&errors, 0.5),
            percentile(&errors, 0.95),
            errors[errors.len() - 1],
        );
        eprintln!(
            "{file}: {} segment directions compared ({binding} arm-frames bind a limit): median {median:.3} deg, p95 {p95:.3} deg, max {max:.3} deg",
            errors.len()
        );
        assert!(
            max < 5.0,
            "{file}: direction error up to {max} degrees (median {median}, p95 {p95})"
        );
    }
}
