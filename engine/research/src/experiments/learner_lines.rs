//! The labelled learner lines (`assets/affect/learner_lines.tsv`): a learner's typed line with
//! the valence sign, the arousal level and the act a teacher would pick, split dev and test.
//! Measures how often the text affect and the policy agree with the labels, with intervals, and
//! tunes the text affect's weights on the dev half.

use crate::experiments::interval::mean_interval;
use engine_core::acts::TeachingAct;
use engine_perception::affect::AffectSample;
use engine_perception::policy::{Policy, Thresholds};
use engine_pipeline::pipeline::{TextAffect, TextAffectSettings};

/// The labelled lines shipped with the engine.
pub const LEARNER_LINES_TSV: &str = include_str!("../../../../assets/affect/learner_lines.tsv");

/// Compound valence within this of zero reads as neutral (VADER's own convention).
pub const NEUTRAL_VALENCE: f64 = 0.05;

/// A labels file that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}: line {line}: {message}")]
pub struct LinesError {
    /// The file.
    pub source_name: String,
    /// 1-based line.
    pub line: usize,
    /// What is wrong and what was expected.
    pub message: String,
}

/// A valence sign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    /// Below zero.
    Negative,
    /// About zero.
    Neutral,
    /// Above zero.
    Positive,
}

/// One labelled line.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerLine {
    /// Its line in the file, for reports.
    pub line: usize,
    /// True for the test half.
    pub test: bool,
    /// The valence sign a reader gave it.
    pub valence: Sign,
    /// True when the reader heard high arousal.
    pub high_arousal: bool,
    /// The act a teacher would pick.
    pub act: TeachingAct,
    /// The learner's words.
    pub text: String,
}

/// Reads the labels: `#` comments, a header `split valence arousal act text`, then one
/// tab-separated line a row.
pub fn read_learner_lines(text: &str, source: &str) -> Result<Vec<LearnerLine>, LinesError> {
    let mut lines = Vec::new();
    let mut header_seen = false;
    for (i, row) in text.lines().enumerate() {
        let bad = |message: String| LinesError {
            source_name: source.to_string(),
            line: i + 1,
            message,
        };
        if row.starts_with('#') || row.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = row.split('\t').collect();
        if !header_seen {
            if fields != ["split", "valence", "arousal", "act", "text"] {
                return Err(bad(format!(
                    "expected the header `split<TAB>valence<TAB>arousal<TAB>act<TAB>text`, found {row:?}"
                )));
            }
            header_seen = true;
            continue;
        }
        let [split, valence, arousal, act, words] = fields[..] else {
            return Err(bad(format!(
                "expected 5 tab-separated fields, found {}",
                fields.len()
            )));
        };
        let test = match split {
            "dev" => false,
            "test" => true,
            other => return Err(bad(format!("split must be dev or test, found {other:?}"))),
        };
        let valence = match valence {
            "negative" => Sign::Negative,
            "neutral" => Sign::Neutral,
            "positive" => Sign::Positive,
            other => {
                return Err(bad(format!(
                    "valence must be negative, neutral or positive, found {other:?}"
                )));
            }
        };
        let high_arousal = match arousal {
            "high" => true,
            "low" => false,
            other => return Err(bad(format!("arousal must be high or low, found {other:?}"))),
        };
        let act =
            TeachingAct::parse(act).ok_or_else(|| bad(format!("unknown teaching act {act:?}")))?;
        if words.trim().is_empty() {
            return Err(bad("the line's text is empty".into()));
        }
        lines.push(LearnerLine {
            line: i + 1,
            test,
            valence,
            high_arousal,
            act,
            text: words.to_string(),
        });
    }
    if !header_seen {
        return Err(LinesError {
            source_name: source.to_string(),
            line: 0,
            message: "no header and no lines".into(),
        });
    }
    Ok(lines)
}

/// The sign an estimated valence reads as.
pub fn sign_of(valence: f64) -> Sign {
    if valence > NEUTRAL_VALENCE {
        Sign::Positive
    } else if valence < -NEUTRAL_VALENCE {
        Sign::Negative
    } else {
        Sign::Neutral
    }
}

/// One line's reading by an estimator and the policy.
#[derive(Debug, Clone, PartialEq)]
pub struct LineReading {
    /// The estimate.
    pub sample: AffectSample,
    /// The act the policy picks for it, from no history.
    pub act: TeachingAct,
    /// Valence sign, arousal level and act agree with the labels.
    pub hits: [bool; 3],
}

