//! Motion statistics of the paper's evaluation (4.2, Table 1): mean displacement amplitude,
//! velocity magnitude, RMS jerk, motion energy and spatial range, computed from the world
//! trajectories of the gesturing joints, plus the variability the paper uses to tell unclear
//! from neutral motion. Positions are divided by the speaker's body size (hips to head at
//! rest) so speakers of different heights compare.

pub mod frechet;
pub mod realism;
pub mod recogniser_file;
pub mod separation;

use engine_core::motion::{Clip, RoleMap, clip_positions, forward_kinematics};
use glam::DVec3;

/// Statistics of one stretch of motion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionStats {
    /// Mean displacement of a joint between consecutive frames (body sizes).
    pub amplitude: f64,
    /// Mean speed (body sizes per second).
    pub velocity: f64,
    /// Root mean square jerk (body sizes per second cubed).
    pub jerk: f64,
    /// Mean jerk magnitude, GENEA's average jerk (body sizes per second cubed).
    pub average_jerk: f64,
    /// Mean squared speed.
    pub energy: f64,
    /// Mean over joints of the diagonal of the box their trajectory fills (body sizes).
    pub range: f64,
    /// Irregularity: coefficient of variation of the speed peaks, i.e. how much one movement's
    /// intensity differs from the next (0 with fewer than two peaks).
    pub variability: f64,
    /// Frames the statistics cover.
    pub frames: usize,
}

/// Joints whose motion is measured: the arms, hands, neck and head (the gesture).
pub fn gesture_joints(roles: &RoleMap) -> Vec<usize> {
    use engine_core::motion::Role::*;
    [
        LeftUpperArm,
        LeftForearm,
        LeftHand,
        RightUpperArm,
        RightForearm,
        RightHand,
        Neck,
        Head,
    ]
    .iter()
    .map(|&r| roles.joint(r))
    .collect()
}

/// Hips-to-head distance of the skeleton at rest, the unit of the statistics.
pub fn body_size(clip: &Clip, roles: &RoleMap) -> f64 {
    let rest = forward_kinematics(clip.skeleton(), &clip.skeleton().rest_frame());
    let (a, b) = (
        rest.positions[roles.joint(engine_core::motion::Role::Pelvis)],
        rest.positions[roles.joint(engine_core::motion::Role::Head)],
    );
    (a.distance(b)).max(1e-9)
}

/// Per-frame positions of `joints` in body sizes, relative to the pelvis (root motion removed).
pub fn gesture_trajectories(clip: &Clip, roles: &RoleMap) -> Vec<Vec<DVec3>> {
    let joints = gesture_joints(roles);
    let unit = body_size(clip, roles);
    let pelvis = roles.joint(engine_core::motion::Role::Pelvis);
    let n = clip.skeleton().len();
    let all = clip_positions(clip);
    all.chunks(n)
        .map(|frame| {
            joints
                .iter()
                .map(|&j| (frame[j] - frame[pelvis]) / unit)
                .collect()
        })
        .collect()
}

/// Statistics of trajectories (`frames x joints`) at `fps`. Fewer than four frames give zeros.
pub fn motion_stats(trajectories: &[Vec<DVec3>], fps: f64) -> MotionStats {
    stats_and_peaks(trajectories, fps).0
}

/// The statistics and the movement speed peaks they measured the variability on.
fn stats_and_peaks(trajectories: &[Vec<DVec3>], fps: f64) -> (MotionStats, Vec<f64>) {
    let t = trajectories.len();
    if t < 4 || trajectories[0].is_empty() {
        let empty = MotionStats {
            frames: t,
            ..MotionStats::default()
        };
        return (empty, Vec::new());
    }
    let j = trajectories[0].len();
    let mut displacement = 0.0;
    let mut energy = 0.0;
    let mut speeds = Vec::with_capacity(t - 1);
    for pair in trajectories.windows(2) {
        let mut frame_speed = 0.0;
        for (now, before) in pair[1].iter().zip(&pair[0]) {
            let d = now.distance(*before);
            displacement += d;
            energy += (d * fps).powi(2);
            frame_speed += d * fps;
        }
        speeds.push(frame_speed / j as f64);
    }
    let pairs = ((t - 1) * j) as f64;
    let (mut jerk2, mut jerk1) = (0.0, 0.0);
    for w in trajectories.windows(4) {
        for (((a, b), c), d) in w[3].iter().zip(&w[2]).zip(&w[1]).zip(&w[0]) {
            let third = (*a - 3.0 * *b + 3.0 * *c - *d) * fps.powi(3);
            jerk2 += third.length_squared();
            jerk1 += third.length();
        }
    }
    let range = (0..j)
        .map(|k| {
            let (lo, hi) = trajectories.iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(lo, hi), frame| (lo.min(frame[k]), hi.max(frame[k])),
            );
            (hi - lo).length()
        })
        .sum::<f64>()
        / j as f64;
    let peaks = speed_peaks(&speeds);
    let stats = MotionStats {
        amplitude: displacement / pairs,
        velocity: displacement / pairs * fps,
        jerk: (jerk2 / ((t - 3) * j) as f64).sqrt(),
        average_jerk: jerk1 / ((t - 3) * j) as f64,
        energy: energy / pairs,
        range,
        variability: coefficient_of_variation(&peaks),
        frames: t,
    };
    (stats, peaks)
}

