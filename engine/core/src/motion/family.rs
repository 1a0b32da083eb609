//! Skeleton families and canonical roles: which joint of a rig is the pelvis, the chest, the left
//! upper arm, and so on, whatever its naming convention.
//!
//! A role names the joint whose bone it is: the upper-arm role is the shoulder joint (BEAT's
//! `LeftArm`, mocapbank's `LeftShoulder`), the forearm role the elbow, the hand role the wrist.

use std::fmt;
use std::path::Path;

use serde::Deserialize;

use super::MotionError;
use super::skeleton::Skeleton;

/// The canonical upper-body roles that retargeting and the metrics rely on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// The hips / root of the upper body.
    Pelvis,
    /// The lowest spine joint.
    Spine,
    /// The highest spine joint below the neck and clavicles.
    Chest,
    /// The neck.
    Neck,
    /// The head.
    Head,
    /// Left clavicle (collar).
    LeftClavicle,
    /// Left shoulder joint, rotating the upper arm.
    LeftUpperArm,
    /// Left elbow joint, rotating the forearm.
    LeftForearm,
    /// Left wrist joint, rotating the hand.
    LeftHand,
    /// Right clavicle (collar).
    RightClavicle,
    /// Right shoulder joint.
    RightUpperArm,
    /// Right elbow joint.
    RightForearm,
    /// Right wrist joint.
    RightHand,
}

impl Role {
    /// Every role, in a fixed order.
    pub const ALL: [Role; 13] = [
        Role::Pelvis,
        Role::Spine,
        Role::Chest,
        Role::Neck,
        Role::Head,
        Role::LeftClavicle,
        Role::LeftUpperArm,
        Role::LeftForearm,
        Role::LeftHand,
        Role::RightClavicle,
        Role::RightUpperArm,
        Role::RightForearm,
        Role::RightHand,
    ];

    /// The snake_case key used in mapping files.
    pub fn key(self) -> &'static str {
        match self {
            Role::Pelvis => "pelvis",
            Role::Spine => "spine",
            Role::Chest => "chest",
            Role::Neck => "neck",
            Role::Head => "head",
            Role::LeftClavicle => "left_clavicle",
            Role::LeftUpperArm => "left_upper_arm",
            Role::LeftForearm => "left_forearm",
            Role::LeftHand => "left_hand",
            Role::RightClavicle => "right_clavicle",
            Role::RightUpperArm => "right_upper_arm",
            Role::RightForearm => "right_forearm",
            Role::RightHand => "right_hand",
        }
    }

    fn index(self) -> usize {
        Role::ALL.iter().position(|&r| r == self).unwrap_or(0)
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// A naming convention for humanoid rigs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Family {
    /// BEAT and ZEGGS: `Hips`, `Spine`..`Spine3`, `LeftShoulder` (clavicle), `LeftArm`, `LeftForeArm`, `LeftHand`.
    BeatZeggs,
    /// Mixamo: the BEAT-like names behind a `mixamorig:` prefix.
    Mixamo,
    /// mocapbank / CMU-style: `Chest`, `LeftCollar`, `LeftShoulder` (upper arm), `LeftElbow`, `LeftWrist`.
    Mocapbank,
    /// Roles supplied by a user mapping file; the label is the file's `family` or its name.
    Custom(String),
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Family::BeatZeggs => f.write_str("BEAT/ZEGGS"),
            Family::Mixamo => f.write_str("Mixamo"),
            Family::Mocapbank => f.write_str("mocapbank"),
            Family::Custom(label) => write!(f, "custom ({label})"),
        }
    }
}

/// The joint index of every canonical role on one skeleton.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RoleMap {
    /// The family the roles came from.
    pub family: Family,
    joints: [usize; 13],
}

impl RoleMap {
    /// The joint that plays `role`.
    pub fn joint(&self, role: Role) -> usize {
        self.joints[role.index()]
    }
}