/// A share of agreeing lines with its 95% bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Share in [0, 1].
    pub share: f64,
    /// 95% interval of the share.
    pub interval: (f64, f64),
}

/// How an estimator agrees with the labels on a set of lines.
#[derive(Debug, Clone, PartialEq)]
pub struct LinesAgreement {
    /// Lines measured.
    pub lines: usize,
    /// Valence sign, arousal level, act.
    pub agreement: [Agreement; 3],
    /// Each line's reading, in the order given.
    pub readings: Vec<LineReading>,
}

/// Reads one line: the estimate, the policy's act from no history, and the hits.
pub fn read_line(line: &LearnerLine, sample: AffectSample, thresholds: &Thresholds) -> LineReading {
    let act = Policy::new(thresholds.clone()).step(sample).act;
    LineReading {
        sample,
        act,
        hits: [
            sign_of(sample.valence) == line.valence,
            (sample.arousal > thresholds.high_arousal) == line.high_arousal,
            act == line.act,
        ],
    }
}

/// Agreement of `estimate` with the labels of `lines`.
pub fn agreement(
    lines: &[&LearnerLine],
    estimate: &dyn Fn(&str) -> AffectSample,
    thresholds: &Thresholds,
) -> LinesAgreement {
    let readings: Vec<LineReading> = lines
        .iter()
        .map(|l| read_line(l, estimate(&l.text), thresholds))
        .collect();
    LinesAgreement {
        lines: lines.len(),
        agreement: std::array::from_fn(|k| share(&readings, k)),
        readings,
    }
}

fn share(readings: &[LineReading], k: usize) -> Agreement {
    let hits: Vec<f64> = readings
        .iter()
        .map(|r| f64::from(u8::from(r.hits[k])))
        .collect();
    Agreement {
        share: hits.iter().sum::<f64>() / hits.len().max(1) as f64,
        interval: mean_interval(&hits, 51 + k as u64),
    }
}

/// The grid the tuner searches, one list per weight.
#[derive(Debug, Clone, PartialEq)]
pub struct AffectGrid {
    /// Values of [`TextAffectSettings::vector_gain`].
    pub vector_gain: Vec<f64>,
    /// Values of [`TextAffectSettings::arousal_bias`].
    pub arousal_bias: Vec<f64>,
    /// Values of [`TextAffectSettings::arousal_words`].
    pub arousal_words: Vec<f64>,
    /// Values of [`TextAffectSettings::arousal_intensity`].
    pub arousal_intensity: Vec<f64>,
    /// Values of [`TextAffectSettings::arousal_exclamation`].
    pub arousal_exclamation: Vec<f64>,
    /// Values of [`TextAffectSettings::arousal_question`].
    pub arousal_question: Vec<f64>,
    /// Values of [`TextAffectSettings::arousal_emphasis`].
    pub arousal_emphasis: Vec<f64>,
    /// Values of [`TextAffectSettings::hedge_doubt`].
    pub hedge_doubt: Vec<f64>,
}

impl Default for AffectGrid {
    fn default() -> Self {
        AffectGrid {
            vector_gain: vec![0.0, 0.3, 0.6],
            arousal_bias: vec![-2.0, -1.5, -1.0],
            arousal_words: vec![0.0, 0.3, 0.6],
            arousal_intensity: vec![0.0, 1.0, 2.0, 3.0],
            arousal_exclamation: vec![0.5, 1.0, 1.5],
            arousal_question: vec![0.0, 0.5, 1.0],
            arousal_emphasis: vec![0.0, 0.5, 1.0],
            hedge_doubt: vec![1.0, 1.5, 2.0],
        }
    }
}

/// A setter of one weight of the text affect's settings.
type Setter = fn(&mut TextAffectSettings, f64);

impl AffectGrid {
    /// The grid's axes with their setters, in the order the search nests them (the last
    /// varies fastest).
    fn axes(&self) -> [(&[f64], Setter); 8] {
        [
            (&self.vector_gain, |s, v| s.vector_gain = v),
            (&self.arousal_bias, |s, v| s.arousal_bias = v),
            (&self.arousal_words, |s, v| s.arousal_words = v),
            (&self.arousal_intensity, |s, v| s.arousal_intensity = v),
            (&self.arousal_exclamation, |s, v| s.arousal_exclamation = v),
            (&self.arousal_question, |s, v| s.arousal_question = v),
            (&self.arousal_emphasis, |s, v| s.arousal_emphasis = v),
            (&self.hedge_doubt, |s, v| s.hedge_doubt = v),
        ]
    }
}