/// Local maxima of a speed series (each movement's peak), ignoring those under a tenth of the
/// largest, which are idle sway.
fn speed_peaks(speeds: &[f64]) -> Vec<f64> {
    let top = speeds.iter().copied().fold(0.0f64, f64::max);
    (1..speeds.len().saturating_sub(1))
        .filter(|&i| {
            speeds[i] > speeds[i - 1] && speeds[i] >= speeds[i + 1] && speeds[i] > 0.1 * top
        })
        .map(|i| speeds[i])
        .collect()
}

/// Standard deviation over mean (0 for fewer than two values or a zero mean).
fn coefficient_of_variation(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    if mean <= 0.0 {
        return 0.0;
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64;
    var.sqrt() / mean
}

/// Frame-weighted mean of statistics (of several stretches of one condition).
pub fn pooled(stats: &[MotionStats]) -> MotionStats {
    let total: usize = stats.iter().map(|s| s.frames).sum();
    if total == 0 {
        return MotionStats::default();
    }
    let w = |f: fn(&MotionStats) -> f64| {
        stats.iter().map(|s| f(s) * s.frames as f64).sum::<f64>() / total as f64
    };
    MotionStats {
        amplitude: w(|s| s.amplitude),
        velocity: w(|s| s.velocity),
        jerk: w(|s| s.jerk),
        average_jerk: w(|s| s.average_jerk),
        energy: w(|s| s.energy),
        range: w(|s| s.range),
        variability: w(|s| s.variability),
        frames: total,
    }
}

/// Accumulates statistics per teaching act over stretches of frames that share an act.
#[derive(Debug, Clone, Default)]
pub struct ActStatistics {
    stretches: [Vec<MotionStats>; 8],
    peaks: [Vec<f64>; 8],
}

impl ActStatistics {
    /// Adds a clip with one act per frame (a schedule at the clip's frame rate). Stretches
    /// shorter than `min_frames` are left out, since their statistics are mostly transition.
    pub fn add(
        &mut self,
        clip: &Clip,
        roles: &RoleMap,
        schedule: &[engine_core::acts::TeachingAct],
        min_frames: usize,
    ) {
        let trajectories = gesture_trajectories(clip, roles);
        let n = trajectories.len().min(schedule.len());
        let mut start = 0;
        while start < n {
            let mut end = start;
            while end < n && schedule[end] == schedule[start] {
                end += 1;
            }
            if end - start >= min_frames.max(4) {
                let part = &trajectories[start..end];
                let k = schedule[start].index();
                let (stats, peaks) = stats_and_peaks(part, clip.fps());
                self.stretches[k].push(stats);
                self.peaks[k].extend(peaks);
            }
            start = end;
        }
    }

    /// Pooled statistics per act (`None` for an act never seen); the variability is that of
    /// every movement peak of the act together.
    pub fn per_act(&self) -> [Option<MotionStats>; 8] {
        std::array::from_fn(|k| {
            (!self.stretches[k].is_empty()).then(|| MotionStats {
                variability: coefficient_of_variation(&self.peaks[k]),
                ..pooled(&self.stretches[k])
            })
        })
    }

    /// The paper's Table 1: each statistic divided by its maximum over the acts, plus the
    /// frames and variability columns.
    pub fn table(&self) -> String {
        use engine_core::acts::TeachingAct;
        let per = self.per_act();
        let max = |f: fn(&MotionStats) -> f64| {
            per.iter()
                .flatten()
                .map(f)
                .fold(f64::MIN_POSITIVE, f64::max)
        };
        type Column = (&'static str, fn(&MotionStats) -> f64);
        let cols: [Column; 6] = [
            ("amplitude", |s| s.amplitude),
            ("velocity", |s| s.velocity),
            ("jerk", |s| s.jerk),
            ("energy", |s| s.energy),
            ("range", |s| s.range),
            ("variability", |s| s.variability),
        ];
        let maxima: Vec<f64> = cols.iter().map(|(_, f)| max(*f)).collect();
        let mut out = format!("{:<10}", "act");
        for (name, _) in &cols {
            out.push_str(&format!(" {name:>11}"));
        }
        out.push_str("      frames\n");
        for act in TeachingAct::ALL {
            let Some(s) = per[act.index()] else { continue };
            out.push_str(&format!("{:<10}", act.name()));
            for ((_, f), m) in cols.iter().zip(&maxima) {
                out.push_str(&format!(" {:>11.2}", f(&s) / m));
            }
            out.push_str(&format!(" {:>11}\n", s.frames));
        }
        out
    }
}

/// Summary features of a window of normalised gesture rows (`frames x dim`): each column's
/// mean, standard deviation and mean absolute frame-to-frame change. What an act looks like
/// to a classifier: where the joints sit, how far they swing, how fast they move.
pub fn window_features(rows: &[f32], dim: usize) -> Vec<f64> {
    let frames = rows.len() / dim.max(1);
    let mut out = vec![0.0; dim * 3];
    if frames == 0 {
        return out;
    }
    for k in 0..dim {
        let col = || (0..frames).map(|f| rows[f * dim + k] as f64);
        let mean = col().sum::<f64>() / frames as f64;
        let var = col().map(|v| (v - mean).powi(2)).sum::<f64>() / frames as f64;
        let speed = (1..frames)
            .map(|f| (rows[f * dim + k] - rows[(f - 1) * dim + k]).abs() as f64)
            .sum::<f64>()
            / (frames - 1).max(1) as f64;
        out[k] = mean;
        out[dim + k] = var.sqrt();
        out[2 * dim + k] = speed;
    }
    out
}

/// The posture part of [`window_features`]: each column's mean over the window, nothing
/// else. A recogniser on it tells how much of an act a corpus gives away in posture alone.
pub fn posture_features(rows: &[f32], dim: usize) -> Vec<f64> {
    let mut all = window_features(rows, dim);
    all.truncate(dim);
    all
}

/// The dynamics part of [`window_features`]: each column's standard deviation and mean
/// absolute change, which a constant posture offset leaves unchanged, so that an offset
/// alone cannot score with a recogniser on them.
pub fn dynamics_features(rows: &[f32], dim: usize) -> Vec<f64> {
    window_features(rows, dim).split_off(dim)
}

/// A teaching-act recogniser on window features: standardised inputs and multinomial
/// logistic regression with an L2 penalty. It tells whether generated motion shows the act
/// that was asked for.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActRecogniser {
    mean: Vec<f64>,
    std: Vec<f64>,
    /// `classes x (features + 1)`, bias last.
    weights: Vec<Vec<f64>>,
}

impl ActRecogniser {
    /// Fits the recogniser to feature vectors and their class indices (`classes` classes).
    pub fn fit(features: &[Vec<f64>], labels: &[usize], classes: usize) -> ActRecogniser {
        let n = features.len().max(1);
        let d = features.first().map_or(0, |f| f.len());
        let mut mean = vec![0.0; d];
        let mut std = vec![0.0; d];
        for f in features {
            for k in 0..d {
                mean[k] += f[k] / n as f64;
            }
        }
        for f in features {
            for k in 0..d {
                std[k] += (f[k] - mean[k]).powi(2) / n as f64;
            }
        }
        let std: Vec<f64> = std.iter().map(|v| v.sqrt().max(1e-6)).collect();
        let x: Vec<Vec<f64>> = features
            .iter()
            .map(|f| (0..d).map(|k| (f[k] - mean[k]) / std[k]).collect())
            .collect();
        let mut weights = vec![vec![0.0; d + 1]; classes];
        let mut velocity = vec![vec![0.0; d + 1]; classes];
        let (rate, l2, momentum) = (0.5, 1e-3, 0.9);
        for _ in 0..300 {
            let mut grad = vec![vec![0.0; d + 1]; classes];
            for (xi, &yi) in x.iter().zip(labels) {
                let p = softmax_scores(&weights, xi);
                for c in 0..classes {
                    let e = p[c] - if c == yi { 1.0 } else { 0.0 };
                    for k in 0..d {
                        grad[c][k] += e * xi[k] / n as f64;
                    }
                    grad[c][d] += e / n as f64;
                }
            }
            for c in 0..classes {
                for k in 0..=d {
                    let g = grad[c][k] + if k < d { l2 * weights[c][k] } else { 0.0 };
                    velocity[c][k] = momentum * velocity[c][k] - rate * g;
                    weights[c][k] += velocity[c][k];
                }
            }
        }
        ActRecogniser { mean, std, weights }
    }

    /// What is wrong with the recogniser's shape for `features` inputs and `classes` classes
    /// (a file read from disk may hold anything), or None.
    pub fn shape_problem(&self, features: usize, classes: usize) -> Option<String> {
        if self.mean.len() != features || self.std.len() != features {
            return Some(format!(
                "{} means and {} deviations, expected {features}",
                self.mean.len(),
                self.std.len()
            ));
        }
        if self.weights.len() != classes {
            return Some(format!(
                "{} classes, expected {classes}",
                self.weights.len()
            ));
        }
        if let Some(row) = self.weights.iter().position(|w| w.len() != features + 1) {
            return Some(format!(
                "class {row} has {} weights, expected {}",
                self.weights[row].len(),
                features + 1
            ));
        }
        let finite = |v: &f64| v.is_finite();
        if !(self.mean.iter().all(finite)
            && self.std.iter().all(|v| v.is_finite() && *v > 0.0)
            && self.weights.iter().flatten().all(finite))
        {
            return Some("non-finite weights or non-positive deviations".into());
        }
        None
    }

    /// The class probabilities of a feature vector.
    pub fn probabilities(&self, features: &[f64]) -> Vec<f64> {
        let x: Vec<f64> = features
            .iter()
            .zip(self.mean.iter().zip(&self.std))
            .map(|(v, (m, s))| (v - m) / s)
            .collect();
        softmax_scores(&self.weights, &x)
    }

    /// The most likely class of a feature vector.
    pub fn predict(&self, features: &[f64]) -> usize {
        let x: Vec<f64> = features
            .iter()
            .zip(self.mean.iter().zip(&self.std))
            .map(|(v, (m, s))| (v - m) / s)
            .collect();
        let p = softmax_scores(&self.weights, &x);
        (0..p.len())
            .max_by(|&a, &b| p[a].total_cmp(&p[b]))
            .unwrap_or(0)
    }

    /// Share of feature vectors recognised as their label.
    pub fn accuracy(&self, features: &[Vec<f64>], labels: &[usize]) -> f64 {
        let right = features
            .iter()
            .zip(labels)
            .filter(|(f, l)| self.predict(f) == **l)
            .count();
        right as f64 / features.len().max(1) as f64
    }
}

fn softmax_scores(weights: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
    let d = x.len();
    let scores: Vec<f64> = weights
        .iter()
        .map(|w| w[d] + w[..d].iter().zip(x).map(|(a, b)| a * b).sum::<f64>())
        .collect();
    let top = scores.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let exp: Vec<f64> = scores.iter().map(|s| (s - top).exp()).collect();
    let sum: f64 = exp.iter().sum();
    exp.iter().map(|e| e / sum).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dynamics_features_ignore_a_constant_posture_offset_and_posture_features_see_it() {
        let dim = 3;
        let rows: Vec<f32> = (0..40)
            .flat_map(|f| (0..dim).map(move |k| ((f as f32) * 0.3 + k as f32).sin()))
            .collect();
        let shifted: Vec<f32> = rows
            .iter()
            .enumerate()
            .map(|(i, v)| v + [2.0, -1.5, 0.25][i % dim])
            .collect();
        let (a, b) = (
            dynamics_features(&rows, dim),
            dynamics_features(&shifted, dim),
        );
        assert_eq!(a.len(), 2 * dim);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-5, "{a:?} vs {b:?}");
        }
        let (p, q) = (
            posture_features(&rows, dim),
            posture_features(&shifted, dim),
        );
        assert_eq!(p.len(), dim);
        assert!((q[0] - p[0] - 2.0).abs() < 1e-5 && (q[1] - p[1] + 1.5).abs() < 1e-5);
        let mut whole = p.clone();
        whole.extend(&a);
        assert_eq!(whole, window_features(&rows, dim));
    }

    #[test]
    fn statistics_of_known_motions() {
        // One joint moving at constant speed 0.3 units/s along x at 30 fps.
        let line: Vec<Vec<DVec3>> = (0..31)
            .map(|f| vec![DVec3::new(0.01 * f as f64, 0.0, 0.0)])
            .collect();
        let s = motion_stats(&line, 30.0);
        assert!((s.amplitude - 0.01).abs() < 1e-12);
        assert!((s.velocity - 0.3).abs() < 1e-9);
        assert!(s.jerk < 1e-6, "constant velocity has no jerk: {}", s.jerk);
        assert!((s.energy - 0.09).abs() < 1e-9);
        assert!((s.range - 0.3).abs() < 1e-9);
        assert!(s.variability < 1e-9);
        // The same path twice as fast doubles velocity, quadruples energy, keeps the range.
        let fast: Vec<Vec<DVec3>> = (0..16)
            .map(|f| vec![DVec3::new(0.02 * f as f64, 0.0, 0.0)])
            .collect();
        let t = motion_stats(&fast, 30.0);
        assert!((t.velocity / s.velocity - 2.0).abs() < 1e-9);
        assert!((t.energy / s.energy - 4.0).abs() < 1e-9);
        assert!((t.range - s.range).abs() < 1e-9);
        // Movements of equal intensity are regular; of unequal intensity, irregular.
        let beats = |amplitudes: &[f64]| -> Vec<Vec<DVec3>> {
            let mut x = 0.0;
            (0..60)
                .map(|f| {
                    let a = amplitudes[(f / 10) % amplitudes.len()];
                    x += a * (std::f64::consts::PI * (f % 10) as f64 / 10.0).sin();
                    vec![DVec3::new(x, 0.0, 0.0)]
                })
                .collect()
        };
        let regular = motion_stats(&beats(&[0.01]), 30.0);
        let irregular = motion_stats(&beats(&[0.004, 0.02, 0.01]), 30.0);
        assert!(regular.variability < 0.05, "{regular:?}");
        assert!(irregular.variability > 0.3, "{irregular:?}");
        let u = irregular;
        assert!(u.jerk > regular.jerk);
        let p = pooled(&[s, t]);
        assert_eq!(p.frames, 47);
        assert!(p.velocity > s.velocity && p.velocity < t.velocity);
    }

    /// Every statistic of x = A sin(w t) against its closed form: mean |dx| per frame
    /// 2 A w / (pi fps), mean speed 2 A w / pi, RMS jerk A w^3 / sqrt(2), mean |jerk|
    /// 2 A w^3 / pi, energy A^2 w^2 / 2, range 2 A.
    #[test]
    fn statistics_of_a_sine_match_their_closed_forms() {
        let (a, hz, fps) = (0.15, 2.0, 600.0);
        let w = 2.0 * std::f64::consts::PI * hz;
        let traj: Vec<Vec<DVec3>> = (0..=3000)
            .map(|f| {
                let t = f as f64 / fps;
                vec![DVec3::new(a * (w * t).sin(), 0.0, 0.0)]
            })
            .collect();
        let s = motion_stats(&traj, fps);
        let pi = std::f64::consts::PI;
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                (got - want).abs() / want < 2e-3,
                "{what}: {got} vs closed form {want}"
            );
        };
        close(s.amplitude, 2.0 * a * w / (pi * fps), "amplitude");
        close(s.velocity, 2.0 * a * w / pi, "velocity");
        close(s.jerk, a * w.powi(3) / 2f64.sqrt(), "RMS jerk");
        close(s.average_jerk, 2.0 * a * w.powi(3) / pi, "average jerk");
        close(s.energy, a * a * w * w / 2.0, "energy");
        close(s.range, 2.0 * a, "range");
        // Equal peaks: regular.
        assert!(s.variability < 1e-3, "{}", s.variability);
    }

    #[test]
    fn the_recogniser_tells_distinct_motions_apart_and_not_random_labels() {
        let mut rng = engine_core::rng::Rng::new(4);
        let dim = 3;
        let window = |class: usize, rng: &mut engine_core::rng::Rng| -> Vec<f32> {
            (0..60)
                .flat_map(|f| {
                    let t = f as f32 / 30.0;
                    let speed = 1.0 + class as f32;
                    (0..dim)
                        .map(|k| (t * speed + k as f32).sin() * 0.5 + rng.normal() as f32 * 0.05)
                        .collect::<Vec<_>>()
                })
                .collect()
        };
        let mut features = Vec::new();
        let mut labels = Vec::new();
        for i in 0..160 {
            let class = i % 4;
            features.push(window_features(&window(class, &mut rng), dim));
            labels.push(class);
        }
        let (train_x, test_x) = features.split_at(120);
        let (train_y, test_y) = labels.split_at(120);
        let model = ActRecogniser::fit(train_x, train_y, 4);
        assert!(
            model.accuracy(test_x, test_y) > 0.95,
            "{}",
            model.accuracy(test_x, test_y)
        );
        // Labels unrelated to the motion are not learnt beyond chance on held-out windows.
        let shuffled: Vec<usize> = (0..160).map(|_| rng.below(4)).collect();
        let model = ActRecogniser::fit(train_x, &shuffled[..120], 4);
        assert!(model.accuracy(test_x, &shuffled[120..]) < 0.5);
    }
}
