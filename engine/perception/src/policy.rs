//! The affect-driven teaching-act policy (paper 3.3): sentence-level valence/arousal estimates
//! are smoothed (exponential, alpha 0.3), their trends taken, and prioritised rules pick one of
//! eight teaching acts. Every decision carries the rule that fired and the values it saw.
//!
//! Rule order (first match wins):
//! 1. `slow_down` — regulation first: high arousal with negative valence, or arousal rising
//!    while valence falls. It comes before the reliability check: calming a learner is safe
//!    even on uncertain estimates.
//! 2. `unclear` — the estimate is unreliable (gate confidence below the minimum, or the
//!    experts disagree by more than the maximum); no escalation is built on noise.
//! 3. `challenge` — positive valence, elevated arousal and an improving valence trend;
//!    `praise` — strongly positive valence. Challenge is tested first so that it is reachable
//!    (a strongly positive, activated, improving learner is ready for more).
//! 4. `hint` — a falling valence trend, or negative valence, without high arousal;
//!    `explain` — neutral valence with moderate arousal.
//! 5. `checkin` (an extension: the paper gives no rule for it) — arousal low and falling over
//!    the last `checkin_sentences` sentences: a learner drifting away.
//! 6. `neutral` — neutral valence and low arousal, and whatever no rule above claims.

use serde::{Deserialize, Serialize};

// The act vocabulary lives in `engine_core::acts`; this path stays for existing callers.
use engine_core::acts::TeachingAct;
// Every affect estimator produces samples, so the type lives in `crate::affect`; this path
// stays for existing callers.
pub use crate::affect::AffectSample;

/// Errors of the policy module.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// A thresholds file that does not parse or holds inconsistent values.
    #[error("{source_name}: {message}")]
    Config {
        /// The file.
        source_name: String,
        /// What is wrong.
        message: String,
    },
    /// An input value out of its range.
    #[error("sentence {index}: {message}")]
    Input {
        /// 0-based sentence index.
        index: usize,
        /// What is wrong.
        message: String,
    },
}

/// Policy settings; defaults in `assets/config/policy.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Thresholds {
    /// Exponential smoothing factor for valence and arousal.
    pub alpha: f64,
    /// Smoothed valence above this is clearly positive.
    pub positive_valence: f64,
    /// Smoothed valence below this is negative.
    pub negative_valence: f64,
    /// Smoothed arousal above this is high.
    pub high_arousal: f64,
    /// Smoothed arousal below this is low (neutral or drifting away).
    pub low_arousal: f64,
    /// A trend (change of a smoothed value per sentence) beyond this counts as rising/falling.
    pub trend: f64,
    /// Gate confidence below this makes the estimate unreliable.
    pub min_confidence: f64,
    /// Expert disagreement (spread of the experts' valence) above this makes it unreliable.
    pub max_disagreement: f64,
    /// Sentences of low, falling arousal before `checkin`.
    pub checkin_sentences: usize,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            alpha: 0.3,
            positive_valence: 0.24,
            negative_valence: -0.11,
            high_arousal: 0.42,
            low_arousal: 0.25,
            trend: 0.02,
            min_confidence: 0.5,
            max_disagreement: 0.6,
            checkin_sentences: 2,
        }
    }
}

/// The thresholds as shipped.
pub const DEFAULT_THRESHOLDS_TOML: &str = include_str!("../../../assets/config/policy.toml");

