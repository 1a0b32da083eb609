//! Self-collision of NAO's upper body: capsules for the torso, head, thighs, upper arms,
//! forearms and hands, placed on the URDF's link frames, and the clearance between every pair
//! of parts a gesture can bring together (an arm against the body, the head or the other arm).
//!
//! Sizes. Segment ends follow NAO's published link lengths (NAO_FACTS.md, Aldebaran's "Links"
//! page: UpperArmLength 105 mm, ElbowOffsetY 15 mm, LowerArmLength 55.95 mm, HandOffsetX
//! 57.75 mm, NeckOffsetZ 126.5 mm, HipOffsetY/Z 50/85 mm, ThighLength 100 mm). Radii and the
//! torso and head extents are those of the shells drawn by `assets/nao/nao.urdf` (torso
//! 85 x 130 x 160 mm, head 105 x 130 x 105 mm, upper arm 24 mm, forearm 21 mm, hand 55 x 30 x
//! 45 mm, thigh 34 mm), which approximate Aldebaran's published outline; they are not a scan of
//! the shell, so the default clearance of 1 cm is the margin for that approximation.
//!
//! A joint's rotation by `d` radians moves no point of the shapes it carries by more than
//! [`LIPSCHITZ`] times `|d|`, so the clearance along a straight joint-space path (what both
//! NAOqi interpolations follow between keys) is bounded from its ends; [`CollisionModel::path_clear`]
//! bisects until that bound proves the path clear or a sample is found inside the clearance.

use faer::prelude::Solve;
use glam::DVec3;

use super::RobotError;
use super::model::{JointKind, JointLimits, RobotModel, Transform};

/// Minimum distance (metres) between an arm segment and another body part, by default.
pub const DEFAULT_CLEARANCE: f64 = 0.01;

/// The largest clearance accepted (metres): more would forbid NAO's own rest posture.
pub const MAX_CLEARANCE: f64 = 0.05;

/// An upper bound (metres per radian) on how far any joint's rotation moves a point of the
/// shapes it carries: the shoulder to the far end of the hand capsule (15 + 105 + 55.95 +
/// 70 mm of segments plus a 22 mm radius) is 0.27 m, and the head's far corner is nearer.
const LIPSCHITZ: f64 = 0.3;

/// The upper-body joints that move geometry (the hands' open fraction moves none).
const GEOMETRY_JOINTS: [usize; 12] = [0, 1, 2, 3, 4, 5, 6, 8, 9, 10, 11, 12];

/// The arm joints a collision correction may change: shoulder pitch and roll, elbow yaw and
/// roll and wrist yaw of both arms (indices in [`super::UPPER_BODY`]).
pub(crate) const ARM_JOINTS: [usize; 10] = [2, 3, 4, 5, 6, 8, 9, 10, 11, 12];

/// A part of NAO's body in the collision model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyPart {
    /// The chest and belly.
    Torso,
    /// The head shell.
    Head,
    /// The left thigh.
    LeftThigh,
    /// The right thigh.
    RightThigh,
    /// Shoulder to elbow, left.
    LeftUpperArm,
    /// Elbow to wrist, left.
    LeftForearm,
    /// The left hand.
    LeftHand,
    /// Shoulder to elbow, right.
    RightUpperArm,
    /// Elbow to wrist, right.
    RightForearm,
    /// The right hand.
    RightHand,
}

impl BodyPart {
    /// The part's name in reports.
    pub fn name(self) -> &'static str {
        match self {
            BodyPart::Torso => "torso",
            BodyPart::Head => "head",
            BodyPart::LeftThigh => "left thigh",
            BodyPart::RightThigh => "right thigh",
            BodyPart::LeftUpperArm => "left upper arm",
            BodyPart::LeftForearm => "left forearm",
            BodyPart::LeftHand => "left hand",
            BodyPart::RightUpperArm => "right upper arm",
            BodyPart::RightForearm => "right forearm",
            BodyPart::RightHand => "right hand",
        }
    }
}

/// A capsule on a URDF link: the segment `a`-`b` (link frame, metres) swept by `radius`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Capsule {
    link: &'static str,
    a: DVec3,
    b: DVec3,
    radius: f64,
}

