//! Figures over several trained models of one variant (training seeds): every figure is the
//! mean over the seeds' clips with a 95% bootstrap interval that resamples seeds and, within
//! each drawn seed, its clips, so that a figure carries the spread between training runs as
//! well as the spread between clips. What the conditioning ablation and the evaluation report
//! when asked for several seeds.

use super::ablation::{ActClips, ActReport, STAT_NAMES, per_act_means};
use super::eval::{
    BEAT_LAGS, EvalClips, clip_distance, corpus_peak_lag, fgd_of, mean_pairwise_distance,
};
use super::interval::{
    BOOTSTRAP_RESAMPLES, grouped_bootstrap_interval, grouped_bootstrap_share,
    grouped_mean_interval, grouped_ratio_interval,
};
use engine_model::metrics::separation::{distance_matrix, normalise_columns};
use engine_perception::reasoning::ACTS;

/// Resamples of the figures whose statistic is costly (FGD, diversity, separation, orderings).
pub const COSTLY_RESAMPLES: usize = BOOTSTRAP_RESAMPLES / 4;

/// A figure with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figure {
    /// The figure over every clip of every seed.
    pub mean: f64,
    /// Lower end of the interval.
    pub low: f64,
    /// Upper end of the interval.
    pub high: f64,
}

impl Figure {
    /// The figure as `mean [low, high]` with `digits` decimals.
    pub fn show(&self, digits: usize) -> String {
        format!(
            "{:.digits$} [{:.digits$}, {:.digits$}]",
            self.mean, self.low, self.high
        )
    }

    /// A share as percentages, `mean% [low, high]`.
    pub fn percent(&self) -> String {
        format!(
            "{:.1}% [{:.1}, {:.1}]",
            100.0 * self.mean,
            100.0 * self.low,
            100.0 * self.high
        )
    }

    /// Whether the whole interval lies above `other`'s.
    pub fn above(&self, other: &Figure) -> bool {
        self.low > other.high
    }
}

fn figure(mean: f64, (low, high): (f64, f64)) -> Figure {
    Figure { mean, low, high }
}

fn mean_of(groups: &[Vec<f64>]) -> f64 {
    let n: usize = groups.iter().map(Vec::len).sum();
    groups.iter().flatten().sum::<f64>() / n.max(1) as f64
}

/// The evaluation's figures over the clips of every seed.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledEval {
    /// Seeds pooled.
    pub seeds: usize,
    /// Clips per seed.
    pub clips: usize,
    /// Share recognised as the requested act (recogniser on means, deviations and change).
    pub act: Figure,
    /// The same by the dynamics-only recogniser.
    pub dynamics: Figure,
    /// Per act: clips and recognised, over every seed.
    pub per_act: [(usize, usize); ACTS],
    /// The recogniser's accuracy on the corpus windows whose speech was used.
    pub corpus_accuracy: f64,
    /// RMS jerk of the generated clips over that of the corpus windows they continue.
    pub jerk_ratio: Figure,
    /// The ratio's two means: (generated clips, corpus windows), RMS jerk in body sizes per
    /// second cubed.
    pub jerk_means: (f64, f64),
    /// Pearson r, over every clip of every seed, of the log jerk of a generated clip with the
    /// log jerk of the corpus window it continues: whether the model carries the sharpness of
    /// the motion it is seeded with and the speech it is given, or moves alike whoever speaks.
    pub jerk_follows: f64,
    /// Step at the seed seam (normalised units).
    pub seam_step: Figure,
    /// Mean and 95th percentile of the corpus's frame-to-frame steps.
    pub corpus_steps: (f64, f64),
    /// Beat consistency with the prominences: generated aligned and shifted.
    pub beats: (f64, f64),
    /// Generated clips' margin, aligned minus shifted.
    pub beat_margin: Figure,
    /// The corpus windows' aligned and shifted beat consistency.
    pub corpus_beats: (f64, f64),
    /// Mean per-frame distance between two generated clips of one seed.
    pub diversity: Figure,
    /// The same between the corpus windows.
    pub corpus_diversity: f64,
    /// FGD of the generated clips against the corpus windows they continue (mean of the
    /// seeds' FGDs).
    pub fgd: Option<Figure>,
    /// FGD of those corpus windows against others of the split.
    pub fgd_floor: Option<f64>,
    /// The NAO-angle judge's figures, when every evaluation was judged so.
    pub nao: Option<PooledNao>,
    /// Listening read on the strokes, when every evaluation measured it.
    pub strokes: Option<PooledStrokes>,
}