/// Candidate names per role for a built-in family, in order of preference.
fn candidates(family: &Family, role: Role) -> &'static [&'static str] {
    match family {
        Family::BeatZeggs | Family::Mixamo => match role {
            Role::Pelvis => &["Hips"],
            Role::Spine => &["Spine"],
            Role::Chest => &["Spine3", "Spine2", "Spine1"],
            Role::Neck => &["Neck"],
            Role::Head => &["Head"],
            Role::LeftClavicle => &["LeftShoulder"],
            Role::LeftUpperArm => &["LeftArm"],
            Role::LeftForearm => &["LeftForeArm"],
            Role::LeftHand => &["LeftHand"],
            Role::RightClavicle => &["RightShoulder"],
            Role::RightUpperArm => &["RightArm"],
            Role::RightForearm => &["RightForeArm"],
            Role::RightHand => &["RightHand"],
        },
        Family::Mocapbank => match role {
            Role::Pelvis => &["Hips"],
            Role::Spine => &["Chest"],
            Role::Chest => &["Chest4", "Chest3", "Chest2", "Chest"],
            Role::Neck => &["Neck"],
            Role::Head => &["Head"],
            Role::LeftClavicle => &["LeftCollar"],
            Role::LeftUpperArm => &["LeftShoulder"],
            Role::LeftForearm => &["LeftElbow"],
            Role::LeftHand => &["LeftWrist"],
            Role::RightClavicle => &["RightCollar"],
            Role::RightUpperArm => &["RightShoulder"],
            Role::RightForearm => &["RightElbow"],
            Role::RightHand => &["RightWrist"],
        },
        Family::Custom(_) => &[],
    }
}

/// The name with a Mixamo namespace prefix (`mixamorig:`, `mixamorig1:`...) removed, if any.
fn strip_mixamo(name: &str) -> Option<&str> {
    let rest = name.strip_prefix("mixamorig")?;
    let colon = rest.find(':')?;
    rest[..colon]
        .chars()
        .all(|c| c.is_ascii_digit())
        .then(|| &rest[colon + 1..])
}

/// Tries one built-in family; on failure returns the roles it could not find.
fn match_family(skeleton: &Skeleton, family: &Family) -> Result<RoleMap, Vec<Role>> {
    let names: Vec<Option<&str>> = skeleton
        .joints()
        .iter()
        .map(|j| match family {
            Family::Mixamo => strip_mixamo(&j.name),
            _ => (strip_mixamo(&j.name).is_none()).then_some(j.name.as_str()),
        })
        .collect();
    let mut joints = [0; 13];
    let mut missing = Vec::new();
    for role in Role::ALL {
        let found = candidates(family, role).iter().find_map(|want| {
            names
                .iter()
                .position(|n| n.is_some_and(|n| n.eq_ignore_ascii_case(want)))
        });
        match found {
            Some(j) => joints[role.index()] = j,
            None => missing.push(role),
        }
    }
    if missing.is_empty() {
        Ok(RoleMap {
            family: family.clone(),
            joints,
        })
    } else {
        Err(missing)
    }
}

/// Detects the skeleton's family and maps its joints to the canonical roles.
///
/// On failure the error lists, for every built-in family, the roles it could not find and the
/// joint names it looked for, so the user can write a mapping file.
pub fn detect_family(skeleton: &Skeleton) -> Result<RoleMap, MotionError> {
    let families = [Family::Mixamo, Family::BeatZeggs, Family::Mocapbank];
    let mut report = Vec::new();
    for family in &families {
        match match_family(skeleton, family) {
            Ok(map) => return Ok(map),
            Err(missing) => {
                let detail: Vec<String> = missing
                    .iter()
                    .map(|r| format!("{r} ({})", candidates(family, *r).join(" or ")))
                    .collect();
                report.push(format!("{family}: missing {}", detail.join(", ")));
            }
        }
    }
    Err(MotionError::UnknownFamily {
        report: report.join("; "),
    })
}

/// The user mapping file: one joint name per role.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MappingFile {
    family: Option<String>,
    roles: MappingRoles,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MappingRoles {
    pelvis: String,
    spine: String,
    chest: String,
    neck: String,
    head: String,
    left_clavicle: String,
    left_upper_arm: String,
    left_forearm: String,
    left_hand: String,
    right_clavicle: String,
    right_upper_arm: String,
    right_forearm: String,
    right_hand: String,
}

impl MappingRoles {
    fn name(&self, role: Role) -> &str {
        match role {
            Role::Pelvis => &self.pelvis,
            Role::Spine => &self.spine,
            Role::Chest => &self.chest,
            Role::Neck => &self.neck,
            Role::Head => &self.head,
            Role::LeftClavicle => &self.left_clavicle,
            Role::LeftUpperArm => &self.left_upper_arm,
            Role::LeftForearm => &self.left_forearm,
            Role::LeftHand => &self.left_hand,
            Role::RightClavicle => &self.right_clavicle,
            Role::RightUpperArm => &self.right_upper_arm,
            Role::RightForearm => &self.right_forearm,
            Role::RightHand => &self.right_hand,
        }
    }
}

