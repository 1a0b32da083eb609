//! The seeded ablation: each variant's training seeds measured by the ablation (Table 1's
//! statistics, separation, recognition) and by the evaluation of `motion eval` (two
//! recognisers, jerk, FGD, diversity, beats; both protocols, at the sampling defaults and with
//! the temporal filter and seam easing off), pooled with intervals over clips and seeds, and
//! the paper's claims read off them with a verdict each. The research tier owns the claims so
//! that a front end only parses flags and prints.

use std::fmt::Write as _;

use crate::experiments::ablation::{AblationOptions, AblationReference, ActReport, STAT_NAMES};
use crate::experiments::eval::{EvalClips, EvalOptions, Protocol, measure_clips};
use crate::experiments::pooled::{
    Figure, PooledAct, PooledEval, highest_act, merged_report, pool_ablation, pool_evaluations,
};
use crate::experiments::tuning::{TuningGrid, pick, sweep};
use engine_core::acts::TeachingAct;
use engine_model::corpus::{PackedCorpus, Split};
use engine_model::diffusion::{DiffusionError, RapidMotion, SampleOptions};

/// Why a variant's seeds could not be measured.
#[derive(Debug, thiserror::Error)]
pub enum SeededAblationError {
    /// Sampling or measuring one seed's model failed.
    #[error("{stage}: {source}")]
    Measure {
        /// The stage that failed, e.g. "measure additive seed 2".
        stage: String,
        /// What went wrong.
        #[source]
        source: DiffusionError,
    },
    /// A variant was given no model, so there is nothing to pool.
    #[error("{variant}: no seed was measured")]
    NoSeeds {
        /// The variant's name.
        variant: String,
    },
    /// The dev sweep of a seed's model measured no setting.
    #[error("{stage}: the dev sweep measured nothing")]
    EmptySweep {
        /// The stage, e.g. "tune additive seed 2 on dev".
        stage: String,
    },
}

/// What a long measurement tells its caller as it goes, so that a front end can show
/// progress (the CLI draws bars; tests record the stages).
pub trait StageProgress {
    /// A stage of `total` items, named `label`, begins.
    fn begin(&mut self, label: &str, total: usize);
    /// `done` items of the current stage are finished.
    fn advance(&mut self, done: usize);
    /// The current stage is over.
    fn end(&mut self);
}

/// Progress nobody watches.
pub struct Unwatched;

impl StageProgress for Unwatched {
    fn begin(&mut self, _: &str, _: usize) {}
    fn advance(&mut self, _: usize) {}
    fn end(&mut self) {}
}

/// Seed of every bootstrap of the report.
const BOOTSTRAP_SEED: u64 = 11;

/// One setting the evaluation measures every variant at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    /// How the requested act relates to the speech.
    pub protocol: Protocol,
    /// Whether the temporal filter and seam easing run (the sampling defaults) or are off.
    pub filtered: bool,
}

/// The settings, in the report's order.
pub const SETTINGS: [Setting; 4] = [
    Setting {
        protocol: Protocol::Crossed,
        filtered: true,
    },
    Setting {
        protocol: Protocol::Crossed,
        filtered: false,
    },
    Setting {
        protocol: Protocol::Matched,
        filtered: true,
    },
    Setting {
        protocol: Protocol::Matched,
        filtered: false,
    },
];

impl Setting {
    /// How the report names it.
    pub fn describe(&self) -> String {
        format!(
            "{}, {}",
            self.protocol.name(),
            if self.filtered {
                "defaults"
            } else {
                "filter and seam easing off"
            }
        )
    }
}

/// Everything measured of one variant.
pub struct VariantResult {
    /// The variant's name.
    pub name: &'static str,
    /// What it is.
    pub what: &'static str,
    /// The training seeds, in order.
    pub seeds: Vec<u64>,
    /// The ablation's report of each seed.
    pub per_seed: Vec<ActReport>,
    /// Those pooled.
    pub pooled: PooledAct,
    /// One report standing for the seeds (tables and heatmaps).
    pub merged: ActReport,
    /// The evaluation at each setting, pooled over the seeds (empty when not asked for).
    pub evaluations: Vec<(Setting, PooledEval)>,
    /// Each seed's sampling settings as tuned on dev (empty when not tuned).
    pub tuned: Vec<Tuned>,
}

