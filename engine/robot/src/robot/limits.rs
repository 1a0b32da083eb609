//! The safety layer: position limits, velocity limits and the head coupling table, enforced on
//! every trajectory before it can be exported, and an independent checker of the result.
//!
//! Each frame is clamped to the joint range, the head yaw is velocity-limited, the head pitch is
//! clamped to the coupling range at that yaw and velocity-limited toward it, and every other
//! joint is velocity-limited. Because the coupling bounds move at most 0.46 degree of pitch per
//! degree of yaw, less than the pitch/yaw velocity ratio, the last clamp never breaks the
//! pitch velocity limit. Where the straight head path between two keys would cut a convex
//! corner of the coupling table, the yaw step is shortened. The first key is placed late enough
//! that NAO can reach it from any in-range posture within the same velocity budget; that
//! lead-in path is NAOqi's, which clamps head commands to the table itself.

use std::fmt;

use super::RobotError;
use super::collision::ARM_JOINTS;
use super::nao::{Nao, UPPER_BODY, head_pitch_range, idx};
use super::trajectory::NaoTrajectory;

/// Changes smaller than this (radians) are not reported: rounding between the coupling table
/// in degrees and the URDF limits in radians.
const REPORT_THRESHOLD: f64 = 1e-6;

/// Which limit a change enforced.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LimitKind {
    /// The joint's position range.
    Position,
    /// The joint's velocity limit (times the speed fraction).
    Velocity,
    /// The head yaw/pitch coupling table.
    HeadCoupling,
    /// The self-collision clearance between body parts.
    SelfCollision,
}

impl fmt::Display for LimitKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LimitKind::Position => "position limit",
            LimitKind::Velocity => "velocity limit",
            LimitKind::HeadCoupling => "head coupling",
            LimitKind::SelfCollision => "self-collision clearance",
        })
    }
}

/// One change the safety layer made.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitEvent {
    /// Index in [`UPPER_BODY`].
    pub joint: usize,
    /// Frame index.
    pub frame: usize,
    /// Time of the key, seconds.
    pub time: f64,
    /// The limit that bound.
    pub kind: LimitKind,
    /// Value asked for (radians, or open fraction for hands).
    pub requested: f64,
    /// Value delivered.
    pub delivered: f64,
}

/// Every change the safety layer made to a trajectory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LimitReport {
    /// The changes, in frame order.
    pub events: Vec<LimitEvent>,
}

impl LimitReport {
    /// True when nothing was changed.
    pub fn is_clean(&self) -> bool {
        self.events.is_empty()
    }

    /// Per joint: the number of frames changed and the largest change.
    pub fn summary(&self) -> Vec<(&'static str, usize, f64)> {
        let mut rows = Vec::new();
        for (j, name) in UPPER_BODY.iter().enumerate() {
            let events: Vec<&LimitEvent> = self.events.iter().filter(|e| e.joint == j).collect();
            if !events.is_empty() {
                let mut frames: Vec<usize> = events.iter().map(|e| e.frame).collect();
                frames.dedup();
                let worst = events
                    .iter()
                    .map(|e| (e.requested - e.delivered).abs())
                    .fold(0.0, f64::max);
                rows.push((*name, frames.len(), worst));
            }
        }
        rows
    }
}

impl fmt::Display for LimitReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_clean() {
            return writeln!(f, "limit report: no joint was changed");
        }
        writeln!(f, "limit report: {} changes", self.events.len())?;
        for (name, frames, worst) in self.summary() {
            writeln!(
                f,
                "  {name:<15} {frames:>5} frames changed, largest change {:.2} deg",
                worst.to_degrees()
            )?;
        }
        for e in self.events.iter().take(20) {
            writeln!(
                f,
                "  t={:7.3}s frame {:>5} {:<15} {}: {:.4} -> {:.4}",
                e.time, e.frame, UPPER_BODY[e.joint], e.kind, e.requested, e.delivered
            )?;
        }
        if self.events.len() > 20 {
            writeln!(f, "  ... {} more", self.events.len() - 20)?;
        }
        Ok(())
    }
}

/// Time NAO needs to reach any in-range posture of the upper body at `speed_fraction` of its
/// velocity limits: the time of the first key.
pub fn lead_in(nao: &Nao, speed_fraction: f64) -> f64 {
    nao.limits
        .iter()
        .map(|l| (l.upper - l.lower) / (l.velocity * speed_fraction))
        .fold(0.0, f64::max)
}