/// The NAO-angle judge over the seeds' clips.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledNao {
    /// Share of clips whose delivered angles it reads as the requested act.
    pub act: Figure,
    /// Per act: clips and recognised, over every seed.
    pub per_act: [(usize, usize); ACTS],
    /// Its accuracy on the retargeted corpus windows (the same windows for every seed).
    pub corpus_accuracy: f64,
    /// The same by the windows' own act: (windows, recognised).
    pub corpus_per_act: [(usize, usize); ACTS],
}

/// The gesture speed's correlation with the speech's energy over the seeds' clips, at the lag
/// where the corpus windows' profile peaks within half a second.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledStrokes {
    /// That lag (s).
    pub lag: f64,
    /// The generated clips' Pearson r there.
    pub generated: Figure,
    /// The generated clips against another clip's speech (the null).
    pub mismatched: Figure,
    /// The corpus windows' own r there (the same windows for every seed).
    pub corpus: f64,
}

/// The judge's figures of runs that were all judged on NAO's angles.
fn pooled_nao(runs: &[EvalClips], seed: u64) -> Option<PooledNao> {
    let first = runs.first()?;
    if runs.iter().any(|c| c.by_nao.is_empty()) {
        return None;
    }
    let hits: Vec<Vec<f64>> = runs.iter().map(|c| c.hits(&c.by_nao)).collect();
    let mut per_act = [(0usize, 0usize); ACTS];
    for confusion in runs.iter().map(|c| c.confusion_of(&c.by_nao)) {
        for (k, row) in confusion.iter().enumerate() {
            per_act[k].0 += row.iter().sum::<usize>();
            per_act[k].1 += row[k];
        }
    }
    Some(PooledNao {
        act: figure(mean_of(&hits), grouped_mean_interval(&hits, seed)),
        per_act,
        corpus_accuracy: first.nao_corpus_accuracy,
        corpus_per_act: first.nao_corpus_per_act,
    })
}

/// The stroke figures of runs that all measured them.
fn pooled_strokes(runs: &[EvalClips], seed: u64) -> Option<PooledStrokes> {
    let first = runs.first()?;
    if runs.iter().any(|c| c.speed_energy.is_empty()) {
        return None;
    }
    let k = corpus_peak_lag(&first.speed_energy)?;
    let n = first.speed_energy.len() as f64;
    let corpus = first.speed_energy.iter().map(|c| c.corpus[k]).sum::<f64>() / n;
    let values = |pick: fn(&super::eval::SpeedEnergy) -> &Vec<f64>| -> Vec<Vec<f64>> {
        runs.iter()
            .map(|c| {
                c.speed_energy
                    .iter()
                    .filter_map(|m| pick(m).get(k).copied())
                    .collect()
            })
            .collect()
    };
    let generated = values(|m| &m.generated);
    let mismatched = values(|m| &m.mismatched);
    Some(PooledStrokes {
        lag: BEAT_LAGS[k],
        generated: figure(mean_of(&generated), grouped_mean_interval(&generated, seed)),
        mismatched: figure(
            mean_of(&mismatched),
            grouped_mean_interval(&mismatched, seed),
        ),
        corpus,
    })
}

/// Mean per-frame L2 distance of every pair of `clips` (rows of `dim` columns).
fn pair_distances(clips: &[Vec<f32>], dim: usize) -> Vec<Vec<f64>> {
    let n = clips.len();
    let mut d = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in i + 1..n {
            d[i][j] = clip_distance(&clips[i], &clips[j], dim);
            d[j][i] = d[i][j];
        }
    }
    d
}

