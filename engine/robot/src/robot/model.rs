//! A kinematic robot model read from any URDF: links, joints, limits, mimic joints and
//! forward kinematics. The URDF is the one source of truth about the robot.

use std::path::Path;

use glam::{DQuat, DVec3, EulerRot};

use super::RobotError;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis within limits.
    Revolute,
    /// Rotation about the axis without limits.
    Continuous,
    /// Translation along the axis.
    Prismatic,
    /// No motion.
    Fixed,
}

/// Position and velocity limits of a joint (radians or metres, per second).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Largest speed; infinite when the URDF gives none.
    pub velocity: f64,
}

/// One URDF joint.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotJoint {
    /// Joint name.
    pub name: String,
    /// Motion type.
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Origin translation in the parent link frame.
    pub origin_translation: DVec3,
    /// Origin rotation in the parent link frame.
    pub origin_rotation: DQuat,
    /// Unit motion axis in the joint frame.
    pub axis: DVec3,
    /// Limits (infinite for continuous and fixed joints).
    pub limits: JointLimits,
    /// `(source joint, multiplier, offset)` when this joint mimics another.
    pub mimic: Option<(usize, f64, f64)>,
}

/// Visual geometry of a link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Box with full side lengths.
    Box(DVec3),
    /// Cylinder along the local Z axis.
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length.
        length: f64,
    },
    /// Capsule along the local Z axis.
    Capsule {
        /// Radius.
        radius: f64,
        /// Length of the cylindrical part.
        length: f64,
    },
    /// Sphere.
    Sphere(f64),
}

/// One visual element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// Geometry.
    pub shape: Shape,
    /// Translation in the link frame.
    pub translation: DVec3,
    /// Rotation in the link frame.
    pub rotation: DQuat,
    /// RGBA colour, when the URDF names one.
    pub color: Option<[f64; 4]>,
}

/// One URDF link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Link name.
    pub name: String,
    /// Visual elements (meshes are skipped: the project ships no mesh files).
    pub visuals: Vec<Visual>,
}

/// A world transform of a link: `world_from_link`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Translation.
    pub translation: DVec3,
    /// Rotation.
    pub rotation: DQuat,
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        translation: DVec3::ZERO,
        rotation: DQuat::IDENTITY,
    };

    /// `self * other`.
    pub fn then(&self, translation: DVec3, rotation: DQuat) -> Transform {
        Transform {
            translation: self.translation + self.rotation * translation,
            rotation: (self.rotation * rotation).normalize(),
        }
    }

    /// Maps a point from the local frame to the world.
    pub fn apply(&self, p: DVec3) -> DVec3 {
        self.translation + self.rotation * p
    }
}

/// A kinematic tree read from URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The robot's name.
    pub name: String,
    /// Links, in URDF order.
    pub links: Vec<Link>,
    /// Joints, ordered so that every joint's parent link is placed before it.
    pub joints: Vec<RobotJoint>,
    root: usize,
}

fn rpy(r: &[f64; 3]) -> DQuat {
    // URDF: roll about X, then pitch about Y, then yaw about Z, all about fixed axes.
    DQuat::from_euler(EulerRot::ZYX, r[2], r[1], r[0])
}

/// One URDF joint with its links resolved to indices in `links`, its type, axis, limits and
/// origin checked; its mimic is resolved later, once every joint is known.
fn convert_joint(
    j: &urdf_rs::Joint,
    links: &[Link],
    bad: &dyn Fn(String) -> RobotError,
) -> Result<RobotJoint, RobotError> {
    let link_index = |name: &str| links.iter().position(|l| l.name == name);
    let parent = link_index(&j.parent.link).ok_or_else(|| {
        bad(format!(
            "joint `{}` names unknown parent link `{}`",
            j.name, j.parent.link
        ))
    })?;
    let child = link_index(&j.child.link).ok_or_else(|| {
        bad(format!(
            "joint `{}` names unknown child link `{}`",
            j.name, j.child.link
        ))
    })?;
    let kind = match &j.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        other => {
            return Err(bad(format!(
                "joint `{}` has unsupported type {other:?}",
                j.name
            )));
        }
    };
    let axis = DVec3::from_array(*j.axis.xyz);
    if kind != JointKind::Fixed && !(axis.is_finite() && axis.length() > 1e-9) {
        return Err(bad(format!(
            "joint `{}` has a zero or invalid axis",
            j.name
        )));
    }
    let limits = joint_limits(j, kind, bad)?;
    let origin = [*j.origin.xyz, *j.origin.rpy];
    if origin.iter().flatten().any(|v| !v.is_finite()) {
        return Err(bad(format!("joint `{}` has a non-finite origin", j.name)));
    }
    Ok(RobotJoint {
        name: j.name.clone(),
        kind,
        parent,
        child,
        origin_translation: DVec3::from_array(*j.origin.xyz),
        origin_rotation: rpy(&j.origin.rpy),
        axis: axis.normalize_or_zero(),
        limits,
        mimic: None,
    })
}

