//! Confidence intervals of evaluation figures: a percentile bootstrap over the measured clips,
//! so that a figure computed from a few hundred generated clips comes with the spread a
//! reviewer asks for.

use engine_core::rng::Rng;

/// Resamples a bootstrap interval is computed from.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// The 95% percentile bootstrap interval of `statistic` over `n` items: the statistic is
/// computed on `resamples` draws of `n` item indices with replacement, and the 2.5th and
/// 97.5th percentiles are returned. Deterministic in `seed`; `(NaN, NaN)` for no items.
pub fn bootstrap_interval(
    n: usize,
    resamples: usize,
    seed: u64,
    statistic: impl Fn(&[usize]) -> f64,
) -> (f64, f64) {
    if n == 0 || resamples == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mut rng = Rng::new(seed);
    let mut values = Vec::with_capacity(resamples);
    let mut picks = vec![0usize; n];
    for _ in 0..resamples {
        for p in picks.iter_mut() {
            *p = rng.below(n);
        }
        values.push(statistic(&picks));
    }
    central_95(values)
}

/// The bootstrap interval of a mean of `values`.
pub fn mean_interval(values: &[f64], seed: u64) -> (f64, f64) {
    bootstrap_interval(values.len(), BOOTSTRAP_RESAMPLES, seed, |picks| {
        picks.iter().map(|&i| values[i]).sum::<f64>() / picks.len() as f64
    })
}

/// The bootstrap interval of a ratio of two means over paired items (`a[i]` and `b[i]` from
/// the same clip), resampling the pairs together.
pub fn ratio_interval(a: &[f64], b: &[f64], seed: u64) -> (f64, f64) {
    let n = a.len().min(b.len());
    bootstrap_interval(n, BOOTSTRAP_RESAMPLES, seed, |picks| {
        let top: f64 = picks.iter().map(|&i| a[i]).sum();
        let bottom: f64 = picks.iter().map(|&i| b[i]).sum();
        top / bottom.max(1e-12)
    })
}

/// The 95% normal-approximation interval of the mean of `values` (sample deviation; the
/// mean itself for fewer than two values), for figures whose spread over clips or windows is
/// read without resampling.
pub fn normal_mean_interval(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
    let half = 1.96 * sd / n.sqrt();
    (mean - half, mean + half)
}

/// The 2.5th and 97.5th percentiles of `values`.
fn central_95(mut values: Vec<f64>) -> (f64, f64) {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let at = |q: f64| values[((q * (n - 1) as f64).round() as usize).min(n - 1)];
    (at(0.025), at(0.975))
}

/// Draws `resamples` grouped resamples of items in groups of `sizes` and hands each to
/// `visit` as its `(group, item)` pairs: as many groups as there are (the non-empty ones),
/// drawn with replacement, then as many items of each drawn group as it holds. Nothing is
/// drawn when there is no item. Deterministic in `seed`.
fn grouped_resamples(
    sizes: &[usize],
    resamples: usize,
    seed: u64,
    mut visit: impl FnMut(&[(usize, usize)]),
) {
    let groups: Vec<usize> = (0..sizes.len()).filter(|&g| sizes[g] > 0).collect();
    if groups.is_empty() {
        return;
    }
    let mut rng = Rng::new(seed);
    let mut picks = Vec::new();
    for _ in 0..resamples {
        picks.clear();
        for _ in 0..groups.len() {
            let g = groups[rng.below(groups.len())];
            picks.extend((0..sizes[g]).map(|_| (g, rng.below(sizes[g]))));
        }
        visit(&picks);
    }
}

