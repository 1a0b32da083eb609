//! Retargeting a human clip (any supported skeleton family) to NAO's 14 upper-body joints.
//!
//! Direction based: the torso frame comes from the rest pose (up from pelvis to neck, left from
//! the right to the left shoulder), so left and right never flip whatever the rest pose (T-pose,
//! A-pose, arms down). Upper-arm and forearm directions in that frame give the shoulder and
//! elbow angles analytically; where a limit binds, damped least squares on the two directions
//! (faer) finds the in-limit posture whose arm points closest to the human's. The wrist yaw is
//! the hand's twist about the forearm relative to the rest pose, the head angles the head's
//! rotation relative to the chest, and the hands' open fraction comes from finger curl.

use faer::prelude::Solve;
use glam::{DMat3, DQuat, DVec3, EulerRot};

use super::RobotError;
use super::limits::{LimitReport, enforce_limits};
use super::nao::{Nao, idx};
use super::trajectory::NaoTrajectory;
use engine_core::motion::{Clip, Role, RoleMap, Skeleton, forward_kinematics_into};

/// Retargeting settings; every default is written in `assets/config/retarget.toml`.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RetargetConfig {
    /// Fraction of each joint's URDF velocity limit the trajectory may use (0, 2/3].
    pub speed_fraction: f64,
    /// Open fraction of the hands when the skeleton has no fingers.
    pub default_hand_open: f64,
    /// Finger curl (radians, mean per finger joint) at which a hand counts as closed.
    pub closed_curl: f64,
    /// Refine arm angles by damped least squares where a limit binds.
    pub refine: bool,
    /// Least distance (metres) between an arm and another body part or the other arm.
    pub clearance: f64,
}

impl Default for RetargetConfig {
    fn default() -> Self {
        RetargetConfig {
            speed_fraction: 0.6,
            default_hand_open: 0.5,
            closed_curl: 1.2,
            refine: true,
            clearance: super::collision::DEFAULT_CLEARANCE,
        }
    }
}

impl RetargetConfig {
    /// Checks the ranges, naming the field that is off.
    pub fn validate(&self) -> Result<(), RobotError> {
        let bad = |field: &str, expected: &str, found: f64| {
            Err(RobotError::Config(format!(
                "{field} must be {expected}, found {found}"
            )))
        };
        if !(self.speed_fraction > 0.0 && self.speed_fraction <= 2.0 / 3.0) {
            return bad("speed_fraction", "in (0, 0.667]", self.speed_fraction);
        }
        if !(0.0..=1.0).contains(&self.default_hand_open) {
            return bad("default_hand_open", "in [0, 1]", self.default_hand_open);
        }
        if !(self.closed_curl > 0.0 && self.closed_curl.is_finite()) {
            return bad(
                "closed_curl",
                "a positive angle in radians",
                self.closed_curl,
            );
        }
        let most = super::collision::MAX_CLEARANCE;
        if !(self.clearance.is_finite() && (0.0..=most).contains(&self.clearance)) {
            return bad(
                "clearance",
                &format!("in [0, {most}] metres"),
                self.clearance,
            );
        }
        Ok(())
    }
}

/// Raw (unenforced) NAO angles for every frame, plus the enforced trajectory and its report.
#[derive(Debug, Clone)]
pub struct Retargeted {
    /// Safe trajectory, ready for export.
    pub trajectory: NaoTrajectory,
    /// What the safety layer changed.
    pub report: LimitReport,
    /// Angles before the safety layer, one row per frame.
    pub raw: Vec<[f64; 14]>,
}

/// Calibration of one skeleton: its rest-pose torso frame and rest relations.
#[derive(Debug, Clone)]
struct Calibration {
    roles: RoleMap,
    /// `world_from_torso` at rest (columns: forward, left, up).
    torso_rest: DQuat,
    chest_rest: DQuat,
    head_in_torso_rest: DQuat,
    /// Per arm: rest relation forearm -> hand, the forearm bone axis in the forearm's frame,
    /// and finger chains below the hand (joint, child) with their rest bend.
    arms: [ArmRest; 2],
}

#[derive(Debug, Clone)]
struct ArmRest {
    hand_in_forearm: DQuat,
    forearm_axis: DVec3,
    fingers: Vec<(usize, usize, usize)>,
    finger_rest_bend: f64,
}