/// The sampling setting a seed's model was tuned to on dev, and what dev measured at it.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuned {
    /// Guidance scale picked.
    pub guidance: f32,
    /// Smoothing width picked (frames).
    pub smoothing: f32,
    /// Dev act recognition at the pick.
    pub dev_accuracy: f64,
    /// Dev jerk ratio at the pick.
    pub dev_jerk_ratio: f64,
}

/// How many clips and on what the evaluation measures.
pub struct EvaluationPlan {
    /// Clips per setting and seed (0: the evaluation is skipped).
    pub clips: usize,
    /// The sampling defaults.
    pub sample: SampleOptions,
    /// The split generated for.
    pub split: Split,
    /// Dev clips per setting of the tuning sweep of every seed's model (0: no tuning, every
    /// model sampled at `sample`).
    pub tune_clips: usize,
}

impl EvaluationPlan {
    fn options(&self, setting: Setting, sample: &SampleOptions) -> EvalOptions {
        let mut sample = sample.clone();
        if !setting.filtered {
            sample.smoothing = 0.0;
            sample.seam_blend = 0;
        }
        EvalOptions {
            clips: self.clips,
            sample,
            split: self.split,
            protocol: setting.protocol,
            ..EvalOptions::default()
        }
    }
}

/// Measures every seed of one variant and pools the figures.
pub fn measure_variant(
    (name, what): (&'static str, &'static str),
    models: &[RapidMotion],
    reference: &AblationReference,
    corpus: &PackedCorpus,
    (options, plan): (&AblationOptions, &EvaluationPlan),
    progress: &mut dyn StageProgress,
) -> Result<VariantResult, SeededAblationError> {
    let mut per_seed = Vec::new();
    let mut tuned = Vec::new();
    let mut clips: Vec<Vec<EvalClips>> = vec![Vec::new(); SETTINGS.len()];
    for model in models {
        let tag = format!("{name} seed {}", model.meta.training.seed);
        let mut sample = plan.sample.clone();
        if plan.tune_clips > 0 {
            let t = tune_on_dev(model, corpus, plan, &tag, progress)?;
            (sample.guidance, sample.smoothing) = (t.guidance, t.smoothing);
            tuned.push(t);
        }
        let options = AblationOptions {
            sample: sample.clone(),
            ..options.clone()
        };
        let total = options.clips_per_act * TeachingAct::ALL.len() + options.scheduled_clips;
        let stage = format!("measure {tag}");
        progress.begin(&stage, total);
        let report = reference.measure(model, &options, &mut |i, _| progress.advance(i));
        progress.end();
        per_seed.push(report.map_err(|source| SeededAblationError::Measure { stage, source })?);
        if plan.clips == 0 {
            continue;
        }
        for (s, setting) in SETTINGS.iter().enumerate() {
            let stage = format!("evaluate {tag}, {}", setting.describe());
            progress.begin(&stage, plan.clips);
            let measured = measure_clips(
                model,
                corpus,
                &plan.options(*setting, &sample),
                &mut |i, _| progress.advance(i),
            );
            progress.end();
            clips[s]
                .push(measured.map_err(|source| SeededAblationError::Measure { stage, source })?);
        }
    }
    let refs: Vec<&ActReport> = per_seed.iter().collect();
    let no_seeds = || SeededAblationError::NoSeeds {
        variant: name.to_string(),
    };
    let pooled = pool_ablation(&refs, BOOTSTRAP_SEED).ok_or_else(no_seeds)?;
    let merged = merged_report(&refs, &pooled).ok_or_else(no_seeds)?;
    let evaluations = SETTINGS
        .iter()
        .zip(&clips)
        .filter_map(|(s, runs)| Some((*s, pool_evaluations(runs, BOOTSTRAP_SEED)?)))
        .collect();
    Ok(VariantResult {
        name,
        what,
        seeds: models.iter().map(|m| m.meta.training.seed).collect(),
        per_seed,
        pooled,
        merged,
        evaluations,
        tuned,
    })
}