/// Applies the safety layer to raw per-frame angles sampled every `frame_time` seconds.
pub fn enforce_limits(
    nao: &Nao,
    raw: &[[f64; 14]],
    frame_time: f64,
    speed_fraction: f64,
) -> Result<(NaoTrajectory, LimitReport), RobotError> {
    let mut enforcer = LimitEnforcer::new(nao, frame_time, speed_fraction, None)?;
    let angles: Vec<[f64; 14]> = raw.iter().map(|r| enforcer.push(r)).collect();
    let times = (0..angles.len()).map(|f| enforcer.time_of(f)).collect();
    let trajectory = NaoTrajectory::new(times, angles, speed_fraction)?;
    Ok((trajectory, enforcer.into_report()))
}

/// The safety layer frame by frame, for motion that arrives in pieces (streaming): each raw
/// posture is clamped to the joint limits and the head coupling table and moved at most one
/// frame's velocity step from the posture before it.
#[derive(Debug, Clone)]
pub struct LimitEnforcer {
    nao: Nao,
    frame_time: f64,
    speed_fraction: f64,
    start: f64,
    previous: Option<[f64; 14]>,
    /// The least clearance the next move may come to: the configured clearance, or less while
    /// the robot is still inside it after starting there (`from`); it never decreases.
    collision_floor: f64,
    frame: usize,
    report: LimitReport,
}

impl LimitEnforcer {
    /// A safety layer for frames every `frame_time` seconds at `speed_fraction` of the velocity
    /// limits. `from` is where the robot already is (the first frame is then limited by the
    /// velocity step from it); with none, the first frame is reached over the lead-in.
    pub fn new(
        nao: &Nao,
        frame_time: f64,
        speed_fraction: f64,
        from: Option<[f64; 14]>,
    ) -> Result<LimitEnforcer, RobotError> {
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(RobotError::Trajectory(format!(
                "frame time must be positive, found {frame_time}"
            )));
        }
        if !(speed_fraction > 0.0 && speed_fraction <= 1.0) {
            return Err(RobotError::Trajectory(format!(
                "speed fraction must be in (0, 1], found {speed_fraction}"
            )));
        }
        Ok(LimitEnforcer {
            nao: nao.clone(),
            frame_time,
            speed_fraction,
            start: lead_in(nao, speed_fraction),
            previous: from,
            collision_floor: from.map_or(nao.collision.clearance, |p| {
                let distance = nao.contact(&p).distance;
                raised_floor(
                    nao.collision.clearance,
                    f64::NEG_INFINITY,
                    distance,
                    FLOOR_SLACK,
                )
            }),
            frame: 0,
            report: LimitReport::default(),
        })
    }

    /// The time of frame `frame` in the whole trajectory: the lead-in, then one frame time
    /// per frame.
    pub fn time_of(&self, frame: usize) -> f64 {
        self.start + frame as f64 * self.frame_time
    }

    /// The last safe posture.
    pub fn last(&self) -> Option<[f64; 14]> {
        self.previous
    }

    /// What the layer changed.
    pub fn into_report(self) -> LimitReport {
        self.report
    }

    /// Raises the collision floor after the key `out` (once at the clearance it stays there,
    /// and no distance is needed).
    fn raise_collision_floor(&mut self, out: &[f64; 14]) {
        let clearance = self.nao.collision.clearance;
        if self.collision_floor < clearance {
            let distance = self.nao.contact(out).distance;
            self.collision_floor =
                raised_floor(clearance, self.collision_floor, distance, FLOOR_SLACK);
        }
    }

    /// The safe posture for the next frame's raw angles.
    pub fn push(&mut self, requested: &[f64; 14]) -> [f64; 14] {
        let nao = &self.nao;
        let frame = self.frame;
        let time = self.time_of(frame);
        let frame_time = self.frame_time;
        let speed_fraction = self.speed_fraction;
        let report = &mut self.report;
        let mut note = |joint: usize, kind: LimitKind, requested: f64, delivered: f64| {
            if (requested - delivered).abs() > REPORT_THRESHOLD || !requested.is_finite() {
                report.events.push(LimitEvent {
                    joint,
                    frame,
                    time,
                    kind,
                    requested,
                    delivered,
                });
            }
        };
        let previous = self.previous;
        let mut out = [0.0; 14];
        for j in 0..14 {
            let l = nao.limits[j];
            let value = if requested[j].is_finite() {
                requested[j]
            } else {
                previous.map_or(l.lower.max(0.0).min(l.upper), |p| p[j])
            };
            let clamped = value.clamp(l.lower, l.upper);
            note(j, LimitKind::Position, requested[j], clamped);
            out[j] = clamped;
        }
        let mut out = clear_of_collision(nao, out, &mut note);
        let step = |j: usize| nao.limits[j].velocity * speed_fraction * frame_time;
        let limit_speed =
            |j: usize, target: f64, note: &mut dyn FnMut(usize, LimitKind, f64, f64)| -> f64 {
                match previous {
                    Some(p) => {
                        let v = target.clamp(p[j] - step(j), p[j] + step(j));
                        note(j, LimitKind::Velocity, target, v);
                        v
                    }
                    None => target,
                }
            };
        let wanted_yaw = limit_speed(idx::HEAD_YAW, out[idx::HEAD_YAW], &mut note);
        let wanted_pitch = out[idx::HEAD_PITCH];
        // Head pitch at a yaw: clamped to the coupling range there, velocity-limited, clamped again.
        let pitch_at = |yaw: f64, note: &mut dyn FnMut(usize, LimitKind, f64, f64)| {
            let (lo, hi) = head_pitch_range(yaw);
            let coupled = wanted_pitch.clamp(lo, hi);
            note(
                idx::HEAD_PITCH,
                LimitKind::HeadCoupling,
                wanted_pitch,
                coupled,
            );
            limit_speed(idx::HEAD_PITCH, coupled, note).clamp(lo, hi)
        };
        // Both interpolations NAOqi runs move yaw and pitch along the straight segment between
        // keys; where that segment would cut a corner of the coupling table, shorten the yaw step.
        let mut yaw = wanted_yaw;
        if let Some(p) = previous {
            for halving in 0..=30 {
                if halving == 30 {
                    yaw = p[idx::HEAD_YAW];
                }
                let mut quiet = |_: usize, _: LimitKind, _: f64, _: f64| {};
                let pitch = pitch_at(yaw, &mut quiet);
                if segment_respects_coupling(p[idx::HEAD_YAW], p[idx::HEAD_PITCH], yaw, pitch) {
                    break;
                }
                yaw = p[idx::HEAD_YAW] + (yaw - p[idx::HEAD_YAW]) * 0.5;
            }
            note(idx::HEAD_YAW, LimitKind::HeadCoupling, wanted_yaw, yaw);
        }
        out[idx::HEAD_PITCH] = pitch_at(yaw, &mut note);
        out[idx::HEAD_YAW] = yaw;
        for (j, value) in out.iter_mut().enumerate().skip(2) {
            *value = limit_speed(j, *value, &mut note);
        }
        let steps: [f64; 14] = std::array::from_fn(step);
        let out = keep_path_clear(
            nao,
            previous,
            out,
            (self.collision_floor, &steps),
            &mut note,
        );
        self.raise_collision_floor(&out);
        self.previous = Some(out);
        self.frame += 1;
        out
    }
}

