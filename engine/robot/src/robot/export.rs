//! The exports of a [`NaoTrajectory`]: NAOqi `angleInterpolation` JSON,
//! `angleInterpolationBezier` JSON in Choregraphe's key format, a runnable `qi` Python script
//! and CSV, and reading them back. Every export re-checks the safety invariants first.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::RobotError;
use super::limits::check_trajectory;
use super::nao::{Nao, UPPER_BODY};
use super::trajectory::NaoTrajectory;

/// Export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ExportFormat {
    /// `ALMotion.angleInterpolation` arguments as JSON.
    Naoqi,
    /// `ALMotion.angleInterpolationBezier` arguments as JSON (Choregraphe key format).
    Bezier,
    /// A runnable Python script for the `qi` SDK.
    Python,
    /// CSV: `time` then one column per joint.
    Csv,
}

/// The JSON form of `angleInterpolation(names, angleLists, timeLists, isAbsolute)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase", deny_unknown_fields)]
pub struct AngleInterpolation {
    /// Joint names.
    pub names: Vec<String>,
    /// One list of angles per joint (radians; hands: open fraction).
    pub angle_lists: Vec<Vec<f64>>,
    /// One list of times per joint (seconds from the call).
    pub time_lists: Vec<Vec<f64>>,
    /// Absolute angles.
    pub is_absolute: bool,
}

impl AngleInterpolation {
    /// Rebuilds a trajectory from the JSON arguments, checking their shape.
    pub fn to_trajectory(&self, speed_fraction: f64) -> Result<NaoTrajectory, RobotError> {
        let expected: Vec<&str> = UPPER_BODY.to_vec();
        if self.names != expected {
            return Err(RobotError::Trajectory(format!(
                "names must be {expected:?}, found {:?}",
                self.names
            )));
        }
        let times = self.time_lists.first().cloned().unwrap_or_default();
        if self.time_lists.len() != 14 || self.time_lists.iter().any(|t| *t != times) {
            return Err(RobotError::Trajectory(
                "timeLists must hold the same times for all 14 joints".into(),
            ));
        }
        if self.angle_lists.len() != 14 || self.angle_lists.iter().any(|a| a.len() != times.len()) {
            return Err(RobotError::Trajectory(
                "angleLists must hold one angle per time for all 14 joints".into(),
            ));
        }
        let angles = (0..times.len())
            .map(|k| std::array::from_fn(|j| self.angle_lists[j][k]))
            .collect();
        NaoTrajectory::new(times, angles, speed_fraction)
    }
}

/// Refuses a trajectory that breaks any limit for the interpolation of `format`.
fn ensure_safe(
    nao: &Nao,
    trajectory: &NaoTrajectory,
    format: ExportFormat,
) -> Result<(), RobotError> {
    let peak = if format == ExportFormat::Bezier {
        1.5
    } else {
        1.0
    };
    let violations = check_trajectory(nao, trajectory, peak);
    if let Some(v) = violations.first() {
        return Err(RobotError::Unsafe(format!(
            "{} violations, first at key {}: {} {}",
            violations.len(),
            v.key,
            v.joint,
            v.what
        )));
    }
    Ok(())
}

/// The `angleInterpolation` arguments.
pub fn angle_interpolation(trajectory: &NaoTrajectory) -> AngleInterpolation {
    AngleInterpolation {
        names: UPPER_BODY.iter().map(|s| s.to_string()).collect(),
        angle_lists: (0..14).map(|j| trajectory.column(j)).collect(),
        time_lists: vec![trajectory.times.clone(); 14],
        is_absolute: true,
    }
}

/// The text of an export in `format`, after the safety check.
pub fn export_text(
    nao: &Nao,
    trajectory: &NaoTrajectory,
    format: ExportFormat,
) -> Result<String, RobotError> {
    ensure_safe(nao, trajectory, format)?;
    Ok(match format {
        ExportFormat::Naoqi => to_json(&angle_interpolation(trajectory)),
        ExportFormat::Bezier => bezier_json(trajectory),
        ExportFormat::Python => python_script(trajectory),
        ExportFormat::Csv => csv(trajectory),
    })
}

/// Writes an export atomically.
pub fn export_file(
    nao: &Nao,
    trajectory: &NaoTrajectory,
    format: ExportFormat,
    path: &Path,
) -> Result<(), RobotError> {
    let text = export_text(nao, trajectory, format)?;
    engine_core::io::write_atomic(path, text.as_bytes()).map_err(|source| RobotError::Io {
        file: path.display().to_string(),
        source,
    })
}

fn to_json<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_default()
}

/// Each key's Bezier handle lengths (in, out): a third of the interval before and after it
/// (the first key's interval before is its time from the start; the last key's after is its
/// before), in the units of `times`. With zero angle offsets (as Choregraphe writes them) the
/// curve never leaves the range between neighbouring keys and peaks at 1.5 times the mean
/// speed between them, the factor the safety check uses for Bezier motion.
pub(super) fn bezier_handles(times: &[f64]) -> Vec<(f64, f64)> {
    (0..times.len())
        .map(|k| {
            let before = if k == 0 {
                times[0]
            } else {
                times[k] - times[k - 1]
            };
            let after = times.get(k + 1).map_or(before, |next| next - times[k]);
            (before / 3.0, after / 3.0)
        })
        .collect()
}