const fn capsule(link: &'static str, a: [f64; 3], b: [f64; 3], radius: f64) -> Capsule {
    Capsule {
        link,
        a: DVec3::new(a[0], a[1], a[2]),
        b: DVec3::new(b[0], b[1], b[2]),
        radius,
    }
}

/// Each part's capsules. The torso box (85 x 130 x 160 mm, centred 45 mm above the torso
/// frame) is covered by two upright capsules; the head box by one running left to right.
const PARTS: [(BodyPart, &[Capsule]); 10] = [
    (
        BodyPart::Torso,
        &[
            capsule("torso", [-0.005, 0.02, 0.01], [-0.005, 0.02, 0.08], 0.045),
            capsule("torso", [-0.005, -0.02, 0.01], [-0.005, -0.02, 0.08], 0.045),
        ],
    ),
    (
        BodyPart::Head,
        &[capsule(
            "Head",
            [0.0, -0.015, 0.065],
            [0.0, 0.015, 0.065],
            0.055,
        )],
    ),
    (
        BodyPart::LeftThigh,
        &[capsule(
            "LThigh",
            [0.0, 0.0, -0.01],
            [0.0, 0.0, -0.09],
            0.034,
        )],
    ),
    (
        BodyPart::RightThigh,
        &[capsule(
            "RThigh",
            [0.0, 0.0, -0.01],
            [0.0, 0.0, -0.09],
            0.034,
        )],
    ),
    (
        BodyPart::LeftUpperArm,
        &[capsule(
            "LBicep",
            [0.015, 0.0, 0.0],
            [0.105, 0.015, 0.0],
            0.024,
        )],
    ),
    (
        BodyPart::LeftForearm,
        &[capsule(
            "LForeArm",
            [0.0, 0.0, 0.0],
            [0.05595, 0.0, 0.0],
            0.022,
        )],
    ),
    (
        BodyPart::LeftHand,
        &[capsule(
            "l_wrist",
            [0.015, 0.0, -0.008],
            [0.07, 0.0, -0.008],
            0.022,
        )],
    ),
    (
        BodyPart::RightUpperArm,
        &[capsule(
            "RBicep",
            [0.015, 0.0, 0.0],
            [0.105, -0.015, 0.0],
            0.024,
        )],
    ),
    (
        BodyPart::RightForearm,
        &[capsule(
            "RForeArm",
            [0.0, 0.0, 0.0],
            [0.05595, 0.0, 0.0],
            0.022,
        )],
    ),
    (
        BodyPart::RightHand,
        &[capsule(
            "r_wrist",
            [0.015, 0.0, -0.008],
            [0.07, 0.0, -0.008],
            0.022,
        )],
    ),
];

/// The pairs of parts that are checked: each forearm and hand against the torso, the head and
/// both thighs; each upper arm against the head; and the arms against each other. Neighbours on
/// one chain (an upper arm and the torso it hangs from) touch by construction and are left out.
fn checked_pairs() -> Vec<(BodyPart, BodyPart)> {
    use BodyPart::*;
    let mut pairs = Vec::new();
    for part in [LeftForearm, LeftHand, RightForearm, RightHand] {
        for body in [Torso, Head, LeftThigh, RightThigh] {
            pairs.push((part, body));
        }
    }
    pairs.push((LeftUpperArm, Head));
    pairs.push((RightUpperArm, Head));
    for left in [LeftUpperArm, LeftForearm, LeftHand] {
        for right in [RightUpperArm, RightForearm, RightHand] {
            if !(left == LeftUpperArm && right == RightUpperArm) {
                pairs.push((left, right));
            }
        }
    }
    pairs
}

/// The closest pair of parts in one posture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Surface-to-surface distance, metres (negative: the shapes interpenetrate).
    pub distance: f64,
    /// The moving part.
    pub part: BodyPart,
    /// What it comes closest to.
    pub other: BodyPart,
}

/// Most links the collision model places (the torso, head and arm chains, and the legs' links
/// down to the thighs), and most capsules (11 in [`PARTS`]).
const MAX_SLOTS: usize = 32;