/// Margin (metres) above the clearance that collision corrections aim for, so that the paths
/// between corrected keys stay clear.
const COLLISION_MARGIN: f64 = 0.002;

/// The posture near `posture` that keeps the clearance plus a margin, the arms pointing as
/// nearly as they can where they pointed ([`Nao::resolve_collision`]); `posture` itself when
/// it is clear or no such posture is found nearby (the path check after the velocity limit
/// then holds the robot).
fn clear_of_collision(
    nao: &Nao,
    posture: [f64; 14],
    note: &mut dyn FnMut(usize, LimitKind, f64, f64),
) -> [f64; 14] {
    let target = nao.collision.clearance + COLLISION_MARGIN;
    if nao.contact(&posture).distance >= target {
        return posture;
    }
    let Some(clear) = nao.resolve_collision(&posture, target) else {
        return posture;
    };
    for j in ARM_JOINTS {
        note(j, LimitKind::SelfCollision, posture[j], clear[j]);
    }
    clear
}

/// The collision floor after a key at `distance` from the nearest body part: it only rises,
/// `slack` below the distance reached, and never above `clearance`. From no key (`floor` minus
/// infinity) it is the starting floor of a robot that may begin inside the clearance.
fn raised_floor(clearance: f64, floor: f64, distance: f64, slack: f64) -> f64 {
    clearance.min(floor.max(distance - slack))
}