/// The limits of a URDF joint: its position range for revolute and prismatic joints (an
/// error when it is empty or NaN), unbounded otherwise; its velocity limit, infinite when the
/// URDF gives none.
fn joint_limits(
    j: &urdf_rs::Joint,
    kind: JointKind,
    bad: &dyn Fn(String) -> RobotError,
) -> Result<JointLimits, RobotError> {
    let velocity = if j.limit.velocity > 0.0 {
        j.limit.velocity
    } else {
        f64::INFINITY
    };
    match kind {
        JointKind::Revolute | JointKind::Prismatic => {
            let (lower, upper) = (j.limit.lower, j.limit.upper);
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(bad(format!(
                    "joint `{}` has lower limit {lower} above upper limit {upper}",
                    j.name
                )));
            }
            Ok(JointLimits {
                lower,
                upper,
                velocity,
            })
        }
        _ => Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity,
        }),
    }
}

/// Sets each joint's mimic source: URDF names it, `joints` (in URDF order, like `urdf`) holds
/// it as an index.
fn resolve_mimics(
    urdf: &[urdf_rs::Joint],
    joints: &mut [RobotJoint],
    bad: &dyn Fn(String) -> RobotError,
) -> Result<(), RobotError> {
    for (i, j) in urdf.iter().enumerate() {
        if let Some(m) = &j.mimic {
            let source = joints
                .iter()
                .position(|s| s.name == m.joint)
                .ok_or_else(|| {
                    bad(format!(
                        "joint `{}` mimics unknown joint `{}`",
                        j.name, m.joint
                    ))
                })?;
            joints[i].mimic = Some((source, m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0)));
        }
    }
    Ok(())
}

/// The root: the one link that is no joint's child; an error when a link has two parent
/// joints or there is not exactly one root.
fn root_link(
    links: &[Link],
    joints: &[RobotJoint],
    bad: &dyn Fn(String) -> RobotError,
) -> Result<usize, RobotError> {
    let mut is_child = vec![false; links.len()];
    for j in joints {
        if is_child[j.child] {
            return Err(bad(format!(
                "link `{}` has two parent joints",
                links[j.child].name
            )));
        }
        is_child[j.child] = true;
    }
    let roots: Vec<usize> = (0..links.len()).filter(|&l| !is_child[l]).collect();
    let [root] = roots[..] else {
        let names: Vec<&str> = roots.iter().map(|&l| links[l].name.as_str()).collect();
        return Err(bad(format!(
            "expected one root link, found {}: {}",
            roots.len(),
            names.join(", ")
        )));
    };
    Ok(root)
}

/// The joints reordered so that every joint's parent link is placed before it (the root link
/// first), with mimic sources renumbered; an error when the joints do not form a tree below
/// the root or a joint mimics a joint that itself mimics another.
fn parents_first(
    joints: Vec<RobotJoint>,
    link_count: usize,
    root: usize,
    bad: &dyn Fn(String) -> RobotError,
) -> Result<Vec<RobotJoint>, RobotError> {
    let mut ordered = Vec::with_capacity(joints.len());
    let mut placed = vec![false; link_count];
    placed[root] = true;
    let mut remaining: Vec<RobotJoint> = joints;
    let mut remap = vec![usize::MAX; remaining.len()];
    let original_names: Vec<String> = remaining.iter().map(|j| j.name.clone()).collect();
    while !remaining.is_empty() {
        let before = remaining.len();
        let mut k = 0;
        while k < remaining.len() {
            if placed[remaining[k].parent] {
                let j = remaining.remove(k);
                placed[j.child] = true;
                let old = original_names
                    .iter()
                    .position(|n| *n == j.name)
                    .unwrap_or(0);
                remap[old] = ordered.len();
                ordered.push(j);
            } else {
                k += 1;
            }
        }
        if remaining.len() == before {
            return Err(bad(
                "the joints do not form a tree below the root link".into()
            ));
        }
    }
    for j in &mut ordered {
        if let Some((source, m, o)) = j.mimic {
            j.mimic = Some((remap[source], m, o));
        }
    }
    for j in &ordered {
        if let Some((source, _, _)) = j.mimic
            && ordered[source].mimic.is_some()
        {
            return Err(bad(format!(
                "joint `{}` mimics a joint that itself mimics another",
                j.name
            )));
        }
    }
    Ok(ordered)
}