/// One joint on the way from the root to a link the collision model needs.
#[derive(Debug, Clone, PartialEq)]
struct ChainStep {
    parent: usize,
    child: usize,
    translation: DVec3,
    rotation: glam::DQuat,
    axis: DVec3,
    moves: bool,
    /// `(upper-body joint, multiplier, offset)`: the joint's value from the posture; none for
    /// joints held at zero (the legs).
    value: Option<(usize, f64, f64)>,
}

/// NAO's collision model: capsules on link frames, the checked pairs and the clearance.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionModel {
    /// The joints that place the capsules' links, parents first; slot 0 is the root.
    chain: Vec<ChainStep>,
    /// Every capsule: its part, its link's slot and its shape.
    capsules: Vec<(BodyPart, usize, Capsule)>,
    /// The capsule pairs that are checked.
    pairs: Vec<(usize, usize)>,
    /// Slots of the left and right bicep and forearm links, whose X axes are the arms'
    /// segment directions.
    segment_slots: [usize; 4],
    /// Minimum distance (metres) every checked pair keeps.
    pub clearance: f64,
}

impl CollisionModel {
    /// The model on `robot`'s links, with the default clearance; `upper_body` gives the model
    /// joint of each of the 14 upper-body joints (other joints stay at zero, as NAO stands).
    pub fn new(robot: &RobotModel, upper_body: &[usize; 14]) -> Result<CollisionModel, RobotError> {
        let missing = |link: &str, part: BodyPart| RobotError::Urdf {
            file: robot.name.clone(),
            message: format!(
                "the collision model needs link `{link}` for the {}",
                part.name()
            ),
        };
        let mut placed_on = Vec::new();
        for (part, shapes) in PARTS {
            for c in shapes {
                let link = robot
                    .link_index(c.link)
                    .ok_or_else(|| missing(c.link, part))?;
                placed_on.push((part, link, *c));
            }
        }
        // The joints on the path from the root to every capsule's link.
        let mut needed = vec![false; robot.joints.len()];
        for &(_, mut link, _) in &placed_on {
            while let Some(j) = robot.joints.iter().position(|j| j.child == link) {
                if needed[j] {
                    break;
                }
                needed[j] = true;
                link = robot.joints[j].parent;
            }
        }
        let mut slot_of = vec![None; robot.links.len()];
        let mut chain = Vec::new();
        for (i, j) in robot.joints.iter().enumerate().filter(|(i, _)| needed[*i]) {
            let parent = *slot_of[j.parent].get_or_insert(0);
            let child = chain.len() + 1;
            slot_of[j.child] = Some(child);
            let source = |joint: usize| upper_body.iter().position(|&u| u == joint);
            let value = match j.mimic {
                Some((src, m, o)) => source(src).map(|k| (k, m, o)),
                None => source(i).map(|k| (k, 1.0, 0.0)),
            };
            chain.push(ChainStep {
                parent,
                child,
                translation: j.origin_translation,
                rotation: j.origin_rotation,
                axis: j.axis,
                moves: matches!(j.kind, JointKind::Revolute | JointKind::Continuous),
                value,
            });
        }
        if chain.len() + 1 > MAX_SLOTS {
            return Err(RobotError::Urdf {
                file: robot.name.clone(),
                message: format!(
                    "the collision model's links hang on {} joints, more than {}",
                    chain.len(),
                    MAX_SLOTS - 1
                ),
            });
        }
        let capsules: Vec<(BodyPart, usize, Capsule)> = placed_on
            .iter()
            .map(|&(part, link, c)| (part, slot_of[link].unwrap_or(0), c))
            .collect();
        // The upper-arm and forearm capsules sit on the bicep and forearm links.
        let slot_of_part =
            |part: BodyPart| capsules.iter().find(|c| c.0 == part).map_or(0, |c| c.1);
        let segment_slots = [
            BodyPart::LeftUpperArm,
            BodyPart::LeftForearm,
            BodyPart::RightUpperArm,
            BodyPart::RightForearm,
        ]
        .map(slot_of_part);
        let mut pairs = Vec::new();
        for (a, b) in checked_pairs() {
            for (i, _) in capsules.iter().enumerate().filter(|(_, c)| c.0 == a) {
                for (k, _) in capsules.iter().enumerate().filter(|(_, c)| c.0 == b) {
                    pairs.push((i, k));
                }
            }
        }
        Ok(CollisionModel {
            chain,
            capsules,
            pairs,
            segment_slots,
            clearance: DEFAULT_CLEARANCE,
        })
    }