/// The arms hanging beside the body, clear of it (values of [`ARM_JOINTS`]): where a first
/// key is inside the clearance and no correction is found, its arms are replaced by these.
const ARMS_AT_REST: [f64; 10] = [1.57, 0.15, 0.0, -0.035, 0.0, 1.57, -0.15, 0.0, 0.035, 0.0];

/// How much closer than its starting distance a robot that starts inside the clearance may
/// come on its way out (metres): room for the path bound to prove a move out.
const FLOOR_SLACK: f64 = 2e-3;

/// How far above the path floor every key stays (metres): a path from a key exactly at the
/// floor could never be proven clear by the Lipschitz bound, and the robot would freeze.
const KEY_MARGIN: f64 = 1e-3;

/// The move from `previous` toward `next` whose keys stay [`KEY_MARGIN`] above `floor` and
/// whose straight path stays above `floor` all the way, each joint moving at most its `steps`
/// entry: the whole move when that holds; else `next` pushed out of the clearance from part of
/// the way there and limited to the steps again (sliding along the other body part instead of
/// through it); else the longest such fraction of the move (halving), else no move. A first
/// key (no `previous`) inside the clearance gets resting arms.
fn keep_path_clear(
    nao: &Nao,
    previous: Option<[f64; 14]>,
    next: [f64; 14],
    (floor, steps): (f64, &[f64; 14]),
    note: &mut dyn FnMut(usize, LimitKind, f64, f64),
) -> [f64; 14] {
    let clearance = nao.collision.clearance;
    let chosen = match previous {
        None if nao.contact(&next).distance < floor + KEY_MARGIN => {
            let mut rest = next;
            for (&j, &value) in ARM_JOINTS.iter().zip(&ARMS_AT_REST) {
                rest[j] = value;
            }
            rest
        }
        None => next,
        Some(p) => {
            let fits = |c: &[f64; 14]| {
                nao.contact(c).distance >= floor + KEY_MARGIN && nao.path_clear(&p, c, floor)
            };
            let toward =
                |s: f64| -> [f64; 14] { std::array::from_fn(|j| p[j] + s * (next[j] - p[j])) };
            // Part of the way there, pushed out of the clearance from where it is: the side of
            // the other body part the robot is on, not the side the target is on.
            let slide = |s: f64| {
                nao.resolve_collision(&toward(s), clearance + COLLISION_MARGIN)
                    .map(|c| -> [f64; 14] {
                        std::array::from_fn(|j| c[j].clamp(p[j] - steps[j], p[j] + steps[j]))
                    })
                    .filter(fits)
            };
            let halving = || {
                (1..=10)
                    .map(|k| toward(0.5f64.powi(k)))
                    .find(|c| fits(c))
                    .unwrap_or(p)
            };
            if fits(&next) {
                next
            } else {
                [1.0, 0.5, 0.25, 0.125]
                    .into_iter()
                    .find_map(slide)
                    .unwrap_or_else(halving)
            }
        }
    };
    for j in 0..14 {
        note(j, LimitKind::SelfCollision, next[j], chosen[j]);
    }
    chosen
}

/// True when the straight segment from (yaw0, pitch0) to (yaw1, pitch1) stays within the head
/// coupling range: the range is piecewise linear in |yaw|, so checking the table's corners that
/// the segment crosses suffices.
pub fn segment_respects_coupling(yaw0: f64, pitch0: f64, yaw1: f64, pitch1: f64) -> bool {
    const TOLERANCE: f64 = 1e-9;
    let (lo, hi) = (yaw0.min(yaw1), yaw0.max(yaw1));
    for corner in super::nao::head_coupling_corners() {
        for yaw in [corner, -corner] {
            if yaw > lo && yaw < hi {
                let s = (yaw - yaw0) / (yaw1 - yaw0);
                let pitch = pitch0 + s * (pitch1 - pitch0);
                let (min, max) = head_pitch_range(yaw);
                if pitch < min - TOLERANCE || pitch > max + TOLERANCE {
                    return false;
                }
            }
        }
    }
    true
}

/// One broken limit found by [`check_trajectory`].
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Joint name (for a self-collision, the body part that comes too close).
    pub joint: &'static str,
    /// Key index.
    pub key: usize,
    /// What is broken, with the numbers.
    pub what: String,
}

/// Checks a trajectory against every limit, independently of how it was made: positions, the
/// head coupling table, velocities between keys (times `peak_factor`, the ratio of the
/// interpolator's peak speed to the mean speed between keys: 1 for linear, 1.5 for the
/// zero-slope Bezier handles of the Bezier export) and the lead-in from any in-range posture.
pub fn check_trajectory(nao: &Nao, trajectory: &NaoTrajectory, peak_factor: f64) -> Vec<Violation> {
    check_keys(nao, None, trajectory, peak_factor)
}

