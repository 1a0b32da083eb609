//! `rgvlmd affect text-eval`: the text affect and the policy against the labelled learner
//! lines, beside the estimator they replaced, and the tuning of the text affect on dev.

use std::path::Path;

use anyhow::{Context, Result, bail};
use engine::experiments::learner_lines::{
    self, AffectGrid, LEARNER_LINES_TSV, LearnerLine, LinesAgreement,
};
use engine::pipeline::{TextAffect, TextAffectSettings};
use engine::policy::Thresholds;

/// The split a run reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LineSplit {
    /// The half the weights are tuned on.
    Dev,
    /// The half read once, after the weights are fixed.
    Test,
}

/// What `text-eval` was asked to do.
#[derive(Debug, Clone)]
pub struct TextEvalArgs<'a> {
    /// The labels file (None: the shipped lines).
    pub lines: Option<&'a Path>,
    /// The half to read.
    pub split: LineSplit,
    /// Settings file (TOML) for the text affect (None: the shipped defaults).
    pub settings: Option<&'a Path>,
    /// Search the weights on the split (dev only) and print the best.
    pub tune: bool,
    /// Print every line's reading.
    pub show: bool,
}

fn load_lines(path: Option<&Path>) -> Result<Vec<LearnerLine>> {
    Ok(match path {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            learner_lines::read_learner_lines(&text, &p.display().to_string())?
        }
        None => {
            learner_lines::read_learner_lines(LEARNER_LINES_TSV, "assets/affect/learner_lines.tsv")?
        }
    })
}

fn load_settings(path: Option<&Path>) -> Result<TextAffectSettings> {
    let Some(path) = path else {
        return Ok(TextAffectSettings::default());
    };
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    Ok(TextAffectSettings::from_toml(
        &text,
        &path.display().to_string(),
    )?)
}

fn print_agreement(name: &str, a: &LinesAgreement) {
    let cell = |k: usize| {
        let g = a.agreement[k];
        format!(
            "{:5.1}% [{:.1}, {:.1}]",
            100.0 * g.share,
            100.0 * g.interval.0,
            100.0 * g.interval.1
        )
    };
    println!("| {name:<26} | {} | {} | {} |", cell(0), cell(1), cell(2));
}

/// Runs `affect text-eval`.
pub fn run(args: &TextEvalArgs<'_>) -> Result<()> {
    let lines = load_lines(args.lines)?;
    let test = args.split == LineSplit::Test;
    let chosen: Vec<&LearnerLine> = lines.iter().filter(|l| l.test == test).collect();
    if chosen.is_empty() {
        bail!("no {:?} lines in the labels", args.split);
    }
    let thresholds = Thresholds::default();
    let mut affect = TextAffect::embedded();
    affect.settings = load_settings(args.settings)?;
    if args.tune {
        if test {
            bail!("--tune reads the dev half only: the test half is read once, after tuning");
        }
        let started = std::time::Instant::now();
        let (best, mean) =
            learner_lines::tune(&affect, &chosen, &AffectGrid::default(), &thresholds);
        println!(
            "tuned on {} dev lines in {:.1} s: mean agreement {:.1}%\n\n{}",
            chosen.len(),
            started.elapsed().as_secs_f64(),
            100.0 * mean,
            best.to_toml()
        );
        affect.settings = best;
    }
    let ours = learner_lines::agreement(&chosen, &|t| affect.estimate(t).sample, &thresholds);
    let baseline = learner_lines::agreement(
        &chosen,
        &|t| affect.baseline_estimate(t).sample,
        &thresholds,
    );
    println!(
        "{} lines of the {} half, policy thresholds as shipped, 95% bootstrap intervals\n",
        chosen.len(),
        if test { "test" } else { "dev" }
    );
    println!(
        "| estimator                  | valence sign          | arousal high/low      | act                   |"
    );
    println!("|---|---|---|---|");
    print_agreement("lexicon (embedded)", &ours);
    print_agreement("word vectors (baseline)", &baseline);
    if args.show {
        println!();
        for (line, r) in chosen.iter().zip(&ours.readings) {
            let mark = |h: bool| if h { ' ' } else { 'x' };
            println!(
                "{}{}{} line {:3}: v {:+.2} a {:.2} c {:.2} {:<9} (label {:<9}) {}",
                mark(r.hits[0]),
                mark(r.hits[1]),
                mark(r.hits[2]),
                line.line,
                r.sample.valence,
                r.sample.arousal,
                r.sample.confidence,
                r.act.name(),
                line.act.name(),
                line.text
            );
            let e = affect.estimate(&line.text);
            let words: Vec<String> = e
                .words
                .iter()
                .map(|w| format!("{} {:+.1}", w.word, w.valence))
                .collect();
            println!(
                "       words: {}; {}",
                words.join(", "),
                e.confidence_reason
            );
        }
    }
    Ok(())
}
