//! Tuning a model's sampling settings on the dev split: a sweep over guidance scales,
//! temporal smoothing widths and DDIM step spacings, measured as the evaluation measures,
//! and the one rule that picks a setting from it. `motion tune` prints the sweep and the pick; the ablation tunes
//! every variant by the same rule, so that no variant is measured at settings chosen for
//! another.

use engine_model::corpus::{PackedCorpus, Split};
use engine_model::diffusion::{DiffusionError, RapidMotion, SampleOptions};

use super::eval::{EvalOptions, EvalReport, evaluate};

/// The settings a sweep tries: every guidance scale with every smoothing width and every
/// step spacing.
#[derive(Debug, Clone, PartialEq)]
pub struct TuningGrid {
    /// Classifier-free guidance scales.
    pub guidance: Vec<f32>,
    /// Temporal smoothing widths (frames; 0 turns the filter off).
    pub smoothing: Vec<f32>,
    /// Exponents of the DDIM step spacing (1 = evenly spaced).
    pub spacing: Vec<f32>,
}

impl Default for TuningGrid {
    /// The grid the shipped defaults were chosen from.
    fn default() -> Self {
        TuningGrid {
            guidance: vec![1.0, 2.0, 2.5, 4.0],
            smoothing: vec![0.0, 1.4],
            spacing: vec![SampleOptions::default().spacing],
        }
    }
}

impl TuningGrid {
    /// How many settings the grid holds.
    pub fn settings(&self) -> usize {
        self.guidance.len() * self.smoothing.len() * self.spacing.len()
    }

    /// Every setting as (guidance, smoothing, spacing), the spacing varying fastest.
    fn points(&self) -> impl Iterator<Item = (f32, f32, f32)> + '_ {
        self.guidance.iter().flat_map(move |&g| {
            self.smoothing
                .iter()
                .flat_map(move |&w| self.spacing.iter().map(move |&p| (g, w, p)))
        })
    }
}

/// One setting of a sweep and what the evaluation measured at it.
#[derive(Debug, Clone, PartialEq)]
pub struct TuningRow {
    /// The guidance scale tried.
    pub guidance: f32,
    /// The smoothing width tried.
    pub smoothing: f32,
    /// The step spacing tried.
    pub spacing: f32,
    /// The evaluation on dev at that setting.
    pub report: EvalReport,
}