/// [`check_trajectory`] for a trajectory started where the robot is known to be, at `from`
/// (a streamed window continuing the one before): the first key is checked for its speed and
/// head path from `from` instead of the lead-in from any posture.
pub fn check_continuation(
    nao: &Nao,
    from: [f64; 14],
    trajectory: &NaoTrajectory,
    peak_factor: f64,
) -> Vec<Violation> {
    check_keys(nao, Some(from), trajectory, peak_factor)
}

/// The clearance broken on the way to `key` (from the posture before it, along the straight
/// joint-space path both interpolations follow) or at `key` itself when nothing came before;
/// `floor` is the least distance allowed (below the clearance only while a continuation that
/// started inside it gets out).
fn collision_violation(
    nao: &Nao,
    before: Option<[f64; 14]>,
    key: &[f64; 14],
    k: usize,
    floor: f64,
) -> Option<Violation> {
    let clear = match before {
        Some(p) => nao.path_clear(&p, key, floor),
        None => nao.contact(key).distance >= floor,
    };
    if clear {
        return None;
    }
    let at = nao.contact(key);
    Some(Violation {
        joint: at.part.name(),
        key: k,
        what: format!(
            "comes closer to the {} than the {:.1} mm clearance on the way to this key \
             ({:.1} mm at the key)",
            at.other.name(),
            nao.collision.clearance * 1000.0,
            at.distance * 1000.0,
        ),
    })
}

fn check_keys(
    nao: &Nao,
    from: Option<[f64; 14]>,
    trajectory: &NaoTrajectory,
    peak_factor: f64,
) -> Vec<Violation> {
    const EPS: f64 = 1e-9;
    let mut found = Vec::new();
    let times = trajectory.times();
    // The checker's clearance floor follows the safety layer's, with slack for rounding.
    let clearance = nao.collision.clearance - 1e-9;
    let slack = FLOOR_SLACK + 1e-6;
    let mut floor = from.map_or(clearance, |p| {
        raised_floor(
            clearance,
            f64::NEG_INFINITY,
            nao.contact(&p).distance,
            slack,
        )
    });
    for (k, key) in trajectory.angles().iter().enumerate() {
        // The posture this key is reached from (none known: any posture over the lead-in).
        let (before, dt) = if k == 0 {
            (from, times[0])
        } else {
            (Some(trajectory.angles()[k - 1]), times[k] - times[k - 1])
        };
        for j in 0..14 {
            let l = nao.limits[j];
            let v = key[j];
            if !(v.is_finite() && v >= l.lower - EPS && v <= l.upper + EPS) {
                found.push(Violation {
                    joint: UPPER_BODY[j],
                    key: k,
                    what: format!("{v} outside [{}, {}]", l.lower, l.upper),
                });
            }
            let speed = match before {
                Some(p) => (v - p[j]).abs() / dt,
                None => (l.upper - l.lower) / dt,
            };
            if speed * peak_factor > l.velocity * (1.0 + 1e-9) {
                found.push(Violation {
                    joint: UPPER_BODY[j],
                    key: k,
                    what: format!(
                        "speed {:.4} (x{peak_factor}) above {:.4}",
                        speed, l.velocity
                    ),
                });
            }
        }
        if let Some(v) = collision_violation(nao, before, key, k, floor) {
            found.push(v);
        }
        if floor < clearance {
            floor = raised_floor(clearance, floor, nao.contact(key).distance, slack);
        }
        let (lo, hi) = head_pitch_range(key[idx::HEAD_YAW]);
        let pitch = key[idx::HEAD_PITCH];
        if let Some(p) = before
            && !segment_respects_coupling(
                p[idx::HEAD_YAW],
                p[idx::HEAD_PITCH],
                key[idx::HEAD_YAW],
                pitch,
            )
        {
            found.push(Violation {
                joint: "HeadPitch",
                key: k,
                what: "the head path from the previous key cuts a corner of the coupling table"
                    .into(),
            });
        }
        if pitch < lo - EPS || pitch > hi + EPS {
            found.push(Violation {
                joint: "HeadPitch",
                key: k,
                what: format!(
                    "{pitch} outside the coupled range [{lo}, {hi}] at yaw {}",
                    key[idx::HEAD_YAW]
                ),
            });
        }
    }
    found
}