    /// The closest checked pair in an upper-body posture.
    pub fn contact(&self, posture: &[f64; 14]) -> Contact {
        self.contact_and_directions(posture).0
    }

    /// The closest checked pair and the unit directions (torso frame) of the left upper arm,
    /// left forearm, right upper arm and right forearm.
    fn contact_and_directions(&self, posture: &[f64; 14]) -> (Contact, [DVec3; 4]) {
        let mut world = [Transform::IDENTITY; MAX_SLOTS];
        for step in &self.chain {
            let q = step.value.map_or(0.0, |(k, m, o)| posture[k] * m + o);
            let base = world[step.parent].then(step.translation, step.rotation);
            world[step.child] = if step.moves {
                base.then(DVec3::ZERO, glam::DQuat::from_axis_angle(step.axis, q))
            } else {
                base
            };
        }
        let mut placed = [(DVec3::ZERO, DVec3::ZERO); MAX_SLOTS];
        for (i, (_, slot, c)) in self.capsules.iter().enumerate() {
            placed[i] = (world[*slot].apply(c.a), world[*slot].apply(c.b));
        }
        let mut best = Contact {
            distance: f64::INFINITY,
            part: BodyPart::LeftForearm,
            other: BodyPart::Torso,
        };
        for &(a, b) in &self.pairs {
            let (ca, cb) = (&self.capsules[a], &self.capsules[b]);
            let d = segment_distance(placed[a].0, placed[a].1, placed[b].0, placed[b].1)
                - ca.2.radius
                - cb.2.radius;
            if d < best.distance {
                best = Contact {
                    distance: d,
                    part: ca.0,
                    other: cb.0,
                };
            }
        }
        let directions = self
            .segment_slots
            .map(|slot| world[slot].rotation * DVec3::X);
        (best, directions)
    }

    /// True when every posture on the straight joint-space path from `from` to `to` keeps at
    /// least `clearance`: proved by bisection with the Lipschitz bound, false as soon as a
    /// sample is inside, or when 12 halvings have not decided it.
    pub fn path_clear(&self, from: &[f64; 14], to: &[f64; 14], clearance: f64) -> bool {
        let span = LIPSCHITZ
            * GEOMETRY_JOINTS
                .iter()
                .map(|&j| (to[j] - from[j]).abs())
                .sum::<f64>();
        let at = |s: f64| -> f64 {
            let q: [f64; 14] = std::array::from_fn(|j| from[j] + s * (to[j] - from[j]));
            self.contact(&q).distance
        };
        let (d0, d1) = (at(0.0), at(1.0));
        if d0 < clearance || d1 < clearance {
            return false;
        }
        let mut stack = vec![(0.0, 1.0, d0, d1, 0u32)];
        while let Some((s0, s1, d0, d1, depth)) = stack.pop() {
            // The lowest the distance can dip between two samples `s1 - s0` apart.
            if (d0 + d1 - (s1 - s0) * span) / 2.0 >= clearance {
                continue;
            }
            if depth >= 12 {
                return false;
            }
            let mid = (s0 + s1) / 2.0;
            let dm = at(mid);
            if dm < clearance {
                return false;
            }
            stack.push((s0, mid, d0, dm, depth + 1));
            stack.push((mid, s1, dm, d1, depth + 1));
        }
        true
    }