/// Measures `model` on the dev split at every setting of `grid`, `clips` clips each, the
/// other sampling knobs from `base`. There is no split argument: tuning never sees test.
pub fn sweep(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    (grid, clips): (&TuningGrid, usize),
    base: &SampleOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<TuningRow>, DiffusionError> {
    let total = grid.settings() * clips;
    let mut rows = Vec::new();
    for (guidance, smoothing, spacing) in grid.points() {
        let options = EvalOptions {
            clips,
            sample: SampleOptions {
                guidance,
                smoothing,
                spacing,
                ..base.clone()
            },
            split: Split::Dev,
            ..EvalOptions::default()
        };
        let done = rows.len() * clips;
        let report = evaluate(model, corpus, &options, &mut |i, _| {
            progress(done + i, total)
        })?;
        rows.push(TuningRow {
            guidance,
            smoothing,
            spacing,
            report,
        });
    }
    Ok(rows)
}

/// The rule that picks a setting from a sweep: act recognition first (the paper's claim),
/// realism second. The candidates are the settings whose recognition reaches the lower end
/// of the best setting's 95% interval (indistinguishable from the best on these clips);
/// among them, the one whose jerk ratio is nearest the corpus's on a log scale; the earlier
/// in grid order on a tie. `None` for an empty sweep.
pub fn pick(rows: &[TuningRow]) -> Option<usize> {
    let top = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.report.act_accuracy.is_finite())
        .max_by(|a, b| {
            a.1.report
                .act_accuracy
                .total_cmp(&b.1.report.act_accuracy)
                .then(b.0.cmp(&a.0))
        })?;
    let floor = top.1.report.act_interval.0.min(top.1.report.act_accuracy);
    let off = |r: &TuningRow| {
        let ratio = r.report.jerk_ratio();
        if ratio.is_finite() && ratio > 0.0 {
            ratio.ln().abs()
        } else {
            f64::INFINITY
        }
    };
    rows.iter()
        .enumerate()
        .filter(|(_, r)| r.report.act_accuracy >= floor)
        .min_by(|a, b| off(a.1).total_cmp(&off(b.1)).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine_perception::reasoning::ACTS;

    fn row(guidance: f32, accuracy: f64, interval: (f64, f64), jerk: f64) -> TuningRow {
        TuningRow {
            guidance,
            smoothing: 0.0,
            spacing: 1.0,
            report: EvalReport {
                act_accuracy: accuracy,
                act_interval: interval,
                dynamics_accuracy: 0.0,
                dynamics_interval: (0.0, 0.0),
                per_act: [(0, 0); ACTS],
                confusion: [[0; ACTS]; ACTS],
                corpus_accuracy: 0.9,
                jerk_generated: jerk,
                jerk_corpus: 1.0,
                jerk_ratio_interval: (jerk, jerk),
                seam_step: 0.0,
                corpus_step_mean: 0.0,
                corpus_step_p95: 0.0,
                beat_generated: (0.0, 0.0),
                beat_margin_interval: (0.0, 0.0),
                beat_corpus: (0.0, 0.0),
                beat_lags: Vec::new(),
                speed_energy: None,
                speech_swap: None,
                nao: None,
                diversity: (0.0, 0.0),
                fgd: None,
            },
        }
    }

    #[test]
    fn the_pick_is_the_most_realistic_of_the_settings_as_good_as_the_best() {
        let rows = [
            row(1.0, 0.30, (0.20, 0.40), 1.0),
            row(2.0, 0.50, (0.42, 0.58), 0.5),
            row(2.5, 0.45, (0.37, 0.53), 0.8),
            row(4.0, 0.55, (0.47, 0.63), 3.0),
        ];
        // The best, 4.0, reaches down to 0.47: only 2.0 (0.50) is as good; its jerk ratio (0.5,
        // |ln| 0.69) is nearer 1 than 4.0's (3.0, |ln| 1.10).
        assert_eq!(pick(&rows), Some(1));
        // A perfectly realistic setting far below the best is never picked.
        let mut rows = rows.to_vec();
        rows[0].report.act_accuracy = 0.46;
        assert_eq!(pick(&rows), Some(1));
        rows[0].report.act_accuracy = 0.47;
        assert_eq!(pick(&rows), Some(0));
    }

    #[test]
    fn the_grid_holds_every_combination_the_spacing_fastest() {
        let grid = TuningGrid {
            guidance: vec![1.0, 2.0],
            smoothing: vec![0.0],
            spacing: vec![1.0, 3.0],
        };
        let points: Vec<_> = grid.points().collect();
        assert_eq!(
            points,
            [
                (1.0, 0.0, 1.0),
                (1.0, 0.0, 3.0),
                (2.0, 0.0, 1.0),
                (2.0, 0.0, 3.0)
            ]
        );
        assert_eq!(grid.settings(), points.len());
    }

    #[test]
    fn ties_go_to_the_earlier_setting_and_broken_figures_are_passed_over() {
        let rows = [
            row(1.0, 0.5, (0.4, 0.6), 2.0),
            row(2.0, 0.5, (0.4, 0.6), 2.0),
            row(4.0, f64::NAN, (0.0, 1.0), 1.0),
        ];
        assert_eq!(pick(&rows), Some(0), "equal figures: the earlier setting");
        let broken = [
            row(1.0, 0.5, (0.4, 0.6), f64::NAN),
            row(2.0, 0.45, (0.4, 0.5), 4.0),
        ];
        assert_eq!(
            pick(&broken),
            Some(1),
            "a jerk that is not a number is never nearest"
        );
        assert_eq!(pick(&[]), None);
    }
}
