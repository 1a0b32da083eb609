//! Self-collision clearance on real motion: a human who folds both forearms across the chest
//! (which on NAO puts the hands through each other while every joint is in range) is corrected
//! by the safety layer, with the arms still pointing where the human's point; every real clip
//! in `../shared/data/bvh` and the default model's gestures for all eight acts keep the
//! clearance in every frame and on the way between frames.

mod common;

use engine::acts::TeachingAct;
use engine::diffusion::SampleOptions;
use engine::motion::{Clip, Proportions, beat_skeleton, detect_family, read_bvh_file};
use engine::pipeline::{Session, SessionConfig};
use engine::robot::{LimitKind, Nao, NaoTrajectory, RetargetConfig, Retargeter};
use glam::DVec3;

/// The least clearance over every key and along the straight path between keys, sampled
/// 16 times per interval.
fn least_clearance(nao: &Nao, trajectory: &NaoTrajectory) -> f64 {
    let keys = trajectory.angles();
    let mut least = f64::INFINITY;
    for (k, key) in keys.iter().enumerate() {
        least = least.min(nao.contact(key).distance);
        if k > 0 {
            for s in 1..16 {
                let u = s as f64 / 16.0;
                let q: [f64; 14] =
                    std::array::from_fn(|j| keys[k - 1][j] + u * (key[j] - keys[k - 1][j]));
                least = least.min(nao.contact(&q).distance);
            }
        }
    }
    least
}

/// NAO's upper-arm and forearm directions (bicep and forearm link axes) in the torso frame.
fn robot_directions(nao: &Nao, angles: &[f64; 14]) -> [DVec3; 4] {
    let world = nao
        .model
        .forward_kinematics(&nao.full_configuration(angles));
    ["LBicep", "LForeArm", "RBicep", "RForeArm"]
        .map(|l| world[nao.model.link_index(l).unwrap()].rotation * DVec3::X)
}

#[test]
fn forearms_folded_across_the_chest_are_moved_apart_and_keep_their_direction() {
    let skeleton = beat_skeleton(Proportions::default());
    let roles = detect_family(&skeleton).unwrap();
    let down = DVec3::new(0.0, -1.0, 0.0);
    // Upper arms down and forward, forearms across the body at chest height.
    let upper = DVec3::new(-0.1, -0.75, 0.65);
    let fore = DVec3::new(-1.0, 0.15, 0.2);
    let mut values = Vec::new();
    for f in 0..60 {
        let s = ((f as f64 - 15.0) / 20.0).clamp(0.0, 1.0);
        let u = down.lerp(upper.normalize(), s);
        let fo = down.lerp(fore.normalize(), s);
        values.extend(common::frame_with_rotations(
            &skeleton,
            &common::arm_rotations(&skeleton, &roles, u, fo),
        ));
    }
    let clip = Clip::new(skeleton.clone(), 1.0 / 30.0, values).unwrap();
    let retargeter = Retargeter::new(
        Nao::embedded().unwrap(),
        &skeleton,
        roles,
        RetargetConfig::default(),
    )
    .unwrap();
    let nao = retargeter.nao().clone();
    let out = retargeter.retarget(&clip).unwrap();
    let before = out
        .raw
        .iter()
        .map(|q| nao.contact(q).distance)
        .fold(f64::INFINITY, f64::min);
    let after = least_clearance(&nao, &out.trajectory);
    let corrected = out
        .report
        .events
        .iter()
        .filter(|e| e.kind == LimitKind::SelfCollision)
        .count();
    // Direction error of the delivered arm against the human's over the held crossed pose.
    let human = retargeter.human_arm_directions(&clip);
    let error_of = |postures: &[[f64; 14]]| -> Vec<f64> {
        let mut e: Vec<f64> = (45..60)
            .flat_map(|f| {
                let robot = robot_directions(&nao, &postures[f]);
                (0..4)
                    .map(|s| robot[s].angle_between(human[f][s]).to_degrees())
                    .collect::<Vec<_>>()
            })
            .collect();
        e.sort_by(f64::total_cmp);
        e
    };
    let errors = error_of(out.trajectory.angles());
    let (median, max) = (errors[errors.len() / 2], errors[errors.len() - 1]);
    eprintln!(
        "forearms across the chest: least clearance {:.1} mm before the safety layer, {:.1} mm \
         after ({corrected} joint corrections); direction error of the held pose median \
         {median:.1} deg, max {max:.1} deg",
        before * 1000.0,
        after * 1000.0
    );
    assert!(
        before < -0.01,
        "the human pose must interpenetrate on NAO ({before} m)"
    );
    assert!(after >= nao.collision.clearance - 1e-9, "{after} m after");
    assert!(corrected > 0);
    // Separating centre-lines that cross needs about 56 mm (two radii and the clearance) at
    // about 0.1 m from the elbows, so no correction keeps every direction: a median under
    // 10 degrees and a worst segment under 25 say the gesture's shape survived.
    assert!(
        median < 10.0 && max < 25.0,
        "the corrected arms point {median} (median) to {max} degrees away from the human's"
    );
}