fn calibrate(skeleton: &Skeleton, roles: RoleMap) -> Result<Calibration, RobotError> {
    let n = skeleton.len();
    let (mut p, mut q) = (vec![DVec3::ZERO; n], vec![DQuat::IDENTITY; n]);
    forward_kinematics_into(skeleton, &skeleton.rest_frame(), &mut p, &mut q);
    let at = |r: Role| p[roles.joint(r)];
    let up = (at(Role::Neck) - at(Role::Pelvis)).normalize_or_zero();
    let across = at(Role::LeftUpperArm) - at(Role::RightUpperArm);
    let left = (across - up * up.dot(across)).normalize_or_zero();
    if up == DVec3::ZERO || left == DVec3::ZERO {
        return Err(RobotError::Calibration(
            "the rest pose has no torso: the neck sits on the pelvis or the shoulders coincide"
                .into(),
        ));
    }
    let forward = left.cross(up);
    let torso_rest = DQuat::from_mat3(&DMat3::from_cols(forward, left, up)).normalize();
    let chest_rest = q[roles.joint(Role::Chest)];
    let head_in_torso_rest = torso_rest.inverse() * q[roles.joint(Role::Head)];
    let arm = |forearm: Role, hand: Role| -> ArmRest {
        let (f, h) = (roles.joint(forearm), roles.joint(hand));
        let axis = skeleton.joints()[h].offset.normalize_or(DVec3::X);
        let mut fingers = Vec::new();
        for (j, joint) in skeleton.joints().iter().enumerate() {
            if let Some(parent) = joint.parent
                && parent != h
                && descends_from(skeleton, parent, h)
                && let Some(child) = skeleton.children(j).next()
            {
                fingers.push((parent, j, child));
            }
        }
        let finger_rest_bend = mean_bend(&p, &fingers);
        ArmRest {
            hand_in_forearm: q[f].inverse() * q[h],
            forearm_axis: axis,
            fingers,
            finger_rest_bend,
        }
    };
    let arms = [
        arm(Role::LeftForearm, Role::LeftHand),
        arm(Role::RightForearm, Role::RightHand),
    ];
    Ok(Calibration {
        roles,
        torso_rest,
        chest_rest,
        head_in_torso_rest,
        arms,
    })
}

fn descends_from(skeleton: &Skeleton, mut joint: usize, ancestor: usize) -> bool {
    while let Some(parent) = skeleton.joints()[joint].parent {
        if parent == ancestor {
            return true;
        }
        joint = parent;
    }
    false
}

/// Mean angle between consecutive finger bones (grandparent->parent vs parent->joint).
fn mean_bend(p: &[DVec3], fingers: &[(usize, usize, usize)]) -> f64 {
    if fingers.is_empty() {
        return 0.0;
    }
    let total: f64 = fingers
        .iter()
        .map(|&(a, b, c)| {
            let (u, v) = (p[b] - p[a], p[c] - p[b]);
            if u.length() < 1e-9 || v.length() < 1e-9 {
                0.0
            } else {
                u.angle_between(v)
            }
        })
        .sum();
    total / fingers.len() as f64
}

/// Unit direction of NAO's upper arm and forearm (torso frame) for shoulder pitch/roll and
/// elbow yaw/roll: the X axes of the bicep and forearm links, along which NAO's arm shells run
/// (the 15 mm elbow offset moves the elbow sideways, not the arm's axis).
fn arm_directions(t: [f64; 4]) -> (DVec3, DVec3) {
    let bicep = DQuat::from_rotation_y(t[0]) * DQuat::from_rotation_z(t[1]);
    let forearm = bicep * DQuat::from_rotation_x(t[2]) * DQuat::from_rotation_z(t[3]);
    (bicep * DVec3::X, forearm * DVec3::X)
}

/// Analytic shoulder and elbow angles for upper-arm `u` and forearm `f` (unit, torso frame).
/// `previous_yaw` keeps the elbow yaw continuous where the elbow is nearly straight.
fn analytic_arm(side: f64, u: DVec3, f: DVec3, previous_yaw: f64) -> [f64; 4] {
    let roll = u.y.clamp(-1.0, 1.0).asin();
    let pitch = if u.x.abs() + u.z.abs() < 1e-9 {
        0.0
    } else {
        (-u.z).atan2(u.x)
    };
    let bicep = DQuat::from_rotation_y(pitch) * DQuat::from_rotation_z(roll);
    let fb = bicep.inverse() * f;
    let bend = fb.x.clamp(-1.0, 1.0).acos();
    let elbow_roll = -side * bend;
    let raw_yaw = if side > 0.0 {
        (-fb.z).atan2(-fb.y)
    } else {
        fb.z.atan2(fb.y)
    };
    let raw_yaw = unwrap_near(raw_yaw, previous_yaw);
    let weight = (bend.sin() / 15f64.to_radians().sin()).clamp(0.0, 1.0);
    let yaw = weight * raw_yaw + (1.0 - weight) * previous_yaw;
    [pitch, roll, yaw, elbow_roll]
}

