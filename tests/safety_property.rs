//! Safety property: over 10,000 generated motions (random, noisy, extreme, with spikes and
//! non-finite values, and human clips through the retargeter), every exported trajectory keeps
//! every joint limit, velocity limit, the head coupling table and the self-collision clearance,
//! checked here on the exported JSON itself, sampled densely along the curve NAOqi interpolates.

#![allow(clippy::needless_range_loop)] // parallel per-joint arrays read clearer by index

mod common;

use engine::motion::{Clip, Proportions, beat_skeleton, detect_family};
use engine::robot::{
    ExportFormat, LimitKind, LimitReport, Nao, RetargetConfig, Retargeter, UPPER_BODY,
    enforce_limits, export_text,
};
use serde_json::Value;

struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }
}

/// The head coupling table of NAO_FACTS.md, typed in independently of the engine's copy.
fn pitch_range_deg(yaw_deg: f64) -> (f64, f64) {
    let rows = [
        (0.0, -38.50, 29.51),
        (27.85, -38.50, 24.18),
        (43.32, -31.40, 21.20),
        (51.74, -27.50, 18.91),
        (62.45, -24.64, 17.19),
        (87.49, -18.91, 11.46),
        (119.52, -25.73, 18.91),
    ];
    let y = yaw_deg.abs();
    for w in rows.windows(2) {
        if y <= w[1].0 {
            let t = (y - w[0].0) / (w[1].0 - w[0].0);
            return (
                w[0].1 + t * (w[1].1 - w[0].1),
                w[0].2 + t * (w[1].2 - w[0].2),
            );
        }
    }
    (rows[6].1, rows[6].2)
}

struct Limits {
    lower: [f64; 14],
    upper: [f64; 14],
    velocity: [f64; 14],
}

fn limits_from_urdf() -> Limits {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/nao/nao.urdf");
    let model = engine::robot::RobotModel::from_urdf_file(&path).unwrap();
    let get = |f: &dyn Fn(&engine::robot::JointLimits) -> f64| -> [f64; 14] {
        std::array::from_fn(|k| f(&model.joints[model.joint_index(UPPER_BODY[k]).unwrap()].limits))
    };
    Limits {
        lower: get(&|l| l.lower),
        upper: get(&|l| l.upper),
        velocity: get(&|l| l.velocity),
    }
}

/// Samples (time, angle) of joint `j` along the curve of an export; the robot starts at an
/// arbitrary in-range posture at t = 0 (`start`).
fn samples(format: ExportFormat, json: &Value, j: usize, start: f64) -> Vec<(f64, f64)> {
    let mut out = vec![(0.0, start)];
    match format {
        ExportFormat::Naoqi => {
            let times = json["timeLists"][j].as_array().unwrap();
            let angles = json["angleLists"][j].as_array().unwrap();
            for (t, a) in times.iter().zip(angles) {
                out.push((t.as_f64().unwrap(), a.as_f64().unwrap()));
            }
        }
        _ => {
            let times: Vec<f64> = json["times"][j]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            let keys = json["keys"][j].as_array().unwrap();
            let key = |k: usize| -> (f64, f64, f64, f64, f64) {
                let v = &keys[k];
                (
                    v[0].as_f64().unwrap(),
                    v[1][1].as_f64().unwrap(),
                    v[1][2].as_f64().unwrap(),
                    v[2][1].as_f64().unwrap(),
                    v[2][2].as_f64().unwrap(),
                )
            };
            let mut prev = (0.0, start, times[0] / 3.0, 0.0);
            for k in 0..times.len() {
                let (a, in_dt, in_da, out_dt, out_da) = key(k);
                let p = [
                    (prev.0, prev.1),
                    (prev.0 + prev.2, prev.1 + prev.3),
                    (times[k] + in_dt, a + in_da),
                    (times[k], a),
                ];
                for s in 1..=24 {
                    let u = s as f64 / 24.0;
                    let w = [
                        (1.0 - u).powi(3),
                        3.0 * u * (1.0 - u).powi(2),
                        3.0 * u * u * (1.0 - u),
                        u.powi(3),
                    ];
                    let t: f64 = (0..4).map(|i| w[i] * p[i].0).sum();
                    let y: f64 = (0..4).map(|i| w[i] * p[i].1).sum();
                    out.push((t, y));
                }
                prev = (times[k], a, out_dt, out_da);
            }
        }
    }
    out
}