/// The 95% percentile bootstrap interval of `statistic` over items in groups (the clips of
/// several training seeds): each resample draws as many groups as there are with replacement,
/// then as many items of each drawn group as it holds, so that the interval carries both the
/// spread between seeds and the spread between clips (conservatively: with few groups the
/// clip-level spread enters twice, through the groups' means and within them, widening the
/// interval by up to a factor sqrt 2 when the groups agree). `statistic` gets the drawn
/// `(group, item)` pairs; a resample it gives no finite value for is left out. Deterministic
/// in `seed`; `(NaN, NaN)` when there is no item or no finite value.
pub fn grouped_bootstrap_interval(
    sizes: &[usize],
    resamples: usize,
    seed: u64,
    statistic: impl Fn(&[(usize, usize)]) -> f64,
) -> (f64, f64) {
    let mut values = Vec::with_capacity(resamples);
    grouped_resamples(sizes, resamples, seed, |picks| {
        values.push(statistic(picks));
    });
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    central_95(values)
}

/// The share of grouped resamples (drawn as [`grouped_bootstrap_interval`] draws them) for
/// which `holds` is true: how firmly a finding such as an ordering stands. NaN when there is
/// no item.
pub fn grouped_bootstrap_share(
    sizes: &[usize],
    resamples: usize,
    seed: u64,
    holds: impl Fn(&[(usize, usize)]) -> bool,
) -> f64 {
    let (mut held, mut drawn) = (0usize, 0usize);
    grouped_resamples(sizes, resamples, seed, |picks| {
        held += usize::from(holds(picks));
        drawn += 1;
    });
    if drawn == 0 {
        f64::NAN
    } else {
        held as f64 / drawn as f64
    }
}

/// The grouped bootstrap interval of the mean of every item of `groups`.
pub fn grouped_mean_interval(groups: &[Vec<f64>], seed: u64) -> (f64, f64) {
    let sizes: Vec<usize> = groups.iter().map(Vec::len).collect();
    grouped_bootstrap_interval(&sizes, BOOTSTRAP_RESAMPLES, seed, |picks| {
        picks.iter().map(|&(g, i)| groups[g][i]).sum::<f64>() / picks.len() as f64
    })
}