impl Thresholds {
    /// Parses a TOML file's text; `source` names it in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<Thresholds, PolicyError> {
        let t: Thresholds = toml::from_str(text).map_err(|e| PolicyError::Config {
            source_name: source.into(),
            message: e.to_string(),
        })?;
        t.validate(source)?;
        Ok(t)
    }

    /// The TOML text of these thresholds (for the studio to save).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks ranges and ordering.
    pub fn validate(&self, source: &str) -> Result<(), PolicyError> {
        let bad = |message: String| {
            Err(PolicyError::Config {
                source_name: source.into(),
                message,
            })
        };
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return bad(format!("alpha must be in (0, 1], found {}", self.alpha));
        }
        let finite = [
            self.positive_valence,
            self.negative_valence,
            self.high_arousal,
            self.low_arousal,
            self.trend,
            self.min_confidence,
            self.max_disagreement,
        ];
        if finite.iter().any(|v| !v.is_finite()) || self.trend < 0.0 {
            return bad("thresholds must be finite and the trend threshold non-negative".into());
        }
        if self.negative_valence >= self.positive_valence {
            return bad(format!(
                "negative_valence ({}) must be below positive_valence ({})",
                self.negative_valence, self.positive_valence
            ));
        }
        if self.low_arousal >= self.high_arousal {
            return bad(format!(
                "low_arousal ({}) must be below high_arousal ({})",
                self.low_arousal, self.high_arousal
            ));
        }
        Ok(())
    }

    /// Thresholds calibrated from development-set predictions: the valence thresholds at the
    /// `positive` and `negative` percentiles of `valences`, the arousal thresholds at the
    /// `high` and `low` percentiles of `arousals` (percentiles in 0..100); other fields kept.
    pub fn calibrated(
        &self,
        valences: &[f64],
        arousals: &[f64],
        percentiles: CalibrationPercentiles,
    ) -> Option<Thresholds> {
        let pct = |values: &[f64], p: f64| -> Option<f64> {
            let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                return None;
            }
            v.sort_by(f64::total_cmp);
            let rank = (p / 100.0).clamp(0.0, 1.0) * (v.len() - 1) as f64;
            let (lo, hi) = (rank.floor() as usize, rank.ceil() as usize);
            Some(v[lo] + (v[hi] - v[lo]) * (rank - lo as f64))
        };
        Some(Thresholds {
            positive_valence: pct(valences, percentiles.positive)?,
            negative_valence: pct(valences, percentiles.negative)?,
            high_arousal: pct(arousals, percentiles.high)?,
            low_arousal: pct(arousals, percentiles.low)?,
            ..self.clone()
        })
    }
}

/// Which percentiles of development-set predictions become thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationPercentiles {
    /// Percentile of valence for `positive_valence`.
    pub positive: f64,
    /// Percentile of valence for `negative_valence`.
    pub negative: f64,
    /// Percentile of arousal for `high_arousal`.
    pub high: f64,
    /// Percentile of arousal for `low_arousal`.
    pub low: f64,
}

impl Default for CalibrationPercentiles {
    fn default() -> Self {
        CalibrationPercentiles {
            positive: 75.0,
            negative: 25.0,
            high: 75.0,
            low: 25.0,
        }
    }
}

/// The smoothed state the rules look at.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AffectState {
    /// Smoothed valence.
    pub valence: f64,
    /// Smoothed arousal.
    pub arousal: f64,
    /// Change of smoothed valence since the previous sentence.
    pub valence_trend: f64,
    /// Change of smoothed arousal since the previous sentence.
    pub arousal_trend: f64,
    /// The sentence's confidence.
    pub confidence: f64,
    /// The sentence's expert disagreement.
    pub disagreement: f64,
    /// Consecutive sentences with low, falling arousal (this one included).
    pub drifting: usize,
}

/// A decision with its reason.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// The act.
    pub act: TeachingAct,
    /// The rule that fired.
    pub rule: &'static str,
    /// The values it fired on, in words.
    pub reason: String,
    /// The state it saw.
    pub state: AffectState,
}

/// The policy: thresholds and the smoothing state across sentences.
#[derive(Debug, Clone)]
pub struct Policy {
    /// Thresholds in use (the studio edits them).
    pub thresholds: Thresholds,
    previous: Option<AffectState>,
}

impl Policy {
    /// A policy with no history.
    pub fn new(thresholds: Thresholds) -> Policy {
        Policy {
            thresholds,
            previous: None,
        }
    }