/// Tunes one model's guidance and smoothing on dev by the rule of `motion tune`.
fn tune_on_dev(
    model: &RapidMotion,
    corpus: &PackedCorpus,
    plan: &EvaluationPlan,
    tag: &str,
    progress: &mut dyn StageProgress,
) -> Result<Tuned, SeededAblationError> {
    let grid = TuningGrid {
        spacing: vec![plan.sample.spacing],
        ..TuningGrid::default()
    };
    let stage = format!("tune {tag} on dev");
    progress.begin(&stage, grid.settings() * plan.tune_clips);
    let rows = sweep(
        model,
        corpus,
        (&grid, plan.tune_clips),
        &plan.sample,
        &mut |i, _| progress.advance(i),
    );
    progress.end();
    let rows = rows.map_err(|source| SeededAblationError::Measure {
        stage: stage.clone(),
        source,
    })?;
    let best = pick(&rows).ok_or(SeededAblationError::EmptySweep { stage })?;
    let row = &rows[best];
    Ok(Tuned {
        guidance: row.guidance,
        smoothing: row.smoothing,
        dev_accuracy: row.report.act_accuracy,
        dev_jerk_ratio: row.report.jerk_ratio(),
    })
}

/// The settings each seed was tuned to on dev (nothing when no variant was tuned).
pub fn tuning_section(r: &mut String, results: &[VariantResult], plan: &EvaluationPlan) {
    if plan.tune_clips == 0 {
        return;
    }
    let grid = TuningGrid::default();
    let list = |v: &[f32]| v.iter().map(f32::to_string).collect::<Vec<_>>().join(", ");
    let _ = writeln!(
        r,
        "## Sampling settings, tuned on dev

Every seed of every variant was tuned on the dev split by one rule before it was measured: each guidance scale ({}) with each smoothing width ({} frames), {} dev clips each (crossed protocol); the pick is the setting whose act recognition reaches the lower end of the best setting's 95% interval and whose jerk ratio is nearest 1 (log scale), the earlier on a tie (`engine::experiments::tuning::pick`, also `rgvlmd motion tune`'s). Below, \"defaults\" means each seed's tuned setting, and \"filter and seam easing off\" keeps its tuned guidance.\n",
        list(&grid.guidance),
        list(&grid.smoothing),
        plan.tune_clips
    );
    let _ = writeln!(
        r,
        "| variant | training seed | guidance | smoothing (frames) | dev act recognised | dev jerk ratio |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|");
    for v in results {
        for (seed, t) in v.seeds.iter().zip(&v.tuned) {
            let _ = writeln!(
                r,
                "| {} | {seed} | {} | {} | {:.1}% | {:.2} |",
                v.name,
                t.guidance,
                t.smoothing,
                100.0 * t.dev_accuracy,
                t.dev_jerk_ratio
            );
        }
    }
    let _ = writeln!(r);
}

fn show(f: Option<Figure>, digits: usize) -> String {
    f.map_or("-".into(), |f| f.show(digits))
}

fn percent(f: Option<Figure>) -> String {
    f.map_or("-".into(), |f| f.percent())
}