/// Maps roles from a TOML mapping (`[roles]` with one joint name per role key, optional
/// `family` label); `source` names the mapping in errors.
pub fn roles_from_mapping(
    skeleton: &Skeleton,
    toml_text: &str,
    source: &str,
) -> Result<RoleMap, MotionError> {
    let file: MappingFile = toml::from_str(toml_text).map_err(|e| MotionError::Mapping {
        file: source.to_string(),
        message: e.to_string(),
    })?;
    let mut joints = [0; 13];
    let mut unknown = Vec::new();
    for role in Role::ALL {
        let name = file.roles.name(role);
        match skeleton.find(name) {
            Some(j) => joints[role.index()] = j,
            None => unknown.push(format!("{role} = {name:?}")),
        }
    }
    if !unknown.is_empty() {
        return Err(MotionError::Mapping {
            file: source.to_string(),
            message: format!(
                "no joint of the skeleton has these names: {}",
                unknown.join(", ")
            ),
        });
    }
    Ok(RoleMap {
        family: Family::Custom(file.family.unwrap_or_else(|| source.to_string())),
        joints,
    })
}

/// Reads a mapping file and maps the roles of `skeleton` with it.
pub fn roles_from_mapping_file(skeleton: &Skeleton, path: &Path) -> Result<RoleMap, MotionError> {
    let text = std::fs::read_to_string(path).map_err(|source| MotionError::Io {
        file: path.display().to_string(),
        source,
    })?;
    roles_from_mapping(skeleton, &text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::skeleton::Joint;
    use glam::DVec3;

    fn chain(names: &[&str]) -> Skeleton {
        Skeleton::new(
            names
                .iter()
                .enumerate()
                .map(|(i, n)| Joint {
                    name: n.to_string(),
                    parent: i.checked_sub(1),
                    offset: DVec3::X,
                    channels: vec![],
                    end_site: None,
                })
                .collect(),
        )
        .unwrap()
    }

    #[test]
    fn unknown_family_lists_what_is_missing() {
        let s = chain(&["root", "spine_01", "head"]);
        let message = detect_family(&s).unwrap_err().to_string();
        assert!(
            message.contains("BEAT/ZEGGS: missing pelvis (Hips)"),
            "{message}"
        );
        assert!(
            message.contains("left_upper_arm (LeftShoulder)"),
            "{message}"
        );
    }

    #[test]
    fn mapping_file_supplies_roles_and_refuses_bad_keys() {
        let names = [
            "root", "s1", "s2", "n", "h", "lc", "lu", "lf", "lh", "rc", "ru", "rf", "rh",
        ];
        let s = chain(&names);
        let mut toml = String::from("family = \"my rig\"\n[roles]\n");
        for (role, name) in Role::ALL.iter().zip(names) {
            toml.push_str(&format!("{} = \"{name}\"\n", role.key()));
        }
        let map = roles_from_mapping(&s, &toml, "map.toml").unwrap();
        assert_eq!(map.joint(Role::RightHand), 12);
        assert_eq!(map.family, Family::Custom("my rig".into()));

        let extra = format!("{toml}tail = \"x\"\n");
        let e = roles_from_mapping(&s, &extra, "map.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("map.toml") && e.contains("unknown field `tail`"),
            "{e}"
        );
        let wrong = toml.replace("\"rh\"", "\"nope\"");
        let e = roles_from_mapping(&s, &wrong, "map.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("right_hand = \"nope\""), "{e}");
        let short = toml.replace("right_hand = \"rh\"\n", "");
        let e = roles_from_mapping(&s, &short, "map.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing field `right_hand`"), "{e}");
    }

    #[test]
    fn mixamo_prefix_is_recognised_only_with_digits() {
        assert_eq!(strip_mixamo("mixamorig:Hips"), Some("Hips"));
        assert_eq!(strip_mixamo("mixamorig12:Hips"), Some("Hips"));
        assert_eq!(strip_mixamo("mixamorigX:Hips"), None);
        assert_eq!(strip_mixamo("Hips"), None);
    }
}
