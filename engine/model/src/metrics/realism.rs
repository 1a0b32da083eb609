//! Measures that keep "distinct" honest: generated motion must also move like the corpus
//! (Hellinger distance between velocity and acceleration histograms) and on the speech's
//! rhythm (beat consistency between audio onsets and motion beats), so that act separation
//! cannot be won by jitter.

use glam::DVec3;

/// Bins of the speed and acceleration histograms.
pub const HISTOGRAM_BINS: usize = 40;

/// Per-frame mean joint speed (units per second) of trajectories (`frames x joints`).
pub fn frame_speeds(trajectories: &[Vec<DVec3>], fps: f64) -> Vec<f64> {
    trajectories
        .windows(2)
        .map(|pair| {
            let joints = pair[0].len().max(1) as f64;
            pair[1]
                .iter()
                .zip(&pair[0])
                .map(|(a, b)| a.distance(*b) * fps)
                .sum::<f64>()
                / joints
        })
        .collect()
}

/// Per-frame mean joint acceleration magnitude (units per second squared).
pub fn frame_accelerations(trajectories: &[Vec<DVec3>], fps: f64) -> Vec<f64> {
    trajectories
        .windows(3)
        .map(|w| {
            let joints = w[0].len().max(1) as f64;
            w[2].iter()
                .zip(&w[1])
                .zip(&w[0])
                .map(|((a, b), c)| (*a - 2.0 * *b + *c).length() * fps * fps)
                .sum::<f64>()
                / joints
        })
        .collect()
}

/// A normalised histogram of `values` over `[0, max]` in [`HISTOGRAM_BINS`] bins (values above
/// `max` go to the last bin).
pub fn histogram(values: &[f64], max: f64) -> Vec<f64> {
    let mut bins = vec![0.0; HISTOGRAM_BINS];
    if values.is_empty() || max <= 0.0 {
        return bins;
    }
    for v in values {
        let k = ((v / max) * HISTOGRAM_BINS as f64).floor();
        let k = (k.max(0.0) as usize).min(HISTOGRAM_BINS - 1);
        bins[k] += 1.0;
    }
    let total = values.len() as f64;
    bins.iter_mut().for_each(|b| *b /= total);
    bins
}

/// Hellinger distance between two discrete distributions: 0 for equal ones, 1 for disjoint.
pub fn hellinger(p: &[f64], q: &[f64]) -> f64 {
    let bc: f64 = p.iter().zip(q).map(|(a, b)| (a * b).sqrt()).sum();
    (1.0 - bc).max(0.0).sqrt()
}

/// Hellinger distance between the histograms of two sets of values, both binned over the
/// range of the reference (its 99th percentile), so that outliers do not stretch the bins.
pub fn hellinger_of(values: &[f64], reference: &[f64]) -> f64 {
    let mut sorted = reference.to_vec();
    sorted.sort_by(f64::total_cmp);
    let max = sorted
        .get(((sorted.len() as f64 - 1.0) * 0.99).round().max(0.0) as usize)
        .copied()
        .unwrap_or(1.0)
        .max(1e-9);
    hellinger(&histogram(values, max), &histogram(reference, max))
}

/// Motion beats: times (s) of the local minima of the speed curve between movements (a
/// stroke's end), ignoring dips shallower than a tenth of the speed range.
pub fn motion_beats(speeds: &[f64], fps: f64) -> Vec<f64> {
    let (lo, hi) = speeds
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let depth = 0.1 * (hi - lo);
    let mut beats = Vec::new();
    for i in 1..speeds.len().saturating_sub(1) {
        if speeds[i] < speeds[i - 1] && speeds[i] <= speeds[i + 1] {
            let left = speeds[..i]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            let right = speeds[i + 1..]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max);
            if left.min(right) - speeds[i] >= depth {
                // Speed i is measured between frames i and i + 1.
                beats.push((i as f64 + 0.5) / fps);
            }
        }
    }
    beats
}

/// Pearson correlation of `motion[i + lag]` with `speech[i]` over the frames both hold: a
/// positive lag pairs the motion with the speech `lag` frames before it. Zero when fewer than
/// three frames overlap or either side is constant there.
pub fn lagged_correlation(motion: &[f64], speech: &[f64], lag: isize) -> f64 {
    let pairs: Vec<(f64, f64)> = speech
        .iter()
        .enumerate()
        .filter_map(|(i, &s)| {
            let j = i as isize + lag;
            (j >= 0)
                .then(|| motion.get(j as usize))
                .flatten()
                .map(|&m| (m, s))
        })
        .collect();
    if pairs.len() < 3 {
        return 0.0;
    }
    let n = pairs.len() as f64;
    let (mm, ms) = pairs
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (mut cov, mut vm, mut vs) = (0.0, 0.0, 0.0);
    for &(m, s) in &pairs {
        cov += (m - mm) * (s - ms);
        vm += (m - mm) * (m - mm);
        vs += (s - ms) * (s - ms);
    }
    if vm <= 1e-12 || vs <= 1e-12 {
        return 0.0;
    }
    cov / (vm * vs).sqrt()
}