/// The settings of the grid with the best mean of the three agreements on `lines` (ties: the
/// first in grid order), and that mean; the affect's own settings and minus infinity for an
/// empty grid. Weights the grid does not vary keep the affect's values.
pub fn tune(
    affect: &TextAffect,
    lines: &[&LearnerLine],
    grid: &AffectGrid,
    thresholds: &Thresholds,
) -> (TextAffectSettings, f64) {
    let analyses: Vec<_> = lines.iter().map(|l| affect.analyse(&l.text)).collect();
    let mut best = (affect.settings, f64::NEG_INFINITY);
    let axes = grid.axes();
    if axes.iter().any(|(values, _)| values.is_empty()) {
        return best;
    }
    let mut at = [0usize; 8];
    loop {
        let mut settings = affect.settings;
        for ((values, set), &i) in axes.iter().zip(&at) {
            set(&mut settings, values[i]);
        }
        let hits: usize = lines
            .iter()
            .zip(&analyses)
            .map(|(l, a)| {
                let sample = affect.score(a, &settings).sample;
                read_line(l, sample, thresholds)
                    .hits
                    .iter()
                    .filter(|h| **h)
                    .count()
            })
            .sum();
        let mean = hits as f64 / (3 * lines.len().max(1)) as f64;
        if mean > best.1 {
            best = (settings, mean);
        }
        // The next point of the grid, the last axis fastest.
        let Some(k) = (0..at.len()).rev().find(|&k| at[k] + 1 < axes[k].0.len()) else {
            break;
        };
        at[k] += 1;
        at[k + 1..].fill(0);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_lines_parse_into_two_halves_of_every_kind() {
        let lines = read_learner_lines(LEARNER_LINES_TSV, "learner_lines.tsv").unwrap();
        assert!(lines.len() >= 120, "{}", lines.len());
        let test = lines.iter().filter(|l| l.test).count();
        assert!(test * 2 >= lines.len() - 2 && test * 2 <= lines.len() + 2);
        for act in TeachingAct::ALL {
            assert!(
                lines.iter().any(|l| l.act == act && l.test)
                    && lines.iter().any(|l| l.act == act && !l.test),
                "{act:?} in both halves"
            );
        }
    }

    #[test]
    fn a_bad_row_names_its_line_and_field() {
        let head = "split\tvalence\tarousal\tact\ttext\n";
        let e = read_learner_lines(
            &format!("{head}dev\tpositive\tloud\tpraise\tyes\n"),
            "f.tsv",
        )
        .unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.message.contains("arousal must be high or low"), "{e}");
        let e = read_learner_lines(&format!("{head}dev\tpositive\thigh\tcheer\tyes\n"), "f.tsv")
            .unwrap_err();
        assert!(
            e.to_string()
                .contains("f.tsv: line 2: unknown teaching act"),
            "{e}"
        );
        assert!(read_learner_lines("dev\tpositive\thigh\tpraise\tyes\n", "f.tsv").is_err());
        assert!(read_learner_lines(&format!("{head}dev\tpositive\thigh\tpraise\n"), "f").is_err());
    }

    #[test]
    fn agreement_counts_the_hits_of_an_estimate() {
        let lines = read_learner_lines(LEARNER_LINES_TSV, "learner_lines.tsv").unwrap();
        let refs: Vec<&LearnerLine> = lines.iter().collect();
        let t = Thresholds::default();
        let positive = |_: &str| AffectSample {
            valence: 0.8,
            arousal: 0.9,
            confidence: 1.0,
            disagreement: 0.0,
        };
        let a = agreement(&refs, &positive, &t);
        let positives = lines.iter().filter(|l| l.valence == Sign::Positive).count();
        assert_eq!(a.agreement[0].share, positives as f64 / lines.len() as f64);
        let (lo, hi) = a.agreement[0].interval;
        assert!(lo < a.agreement[0].share && a.agreement[0].share < hi);
        assert!(a.readings.iter().all(|r| r.act == TeachingAct::Praise));
    }
}
