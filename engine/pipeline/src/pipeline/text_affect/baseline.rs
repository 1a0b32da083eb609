//! The embedded text estimator before issue 51, kept as the measured baseline of
//! `rgvlmd affect eval --text-lines`: the SemAxis scores of the content words, averaged by
//! their distance from neutral, a negation flipping the next three, exclamation marks raising
//! arousal, hedges and unknown words lowering confidence.

use super::semaxis::{Axes, weighted_mean};
use super::{TextEstimate, WordAffect, WordSource, text_sample};
use engine_core::speech::{WordVectors, vocabulary_key};

/// Words that carry no affect of their own.
const FUNCTION_WORDS: [&str; 24] = [
    "a", "an", "the", "is", "it", "to", "of", "and", "or", "in", "on", "at", "we", "you", "i",
    "that", "this", "be", "are", "for", "with", "as", "so", "let",
];
const NEGATIONS: [&str; 10] = [
    "not", "no", "never", "don't", "didn't", "can't", "won't", "isn't", "doesn't", "cannot",
];
const HEDGES: [&str; 9] = [
    "um", "uh", "hmm", "erm", "maybe", "guess", "perhaps", "dunno", "unsure",
];
const UNSURE_PHRASES: [&str; 4] = ["don't know", "not sure", "no idea", "don't get"];
const VALENCE_GAIN: f64 = 0.35;
const AROUSAL_GAIN: f64 = 0.8;
const EXCLAMATION_AROUSAL: f64 = 0.08;

fn tokens(text: &str) -> Vec<String> {
    text.to_lowercase()
        .replace(['\u{2019}', '`'], "'")
        .split(|c: char| !(c.is_alphanumeric() || c == '\''))
        .map(|w| w.trim_matches('\'').to_string())
        .filter(|w| !w.is_empty())
        .collect()
}

/// The baseline's estimate of one sentence.
pub(crate) fn estimate(axes: &Axes, vectors: &WordVectors, text: &str) -> TextEstimate {
    let mut scored = Vec::new();
    let mut unknown = Vec::new();
    let (mut negated, mut hedges) = (0usize, 0usize);
    for w in &tokens(text) {
        if NEGATIONS.contains(&w.as_str()) || w.ends_with("n't") {
            negated = 3;
            continue;
        }
        if HEDGES.contains(&w.as_str()) {
            hedges += 1;
            continue;
        }
        if FUNCTION_WORDS.contains(&w.as_str()) {
            continue;
        }
        let key = vocabulary_key(w);
        let Some((mut valence, arousal)) = axes.score(vectors, &key) else {
            unknown.push(w.clone());
            negated = negated.saturating_sub(1);
            continue;
        };
        if negated > 0 {
            valence = -valence;
            negated -= 1;
        }
        scored.push(WordAffect {
            word: key,
            valence,
            arousal,
            source: WordSource::Vectors,
        });
    }
    let exclamations = text.matches('!').count().min(2) as f64;
    let valence = (VALENCE_GAIN * weighted_mean(scored.iter().map(|w| w.valence))).tanh();
    let arousal = (1.0
        / (1.0 + (-AROUSAL_GAIN * weighted_mean(scored.iter().map(|w| w.arousal))).exp())
        + EXCLAMATION_AROUSAL * exclamations)
        .clamp(0.0, 1.0);
    let lowered = text.to_lowercase().replace('\u{2019}', "'");
    let unsure = UNSURE_PHRASES
        .iter()
        .filter(|p| lowered.contains(*p))
        .count();
    let content = scored.len() + unknown.len();
    let (confidence, confidence_reason) = if scored.is_empty() {
        (0.0, "no word the vectors know".to_string())
    } else {
        let coverage = scored.len() as f64 / content as f64;
        let doubt = (0.25 * (hedges + 2 * unsure) as f64).min(0.75);
        (
            (coverage - doubt).clamp(0.0, 1.0),
            format!("{} of {} content words known", scored.len(), content),
        )
    };
    TextEstimate {
        sample: text_sample(valence, arousal, confidence),
        words: scored,
        unknown,
        corrected: Vec::new(),
        confidence_reason,
    }
}