    /// Forgets the history (a new conversation).
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Checks a sample's ranges; `index` names the sentence in errors.
    pub fn validate_sample(sample: &AffectSample, index: usize) -> Result<(), PolicyError> {
        let check = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(PolicyError::Input {
                    index,
                    message: format!("{name} must be in [{lo}, {hi}], found {v}"),
                })
            }
        };
        check("valence", sample.valence, -1.0, 1.0)?;
        check("arousal", sample.arousal, 0.0, 1.0)?;
        check("confidence", sample.confidence, 0.0, 1.0)?;
        check("disagreement", sample.disagreement, 0.0, 2.0)
    }

    /// Smooths one sentence's estimate into the state (the first sentence starts the average).
    pub fn observe(&mut self, sample: AffectSample) -> AffectState {
        let t = &self.thresholds;
        let state = match self.previous {
            None => AffectState {
                valence: sample.valence,
                arousal: sample.arousal,
                valence_trend: 0.0,
                arousal_trend: 0.0,
                confidence: sample.confidence,
                disagreement: sample.disagreement,
                drifting: 0,
            },
            Some(p) => {
                let valence = t.alpha * sample.valence + (1.0 - t.alpha) * p.valence;
                let arousal = t.alpha * sample.arousal + (1.0 - t.alpha) * p.arousal;
                AffectState {
                    valence,
                    arousal,
                    valence_trend: valence - p.valence,
                    arousal_trend: arousal - p.arousal,
                    confidence: sample.confidence,
                    disagreement: sample.disagreement,
                    drifting: p.drifting,
                }
            }
        };
        let drifting_now = state.arousal < t.low_arousal && state.arousal_trend < -t.trend;
        let state = AffectState {
            drifting: if drifting_now { state.drifting + 1 } else { 0 },
            ..state
        };
        self.previous = Some(state);
        state
    }

    /// Observes a sentence and decides.
    pub fn step(&mut self, sample: AffectSample) -> Decision {
        let state = self.observe(sample);
        decide(&self.thresholds, &state)
    }
}

/// The decision for every sentence of a V/A sequence, from no history: what `rgvlmd policy
/// run` prints and the studio's trace view plots.
pub fn decide_all(thresholds: &Thresholds, samples: &[AffectSample]) -> Vec<Decision> {
    let mut policy = Policy::new(thresholds.clone());
    samples.iter().map(|s| policy.step(*s)).collect()
}

/// The prioritised rules on a smoothed state.
pub fn decide(t: &Thresholds, s: &AffectState) -> Decision {
    let values = format!(
        "v={:.3} a={:.3} dv={:+.3} da={:+.3} conf={:.2}",
        s.valence, s.arousal, s.valence_trend, s.arousal_trend, s.confidence
    );
    let Fired { act, rule, why } = regulation_rule(t, s)
        .or_else(|| uncertainty_rule(t, s))
        .or_else(|| progression_rule(t, s))
        .or_else(|| support_rule(t, s))
        .or_else(|| checkin_rule(t, s))
        .unwrap_or_else(|| Fired {
            act: TeachingAct::Neutral,
            rule: "stable: neutral valence, low arousal",
            why: format!("arousal below {}", t.low_arousal),
        });
    Decision {
        act,
        rule,
        reason: format!("{why} ({values})"),
        state: *s,
    }
}

/// A rule that fired: its act, its name and the thresholds it fired on, in words.
struct Fired {
    act: TeachingAct,
    rule: &'static str,
    why: String,
}

/// Rule 1, `slow_down`: high arousal with negative valence, or arousal rising while valence
/// falls.
fn regulation_rule(t: &Thresholds, s: &AffectState) -> Option<Fired> {
    if s.arousal > t.high_arousal && s.valence < t.negative_valence {
        return Some(Fired {
            act: TeachingAct::SlowDown,
            rule: "regulation: high arousal, negative valence",
            why: format!(
                "arousal above {} with valence below {}",
                t.high_arousal, t.negative_valence
            ),
        });
    }
    if s.arousal_trend > t.trend && s.valence_trend < -t.trend {
        return Some(Fired {
            act: TeachingAct::SlowDown,
            rule: "regulation: arousal rising while valence falls",
            why: format!(
                "arousal trend above +{} with valence trend below -{}",
                t.trend, t.trend
            ),
        });
    }
    None
}

