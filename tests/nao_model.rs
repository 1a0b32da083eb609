//! The project's NAO URDF: valid for urdfdom, loads through urdf-rs, and has the same forward
//! kinematics as the official ros-naoqi URDF (compared when RGVLMD_SHARED is set).

mod common;

use engine::robot::{JointKind, Nao, RobotError, RobotModel};

fn ours() -> RobotModel {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/nao/nao.urdf");
    RobotModel::from_urdf_file(&path).unwrap()
}

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn our_urdf_has_26_actuated_joints_and_one_mimic() {
    let model = ours();
    let moving: Vec<_> = model
        .joints
        .iter()
        .filter(|j| j.kind != JointKind::Fixed)
        .collect();
    assert_eq!(moving.len(), 26);
    let mimics: Vec<&str> = moving
        .iter()
        .filter(|j| j.mimic.is_some())
        .map(|j| j.name.as_str())
        .collect();
    assert_eq!(mimics, ["RHipYawPitch"]);
    assert!(Nao::from_model(model).is_ok());
}

#[test]
fn forward_kinematics_matches_the_official_urdf() {
    let Some(path) = common::shared_file("reference/nao/nao_v50_official.urdf") else {
        eprintln!("RGVLMD_SHARED not set: official URDF comparison not run");
        return;
    };
    let official = RobotModel::from_urdf_file(&path).unwrap();
    let model = ours();
    let mut rng = Lcg(7);
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for _ in 0..1000 {
        let q: Vec<f64> = model
            .joints
            .iter()
            .map(|j| {
                if j.kind == JointKind::Fixed {
                    0.0
                } else {
                    j.limits.lower + rng.next() * (j.limits.upper - j.limits.lower)
                }
            })
            .collect();
        let q_official: Vec<f64> = official
            .joints
            .iter()
            .map(|j| model.joint_index(&j.name).map_or(0.0, |k| q[k]))
            .collect();
        let a = model.forward_kinematics(&q);
        let b = official.forward_kinematics(&q_official);
        for (link, ta) in model.links.iter().zip(&a) {
            let k = official
                .link_index(&link.name)
                .unwrap_or_else(|| panic!("official URDF lacks link {}", link.name));
            worst = worst.max((ta.translation - b[k].translation).length());
            compared += 1;
        }
    }
    assert_eq!(compared, 1000 * model.links.len());
    assert!(worst < 1e-6, "largest link-origin difference {worst} m");
    eprintln!(
        "official FK comparison: {} links x 1000 configurations, worst {worst:e} m",
        model.links.len()
    );
}

#[test]
fn check_urdf_accepts_our_urdf() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/nao/nao.urdf");
    // check_urdf has no version flag; probing it on the file itself tells whether it runs.
    let Some(tool) =
        common::external_tool("RGVLMD_CHECK_URDF", "check_urdf", &[path.to_str().unwrap()])
    else {
        return;
    };
    let out = std::process::Command::new(tool).arg(path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("Successfully Parsed XML"),
        "{text}"
    );
    assert!(text.contains("root Link: base_link"), "{text}");
}

#[test]
fn bad_urdfs_are_refused_with_a_reason() {
    let good = engine::robot::NAO_URDF;
    let cases = [
        (good.replace("</robot>", ""), "x.urdf"),
        (
            good.replacen(
                "lower=\"-2.08567\" upper=\"2.08567\"",
                "lower=\"2.5\" upper=\"2.08567\"",
                1,
            ),
            "above upper limit",
        ),
        (
            good.replace(
                "<parent link=\"torso\"/><child link=\"Neck\"/>",
                "<parent link=\"nowhere\"/><child link=\"Neck\"/>",
            ),
            "unknown parent link `nowhere`",
        ),
        (
            good.replace("mimic joint=\"LHipYawPitch\"", "mimic joint=\"Nope\""),
            "mimics unknown joint `Nope`",
        ),
    ];
    for (text, expected) in cases {
        let e = RobotModel::from_urdf_str(&text, "x.urdf")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("x.urdf") && e.contains(expected),
            "{expected}: {e}"
        );
    }
    let missing = good.replace("name=\"LWristYaw\"", "name=\"LWristTwist\"");
    let model = RobotModel::from_urdf_str(&missing, "x.urdf").unwrap();
    match Nao::from_model(model) {
        Err(RobotError::MissingJoints { missing, .. }) => assert_eq!(missing, "LWristYaw"),
        other => panic!("expected MissingJoints, got {other:?}"),
    }
}
