//! A BEAT-named humanoid skeleton (BEAT v0.2.1 / ZEGGS joint names, Y up, facing +Z, T-pose,
//! centimetres, six channels on every joint as BEAT writes them), scaled per speaker.
//! Used by the procedural corpus, the tests and the benchmarks.

use glam::DVec3;

use super::skeleton::{Channel, Joint, Skeleton};

/// Body proportions of one speaker, as factors of an average adult.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proportions {
    /// Overall size.
    pub height: f64,
    /// Extra factor on arm segments.
    pub arm: f64,
    /// Extra factor on shoulder width.
    pub shoulders: f64,
}

impl Default for Proportions {
    fn default() -> Self {
        Proportions {
            height: 1.0,
            arm: 1.0,
            shoulders: 1.0,
        }
    }
}

/// The BEAT-named skeleton with the given proportions.
pub fn beat_skeleton(p: Proportions) -> Skeleton {
    let six = vec![
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Yrotation,
        Channel::Xrotation,
        Channel::Zrotation,
    ];
    let mut joints: Vec<Joint> = Vec::new();
    let mut add = |name: String, parent: Option<&str>, offset: DVec3| {
        let parent = parent.and_then(|p| joints.iter().position(|j| j.name == p));
        joints.push(Joint {
            name,
            parent,
            offset: offset * p.height,
            channels: six.clone(),
            end_site: None,
        });
    };
    let v = DVec3::new;
    add("Hips".into(), None, v(0.0, 100.0, 0.0));
    let spine = [
        ("Spine", "Hips", v(0.0, 9.0, 0.5)),
        ("Spine1", "Spine", v(0.0, 9.0, 0.0)),
        ("Spine2", "Spine1", v(0.0, 9.0, -0.5)),
        ("Spine3", "Spine2", v(0.0, 9.0, -0.5)),
        ("Neck", "Spine3", v(0.0, 13.0, 0.0)),
        ("Neck1", "Neck", v(0.0, 5.0, 1.0)),
        ("Head", "Neck1", v(0.0, 5.0, 1.0)),
        ("HeadEnd", "Head", v(0.0, 18.0, 0.0)),
    ];
    for (name, parent, offset) in spine {
        add(name.into(), Some(parent), offset);
    }
    for (side, sign) in [("Right", -1.0), ("Left", 1.0)] {
        let s = |n: &str| format!("{side}{n}");
        let along = |len: f64| v(sign * len, 0.0, 0.0);
        add(
            s("Shoulder"),
            Some("Spine3"),
            v(sign * 3.0 * p.shoulders, 9.0, 0.0),
        );
        add(s("Arm"), Some(&s("Shoulder")), along(14.0 * p.shoulders));
        add(s("ForeArm"), Some(&s("Arm")), along(28.0 * p.arm));
        add(s("Hand"), Some(&s("ForeArm")), along(25.0 * p.arm));
        let fingers = [
            ("Thumb", 3.0, 2.5),
            ("Index", 9.0, 1.5),
            ("Middle", 9.5, 0.3),
            ("Ring", 9.0, -1.0),
            ("Pinky", 8.5, -2.3),
        ];
        for (finger, base, z) in fingers {
            let mut parent = s("Hand");
            for k in 1..=4 {
                let name = s(&format!("Hand{finger}{k}"));
                let offset = if k == 1 {
                    v(sign * base, 0.0, z)
                } else {
                    along(3.0 - 0.4 * k as f64)
                };
                add(name.clone(), Some(&parent), offset * p.arm);
                parent = name;
            }
        }
    }
    for (side, sign) in [("Right", -1.0), ("Left", 1.0)] {
        let s = |n: &str| format!("{side}{n}");
        add(s("UpLeg"), Some("Hips"), v(sign * 9.0, -5.0, 0.0));
        add(s("Leg"), Some(&s("UpLeg")), v(0.0, -43.0, 0.0));
        add(s("Foot"), Some(&s("Leg")), v(0.0, -42.0, -1.0));
        add(s("ForeFoot"), Some(&s("Foot")), v(0.0, -6.0, 9.0));
        add(s("ToeBase"), Some(&s("ForeFoot")), v(0.0, -2.0, 5.0));
        add(s("ToeBaseEnd"), Some(&s("ToeBase")), v(0.0, 0.0, 4.0));
    }
    if let Some(head_end) = joints.iter_mut().find(|j| j.name == "HeadEnd") {
        head_end.end_site = Some(DVec3::new(0.0, 5.0, 0.0));
    }
    Skeleton::new(joints).expect("the built-in BEAT skeleton is valid")
}