/// Beat consistency (the beat-alignment score of AIST++, Li et al. 2021): the mean over motion
/// beats of exp(-d^2 / (2 sigma^2)), d the distance to the nearest audio onset. 1 when every
/// motion beat falls on an onset; near 0 when none comes close. No motion beats give 0.
pub fn beat_consistency(motion_beats: &[f64], audio_onsets: &[f64], sigma: f64) -> f64 {
    if motion_beats.is_empty() || audio_onsets.is_empty() {
        return 0.0;
    }
    motion_beats
        .iter()
        .map(|m| {
            let d = audio_onsets
                .iter()
                .map(|a| (a - m).abs())
                .fold(f64::INFINITY, f64::min);
            (-(d * d) / (2.0 * sigma * sigma)).exp()
        })
        .sum::<f64>()
        / motion_beats.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(amplitude: f64, hz: f64, fps: f64, frames: usize) -> Vec<Vec<DVec3>> {
        (0..frames)
            .map(|f| {
                let t = f as f64 / fps;
                vec![DVec3::new(
                    amplitude * (2.0 * std::f64::consts::PI * hz * t).sin(),
                    0.0,
                    0.0,
                )]
            })
            .collect()
    }

    #[test]
    fn speeds_and_accelerations_of_a_sine_match_its_derivatives() {
        // x = A sin(wt): mean |v| = 2 A w / pi, mean |a| = 2 A w^2 / pi.
        let (a, hz, fps) = (0.2, 1.0, 600.0);
        let w = 2.0 * std::f64::consts::PI * hz;
        let traj = sine(a, hz, fps, 6001);
        let speeds = frame_speeds(&traj, fps);
        let mean_speed = speeds.iter().sum::<f64>() / speeds.len() as f64;
        assert!((mean_speed - 2.0 * a * w / std::f64::consts::PI).abs() < 1e-3);
        let acc = frame_accelerations(&traj, fps);
        let mean_acc = acc.iter().sum::<f64>() / acc.len() as f64;
        assert!((mean_acc - 2.0 * a * w * w / std::f64::consts::PI).abs() < 5e-3);
    }

    #[test]
    fn hellinger_is_zero_for_equal_and_one_for_disjoint_histograms() {
        let p = [0.5, 0.5, 0.0, 0.0];
        let q = [0.0, 0.0, 0.25, 0.75];
        assert!(hellinger(&p, &p).abs() < 1e-12);
        assert!((hellinger(&p, &q) - 1.0).abs() < 1e-12);
        // Half overlap: BC = sqrt(0.5 * 1.0) -> H = sqrt(1 - 0.7071).
        let r = [1.0, 0.0];
        let s = [0.5, 0.5];
        assert!((hellinger(&r, &s) - (1.0 - 0.5f64.sqrt()).sqrt()).abs() < 1e-12);
        let slow: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        let fast: Vec<f64> = slow.iter().map(|v| v * 3.0).collect();
        assert!(hellinger_of(&slow, &slow) < 1e-9);
        assert!(hellinger_of(&fast, &slow) > 0.5);
    }

    #[test]
    fn a_lagged_copy_correlates_fully_at_its_lag_and_not_elsewhere() {
        let speech: Vec<f64> = (0..90).map(|i| ((i * 7919) % 13) as f64).collect();
        let motion: Vec<f64> = (0..90)
            .map(|i| if i >= 3 { speech[i - 3] } else { 0.0 })
            .collect();
        assert!((lagged_correlation(&motion, &speech, 3) - 1.0).abs() < 1e-9);
        assert!(lagged_correlation(&motion, &speech, 0) < 0.5);
        assert!(lagged_correlation(&motion, &speech, -3) < 0.5);
        assert_eq!(lagged_correlation(&[1.0; 10], &speech[..10], 0), 0.0);
        assert_eq!(lagged_correlation(&motion, &speech, 200), 0.0);
    }

    #[test]
    fn beats_of_a_sine_fall_at_its_turning_points() {
        // |v| of A sin(2 pi t) dips to zero at t = 0.25 + k / 2.
        let fps = 100.0;
        let traj = sine(0.2, 1.0, fps, 301);
        let beats = motion_beats(&frame_speeds(&traj, fps), fps);
        assert_eq!(beats.len(), 6, "{beats:?}");
        for (k, b) in beats.iter().enumerate() {
            assert!((b - (0.25 + 0.5 * k as f64)).abs() < 0.011, "{beats:?}");
        }
        let on_beat: Vec<f64> = (0..6).map(|k| 0.25 + 0.5 * k as f64).collect();
        assert!(beat_consistency(&beats, &on_beat, 0.3) > 0.99);
        // Onsets a quarter period off: d = 0.25 s, score exp(-0.25^2 / 0.18).
        let off: Vec<f64> = (0..7).map(|k| 0.5 * k as f64).collect();
        let expected = (-(0.25f64 * 0.25) / (2.0 * 0.09)).exp();
        assert!((beat_consistency(&beats, &off, 0.3) - expected).abs() < 0.02);
        assert_eq!(beat_consistency(&[], &off, 0.3), 0.0);
    }
}