/// The grouped bootstrap interval of a ratio of two means over paired items (`a[g][i]` and
/// `b[g][i]` from the same clip), resampling the pairs together.
pub fn grouped_ratio_interval(a: &[Vec<f64>], b: &[Vec<f64>], seed: u64) -> (f64, f64) {
    let sizes: Vec<usize> = a.iter().zip(b).map(|(a, b)| a.len().min(b.len())).collect();
    grouped_bootstrap_interval(&sizes, BOOTSTRAP_RESAMPLES, seed, |picks| {
        let top: f64 = picks.iter().map(|&(g, i)| a[g][i]).sum();
        let bottom: f64 = picks.iter().map(|&(g, i)| b[g][i]).sum();
        top / bottom.max(1e-12)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_interval_holds_the_mean_and_narrows_with_more_values() {
        let few = normal_mean_interval(&[1.0, 3.0]);
        let many = normal_mean_interval(&[1.0, 3.0].repeat(50));
        assert!(few.0 < 2.0 && 2.0 < few.1);
        assert!(many.1 - many.0 < few.1 - few.0);
        assert_eq!(normal_mean_interval(&[5.0]), (5.0, 5.0));
        assert!(normal_mean_interval(&[]).0.is_nan());
    }

    #[test]
    fn the_interval_of_a_mean_holds_the_mean_and_narrows_with_more_items() {
        let mut rng = Rng::new(3);
        let draw = |rng: &mut Rng, n: usize| -> Vec<f64> {
            (0..n).map(|_| (rng.below(1000) as f64) / 1000.0).collect()
        };
        let small = draw(&mut rng, 40);
        let large = draw(&mut rng, 4000);
        let (lo_s, hi_s) = mean_interval(&small, 1);
        let (lo_l, hi_l) = mean_interval(&large, 1);
        let mean_s = small.iter().sum::<f64>() / small.len() as f64;
        assert!(lo_s < mean_s && mean_s < hi_s, "{lo_s} {mean_s} {hi_s}");
        assert!(
            hi_l - lo_l < 0.5 * (hi_s - lo_s),
            "{lo_l}..{hi_l} vs {lo_s}..{hi_s}"
        );
        // Uniform on [0, 1): the standard error of 4000 draws is about 0.0046, so the 95%
        // interval is about 0.018 wide and holds 0.5.
        assert!(
            lo_l < 0.5 && 0.5 < hi_l && hi_l - lo_l < 0.03,
            "{lo_l}..{hi_l}"
        );
    }

    #[test]
    fn a_constant_has_a_point_interval_and_no_items_give_nan() {
        assert_eq!(mean_interval(&[0.25; 30], 9), (0.25, 0.25));
        let (lo, hi) = mean_interval(&[], 9);
        assert!(lo.is_nan() && hi.is_nan());
    }

    #[test]
    fn a_ratio_interval_resamples_pairs_together() {
        // Every pair has a ratio of exactly 2, whatever its size: any resample of whole pairs
        // gives 2, while resampling a and b apart would not.
        let b: Vec<f64> = (1..=50).map(|i| i as f64).collect();
        let a: Vec<f64> = b.iter().map(|x| 2.0 * x).collect();
        let (lo, hi) = ratio_interval(&a, &b, 4);
        assert!(
            (lo - 2.0).abs() < 1e-12 && (hi - 2.0).abs() < 1e-12,
            "{lo} {hi}"
        );
    }

    #[test]
    fn a_grouped_interval_widens_with_the_spread_between_groups() {
        // Three groups of 300 standard normal draws. Without a shift between groups the
        // interval of the mean is at least the pooled one (1.96 / 30 either side) and at
        // most sqrt 2 times it: drawing groups and then items counts the clip-level spread
        // once through the groups' means and once within them, which errs on the wide side.
        // With groups shifted by -1, 0 and +1 the seed-level spread dominates and the
        // interval is several times wider, still holding the grand mean 0.
        let mut rng = Rng::new(5);
        let draw = |rng: &mut Rng, shift: f64| -> Vec<f64> {
            (0..300).map(|_| rng.normal() + shift).collect()
        };
        let alike: Vec<Vec<f64>> = (0..3).map(|_| draw(&mut rng, 0.0)).collect();
        let apart: Vec<Vec<f64>> = [-1.0, 0.0, 1.0]
            .iter()
            .map(|&s| draw(&mut rng, s))
            .collect();
        let (lo_a, hi_a) = grouped_mean_interval(&alike, 2);
        let (lo_b, hi_b) = grouped_mean_interval(&apart, 2);
        let half = 1.96 / 30.0;
        assert!(
            lo_a < 0.0 && 0.0 < hi_a && hi_a - lo_a > 1.8 * half && hi_a - lo_a < 3.0 * half,
            "{lo_a}..{hi_a}"
        );
        assert!(lo_b < 0.0 && 0.0 < hi_b, "{lo_b}..{hi_b}");
        assert!(
            hi_b - lo_b > 4.0 * (hi_a - lo_a),
            "{lo_b}..{hi_b} vs {lo_a}..{hi_a}"
        );
    }

    #[test]
    fn a_grouped_ratio_keeps_pairs_together_and_empty_groups_are_passed_over() {
        let b = vec![vec![1.0, 2.0, 3.0], vec![], vec![10.0, 20.0]];
        let a: Vec<Vec<f64>> = b
            .iter()
            .map(|g| g.iter().map(|x| 3.0 * x).collect())
            .collect();
        let (lo, hi) = grouped_ratio_interval(&a, &b, 1);
        assert!(
            (lo - 3.0).abs() < 1e-12 && (hi - 3.0).abs() < 1e-12,
            "{lo} {hi}"
        );
        let (lo, hi) = grouped_mean_interval(&[vec![], vec![]], 1);
        assert!(lo.is_nan() && hi.is_nan());
    }
}