/// The table of every variant's separation, recognition and distribution distances, the
/// corpus first; every figure pooled over the seeds with its interval.
pub fn summary_table(r: &mut String, corpus: &ActReport, results: &[VariantResult]) {
    let _ = writeln!(
        r,
        "| variant | seeds | separation (between/within) | separation (whole clip, mean over seeds) | act recognised | per-frame accuracy (scheduled) | Hellinger velocity | Hellinger acceleration | beat consistency (onsets) |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|");
    let _ = writeln!(
        r,
        "| corpus (reference) | - | {} | {} | - | - | 0.000 | 0.000 | {:.3} |",
        corpus.separation.map_or("-".into(), |s| format!("{s:.2}")),
        corpus
            .separation_whole_clip
            .map_or("-".into(), |s| format!("{s:.2}")),
        corpus.beat_consistency
    );
    for v in results {
        let p = &v.pooled;
        let _ = writeln!(
            r,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            v.name,
            v.seeds.len(),
            show(p.separation, 2),
            v.merged
                .separation_whole_clip
                .map_or("-".into(), |s| format!("{s:.2}")),
            percent(p.recognised),
            percent(p.frame_accuracy),
            p.hellinger[0].show(3),
            p.hellinger[1].show(3),
            p.beats.show(3)
        );
    }
}

/// Every seed's own figures, so that a reader sees how far training runs differ.
pub fn per_seed_table(r: &mut String, results: &[VariantResult]) {
    let _ = writeln!(
        r,
        "| variant | training seed | separation | act recognised | per-frame accuracy | Hellinger velocity |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|");
    for v in results {
        for (seed, rep) in v.seeds.iter().zip(&v.per_seed) {
            let _ = writeln!(
                r,
                "| {} | {seed} | {} | {} | {} | {:.3} |",
                v.name,
                rep.separation.map_or("-".into(), |s| format!("{s:.2}")),
                rep.accuracy
                    .map_or("-".into(), |a| format!("{:.1}%", 100.0 * a)),
                rep.frame_accuracy
                    .map_or("-".into(), |a| format!("{:.1}%", 100.0 * a)),
                rep.hellinger_velocity
            );
        }
    }
}

/// The evaluation's figures of every variant at every setting.
pub fn evaluation_section(r: &mut String, results: &[VariantResult], plan: &EvaluationPlan) {
    if plan.clips == 0 {
        return;
    }
    let _ = writeln!(
        r,
        "## Evaluation measures\n\nThe measures of `rgvlmd motion eval`, on {} clips per setting and seed (4 s after the 30-frame seed, the eight acts in turn; crossed: the act drawn independently of the speech, matched: the speech's own act), pooled over the seeds. Recognisers learn from train windows; \"dynamics only\" sees the deviations and changes of the motion, not its mean posture. Jerk ratio: generated over the corpus windows continued (1 is the corpus's). Beat margin: beat consistency with the speech's prosodic prominences minus the same with them shifted by 1 s. Diversity: mean per-frame distance between two clips of one seed (normalised units). FGD: a linear autoencoder of 32 latents fitted on train windows; the floor is the corpus windows against others of the split.\n",
        plan.clips
    );
    let _ = writeln!(
        r,
        "| variant | setting | act recognised | dynamics-only recogniser | jerk ratio | seam step | beat margin | diversity | FGD |"
    );
    let _ = writeln!(r, "|---|---|---|---|---|---|---|---|---|");
    for v in results {
        for (setting, e) in &v.evaluations {
            let _ = writeln!(
                r,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                v.name,
                setting.describe(),
                e.act.percent(),
                e.dynamics.percent(),
                e.jerk_ratio.show(2),
                e.seam_step.show(3),
                e.beat_margin.show(3),
                e.diversity.show(2),
                show(e.fgd, 1)
            );
        }
    }
    if let Some((_, e)) = results.first().and_then(|v| v.evaluations.first()) {
        let _ = writeln!(
            r,
            "\nReferences: the recogniser names the act of {:.1}% of the corpus windows whose speech was used; corpus frame-to-frame steps mean {:.3}, 95th percentile {:.3}; corpus beat consistency {:.3} aligned, {:.3} shifted; corpus diversity {:.2}; FGD floor {}.\n",
            100.0 * e.corpus_accuracy,
            e.corpus_steps.0,
            e.corpus_steps.1,
            e.corpus_beats.0,
            e.corpus_beats.1,
            e.corpus_diversity,
            e.fgd_floor.map_or("-".into(), |f| format!("{f:.1}"))
        );
    }
    let names: Vec<&str> = TeachingAct::ALL.iter().map(|a| a.name()).collect();
    let _ = writeln!(
        r,
        "Per act, crossed at the defaults (recognised / clips over every seed):\n\n| variant | {} |\n|---|{}",
        names.join(" | "),
        "---|".repeat(names.len())
    );
    for v in results {
        if let Some((_, e)) = v.evaluations.first() {
            let cells: Vec<String> = e.per_act.iter().map(|(n, k)| format!("{k}/{n}")).collect();
            let _ = writeln!(r, "| {} | {} |", v.name, cells.join(" | "));
        }
    }
    let _ = writeln!(r);
}

