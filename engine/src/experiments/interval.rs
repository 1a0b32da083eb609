//! Confidence intervals of evaluation figures: a percentile bootstrap over the measured clips,
//! so that a figure computed from a few hundred generated clips comes with the spread a
//! reviewer asks for.

use crate::rng::Rng;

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
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((q * (resamples - 1) as f64).round() as usize).min(resamples - 1)];
    (at(0.025), at(0.975))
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