/// The drawn clips of a resample, seed by seed: runs of picks of one seed (a seed drawn twice
/// in a row gives one run).
fn seed_blocks(picks: &[(usize, usize)]) -> impl Iterator<Item = (usize, &[(usize, usize)])> {
    picks
        .chunk_by(|a, b| a.0 == b.0)
        .map(|block| (block[0].0, block))
}

/// The drawn `(seed, clip)` pairs of a resample.
type Picks = [(usize, usize)];

/// The mean over the drawn seeds of `figure` on each seed's drawn clips (NaN if any is).
fn mean_over_seeds(picks: &Picks, figure: &dyn Fn(usize, &Picks) -> f64) -> f64 {
    let values: Vec<f64> = seed_blocks(picks).map(|(g, b)| figure(g, b)).collect();
    values.iter().sum::<f64>() / values.len().max(1) as f64
}

/// Mean distance between two different draws of the same seed.
fn resampled_diversity(distances: &[Vec<Vec<f64>>], picks: &[(usize, usize)]) -> f64 {
    let (mut sum, mut pairs) = (0.0, 0usize);
    for (g, block) in seed_blocks(picks) {
        for (a, pa) in block.iter().enumerate() {
            for pb in &block[a + 1..] {
                if pa.1 != pb.1 {
                    sum += distances[g][pa.1][pb.1];
                    pairs += 1;
                }
            }
        }
    }
    sum / pairs.max(1) as f64
}

/// Mean FGD over the drawn seeds, each on its drawn clips (paired with their windows).
fn resampled_fgd(runs: &[&super::eval::FgdCodes], picks: &[(usize, usize)]) -> f64 {
    mean_over_seeds(picks, &|g, block| {
        let take = |rows: &[Vec<f64>]| -> Vec<Vec<f64>> {
            block.iter().map(|p| rows[p.1].clone()).collect()
        };
        fgd_of(&take(&runs[g].generated), &take(&runs[g].corpus)).unwrap_or(f64::NAN)
    })
}