impl RobotModel {
    /// Reads a URDF file.
    pub fn from_urdf_file(path: &Path) -> Result<RobotModel, RobotError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            file: path.display().to_string(),
            source,
        })?;
        RobotModel::from_urdf_str(&text, &path.display().to_string())
    }

    /// Parses URDF text; `source` names it in errors.
    pub fn from_urdf_str(text: &str, source: &str) -> Result<RobotModel, RobotError> {
        let bad = |message: String| RobotError::Urdf {
            file: source.to_string(),
            message,
        };
        let robot = urdf_rs::read_from_string(text).map_err(|e| bad(e.to_string()))?;
        let links: Vec<Link> = robot
            .links
            .iter()
            .map(|l| Link {
                name: l.name.clone(),
                visuals: l
                    .visual
                    .iter()
                    .filter_map(convert_visual(&robot.materials))
                    .collect(),
            })
            .collect();
        let mut joints = robot
            .joints
            .iter()
            .map(|j| convert_joint(j, &links, &bad))
            .collect::<Result<Vec<_>, _>>()?;
        resolve_mimics(&robot.joints, &mut joints, &bad)?;
        let root = root_link(&links, &joints, &bad)?;
        let ordered = parents_first(joints, links.len(), root, &bad)?;
        Ok(RobotModel {
            name: robot.name,
            links,
            joints: ordered,
            root,
        })
    }

    /// Index of the joint with this name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Index of the link with this name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Indices of the named joints, or an error listing every name the model lacks.
    pub fn require_joints(&self, names: &[&str]) -> Result<Vec<usize>, RobotError> {
        let missing: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| self.joint_index(n).is_none())
            .collect();
        if missing.is_empty() {
            Ok(names.iter().filter_map(|n| self.joint_index(n)).collect())
        } else {
            Err(RobotError::MissingJoints {
                robot: self.name.clone(),
                missing: missing.join(", "),
            })
        }
    }

    /// World transform of every link for joint positions `values` (one per joint, in
    /// `self.joints` order; values of mimic joints are ignored and derived from their source).
    pub fn forward_kinematics(&self, values: &[f64]) -> Vec<Transform> {
        let mut world = vec![Transform::IDENTITY; self.links.len()];
        world[self.root] = Transform::IDENTITY;
        for (i, j) in self.joints.iter().enumerate() {
            let q = match j.mimic {
                Some((source, m, o)) => values.get(source).copied().unwrap_or(0.0) * m + o,
                None => values.get(i).copied().unwrap_or(0.0),
            };
            let base = world[j.parent].then(j.origin_translation, j.origin_rotation);
            world[j.child] = match j.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    base.then(DVec3::ZERO, DQuat::from_axis_angle(j.axis, q))
                }
                JointKind::Prismatic => base.then(j.axis * q, DQuat::IDENTITY),
                JointKind::Fixed => base,
            };
        }
        world
    }
}

fn convert_visual(
    materials: &[urdf_rs::Material],
) -> impl Fn(&urdf_rs::Visual) -> Option<Visual> + '_ {
    move |v| {
        let shape = match &v.geometry {
            urdf_rs::Geometry::Box { size } => Shape::Box(DVec3::from_array(**size)),
            urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                radius: *radius,
                length: *length,
            },
            urdf_rs::Geometry::Sphere { radius } => Shape::Sphere(*radius),
            _ => return None,
        };
        let color = v.material.as_ref().and_then(|m| {
            m.color
                .as_ref()
                .or_else(|| {
                    materials
                        .iter()
                        .find(|g| g.name == m.name)
                        .and_then(|g| g.color.as_ref())
                })
                .map(|c| *c.rgba)
        });
        Some(Visual {
            shape,
            translation: DVec3::from_array(*v.origin.xyz),
            rotation: rpy(&v.origin.rpy),
            color,
        })
    }
}