fn unwrap_near(angle: f64, reference: f64) -> f64 {
    use std::f64::consts::TAU;
    angle + TAU * ((reference - angle) / TAU).round()
}

/// Squared direction error below which a clamped posture needs no refinement (about 0.5 degree).
const GOOD_ENOUGH: f64 = 7.5e-5;

/// Jacobian (6 x 4) of the two arm directions with respect to the four arm angles: each joint
/// turns every direction below it about its world axis, so the column is `axis x direction`.
fn arm_jacobian(t: [f64; 4]) -> faer::Mat<f64> {
    let pitch = DQuat::from_rotation_y(t[0]);
    let bicep = pitch * DQuat::from_rotation_z(t[1]);
    let elbow = bicep * DQuat::from_rotation_x(t[2]);
    let (a, b) = arm_directions(t);
    let axes = [
        DVec3::Y,
        pitch * DVec3::Z,
        bicep * DVec3::X,
        elbow * DVec3::Z,
    ];
    faer::Mat::from_fn(6, 4, |row, k| {
        let moves_upper_arm = k < 2;
        let d = if row < 3 {
            if moves_upper_arm {
                axes[k].cross(a)
            } else {
                DVec3::ZERO
            }
        } else {
            axes[k].cross(b)
        };
        d[row % 3]
    })
}

/// Damped least squares on the two arm directions within the joint limits (projected steps).
fn refine_arm(u: DVec3, f: DVec3, start: [f64; 4], lower: [f64; 4], upper: [f64; 4]) -> [f64; 4] {
    let clamp = |t: [f64; 4]| std::array::from_fn::<f64, 4, _>(|i| t[i].clamp(lower[i], upper[i]));
    let residual = |t: [f64; 4]| {
        let (a, b) = arm_directions(t);
        [u - a, f - b]
    };
    let cost = |r: &[DVec3; 2]| r[0].length_squared() + r[1].length_squared();
    let mut theta = clamp(start);
    let mut r = residual(theta);
    let mut c = cost(&r);
    let mut damping = 0.05;
    for _ in 0..20 {
        if c < GOOD_ENOUGH {
            break;
        }
        let jac = arm_jacobian(theta);
        let e = faer::Mat::<f64>::from_fn(6, 1, |row, _| r[row / 3][row % 3]);
        let jt = jac.transpose();
        let mut normal = jt * &jac;
        for k in 0..4 {
            normal[(k, k)] += damping * damping;
        }
        let step = normal.partial_piv_lu().solve(jt * &e);
        let candidate = clamp(std::array::from_fn(|k| theta[k] + step[(k, 0)]));
        let rc = residual(candidate);
        let cc = cost(&rc);
        if cc < c {
            let converged = c - cc < 1e-6 * c;
            theta = candidate;
            r = rc;
            c = cc;
            damping = (damping * 0.5).max(1e-4);
            if converged {
                break;
            }
        } else {
            damping *= 4.0;
            if damping > 10.0 {
                break;
            }
        }
    }
    theta
}

/// Twist angle of `q` about unit `axis`.
fn twist_about(q: DQuat, axis: DVec3) -> f64 {
    let v = DVec3::new(q.x, q.y, q.z);
    2.0 * v.dot(axis).atan2(q.w)
}

/// A retargeter bound to one skeleton: calibrate once, then map frames.
#[derive(Debug, Clone)]
pub struct Retargeter {
    nao: Nao,
    config: RetargetConfig,
    calibration: Calibration,
    skeleton: Skeleton,
}

impl Retargeter {
    /// Calibrates on the skeleton's rest pose.
    pub fn new(
        nao: Nao,
        skeleton: &Skeleton,
        roles: RoleMap,
        config: RetargetConfig,
    ) -> Result<Retargeter, RobotError> {
        config.validate()?;
        let mut nao = nao;
        nao.set_clearance(config.clearance)?;
        let calibration = calibrate(skeleton, roles)?;
        Ok(Retargeter {
            nao,
            config,
            calibration,
            skeleton: skeleton.clone(),
        })
    }

    /// The robot.
    pub fn nao(&self) -> &Nao {
        &self.nao
    }