/// Pearson r of the logs of paired positive values, pooled over groups (0 when undefined).
fn log_correlation(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let (la, lb): (Vec<f64>, Vec<f64>) = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .filter(|(x, y)| **x > 0.0 && **y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .unzip();
    engine_model::metrics::realism::lagged_correlation(&la, &lb, 0)
}

/// Pools evaluations of one variant, one per training seed, measured on the same windows.
/// An empty `runs` is refused (None).
pub fn pool_evaluations(runs: &[EvalClips], seed: u64) -> Option<PooledEval> {
    let first = runs.first()?;
    let per =
        |f: &dyn Fn(&EvalClips) -> Vec<f64>| -> Vec<Vec<f64>> { runs.iter().map(f).collect() };
    let full = per(&|c| c.hits(&c.recognised));
    let dynamic = per(&|c| c.hits(&c.by_dynamics));
    let jerks = per(&|c| c.jerks.iter().map(|j| j.0).collect());
    let corpus_jerks = per(&|c| c.jerks.iter().map(|j| j.1).collect());
    let seams = per(&|c| c.seam_steps.clone());
    let margins = per(&|c| c.beats.iter().map(|b| b.0 - b.1).collect());
    let mean_pair = |f: &dyn Fn(&EvalClips) -> &[(f64, f64)]| {
        let a = mean_of(&per(&|c| f(c).iter().map(|p| p.0).collect()));
        let b = mean_of(&per(&|c| f(c).iter().map(|p| p.1).collect()));
        (a, b)
    };
    let mut per_act = [(0usize, 0usize); ACTS];
    for confusion in runs.iter().map(EvalClips::confusion) {
        for (k, row) in confusion.iter().enumerate() {
            per_act[k].0 += row.iter().sum::<usize>();
            per_act[k].1 += row[k];
        }
    }
    let sizes: Vec<usize> = runs.iter().map(|c| c.requested.len()).collect();
    let distances: Vec<Vec<Vec<f64>>> = runs
        .iter()
        .map(|c| pair_distances(&c.generated, c.dim))
        .collect();
    let all = every_clip(&sizes);
    let diversity = figure(
        resampled_diversity(&distances, &all),
        grouped_bootstrap_interval(&sizes, COSTLY_RESAMPLES, seed, |p| {
            resampled_diversity(&distances, p)
        }),
    );
    let corpus_diversity = mean_pairwise_distance(&first.corpus, first.dim);
    let codes: Option<Vec<&super::eval::FgdCodes>> =
        runs.iter().map(|c| c.codes.as_ref()).collect();
    let fgd = codes.as_ref().map(|codes| {
        figure(
            resampled_fgd(codes, &all),
            grouped_bootstrap_interval(&sizes, COSTLY_RESAMPLES, seed, |p| resampled_fgd(codes, p)),
        )
    });
    Some(PooledEval {
        seeds: runs.len(),
        clips: first.requested.len(),
        act: figure(mean_of(&full), grouped_mean_interval(&full, seed)),
        dynamics: figure(mean_of(&dynamic), grouped_mean_interval(&dynamic, seed)),
        per_act,
        corpus_accuracy: first.corpus_accuracy,
        jerk_ratio: figure(
            mean_of(&jerks) / mean_of(&corpus_jerks).max(1e-12),
            grouped_ratio_interval(&jerks, &corpus_jerks, seed),
        ),
        jerk_means: (mean_of(&jerks), mean_of(&corpus_jerks)),
        jerk_follows: log_correlation(&jerks, &corpus_jerks),
        seam_step: figure(mean_of(&seams), grouped_mean_interval(&seams, seed)),
        corpus_steps: first.corpus_steps,
        beats: mean_pair(&|c| &c.beats),
        beat_margin: figure(mean_of(&margins), grouped_mean_interval(&margins, seed)),
        corpus_beats: mean_pair(&|c| &c.corpus_beats),
        diversity,
        corpus_diversity,
        fgd: fgd.filter(|f| f.mean.is_finite()),
        fgd_floor: first
            .codes
            .as_ref()
            .and_then(|c| fgd_of(&c.corpus, &c.others)),
        nao: pooled_nao(runs, seed),
        strokes: pooled_strokes(runs, seed),
    })
}

/// The conditioning ablation's figures of one variant over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct PooledAct {
    /// Seeds pooled.
    pub seeds: usize,
    /// Between-act over within-act distance of the clips' normalised statistics: the mean of
    /// the seeds' own (clips of two training runs are not compared).
    pub separation: Option<Figure>,
    /// Share of clips whose act the clip-level recogniser names.
    pub recognised: Option<Figure>,
    /// Share of frames of scheduled clips whose scheduled act the frame recogniser names.
    pub frame_accuracy: Option<Figure>,
    /// Beat consistency with the speech's onsets.
    pub beats: Figure,
    /// Hellinger distances of the speed and acceleration histograms to the corpus's: mean
    /// over the seeds, with the lowest and highest seed's (a histogram distance is not a
    /// mean over clips).
    pub hellinger: [Figure; 2],
    /// Mean statistics per act over every seed's clips (rows in act order, columns
    /// [`STAT_NAMES`]).
    pub per_act: Vec<Vec<f64>>,
    /// Per statistic (in [`STAT_NAMES`] order): the act with the highest mean, and the share
    /// of bootstrap resamples in which it is highest (how firmly the ordering holds); None
    /// where no act has a finite mean.
    pub highest: Vec<Option<(usize, f64)>>,
}

/// Means per act of the drawn clips' statistics.
fn act_means(stats: &[&[Vec<f64>]], acts: &[&[usize]], picks: &Picks) -> Vec<Vec<f64>> {
    per_act_means(
        picks
            .iter()
            .map(|&(g, i)| (acts[g][i], stats[g][i].as_slice())),
    )
}

/// Every clip of every seed once, seed by seed: the picks of the figures themselves.
fn every_clip(sizes: &[usize]) -> Vec<(usize, usize)> {
    sizes
        .iter()
        .enumerate()
        .flat_map(|(g, &n)| (0..n).map(move |i| (g, i)))
        .collect()
}