    /// A posture near `posture` whose clearance is at least `target`, changing the shoulders,
    /// elbows and wrists within their ranges so that the arms' segment directions change least
    /// (the gesture keeps pointing where it pointed): Gauss-Newton steps on the closest pair's
    /// distance in the metric of the direction Jacobian. `None` when 60 steps do not reach it.
    pub fn resolve(
        &self,
        limits: &[JointLimits; 14],
        posture: &[f64; 14],
        target: f64,
    ) -> Option<[f64; 14]> {
        const DELTA: f64 = 1e-5;
        const MAX_STEP: f64 = 0.15;
        // Joint-change cost beside the direction change: keeps the metric invertible (the
        // wrist's yaw turns no segment) and the steps short.
        const DAMPING: f64 = 0.05;
        let n = ARM_JOINTS.len();
        let mut q = *posture;
        for _ in 0..60 {
            let (contact, dirs) = self.contact_and_directions(&q);
            let d = contact.distance;
            if d >= target {
                return Some(q);
            }
            let mut gradient = faer::Mat::<f64>::zeros(n, 1);
            let mut jacobian = faer::Mat::<f64>::zeros(12, n);
            for (col, &j) in ARM_JOINTS.iter().enumerate() {
                let mut probe = q;
                probe[j] += DELTA;
                let (c, moved) = self.contact_and_directions(&probe);
                gradient[(col, 0)] = (c.distance - d) / DELTA;
                for (seg, (m, o)) in moved.iter().zip(&dirs).enumerate() {
                    let change = (*m - *o) / DELTA;
                    for axis in 0..3 {
                        jacobian[(3 * seg + axis, col)] = change[axis];
                    }
                }
            }
            let mut metric = jacobian.transpose() * &jacobian;
            for k in 0..n {
                metric[(k, k)] += DAMPING;
            }
            // The least-metric step that moves the distance by `want` to first order.
            let direction = metric.partial_piv_lu().solve(&gradient);
            let along: f64 = (0..n).map(|k| gradient[(k, 0)] * direction[(k, 0)]).sum();
            if along.abs() < 1e-12 || !along.is_finite() {
                return None;
            }
            // Aim slightly past the target so the last step lands inside it.
            let want = target + 5e-4 - d;
            let mut scale = want / along;
            let length = scale.abs()
                * (0..n)
                    .map(|k| direction[(k, 0)].powi(2))
                    .sum::<f64>()
                    .sqrt();
            if length > MAX_STEP {
                scale *= MAX_STEP / length;
            }
            for (col, &j) in ARM_JOINTS.iter().enumerate() {
                let l = limits[j];
                q[j] = (q[j] + scale * direction[(col, 0)]).clamp(l.lower, l.upper);
            }
        }
        (self.contact(&q).distance >= target).then_some(q)
    }
}