#[test]
fn shared_clips_and_the_default_models_gestures_keep_the_clearance() {
    let Some(_) = common::shared_dir() else {
        eprintln!("RGVLMD_SHARED not set: the shared clips are not retargeted here");
        return;
    };
    let nao = Nao::embedded().unwrap();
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
        let out = retargeter.retarget(&clip).unwrap();
        let least = least_clearance(&nao, &out.trajectory);
        let raw_inside = out
            .raw
            .iter()
            .filter(|q| nao.contact(q).distance < nao.collision.clearance)
            .count();
        eprintln!(
            "{file}: {} frames, {raw_inside} inside the clearance before the safety layer, least \
             clearance delivered {:.1} mm",
            out.raw.len(),
            least * 1000.0
        );
        assert!(least >= nao.collision.clearance - 1e-9, "{file}: {least} m");
    }
    let mut session = Session::embedded(SessionConfig {
        sample: SampleOptions {
            steps: 4,
            ..SampleOptions::default()
        },
        ..SessionConfig::default()
    })
    .unwrap();
    session.set_learner_text("Can you show me how photosynthesis works once more?");
    for act in TeachingAct::ALL {
        session.set_act(Some(act));
        let outcome = session.run().unwrap();
        let least = least_clearance(&nao, &outcome.retargeted.trajectory);
        eprintln!(
            "default model, {}: least clearance delivered {:.1} mm",
            act.name(),
            least * 1000.0
        );
        assert!(
            least >= nao.collision.clearance - 1e-9,
            "{}: {least} m",
            act.name()
        );
    }
}

#[test]
fn a_robot_that_starts_inside_the_clearance_is_brought_out_without_coming_closer() {
    use engine::robot::{LimitEnforcer, check_continuation};
    let nao = Nao::embedded().unwrap();
    // Both forearms across the chest, the hands through each other (where a robot moved by
    // hand, or by another program, may be when a delivery starts).
    let mut inside = [0.0; 14];
    inside[2..7].copy_from_slice(&[0.6, -0.31, -0.68, -1.24, 0.0]);
    inside[8..13].copy_from_slice(&[0.6, 0.31, 0.68, 1.24, 0.0]);
    let start = nao.contact(&inside).distance;
    assert!(start < 0.0, "{start}");
    // Asked to go on holding the crossed arms, then to open them.
    let mut open = inside;
    open[2..7].copy_from_slice(&[1.2, 0.3, -1.0, -0.5, 0.0]);
    open[8..13].copy_from_slice(&[1.2, -0.3, 1.0, 0.5, 0.0]);
    let frame_time = 1.0 / 30.0;
    let mut enforcer = LimitEnforcer::new(&nao, frame_time, 0.6, Some(inside)).unwrap();
    let mut angles = Vec::new();
    for f in 0..90 {
        angles.push(enforcer.push(if f < 30 { &inside } else { &open }));
    }
    let times: Vec<f64> = (1..=angles.len()).map(|k| k as f64 * frame_time).collect();
    let trajectory = NaoTrajectory::new(times, angles.clone(), 0.6).unwrap();
    let violations = check_continuation(&nao, inside, &trajectory, 1.0);
    assert!(
        violations.is_empty(),
        "{:?}",
        &violations[..violations.len().min(3)]
    );
    let distances: Vec<f64> = angles.iter().map(|q| nao.contact(q).distance).collect();
    let least = distances.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(least >= start - 1e-5, "came closer: {least} from {start}");
    let last = *distances.last().unwrap();
    assert!(
        last >= nao.collision.clearance,
        "still inside after 3 s: {last}"
    );
    eprintln!(
        "started {:.1} mm inside, least {:.1} mm, out of the clearance after frame {}",
        -start * 1000.0,
        least * 1000.0,
        distances
            .iter()
            .position(|d| *d >= nao.collision.clearance)
            .unwrap_or(usize::MAX)
    );
}