/// The act (row) with the largest finite value in column `k` of per-act statistics.
pub fn highest_act(means: &[Vec<f64>], k: usize) -> Option<usize> {
    (0..means.len())
        .filter(|&a| means[a][k].is_finite())
        .max_by(|&a, &b| means[a][k].total_cmp(&means[b][k]))
}

/// The pooled separation of the seeds' clips (between-act over within-act distance of their
/// normalised statistics) with its interval.
fn separation_figure(
    clips: &[&ActClips],
    sizes: &[usize],
    all: &[(usize, usize)],
    seed: u64,
) -> Option<Figure> {
    // Distances between every two clips of a seed, computed once. A resample that draws a
    // clip twice does not pair it with itself: a zero within-act distance would inflate the
    // ratio with every duplicate. Like FGD, the figure is the mean over the drawn seeds of
    // each seed's own separation: clips of two training runs are not compared.
    let distances: Vec<Vec<Vec<f64>>> = clips
        .iter()
        .map(|c| distance_matrix(&c.normalised))
        .collect();
    let ratio = |g: usize, block: &[(usize, usize)]| {
        let (mut between, mut nb, mut within, mut nw) = (0.0, 0usize, 0.0, 0usize);
        for (a, &(_, x)) in block.iter().enumerate() {
            for &(_, y) in &block[a + 1..] {
                if x == y {
                    continue;
                }
                if clips[g].acts[x] == clips[g].acts[y] {
                    within += distances[g][x][y];
                    nw += 1;
                } else {
                    between += distances[g][x][y];
                    nb += 1;
                }
            }
        }
        if nb > 0 && nw > 0 && within > 0.0 {
            (between / nb as f64) / (within / nw as f64)
        } else {
            f64::NAN
        }
    };
    let separation_of = |picks: &[(usize, usize)]| mean_over_seeds(picks, &ratio);
    Some(separation_of(all)).filter(|s| s.is_finite()).map(|s| {
        figure(
            s,
            grouped_bootstrap_interval(sizes, COSTLY_RESAMPLES, seed, separation_of),
        )
    })
}