/// Rule 2, `unclear`: low gate confidence, or experts that disagree.
fn uncertainty_rule(t: &Thresholds, s: &AffectState) -> Option<Fired> {
    if s.confidence < t.min_confidence {
        return Some(Fired {
            act: TeachingAct::Unclear,
            rule: "uncertainty: low confidence",
            why: format!("confidence below {}", t.min_confidence),
        });
    }
    if s.disagreement > t.max_disagreement {
        return Some(Fired {
            act: TeachingAct::Unclear,
            rule: "uncertainty: experts disagree",
            why: format!(
                "expert spread {:.2} above {}",
                s.disagreement, t.max_disagreement
            ),
        });
    }
    None
}

/// Rule 3: `challenge` (positive, activated, improving), then `praise` (strongly positive).
fn progression_rule(t: &Thresholds, s: &AffectState) -> Option<Fired> {
    if s.valence > 0.0 && s.arousal > t.high_arousal && s.valence_trend > t.trend {
        return Some(Fired {
            act: TeachingAct::Challenge,
            rule: "progression: positive, activated, improving",
            why: format!(
                "valence positive, arousal above {}, valence trend above +{}",
                t.high_arousal, t.trend
            ),
        });
    }
    if s.valence > t.positive_valence {
        return Some(Fired {
            act: TeachingAct::Praise,
            rule: "reinforcement: strongly positive",
            why: format!("valence above {}", t.positive_valence),
        });
    }
    None
}

/// Rule 4: `hint` (valence falling or negative, arousal not high), then `explain` (neutral
/// valence, moderate arousal).
fn support_rule(t: &Thresholds, s: &AffectState) -> Option<Fired> {
    let negative = s.valence < t.negative_valence;
    let high = s.arousal > t.high_arousal;
    if !high && (s.valence_trend < -t.trend || negative) {
        return Some(Fired {
            act: TeachingAct::Hint,
            rule: "support: valence falling or negative, arousal not high",
            why: format!(
                "valence trend below -{} or valence below {}",
                t.trend, t.negative_valence
            ),
        });
    }
    let neutral_valence = !negative && s.valence <= t.positive_valence;
    if neutral_valence && s.arousal >= t.low_arousal {
        return Some(Fired {
            act: TeachingAct::Explain,
            rule: "support: neutral valence, moderate arousal",
            why: format!(
                "valence within [{}, {}], arousal at least {}",
                t.negative_valence, t.positive_valence, t.low_arousal
            ),
        });
    }
    None
}

/// Rule 5, `checkin`: arousal low and falling over the last `checkin_sentences` sentences.
fn checkin_rule(t: &Thresholds, s: &AffectState) -> Option<Fired> {
    (s.drifting >= t.checkin_sentences.max(1)).then(|| Fired {
        act: TeachingAct::Checkin,
        rule: "extension: arousal low and falling",
        why: format!(
            "{} sentences of arousal below {} and falling",
            s.drifting, t.low_arousal
        ),
    })
}