/// How a comparison of two intervals comes out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClaimVerdict {
    /// The claimed side's interval lies wholly beyond the other's.
    Holds,
    /// The intervals overlap.
    NotShown,
    /// The other side's interval lies wholly beyond the claimed side's.
    Reversed,
    /// A figure it needs was not measured (a variant not run).
    NotMeasured,
}

impl ClaimVerdict {
    /// The table's wording.
    pub fn text(self) -> &'static str {
        match self {
            ClaimVerdict::Holds => "holds",
            ClaimVerdict::NotShown => "not shown (the intervals overlap)",
            ClaimVerdict::Reversed => "does not hold (the other way round)",
            ClaimVerdict::NotMeasured => "not measured",
        }
    }

    /// Whether `claimed` is higher than `other`, by their intervals.
    pub fn higher(claimed: Option<Figure>, other: Option<Figure>) -> ClaimVerdict {
        match (claimed, other) {
            (Some(a), Some(b)) if a.above(&b) => ClaimVerdict::Holds,
            (Some(a), Some(b)) if b.above(&a) => ClaimVerdict::Reversed,
            (Some(_), Some(_)) => ClaimVerdict::NotShown,
            _ => ClaimVerdict::NotMeasured,
        }
    }
}

/// One row of the claims table.
struct Claim {
    claim: &'static str,
    figure: String,
    verdict: String,
}

impl Claim {
    /// A claim whose variant was not run.
    fn not_measured(claim: &'static str) -> Claim {
        Claim {
            claim,
            figure: "-".into(),
            verdict: ClaimVerdict::NotMeasured.text().into(),
        }
    }
}

/// The statistics Table 1's ordering is read on, with their columns in [`STAT_NAMES`].
fn ordered_stats() -> impl Iterator<Item = (&'static str, usize)> {
    ["amplitude", "velocity", "jerk", "energy"]
        .into_iter()
        .map(|stat| {
            let k = STAT_NAMES.iter().position(|s| *s == stat);
            (
                stat,
                k.expect("Table 1's statistics are columns of STAT_NAMES"),
            )
        })
}

fn find<'a>(results: &'a [VariantResult], name: &str) -> Option<&'a VariantResult> {
    results.iter().find(|v| v.name == name)
}

fn evaluation(v: Option<&VariantResult>, setting: Setting) -> Option<&PooledEval> {
    v?.evaluations
        .iter()
        .find(|(s, _)| *s == setting)
        .map(|(_, e)| e)
}

/// A claim that one variant's figure is above another's.
fn comparison(
    claim: &'static str,
    (a, b): (&str, &str),
    figure: impl Fn(&VariantResult) -> Option<Figure>,
    text: impl Fn(Option<Figure>) -> String,
    results: &[VariantResult],
) -> Claim {
    let fa = find(results, a).and_then(&figure);
    let fb = find(results, b).and_then(&figure);
    Claim {
        claim,
        figure: format!("{a} {}, {b} {}", text(fa), text(fb)),
        verdict: ClaimVerdict::higher(fa, fb).text().into(),
    }
}