/// Shortest distance between the segments `p1`-`q1` and `p2`-`q2` (closest points clamped
/// to both segments).
pub fn segment_distance(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
    const EPS: f64 = 1e-12;
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(d1), d2.dot(d2), d2.dot(r));
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let s = if denom > EPS {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Symmetric arms: the right arm mirrors the left (roll and yaw change sign).
    fn arms(shoulder_pitch: f64, roll: f64, elbow_yaw: f64, elbow_roll: f64) -> [f64; 14] {
        let mut q = [0.0; 14];
        q[2..7].copy_from_slice(&[shoulder_pitch, roll, elbow_yaw, elbow_roll, 0.0]);
        q[8..13].copy_from_slice(&[shoulder_pitch, -roll, -elbow_yaw, -elbow_roll, 0.0]);
        q
    }

    /// The closest pair computed from the model's full forward kinematics, independently of
    /// the collision model's own chain.
    fn reference_contact(nao: &Nao, q: &[f64; 14]) -> f64 {
        let world = nao.model.forward_kinematics(&nao.full_configuration(q));
        let place = |part: BodyPart| -> Vec<(DVec3, DVec3, f64)> {
            let (_, capsules) = PARTS.iter().find(|(p, _)| *p == part).unwrap();
            capsules
                .iter()
                .map(|c| {
                    let t = world[nao.model.link_index(c.link).unwrap()];
                    (t.apply(c.a), t.apply(c.b), c.radius)
                })
                .collect()
        };
        let mut best = f64::INFINITY;
        for (a, b) in checked_pairs() {
            for (p1, q1, r1) in place(a) {
                for (p2, q2, r2) in place(b) {
                    best = best.min(segment_distance(p1, q1, p2, q2) - r1 - r2);
                }
            }
        }
        best
    }

    use crate::robot::Nao;

    #[test]
    fn contact_agrees_with_the_full_forward_kinematics() {
        let nao = Nao::embedded().unwrap();
        let mut seed = 0x0bad_cafe_f00d_u64;
        for _ in 0..300 {
            let q: [f64; 14] = std::array::from_fn(|j| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
                nao.limits[j].lower + u * (nao.limits[j].upper - nao.limits[j].lower)
            });
            let (fast, slow) = (nao.contact(&q).distance, reference_contact(&nao, &q));
            assert!((fast - slow).abs() < 1e-12, "{fast} against {slow}");
        }
    }

    #[test]
    fn known_postures_are_clear_or_inside_as_measured_by_hand() {
        let nao = Nao::embedded().unwrap();
        // Arms straight ahead: the nearest pair is an upper arm's inner end (15, 98, 100 mm)
        // and the end of the head's axis (0, 15, 191.5 mm): 124.4 mm apart, less the radii
        // of 55 and 24 mm, 45.4 mm.
        let ahead = nao.contact(&[0.0; 14]);
        assert!((ahead.distance - 0.0454).abs() < 5e-4, "{ahead:?}");
        // Arms hanging with the shoulders rolled 18 degrees in: the hands are in the thighs.
        let inward = nao.contact(&arms(1.57, -0.314, 0.0, -0.035));
        assert!(inward.distance < -0.03, "{inward:?}");
        assert_eq!(
            (inward.part, inward.other),
            (BodyPart::LeftHand, BodyPart::LeftThigh)
        );
        // Both forearms across the chest: the hands pass through each other.
        let crossed = nao.contact(&arms(0.6, -0.31, -0.68, -1.24));
        assert!(crossed.distance < -0.03, "{crossed:?}");
    }

    #[test]
    fn a_collision_is_resolved_by_a_small_change() {
        let nao = Nao::embedded().unwrap();
        let crossed = arms(0.6, -0.31, -0.68, -1.24);
        let clear = nao.resolve_collision(&crossed, 0.012).unwrap();
        assert!(nao.contact(&clear).distance >= 0.012);
        let change: f64 = (0..14)
            .map(|j| (clear[j] - crossed[j]).abs())
            .fold(0.0, f64::max);
        assert!(change < 0.5, "largest joint change {change} rad");
        // A clear posture is left as it is.
        let ahead = [0.0; 14];
        assert_eq!(nao.resolve_collision(&ahead, 0.012), Some(ahead));
    }

    fn brute(p1: DVec3, q1: DVec3, p2: DVec3, q2: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        for i in 0..=400 {
            for k in 0..=400 {
                let a = p1.lerp(q1, i as f64 / 400.0);
                let b = p2.lerp(q2, k as f64 / 400.0);
                best = best.min(a.distance(b));
            }
        }
        best
    }

    #[test]
    fn segment_distance_matches_dense_sampling() {
        let mut seed = 0x1234_5678_9abc_def0u64;
        let mut r = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..60 {
            let v = |r: &mut dyn FnMut() -> f64| DVec3::new(r(), r(), r());
            let (p1, q1, p2, q2) = (v(&mut r), v(&mut r), v(&mut r), v(&mut r));
            let exact = segment_distance(p1, q1, p2, q2);
            let sampled = brute(p1, q1, p2, q2);
            assert!(exact <= sampled + 1e-12, "{exact} above sampled {sampled}");
            assert!(
                sampled - exact < 6e-3,
                "{exact} far below sampled {sampled}"
            );
        }
    }

    #[test]
    fn segment_distance_of_known_configurations() {
        let x = |v: f64| DVec3::new(v, 0.0, 0.0);
        // Crossing at right angles one unit apart.
        let d = segment_distance(
            x(-1.0),
            x(1.0),
            DVec3::new(0.0, -1.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        // Collinear with a gap of 0.5, and a degenerate (point) segment.
        assert!((segment_distance(x(0.0), x(1.0), x(1.5), x(3.0)) - 0.5).abs() < 1e-12);
        let p = DVec3::new(0.5, 2.0, 0.0);
        assert!((segment_distance(x(0.0), x(1.0), p, p) - 2.0).abs() < 1e-12);
        // Parallel, offset sideways by 0.3.
        let d = segment_distance(
            x(0.0),
            x(1.0),
            DVec3::new(0.2, 0.3, 0.0),
            DVec3::new(0.8, 0.3, 0.0),
        );
        assert!((d - 0.3).abs() < 1e-12);
    }
}