/// Reads a V/A sequence from CSV text: a header with `valence` and `arousal` columns and
/// optional `confidence` and `disagreement`, then one sentence a row. `source` names the input.
pub fn read_affect_csv(text: &str, source: &str) -> Result<Vec<AffectSample>, PolicyError> {
    let bad = |line: u64, message: String| PolicyError::Config {
        source_name: format!("{source}: line {line}"),
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| bad(1, e.to_string()))?.clone();
    let column = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
    let (Some(v), Some(a)) = (column("valence"), column("arousal")) else {
        return Err(bad(
            1,
            format!(
                "the header must name `valence` and `arousal` columns, found {:?}",
                headers.iter().collect::<Vec<_>>()
            ),
        ));
    };
    let (c, d) = (column("confidence"), column("disagreement"));
    let mut samples = Vec::new();
    for record in reader.records() {
        let record =
            record.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |k: Option<usize>, name: &str, default: f64| -> Result<f64, PolicyError> {
            let Some(k) = k else { return Ok(default) };
            let text = record.get(k).unwrap_or("");
            if text.is_empty() && default.is_finite() && name != "valence" && name != "arousal" {
                return Ok(default);
            }
            text.parse::<f64>().map_err(|_| {
                bad(
                    line,
                    format!("column `{name}`: expected a number, found {text:?}"),
                )
            })
        };
        let sample = AffectSample {
            valence: field(Some(v), "valence", f64::NAN)?,
            arousal: field(Some(a), "arousal", f64::NAN)?,
            confidence: field(c, "confidence", 1.0)?,
            disagreement: field(d, "disagreement", 0.0)?,
        };
        Policy::validate_sample(&sample, samples.len()).map_err(|e| bad(line, e.to_string()))?;
        samples.push(sample);
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(v: f64, a: f64, dv: f64, da: f64) -> AffectState {
        AffectState {
            valence: v,
            arousal: a,
            valence_trend: dv,
            arousal_trend: da,
            confidence: 1.0,
            disagreement: 0.0,
            drifting: 0,
        }
    }

    #[test]
    fn every_rule_fires_where_it_should_and_in_priority() {
        let t = Thresholds::default();
        let with = |s: AffectState, f: &dyn Fn(&mut AffectState)| {
            let mut s = s;
            f(&mut s);
            s
        };
        let cases: Vec<(&str, AffectState, TeachingAct)> = vec![
            (
                "high arousal + negative valence",
                state(-0.3, 0.6, 0.0, 0.0),
                TeachingAct::SlowDown,
            ),
            (
                "arousal up, valence down",
                state(0.1, 0.3, -0.05, 0.05),
                TeachingAct::SlowDown,
            ),
            (
                "regulation beats low confidence",
                with(state(-0.3, 0.6, 0.0, 0.0), &|s| s.confidence = 0.1),
                TeachingAct::SlowDown,
            ),
            (
                "regulation beats praise-level valence trend",
                state(0.5, 0.3, -0.05, 0.05),
                TeachingAct::SlowDown,
            ),
            (
                "low confidence",
                with(state(0.5, 0.3, 0.0, 0.0), &|s| s.confidence = 0.2),
                TeachingAct::Unclear,
            ),
            (
                "experts disagree",
                with(state(0.5, 0.3, 0.0, 0.0), &|s| s.disagreement = 0.9),
                TeachingAct::Unclear,
            ),
            (
                "unclear beats challenge",
                with(state(0.3, 0.6, 0.05, 0.0), &|s| s.confidence = 0.3),
                TeachingAct::Unclear,
            ),
            (
                "positive, activated, improving",
                state(0.1, 0.6, 0.05, 0.0),
                TeachingAct::Challenge,
            ),
            (
                "challenge beats praise",
                state(0.5, 0.6, 0.05, 0.0),
                TeachingAct::Challenge,
            ),
            (
                "strongly positive",
                state(0.5, 0.3, 0.0, 0.0),
                TeachingAct::Praise,
            ),
            (
                "strongly positive, activated, flat",
                state(0.5, 0.6, 0.0, 0.0),
                TeachingAct::Praise,
            ),
            (
                "praise beats hint",
                state(0.5, 0.3, -0.05, 0.0),
                TeachingAct::Praise,
            ),
            (
                "falling valence, calm",
                state(0.1, 0.3, -0.05, 0.0),
                TeachingAct::Hint,
            ),
            (
                "negative, calm",
                state(-0.3, 0.3, 0.0, 0.0),
                TeachingAct::Hint,
            ),
            (
                "hint beats explain",
                state(0.0, 0.35, -0.05, 0.0),
                TeachingAct::Hint,
            ),
            (
                "neutral, moderate arousal",
                state(0.0, 0.35, 0.0, 0.0),
                TeachingAct::Explain,
            ),
            (
                "neutral, high arousal, flat",
                state(0.1, 0.6, 0.0, 0.0),
                TeachingAct::Explain,
            ),
            (
                "drifting away",
                with(state(0.0, 0.1, 0.0, -0.05), &|s| s.drifting = 2),
                TeachingAct::Checkin,
            ),
            (
                "explain beats checkin",
                with(state(0.0, 0.3, 0.0, -0.05), &|s| s.drifting = 3),
                TeachingAct::Explain,
            ),
            (
                "neutral, low arousal",
                state(0.0, 0.1, 0.0, 0.0),
                TeachingAct::Neutral,
            ),
            (
                "one drifting sentence is not enough",
                with(state(0.0, 0.1, 0.0, -0.05), &|s| s.drifting = 1),
                TeachingAct::Neutral,
            ),
        ];
        for (name, s, expected) in cases {
            let d = decide(&t, &s);
            assert_eq!(d.act, expected, "{name}: {} ({})", d.rule, d.reason);
            assert!(d.reason.contains("v="), "{name}: reason carries the values");
        }
    }

    #[test]
    fn smoothing_follows_the_paper() {
        let mut p = Policy::new(Thresholds::default());
        let s0 = p.observe(AffectSample::new(0.5, 0.2));
        assert_eq!((s0.valence, s0.arousal, s0.valence_trend), (0.5, 0.2, 0.0));
        let s1 = p.observe(AffectSample::new(-0.5, 0.8));
        assert!((s1.valence - (0.3 * -0.5 + 0.7 * 0.5)).abs() < 1e-12);
        assert!((s1.arousal - (0.3 * 0.8 + 0.7 * 0.2)).abs() < 1e-12);
        assert!((s1.valence_trend - (s1.valence - 0.5)).abs() < 1e-12);
        assert!((s1.arousal_trend - (s1.arousal - 0.2)).abs() < 1e-12);
    }

    #[test]
    fn drifting_counts_consecutive_low_falling_sentences() {
        let mut p = Policy::new(Thresholds::default());
        let acts: Vec<TeachingAct> = [0.2, 0.12, 0.05, 0.0, 0.0]
            .into_iter()
            .map(|a| p.step(AffectSample::new(0.0, a)).act)
            .collect();
        assert_eq!(acts[0], TeachingAct::Neutral);
        assert_eq!(acts[2], TeachingAct::Checkin, "{acts:?}");
    }

    #[test]
    fn thresholds_file_round_trips_and_refuses_bad_values() {
        let shipped = Thresholds::from_toml(DEFAULT_THRESHOLDS_TOML, "policy.toml").unwrap();
        assert_eq!(shipped, Thresholds::default());
        let again = Thresholds::from_toml(&shipped.to_toml(), "x").unwrap();
        assert_eq!(again, shipped);
        let e = Thresholds::from_toml("positive_valence = -0.5", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.toml") && e.contains("must be below positive_valence"),
            "{e}"
        );
        let e = Thresholds::from_toml("alpha = 0.3\nbeta = 1", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `beta`"), "{e}");
    }

    #[test]
    fn calibration_takes_percentiles() {
        let v: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0 - 0.5).collect();
        let a: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        let t = Thresholds::default()
            .calibrated(&v, &a, CalibrationPercentiles::default())
            .unwrap();
        assert!(
            (t.positive_valence - 0.25).abs() < 1e-12 && (t.negative_valence + 0.25).abs() < 1e-12
        );
        assert!((t.high_arousal - 0.75).abs() < 1e-12 && (t.low_arousal - 0.25).abs() < 1e-12);
        assert!(
            Thresholds::default()
                .calibrated(&[], &a, CalibrationPercentiles::default())
                .is_none()
        );
    }

    #[test]
    fn csv_input_is_read_with_clear_errors() {
        let rows = read_affect_csv(
            "valence,arousal,confidence\n0.5,0.2,0.9\n-0.3, 0.7,\n",
            "in.csv",
        )
        .unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].confidence, rows[1].confidence), (0.9, 1.0));
        let e = read_affect_csv("valence,arousal\n0.5,abc\n", "in.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("in.csv: line 2") && e.contains("column `arousal`"),
            "{e}"
        );
        let e = read_affect_csv("v,a\n0.5,0.1\n", "in.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("must name `valence` and `arousal`"), "{e}");
        let e = read_affect_csv("valence,arousal\n0.5,1.7\n", "in.csv")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("arousal must be in [0, 1]"),
            "{e}"
        );
        let e = read_affect_csv("valence,arousal\n0.5\n", "in.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2"), "{e}");
    }

    #[test]
    fn samples_out_of_range_are_refused() {
        assert!(
            Policy::validate_sample(&AffectSample::new(1.5, 0.5), 3)
                .unwrap_err()
                .to_string()
                .contains("sentence 3: valence")
        );
        assert!(Policy::validate_sample(&AffectSample::new(0.0, f64::NAN), 0).is_err());
        assert!(Policy::validate_sample(&AffectSample::new(0.0, 0.5), 0).is_ok());
    }
}