/// Table 1's reading: which act has the highest of each named statistic under the
/// additive model, and in what share of the resamples.
fn ordering_claim(results: &[VariantResult]) -> Claim {
    let claim = "Table 1: explain has the highest amplitude, velocity, jerk and energy (additive)";
    let Some(v) = find(results, "additive") else {
        return Claim::not_measured(claim);
    };
    let explain = TeachingAct::Explain.index();
    let (mut parts, mut firm, mut top) = (Vec::new(), true, true);
    for (stat, k) in ordered_stats() {
        let Some((act, held)) = v.pooled.highest[k] else {
            top = false;
            continue;
        };
        parts.push(format!(
            "{stat}: {} ({:.0}% of resamples)",
            TeachingAct::ALL[act].name(),
            100.0 * held
        ));
        top &= act == explain;
        firm &= held >= 0.95;
    }
    let verdict = match (top, firm) {
        (true, true) => "holds".to_string(),
        (true, false) => "holds on the means, in fewer than 95% of resamples".to_string(),
        (false, _) => "does not hold".to_string(),
    };
    Claim {
        claim,
        figure: parts.join("; "),
        verdict,
    }
}

/// Whether the additive model's most moving act per statistic is its corpus's: Table 1's
/// ordering is only a property of the conditioning if the data has it too.
fn corpus_ordering_claim(results: &[VariantResult], corpus: &ActReport) -> Claim {
    let claim = "The act highest in each of those statistics is the corpus's own (additive against the corpus windows)";
    let Some(v) = find(results, "additive") else {
        return Claim::not_measured(claim);
    };
    let name = |a: Option<usize>| a.map_or("-", |a| TeachingAct::ALL[a].name());
    let (mut parts, mut same) = (Vec::new(), 0);
    for (stat, k) in ordered_stats() {
        let (model, data) = (
            highest_act(&v.pooled.per_act, k),
            highest_act(&corpus.per_act, k),
        );
        same += usize::from(model == data && model.is_some());
        parts.push(format!("{stat}: {} / {}", name(model), name(data)));
    }
    Claim {
        claim,
        figure: format!("model / corpus, {}", parts.join("; ")),
        verdict: if same == parts.len() {
            "holds".into()
        } else {
            format!("does not hold ({same} of {} agree)", parts.len())
        },
    }
}

/// The claims of the paper (section 4.3 and the evaluation's), each with its figures and
/// whether it holds on these measurements.
pub fn claims_table(results: &[VariantResult], corpus: &ActReport) -> String {
    let crossed = SETTINGS[0];
    let matched = SETTINGS[2];
    let sep = |v: &VariantResult| v.pooled.separation;
    let act = |s: Setting| move |v: &VariantResult| evaluation(Some(v), s).map(|e| e.act);
    let dynamics = |v: &VariantResult| evaluation(Some(v), crossed).map(|e| e.dynamics);
    let mut rows = vec![
        ordering_claim(results),
        corpus_ordering_claim(results, corpus),
        comparison(
            "Conditioning separates the acts better than the baseline (separation, between/within)",
            ("additive", "none"),
            sep,
            |f| show(f, 2),
            results,
        ),
        comparison(
            "Additive conditioning separates the acts better than FiLM",
            ("additive", "film"),
            sep,
            |f| show(f, 2),
            results,
        ),
        comparison(
            "The frame-level schedule follows act switches within a clip (per-frame accuracy)",
            ("additive", "additive_no_schedule"),
            |v| v.pooled.frame_accuracy,
            percent,
            results,
        ),
        comparison(
            "The auxiliary act classifier strengthens act control (act recognised, crossed)",
            ("additive", "additive_no_head"),
            act(crossed),
            percent,
            results,
        ),
        comparison(
            "The requested act is recognised beyond the baseline (crossed protocol)",
            ("additive", "none"),
            act(crossed),
            percent,
            results,
        ),
        comparison(
            "... also by a recogniser blind to the mean posture (crossed)",
            ("additive", "none"),
            dynamics,
            percent,
            results,
        ),
        comparison(
            "Act conditioning beats a speech-only model that may infer the act from the words (matched)",
            ("additive", "none"),
            act(matched),
            percent,
            results,
        ),
    ];
    rows.extend(realism_claims(results, crossed));
    let mut r = String::from(
        "## Claims\n\n| claim | figure (95% interval over clips and seeds) | verdict |\n|---|---|---|\n",
    );
    for c in rows {
        let _ = writeln!(r, "| {} | {} | {} |", c.claim, c.figure, c.verdict);
    }
    r
}