    /// NAO angles (before the safety layer) for every frame of `clip`.
    pub fn raw_angles(&self, clip: &Clip) -> Vec<[f64; 14]> {
        self.raw_angles_after(clip, [0.0; 14])
    }

    /// [`Retargeter::raw_angles`] of a clip that continues frames already retargeted, the last
    /// of which gave `previous`: angle branches (elbow and wrist yaw) follow on from it, so a
    /// motion retargeted piece by piece gives the angles of the whole.
    pub fn raw_angles_after(&self, clip: &Clip, previous: [f64; 14]) -> Vec<[f64; 14]> {
        let n = self.skeleton.len();
        let (mut p, mut q) = (vec![DVec3::ZERO; n], vec![DQuat::IDENTITY; n]);
        let mut previous = previous;
        let mut out = Vec::with_capacity(clip.frame_count());
        for frame in clip.frames() {
            forward_kinematics_into(&self.skeleton, frame, &mut p, &mut q);
            let angles = self.frame_angles(&p, &q, &previous);
            previous = angles;
            out.push(angles);
        }
        out
    }

    /// `world_from_torso` for one frame's joint orientations.
    fn torso(&self, q: &[DQuat]) -> DQuat {
        let c = &self.calibration;
        (q[c.roles.joint(Role::Chest)] * c.chest_rest.inverse() * c.torso_rest).normalize()
    }

    /// The human's unit arm directions in NAO's torso frame for every frame of `clip`:
    /// left upper arm, left forearm, right upper arm, right forearm. What the robot's arm
    /// directions are compared with.
    pub fn human_arm_directions(&self, clip: &Clip) -> Vec<[DVec3; 4]> {
        let n = self.skeleton.len();
        let (mut p, mut q) = (vec![DVec3::ZERO; n], vec![DQuat::IDENTITY; n]);
        let j = |r: Role| self.calibration.roles.joint(r);
        clip.frames()
            .map(|frame| {
                forward_kinematics_into(&self.skeleton, frame, &mut p, &mut q);
                let to_torso = self.torso(&q).inverse();
                let dir =
                    |a: Role, b: Role| (to_torso * (p[j(b)] - p[j(a)])).normalize_or(DVec3::X);
                [
                    dir(Role::LeftUpperArm, Role::LeftForearm),
                    dir(Role::LeftForearm, Role::LeftHand),
                    dir(Role::RightUpperArm, Role::RightForearm),
                    dir(Role::RightForearm, Role::RightHand),
                ]
            })
            .collect()
    }

    fn frame_angles(&self, p: &[DVec3], q: &[DQuat], previous: &[f64; 14]) -> [f64; 14] {
        let c = &self.calibration;
        let j = |r: Role| c.roles.joint(r);
        let to_torso = self.torso(q).inverse();
        let mut out = [0.0; 14];

        // The head's rotation since rest, relative to the torso, in torso axes: yaw, then pitch.
        let head_delta = (to_torso * q[j(Role::Head)]) * c.head_in_torso_rest.inverse();
        let (yaw, pitch, _roll) = head_delta.to_euler(EulerRot::ZYX);
        out[idx::HEAD_YAW] = yaw;
        out[idx::HEAD_PITCH] = pitch;

        let sides = [
            (
                1.0,
                idx::LEFT_ARM,
                [Role::LeftUpperArm, Role::LeftForearm, Role::LeftHand],
                0,
            ),
            (
                -1.0,
                idx::RIGHT_ARM,
                [Role::RightUpperArm, Role::RightForearm, Role::RightHand],
                1,
            ),
        ];
        for (side, base, [shoulder, elbow, wrist], arm) in sides {
            let dir = |a: Role, b: Role| (to_torso * (p[j(b)] - p[j(a)])).normalize_or(DVec3::X);
            let u = dir(shoulder, elbow);
            let f = dir(elbow, wrist);
            let mut t = analytic_arm(side, u, f, previous[base + idx::ELBOW_YAW]);
            let lim = |k: usize| self.nao.limits[base + k];
            let lower = [0, 1, 2, 3].map(|k| lim(k).lower);
            let upper = [0, 1, 2, 3].map(|k| lim(k).upper);
            let binds = (0..4).any(|k| t[k] < lower[k] || t[k] > upper[k]);
            if binds && self.config.refine {
                t = refine_arm(u, f, t, lower, upper);
            }
            out[base..base + 4].copy_from_slice(&t);

            let rest = &c.arms[arm];
            let rel = q[j(elbow)].inverse() * q[j(wrist)];
            let delta = rest.hand_in_forearm.inverse() * rel;
            // The forearm bone axis, carried into the hand's rest frame where `delta` acts.
            let axis = rest.hand_in_forearm.inverse() * rest.forearm_axis;
            out[base + idx::WRIST_YAW] =
                unwrap_near(twist_about(delta, axis), previous[base + idx::WRIST_YAW]);

            out[base + idx::HAND] = if rest.fingers.is_empty() {
                self.config.default_hand_open
            } else {
                let curl = (mean_bend(p, &rest.fingers) - rest.finger_rest_bend).max(0.0);
                (1.0 - curl / self.config.closed_curl).clamp(0.0, 1.0)
            };
        }
        out
    }