fn violations(
    nao: &Nao,
    format: ExportFormat,
    text: &str,
    limits: &Limits,
    rng: &mut Rng,
) -> Vec<String> {
    let json: Value = serde_json::from_str(text).unwrap();
    let names: Vec<&str> = json["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names, UPPER_BODY);
    let mut found = Vec::new();
    let mut curves = Vec::new();
    for j in 0..14 {
        let start = rng.range(limits.lower[j], limits.upper[j]);
        let curve = samples(format, &json, j, start);
        for w in curve.windows(2) {
            let ((t0, a0), (t1, a1)) = (w[0], w[1]);
            if a1 < limits.lower[j] - 1e-9 || a1 > limits.upper[j] + 1e-9 || !a1.is_finite() {
                found.push(format!("{} = {a1} at {t1}", UPPER_BODY[j]));
            }
            if t1 > t0 && (a1 - a0).abs() / (t1 - t0) > limits.velocity[j] * (1.0 + 1e-6) {
                found.push(format!(
                    "{} speed {} at {t1}",
                    UPPER_BODY[j],
                    (a1 - a0).abs() / (t1 - t0)
                ));
            }
            if t1 <= t0 {
                found.push(format!("{} time does not increase at {t1}", UPPER_BODY[j]));
            }
        }
        curves.push(curve);
    }
    // Coupling on the keys and on the densely sampled curve between them (yaw and pitch share
    // times). The lead-in from the robot's unknown posture to the first key is NAOqi's path,
    // which it clamps to the table itself; it is checked for range and speed above.
    let first_key = json["timeLists"][0]
        .as_array()
        .or(json["times"][0].as_array())
        .unwrap()[0]
        .as_f64()
        .unwrap();
    // Self-collision clearance at every sample along the curve (all joints share the times).
    for i in 1..curves[0].len() {
        if curves[0][i].0 < first_key - 1e-12 {
            continue;
        }
        let posture: [f64; 14] = std::array::from_fn(|j| curves[j][i].1);
        let contact = nao.contact(&posture);
        if contact.distance < nao.collision.clearance - 1e-9 {
            found.push(format!(
                "{} {:.2} mm from the {} at {}",
                contact.part.name(),
                contact.distance * 1000.0,
                contact.other.name(),
                curves[0][i].0
            ));
        }
    }
    for (&(_, yaw), &(t, pitch)) in curves[0].iter().zip(&curves[1]).skip(1) {
        if t < first_key - 1e-12 {
            continue;
        }
        let (lo, hi) = pitch_range_deg(yaw.to_degrees());
        let p = pitch.to_degrees();
        if p < lo - 0.05 || p > hi + 0.05 {
            found.push(format!(
                "head pitch {p:.3} outside [{lo:.3}, {hi:.3}] at yaw {:.3} (t={t})",
                yaw.to_degrees()
            ));
        }
    }
    found
}

fn generated_raw(rng: &mut Rng, kind: usize) -> Vec<[f64; 14]> {
    let frames = 1 + rng.below(60);
    let base: [f64; 14] = std::array::from_fn(|_| rng.range(-2.5, 2.5));
    let freq: [f64; 14] = std::array::from_fn(|_| rng.range(0.0, 3.0));
    (0..frames)
        .map(|f| {
            std::array::from_fn(|j| match kind {
                0 => rng.range(-4.0, 4.0),
                1 => base[j] + (f as f64 * freq[j]).sin() * 1.5 + rng.range(-0.3, 0.3),
                2 => [1e6, -1e6, 3.2, -3.2, 0.0][rng.below(5)],
                _ => {
                    let smooth = base[j] + (f as f64 * 0.2 * freq[j]).sin();
                    match rng.below(40) {
                        0 => smooth + rng.range(-50.0, 50.0),
                        1 => f64::NAN,
                        2 => f64::INFINITY,
                        _ => smooth,
                    }
                }
            })
        })
        .collect()
}

fn count_collisions(report: &LimitReport) -> usize {
    report
        .events
        .iter()
        .filter(|e| e.kind == LimitKind::SelfCollision)
        .count()
}

#[test]
fn ten_thousand_generated_motions_export_without_a_violation() {
    let nao = Nao::embedded().unwrap();
    let limits = limits_from_urdf();
    let skeleton = beat_skeleton(Proportions::default());
    let roles = detect_family(&skeleton).unwrap();
    let retargeter =
        Retargeter::new(nao.clone(), &skeleton, roles, RetargetConfig::default()).unwrap();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let frame_times = [1.0 / 30.0, 1.0 / 60.0, 1.0 / 120.0, 0.1];
    let mut total = Vec::new();
    let mut changed = 0usize;
    let mut collisions = 0usize;
    for motion in 0..10_000 {
        let frame_time = frame_times[rng.below(4)];
        let kind = motion % 5;
        let trajectory = if kind == 4 {
            // A random, jerky human clip through the whole retargeter.
            let frames = 1 + rng.below(30);
            let n = skeleton.channel_count();
            let mut values = Vec::with_capacity(frames * n);
            let amplitude = rng.range(10.0, 400.0);
            for _ in 0..frames {
                for (j, joint) in skeleton.joints().iter().enumerate() {
                    for c in &joint.channels {
                        values.push(if c.is_rotation() {
                            rng.range(-amplitude, amplitude)
                        } else {
                            joint.offset[c.axis()] + if j == 0 { rng.range(-5.0, 5.0) } else { 0.0 }
                        });
                    }
                }
            }
            let clip = Clip::new(skeleton.clone(), frame_time, values).unwrap();
            let out = retargeter.retarget(&clip).unwrap();
            changed += out.report.events.len();
            collisions += count_collisions(&out.report);
            out.trajectory
        } else {
            let raw = generated_raw(&mut rng, kind);
            let (trajectory, report) = enforce_limits(&nao, &raw, frame_time, 0.6).unwrap();
            changed += report.events.len();
            collisions += count_collisions(&report);
            trajectory
        };
        for format in [ExportFormat::Naoqi, ExportFormat::Bezier] {
            let text = export_text(&nao, &trajectory, format).unwrap();
            for v in violations(&nao, format, &text, &limits, &mut rng) {
                total.push(format!("motion {motion} ({format:?}): {v}"));
            }
        }
    }
    assert!(
        changed > 10_000,
        "the generators must exercise the safety layer (only {changed} changes)"
    );
    assert!(
        collisions > 1_000,
        "the generators must exercise the collision correction (only {collisions} changes)"
    );
    eprintln!("{changed} changes by the safety layer, {collisions} of them for self-collision");
    assert!(
        total.is_empty(),
        "{} violations; first: {:?}",
        total.len(),
        &total[..total.len().min(5)]
    );
}