/// The realism and speech claims on the additive model's crossed evaluation (none when it
/// was not evaluated).
fn realism_claims(results: &[VariantResult], crossed: Setting) -> Vec<Claim> {
    let additive = find(results, "additive");
    let Some(e) = evaluation(additive, crossed) else {
        return Vec::new();
    };
    let mut rows = Vec::new();
    let within = e.jerk_ratio.low >= 1.0 / 1.5 && e.jerk_ratio.high <= 1.5;
    rows.push(Claim {
        claim: "Realism: jerk within 1.5x of the corpus's at the defaults (additive, crossed)",
        figure: format!("jerk ratio {}", e.jerk_ratio.show(2)),
        verdict: if within { "holds" } else { "does not hold" }.into(),
    });
    let fgd = |v: &VariantResult| evaluation(Some(v), crossed).and_then(|e| e.fgd);
    let mut claim = comparison(
        "Realism: the additive model's FGD is no higher than the baseline's (crossed, defaults)",
        ("additive", "none"),
        fgd,
        |f| show(f, 1),
        results,
    );
    let (a, b) = (additive.and_then(fgd), find(results, "none").and_then(fgd));
    claim.verdict = match ClaimVerdict::higher(a, b) {
        ClaimVerdict::Holds => "does not hold (additive's is higher)".into(),
        ClaimVerdict::NotMeasured => ClaimVerdict::NotMeasured.text().into(),
        ClaimVerdict::Reversed => "holds (additive's is lower)".into(),
        ClaimVerdict::NotShown => "holds (the intervals overlap)".into(),
    };
    rows.push(claim);
    rows.push(Claim {
        claim: "The gesture follows the speech: beats nearer its prominences than a 1 s shift (additive, crossed)",
        figure: format!("margin {}", e.beat_margin.show(3)),
        verdict: if e.beat_margin.low > 0.0 {
            "holds"
        } else if e.beat_margin.high < 0.0 {
            "does not hold (below the shifted control)"
        } else {
            "not shown (the interval holds 0)"
        }
        .into(),
    });
    rows
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// A share as a percentage with one decimal, or "-".
fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |a| format!("{:.1}%", 100.0 * a))
}

/// The act with the largest value of statistic column `k` (non-finite values skipped).
fn top_act(report: &ActReport, k: usize) -> Option<&'static str> {
    TeachingAct::ALL
        .iter()
        .map(|a| a.name())
        .zip(&report.per_act)
        .filter(|(_, row)| row[k].is_finite())
        .max_by(|a, b| a.1[k].total_cmp(&b.1[k]))
        .map(|(name, _)| name)
}