/// Pools the ablation reports of one variant, one per training seed, measured on the same
/// windows. An empty `reports` is refused (None).
pub fn pool_ablation(reports: &[&ActReport], seed: u64) -> Option<PooledAct> {
    if reports.is_empty() {
        return None;
    }
    let clips: Vec<_> = reports.iter().map(|r| &r.clips).collect();
    let sizes: Vec<usize> = clips.iter().map(|c| c.acts.len()).collect();
    let all = every_clip(&sizes);
    let separation = separation_figure(&clips, &sizes, &all, seed);
    let share = |groups: Vec<Vec<f64>>| {
        (groups.iter().any(|g| !g.is_empty()))
            .then(|| figure(mean_of(&groups), grouped_mean_interval(&groups, seed)))
    };
    let recognised = share(clips.iter().map(|c| c.recognised.clone()).collect());
    let right: Vec<Vec<f64>> = clips
        .iter()
        .map(|c| c.frames.iter().map(|f| f.0).collect())
        .collect();
    let seen: Vec<Vec<f64>> = clips
        .iter()
        .map(|c| c.frames.iter().map(|f| f.1).collect())
        .collect();
    let frame_accuracy = (seen.iter().flatten().sum::<f64>() > 0.0).then(|| {
        figure(
            right.iter().flatten().sum::<f64>() / seen.iter().flatten().sum::<f64>(),
            grouped_ratio_interval(&right, &seen, seed),
        )
    });
    let beats: Vec<Vec<f64>> = clips.iter().map(|c| c.beats.clone()).collect();
    let spread = |f: &dyn Fn(&ActReport) -> f64| {
        let v: Vec<f64> = reports.iter().map(|r| f(r)).collect();
        Figure {
            mean: v.iter().sum::<f64>() / v.len() as f64,
            low: v.iter().copied().fold(f64::INFINITY, f64::min),
            high: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
    };
    let stats: Vec<&[Vec<f64>]> = clips.iter().map(|c| c.stats.as_slice()).collect();
    let acts: Vec<&[usize]> = clips.iter().map(|c| c.acts.as_slice()).collect();
    let per_act = act_means(&stats, &acts, &all);
    let highest = (0..STAT_NAMES.len())
        .map(|k| {
            let best = highest_act(&per_act, k)?;
            let held = grouped_bootstrap_share(&sizes, COSTLY_RESAMPLES, seed ^ k as u64, |p| {
                highest_act(&act_means(&stats, &acts, p), k) == Some(best)
            });
            Some((best, held))
        })
        .collect();
    Some(PooledAct {
        seeds: reports.len(),
        separation,
        recognised,
        frame_accuracy,
        beats: figure(mean_of(&beats), grouped_mean_interval(&beats, seed)),
        hellinger: [
            spread(&|r| r.hellinger_velocity),
            spread(&|r| r.hellinger_acceleration),
        ],
        per_act,
        highest,
    })
}

/// One report standing for the seeds' reports of a variant, for tables and heatmaps drawn
/// from one report: the pooled per-act statistics (and their distances), the pooled
/// separation, recognition and frame accuracy, the confusion counts summed, and the other
/// figures averaged over the seeds.
pub fn merged_report(reports: &[&ActReport], pooled: &PooledAct) -> Option<ActReport> {
    let first = reports.first()?;
    let n = reports.len() as f64;
    let average = |f: &dyn Fn(&ActReport) -> Option<f64>| -> Option<f64> {
        let v: Option<Vec<f64>> = reports.iter().map(|r| f(r)).collect();
        v.map(|v| v.iter().sum::<f64>() / n)
    };
    let mut confusion = first.confusion.clone();
    for r in &reports[1..] {
        for (row, other) in confusion.iter_mut().zip(&r.confusion) {
            row.iter_mut().zip(other).for_each(|(a, b)| *a += b);
        }
    }
    let normalised = normalise_columns(&pooled.per_act);
    Some(ActReport {
        distances: distance_matrix(&normalised),
        per_act: pooled.per_act.clone(),
        normalised,
        separation: pooled.separation.map(|f| f.mean),
        separation_whole_clip: average(&|r| r.separation_whole_clip),
        silhouette: average(&|r| r.silhouette),
        accuracy: pooled.recognised.map(|f| f.mean),
        confusion,
        frame_accuracy: pooled.frame_accuracy.map(|f| f.mean),
        hellinger_velocity: pooled.hellinger[0].mean,
        hellinger_acceleration: pooled.hellinger[1].mean,
        beat_consistency: pooled.beats.mean,
        clips: Default::default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::eval::FgdCodes;

    /// An evaluation of `n` clips whose recogniser named the requested act for the first
    /// `right` clips; every other measure is fixed.
    fn evaluation(n: usize, right: usize, shift: f32) -> EvalClips {
        let requested: Vec<usize> = (0..n).map(|i| i % ACTS).collect();
        let recognised = requested
            .iter()
            .enumerate()
            .map(|(i, &k)| if i < right { k } else { (k + 1) % ACTS })
            .collect();
        let clip = |i: usize, s: f32| vec![s + i as f32 * 0.01; 2 * 3];
        let code = |i: usize, s: f64| vec![s + (i % 7) as f64, (i % 5) as f64];
        EvalClips {
            dim: 3,
            by_dynamics: requested.clone(),
            by_nao: Vec::new(),
            nao_corpus_accuracy: 0.0,
            nao_corpus_per_act: [(0, 0); ACTS],
            nao_perturbed: Vec::new(),
            requested,
            recognised,
            seam_steps: vec![0.5; n],
            jerks: vec![(2.0, 1.0); n],
            beats: vec![(0.6, 0.5); n],
            corpus_beats: vec![(0.7, 0.5); n],
            beat_times: Vec::new(),
            speed_energy: Vec::new(),
            swaps: Vec::new(),
            generated: (0..n).map(|i| clip(i, shift)).collect(),
            corpus: (0..n).map(|i| clip(i, 0.0)).collect(),
            codes: Some(FgdCodes {
                generated: (0..n).map(|i| code(i, f64::from(shift))).collect(),
                corpus: (0..n).map(|i| code(i, 0.0)).collect(),
                others: (0..n).map(|i| code(i + 3, 0.0)).collect(),
            }),
            corpus_accuracy: 0.9,
            corpus_steps: (0.4, 1.0),
        }
    }

    #[test]
    fn pooled_evaluations_take_every_seeds_clips_and_widen_with_their_disagreement() {
        let agreeing = [evaluation(80, 40, 0.0), evaluation(80, 40, 0.0)];
        let disagreeing = [evaluation(80, 8, 0.0), evaluation(80, 72, 0.0)];
        let a = pool_evaluations(&agreeing, 3).unwrap();
        let d = pool_evaluations(&disagreeing, 3).unwrap();
        assert_eq!((a.seeds, a.clips), (2, 80));
        assert!((a.act.mean - 0.5).abs() < 1e-12 && (d.act.mean - 0.5).abs() < 1e-12);
        assert!(
            d.act.high - d.act.low > 2.0 * (a.act.high - a.act.low),
            "{:?} vs {:?}",
            d.act,
            a.act
        );
        assert_eq!(a.per_act.iter().map(|p| p.0).sum::<usize>(), 160);
        assert_eq!(a.dynamics.mean, 1.0);
        assert!((a.jerk_ratio.mean - 2.0).abs() < 1e-12);
        assert!((a.jerk_ratio.low - 2.0).abs() < 1e-12);
        assert!((a.beat_margin.mean - 0.1).abs() < 1e-12);
        assert!(pool_evaluations(&[], 3).is_none());
    }

    #[test]
    fn pooled_jerk_says_whether_the_clips_follow_their_windows_sharpness() {
        let with = |f: &dyn Fn(f64) -> f64| {
            let mut e = evaluation(40, 20, 0.0);
            e.jerks = (0..40)
                .map(|i| 100.0 + 5.0 * i as f64)
                .map(|c| (f(c), c))
                .collect();
            e
        };
        let following = pool_evaluations(&[with(&|c| 2.0 * c), with(&|c| 2.0 * c)], 3).unwrap();
        assert!(
            (following.jerk_follows - 1.0).abs() < 1e-9,
            "{}",
            following.jerk_follows
        );
        let deaf = pool_evaluations(&[with(&|c| 400.0 - c)], 3).unwrap();
        assert!(deaf.jerk_follows < -0.9, "{}", deaf.jerk_follows);
        assert!(
            (deaf.jerk_means.1 - 197.5).abs() < 1e-9,
            "{:?}",
            deaf.jerk_means
        );
        assert!(
            (deaf.jerk_means.0 - 202.5).abs() < 1e-9,
            "{:?}",
            deaf.jerk_means
        );
    }

    #[test]
    fn pooled_nao_and_stroke_figures_come_from_every_seed_and_only_when_each_measured_them() {
        use super::super::eval::SpeedEnergy;
        let lags = BEAT_LAGS.len();
        // The corpus peaks at -0.1 s (index 19); the two seeds' clips follow it at 0.2 and 0.4.
        let with = |e: EvalClips, hits: usize, r: f64| -> EvalClips {
            let n = e.requested.len();
            let mut e = e;
            e.by_nao = (0..n)
                .map(|i| {
                    if i < hits {
                        e.requested[i]
                    } else {
                        (e.requested[i] + 1) % ACTS
                    }
                })
                .collect();
            e.nao_corpus_accuracy = 0.75;
            e.speed_energy = (0..n)
                .map(|_| SpeedEnergy {
                    generated: (0..lags).map(|k| if k == 19 { r } else { 0.0 }).collect(),
                    corpus: (0..lags).map(|k| if k == 19 { 0.5 } else { 0.1 }).collect(),
                    mismatched: vec![0.0; lags],
                })
                .collect();
            e
        };
        let runs = [
            with(evaluation(40, 40, 0.0), 10, 0.2),
            with(evaluation(40, 40, 0.0), 30, 0.4),
        ];
        let pooled = pool_evaluations(&runs, 5).unwrap();
        let nao = pooled.nao.unwrap();
        assert!((nao.act.mean - 0.5).abs() < 1e-12, "{:?}", nao.act);
        assert!(
            nao.act.low < 0.3 && nao.act.high > 0.7,
            "the seeds disagree: {:?}",
            nao.act
        );
        assert_eq!(nao.per_act.iter().map(|p| p.0).sum::<usize>(), 80);
        assert_eq!(nao.corpus_accuracy, 0.75);
        let strokes = pooled.strokes.unwrap();
        assert!((strokes.lag + 0.1).abs() < 1e-9);
        assert!((strokes.generated.mean - 0.3).abs() < 1e-12);
        assert!((strokes.corpus - 0.5).abs() < 1e-12 && strokes.mismatched.mean == 0.0);
        let unjudged = [runs[0].clone(), evaluation(40, 40, 0.0)];
        let partial = pool_evaluations(&unjudged, 5).unwrap();
        assert!(partial.nao.is_none() && partial.strokes.is_none());
    }

    #[test]
    fn pooled_fgd_grows_with_the_generated_clips_distance_from_the_corpus() {
        let near = pool_evaluations(&[evaluation(60, 0, 0.0)], 1).unwrap();
        let far = pool_evaluations(&[evaluation(60, 0, 3.0)], 1).unwrap();
        let (near, far) = (near.fgd.unwrap(), far.fgd.unwrap());
        // Identical latents give 0; a shift of 3 in one latent adds 3^2 to the distance of
        // the means, the covariances being the same.
        assert!(near.mean.abs() < 1e-6, "{near:?}");
        assert!((far.mean - 9.0).abs() < 1e-6, "{far:?}");
        assert!(far.low > near.high);
    }

    fn report(stats: Vec<(usize, Vec<f64>)>, recognised: Vec<f64>) -> ActReport {
        ActReport {
            per_act: Vec::new(),
            normalised: Vec::new(),
            distances: Vec::new(),
            separation: None,
            separation_whole_clip: Some(1.0),
            silhouette: None,
            accuracy: None,
            confusion: vec![vec![1; ACTS]; ACTS],
            frame_accuracy: None,
            hellinger_velocity: 0.2,
            hellinger_acceleration: 0.4,
            beat_consistency: 0.0,
            clips: ActClips {
                acts: stats.iter().map(|s| s.0).collect(),
                normalised: stats.iter().map(|s| s.1.clone()).collect(),
                stats: stats.into_iter().map(|s| s.1).collect(),
                recognised,
                frames: vec![(3.0, 4.0)],
                beats: vec![0.5],
            },
        }
    }

    #[test]
    fn the_pooled_ablation_finds_the_act_that_moves_most_and_how_firmly() {
        // Act 2 has every statistic higher than the others by far in both seeds: it is the
        // highest in every resample.
        let clips = |boost: f64| -> Vec<(usize, Vec<f64>)> {
            (0..64)
                .map(|i| {
                    let a = i % ACTS;
                    let base = 1.0 + 0.01 * i as f64 + if a == 2 { boost } else { 0.0 };
                    (a, vec![base; STAT_NAMES.len()])
                })
                .collect()
        };
        let (r1, r2) = (
            report(clips(5.0), vec![1.0; 64]),
            report(clips(5.0), vec![0.0; 64]),
        );
        let pooled = pool_ablation(&[&r1, &r2], 1).unwrap();
        assert!(pooled.highest.iter().all(|h| *h == Some((2, 1.0))));
        assert!((pooled.recognised.unwrap().mean - 0.5).abs() < 1e-12);
        assert!((pooled.frame_accuracy.unwrap().mean - 0.75).abs() < 1e-12);
        assert!(pooled.separation.unwrap().mean > 1.0);
        let merged = merged_report(&[&r1, &r2], &pooled).unwrap();
        assert_eq!(merged.confusion[0][0], 2);
        assert_eq!(merged.separation_whole_clip, Some(1.0));
        assert!(pool_ablation(&[], 1).is_none());
    }
}