/// Bezier keys `[angle, [3, -dt_in, 0], [3, dt_out, 0]]` with [`bezier_handles`].
fn bezier_json(trajectory: &NaoTrajectory) -> String {
    let t = &trajectory.times;
    let handles = bezier_handles(t);
    let keys: Vec<Vec<serde_json::Value>> = (0..14)
        .map(|j| {
            handles
                .iter()
                .enumerate()
                .map(|(k, &(before, after))| {
                    serde_json::json!([trajectory.angles[k][j], [3, -before, 0.0], [3, after, 0.0]])
                })
                .collect()
        })
        .collect();
    to_json(&serde_json::json!({
        "names": UPPER_BODY,
        "times": vec![t.clone(); 14],
        "keys": keys,
    }))
}

fn python_script(trajectory: &NaoTrajectory) -> String {
    let call = angle_interpolation(trajectory);
    format!(
        r#"#!/usr/bin/env python3
"""NAO gesture exported by RG-VLMD Studio: {keys} keys over {duration:.2} s on the 14 upper-body joints.

Run: python3 this_file.py --url tcp://NAO_IP:9559   (needs the `qi` package: pip install qi)
"""
import argparse
import json

import qi

CALL = json.loads('''{json}''')


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--url", default="tcp://127.0.0.1:9559", help="robot address")
    args = parser.parse_args()
    session = qi.Session()
    session.connect(args.url)
    motion = session.service("ALMotion")
    motion.setStiffnesses(["Head", "LArm", "RArm"], 1.0)
    motion.angleInterpolation(CALL["names"], CALL["angleLists"], CALL["timeLists"], CALL["isAbsolute"])


if __name__ == "__main__":
    main()
"#,
        keys = trajectory.times.len(),
        duration = trajectory.duration(),
        json = to_json(&call),
    )
}

fn csv(trajectory: &NaoTrajectory) -> String {
    let mut out = String::from("time");
    for name in UPPER_BODY {
        let _ = write!(out, ",{name}");
    }
    out.push('\n');
    for (t, a) in trajectory.times.iter().zip(&trajectory.angles) {
        let _ = write!(out, "{t}");
        for v in a {
            let _ = write!(out, ",{v}");
        }
        out.push('\n');
    }
    out
}

/// Reads an exported trajectory back (angleInterpolation or angleInterpolationBezier JSON),
/// so a file can be checked before it is played. Bezier files must carry the zero-angle
/// handles this project writes: other handles could overshoot and are not verified here.
pub fn parse_export(text: &str, source: &str) -> Result<(NaoTrajectory, ExportFormat), RobotError> {
    let bad = |message: String| RobotError::Trajectory(format!("{source}: {message}"));
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| bad(format!("not JSON: {e}")))?;
    if value.get("keys").is_none() {
        let call: AngleInterpolation = serde_json::from_value(value).map_err(|e| {
            bad(format!(
                "not angleInterpolation JSON (names, angleLists, timeLists, isAbsolute): {e}"
            ))
        })?;
        if !call.is_absolute {
            return Err(bad(
                "isAbsolute must be true: relative angles cannot be checked against limits".into(),
            ));
        }
        let trajectory = call
            .to_trajectory(f64::NAN)
            .map_err(|e| bad(e.to_string()))?;
        return Ok((trajectory, ExportFormat::Naoqi));
    }
    /// `[interpolation type, dTime, dAngle]`.
    type Handle = (i64, f64, f64);
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Bezier {
        names: Vec<String>,
        times: Vec<Vec<f64>>,
        keys: Vec<Vec<(f64, Handle, Handle)>>,
    }
    let call: Bezier = serde_json::from_value(value).map_err(|e| {
        bad(format!(
            "not angleInterpolationBezier JSON (names, times, keys): {e}"
        ))
    })?;
    if call
        .keys
        .iter()
        .flatten()
        .any(|k| k.1.2 != 0.0 || k.2.2 != 0.0)
    {
        return Err(bad(
            "Bezier handles with a non-zero angle offset cannot be verified".into(),
        ));
    }
    let as_linear = AngleInterpolation {
        names: call.names,
        angle_lists: call
            .keys
            .iter()
            .map(|keys| keys.iter().map(|k| k.0).collect())
            .collect(),
        time_lists: call.times,
        is_absolute: true,
    };
    let trajectory = as_linear
        .to_trajectory(f64::NAN)
        .map_err(|e| bad(e.to_string()))?;
    Ok((trajectory, ExportFormat::Bezier))
}

/// Checks a trajectory read from a file against every limit for its format's interpolation.
pub fn ensure_safe_for(
    nao: &Nao,
    trajectory: &NaoTrajectory,
    format: ExportFormat,
) -> Result<(), RobotError> {
    ensure_safe(nao, trajectory, format)
}