/// What the ablation's numbers say about the paper's claims (section 4.3), read off the
/// variants' reports: the baseline's separation against the conditioned models', which act
/// moves most under each, what the frame-level schedule adds and FiLM against additive.
pub fn findings(reports: &[(&str, &str, ActReport)]) -> String {
    let mut r = String::new();
    let get = |name: &str| reports.iter().find(|(n, _, _)| *n == name).map(|v| &v.2);
    if let Some(none) = get("none") {
        for (name, _, rep) in reports.iter().filter(|(n, _, _)| *n != "none") {
            if let (Some(a), Some(b)) = (rep.separation, none.separation.filter(|b| *b > 0.0)) {
                let whole = match (
                    rep.separation_whole_clip,
                    none.separation_whole_clip.filter(|b| *b > 0.0),
                ) {
                    (Some(wa), Some(wb)) => {
                        format!(
                            " (whole clip: {wa:.2} against {wb:.2}, {:.2} times)",
                            wa / wb
                        )
                    }
                    _ => String::new(),
                };
                let _ = writeln!(
                    r,
                    "- Separation (between/within): {name} {a:.2} against the baseline's {b:.2}, {:.2} times{whole}.",
                    a / b
                );
            }
        }
    }
    for (name, _, rep) in reports {
        let tops: Vec<String> = STAT_NAMES
            .iter()
            .enumerate()
            .map(|(k, stat)| format!("{stat} {}", top_act(rep, k).unwrap_or("-")))
            .collect();
        let _ = writeln!(
            r,
            "- Highest per statistic under {name}: {}.",
            tops.join(", ")
        );
    }
    if let (Some(with), Some(without)) = (get("additive"), get("additive_no_schedule")) {
        let _ = writeln!(
            r,
            "- Per-frame act accuracy on scheduled clips: {} with the frame-level schedule, {} without it.",
            pct(with.frame_accuracy),
            pct(without.frame_accuracy)
        );
    }
    if let (Some(film), Some(add)) = (get("film"), get("additive")) {
        let _ = writeln!(
            r,
            "- FiLM against additive: act recognised {} against {}, per-frame accuracy {} against {}, separation {} against {}, Hellinger velocity {:.3} against {:.3}.",
            pct(film.accuracy),
            pct(add.accuracy),
            pct(film.frame_accuracy),
            pct(add.frame_accuracy),
            opt(film.separation, 2),
            opt(add.separation, 2),
            film.hellinger_velocity,
            add.hellinger_velocity
        );
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(separation: f64, top: usize, frame_accuracy: f64) -> ActReport {
        let per_act: Vec<Vec<f64>> = (0..TeachingAct::ALL.len())
            .map(|a| vec![if a == top { 2.0 } else { 1.0 }; STAT_NAMES.len()])
            .collect();
        ActReport {
            normalised: per_act.clone(),
            per_act,
            distances: Vec::new(),
            separation: Some(separation),
            separation_whole_clip: Some(separation / 2.0),
            silhouette: None,
            accuracy: Some(0.5),
            confusion: Vec::new(),
            frame_accuracy: Some(frame_accuracy),
            hellinger_velocity: 0.25,
            hellinger_acceleration: 0.5,
            beat_consistency: 0.8,
            clips: Default::default(),
        }
    }

    fn f(mean: f64, low: f64, high: f64) -> Option<Figure> {
        Some(Figure { mean, low, high })
    }

    #[test]
    fn a_claim_holds_only_when_the_intervals_are_apart() {
        assert_eq!(
            ClaimVerdict::higher(f(0.5, 0.4, 0.6), f(0.2, 0.1, 0.3)),
            ClaimVerdict::Holds
        );
        assert_eq!(
            ClaimVerdict::higher(f(0.5, 0.4, 0.6), f(0.35, 0.3, 0.45)),
            ClaimVerdict::NotShown
        );
        assert_eq!(
            ClaimVerdict::higher(f(0.2, 0.1, 0.3), f(0.5, 0.4, 0.6)),
            ClaimVerdict::Reversed
        );
        assert_eq!(
            ClaimVerdict::higher(None, f(0.5, 0.4, 0.6)),
            ClaimVerdict::NotMeasured
        );
    }

    #[test]
    fn findings_read_the_claims_off_the_reports() {
        let explain = TeachingAct::Explain.index();
        let reports = [
            ("none", "", report(0.8, TeachingAct::Hint.index(), 0.1)),
            ("additive", "", report(2.0, explain, 0.7)),
            ("additive_no_schedule", "", report(1.2, explain, 0.3)),
        ];
        let text = findings(&reports);
        assert!(
            text.contains(
                "additive 2.00 against the baseline's 0.80, 2.50 times (whole clip: 1.00 against 0.40, 2.50 times)"
            ),
            "{text}"
        );
        assert!(text.contains("under none: amplitude hint,"), "{text}");
        assert!(
            text.contains("under additive: amplitude explain, velocity explain"),
            "{text}"
        );
        assert!(
            text.contains("70.0% with the frame-level schedule, 30.0% without it"),
            "{text}"
        );
        assert!(
            !text.contains("FiLM"),
            "no film variant, no comparison: {text}"
        );
    }
}