    /// Retargets a clip and runs the safety layer.
    pub fn retarget(&self, clip: &Clip) -> Result<Retargeted, RobotError> {
        let raw = self.raw_angles(clip);
        let (trajectory, report) = enforce_limits(
            &self.nao,
            &raw,
            clip.frame_time(),
            self.config.speed_fraction,
        )?;
        Ok(Retargeted {
            trajectory,
            report,
            raw,
        })
    }
}

/// The default settings as shipped in `assets/config/retarget.toml`.
pub const DEFAULT_CONFIG_TOML: &str = include_str!("../../../../assets/config/retarget.toml");

impl RetargetConfig {
    /// Parses a TOML config; `source` names it in errors. Missing keys take their defaults.
    pub fn from_toml(text: &str, source: &str) -> Result<RetargetConfig, RobotError> {
        let config: RetargetConfig =
            toml::from_str(text).map_err(|e| RobotError::Config(format!("{source}: {e}")))?;
        config.validate()?;
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_config_equals_the_defaults() {
        assert_eq!(
            RetargetConfig::from_toml(DEFAULT_CONFIG_TOML, "retarget.toml").unwrap(),
            RetargetConfig::default()
        );
    }

    #[test]
    fn bad_configs_name_the_field() {
        let e = RetargetConfig::from_toml("speed_fraction = 0.9", "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed_fraction must be in (0, 0.667]"), "{e}");
        let e = RetargetConfig::from_toml("speed = 0.5", "c.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.toml") && e.contains("unknown field `speed`"),
            "{e}"
        );
    }

    #[test]
    fn analytic_arm_reproduces_the_directions_it_was_given() {
        for side in [1.0, -1.0] {
            for t in [
                [0.3, 0.2 * side, -0.4, -0.7 * side],
                [1.2, -0.1 * side, 1.0, -1.2 * side],
            ] {
                let (u, f) = arm_directions(t);
                let back = analytic_arm(side, u, f, t[2]);
                let (u2, f2) = arm_directions(back);
                assert!(
                    (u - u2).length() < 1e-9 && (f - f2).length() < 1e-9,
                    "{t:?} -> {back:?}"
                );
                for k in 0..4 {
                    assert!((back[k] - t[k]).abs() < 1e-9, "{t:?} -> {back:?}");
                }
            }
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let t = [0.4, -0.3, 0.7, -0.9];
        let jac = arm_jacobian(t);
        let h = 1e-7;
        for k in 0..4 {
            let mut tk = t;
            tk[k] += h;
            let (a, b) = arm_directions(tk);
            let (a0, b0) = arm_directions(t);
            let d = [(a - a0) / h, (b - b0) / h];
            for row in 0..6 {
                assert!(
                    (jac[(row, k)] - d[row / 3][row % 3]).abs() < 1e-5,
                    "row {row} col {k}"
                );
            }
        }
    }

    #[test]
    fn refinement_keeps_the_direction_where_a_limit_binds() {
        // Upper arm straight sideways (T-pose) is past the 76 degree roll limit.
        let side = 1.0;
        let u = DVec3::Y;
        let f = DVec3::Y;
        let start = analytic_arm(side, u, f, 0.0);
        let lower = [-2.08567, -0.314159, -2.08567, -1.54462];
        let upper = [2.08567, 1.32645, 2.08567, -0.0349066];
        let clamped: [f64; 4] = std::array::from_fn(|i| start[i].clamp(lower[i], upper[i]));
        let refined = refine_arm(u, f, start, lower, upper);
        let err = |t: [f64; 4]| {
            let (a, b) = arm_directions(t);
            a.angle_between(u) + b.angle_between(f)
        };
        assert!(err(refined) <= err(clamped) + 1e-12);
        for i in 0..4 {
            assert!(refined[i] >= lower[i] && refined[i] <= upper[i]);
        }
    }
}
