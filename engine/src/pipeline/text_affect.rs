//! Valence and arousal of a learner's sentence from its words alone, for when no audio or face
//! features (and no trained estimator) are at hand: the embedded default of the pipeline.
//!
//! Each word is placed on two semantic axes of the word vectors (SemAxis, An et al. 2018): the
//! valence axis runs from the mean of negative seed words to the mean of positive ones, the
//! arousal axis from calm to activated seeds. A word's score is its cosine with the axis,
//! standardised over the whole vocabulary; a sentence's is the average of its content words
//! weighted by how far each sits from neutral, so that "great" or "hate" are not drowned out by
//! the words around them. A negation flips the valence of the next three content words, and
//! exclamation marks raise arousal. Confidence falls with hedges ("um", "I don't know", "maybe"),
//! with question-only sentences and with words the vectors do not know: the policy's
//! `unclear` rule then fires, as it would on a low gate confidence.

use crate::affect::{AffectError, AffectEstimator, AffectInput, AffectSample};
use crate::speech::{WordVectors, vocabulary_key};
use std::sync::Arc;

/// Seed words of the axes: positive / negative valence, high / low arousal.
const POSITIVE: [&str; 14] = [
    "good",
    "great",
    "happy",
    "excellent",
    "wonderful",
    "love",
    "glad",
    "enjoy",
    "easy",
    "fun",
    "right",
    "proud",
    "nice",
    "thanks",
];
const NEGATIVE: [&str; 14] = [
    "bad",
    "terrible",
    "sad",
    "awful",
    "hate",
    "wrong",
    "hard",
    "difficult",
    "confused",
    "stupid",
    "frustrated",
    "worried",
    "angry",
    "annoying",
];
const ACTIVATED: [&str; 12] = [
    "excited",
    "angry",
    "furious",
    "thrilled",
    "panic",
    "shocked",
    "frustrated",
    "amazing",
    "hate",
    "love",
    "wow",
    "scared",
];
const CALM: [&str; 12] = [
    "calm", "tired", "bored", "sleepy", "quiet", "relaxed", "slow", "dull", "boring", "okay",
    "fine", "whatever",
];

/// Words that carry no affect of their own.
const FUNCTION_WORDS: [&str; 24] = [
    "a", "an", "the", "is", "it", "to", "of", "and", "or", "in", "on", "at", "we", "you", "i",
    "that", "this", "be", "are", "for", "with", "as", "so", "let",
];
/// Words that flip the valence of what follows.
const NEGATIONS: [&str; 10] = [
    "not", "no", "never", "don't", "didn't", "can't", "won't", "isn't", "doesn't", "cannot",
];
/// Hedges and fillers: the learner is unsure.
const HEDGES: [&str; 9] = [
    "um", "uh", "hmm", "erm", "maybe", "guess", "perhaps", "dunno", "unsure",
];
/// Phrases of uncertainty (matched on the lower-cased, apostrophe-normalised sentence).
const UNSURE_PHRASES: [&str; 4] = ["don't know", "not sure", "no idea", "don't get"];

/// Gain of the valence sum before tanh, and of the arousal sum before the logistic.
const VALENCE_GAIN: f64 = 0.35;
const AROUSAL_GAIN: f64 = 0.8;
/// Arousal added per exclamation mark (at most two count).
const EXCLAMATION_AROUSAL: f64 = 0.08;

/// The text affect model: two standardised axes over the embedded word vectors. The vectors
/// are shared, so a clone (the pipeline keeps one for its text report and one as its default
/// estimator) costs no copy of them.
#[derive(Debug, Clone)]
pub struct TextAffect {
    vectors: Arc<WordVectors>,
    valence_axis: Vec<f32>,
    arousal_axis: Vec<f32>,
    /// Mean and standard deviation of every vocabulary word's cosine with each axis.
    valence_stats: (f64, f64),
    arousal_stats: (f64, f64),
}

/// One word's contribution, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct WordAffect {
    /// The word, normalised.
    pub word: String,
    /// Standardised valence score (negation applied).
    pub valence: f64,
    /// Standardised arousal score.
    pub arousal: f64,
}

/// A sentence's estimate with the words that drove it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextEstimate {
    /// The estimate the policy reads.
    pub sample: AffectSample,
    /// Content words found in the vectors, with their scores.
    pub words: Vec<WordAffect>,
    /// Content words the vectors do not know.
    pub unknown: Vec<String>,
    /// Why the confidence is what it is.
    pub confidence_reason: String,
}

fn unit(v: &[f32]) -> Vec<f32> {
    let n = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
    v.iter().map(|x| x / n).collect()
}

fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x * y) as f64).sum()
}

fn mean_vector(vectors: &WordVectors, words: &[&str]) -> Vec<f32> {
    let found: Vec<&[f32]> = words.iter().filter_map(|w| vectors.get(w)).collect();
    let dim = found.first().map_or(0, |v| v.len());
    let mut mean = vec![0.0f32; dim];
    for v in &found {
        for (m, x) in mean.iter_mut().zip(v.iter()) {
            *m += x / found.len() as f32;
        }
    }
    mean
}

fn axis(vectors: &WordVectors, high: &[&str], low: &[&str]) -> Vec<f32> {
    let a = mean_vector(vectors, high);
    let b = mean_vector(vectors, low);
    unit(&a.iter().zip(&b).map(|(x, y)| x - y).collect::<Vec<_>>())
}

/// The words of a sentence, lower-cased, with apostrophes kept inside words.
fn tokens(text: &str) -> Vec<String> {
    text.to_lowercase()
        .replace(['\u{2019}', '`'], "'")
        .split(|c: char| !(c.is_alphanumeric() || c == '\''))
        .map(|w| w.trim_matches('\'').to_string())
        .filter(|w| !w.is_empty())
        .collect()
}

impl TextAffect {
    /// The model over the given word vectors; the seed words must be in them.
    pub fn new(vectors: WordVectors) -> Result<TextAffect, String> {
        for seeds in [&POSITIVE[..], &NEGATIVE, &ACTIVATED, &CALM] {
            if seeds.iter().all(|w| vectors.get(w).is_none()) {
                return Err(format!(
                    "the word vectors know none of the seed words {seeds:?}"
                ));
            }
        }
        let valence_axis = axis(&vectors, &POSITIVE, &NEGATIVE);
        let arousal_axis = axis(&vectors, &ACTIVATED, &CALM);
        let stats = |axis: &[f32]| {
            // Sorted, so that the sums do not depend on the vocabulary's hash order.
            let mut scores: Vec<f64> = vectors.iter().map(|(_, v)| dot(&unit(v), axis)).collect();
            scores.sort_by(f64::total_cmp);
            let n = scores.len().max(1) as f64;
            let mean = scores.iter().sum::<f64>() / n;
            let var = scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n;
            (mean, var.sqrt().max(1e-9))
        };
        Ok(TextAffect {
            valence_stats: stats(&valence_axis),
            arousal_stats: stats(&arousal_axis),
            valence_axis,
            arousal_axis,
            vectors: Arc::new(vectors),
        })
    }

    /// The word vectors it reads (the pipeline's text features use the same ones).
    pub fn vectors(&self) -> &WordVectors {
        &self.vectors
    }

    /// The model over the embedded GloVe subset.
    pub fn embedded() -> TextAffect {
        TextAffect::new(WordVectors::embedded())
            .unwrap_or_else(|e| panic!("the embedded word vectors lack the affect seeds: {e}"))
    }

    /// Valence in [-1, 1], arousal in [0, 1] and a confidence for one sentence (or paragraph).
    pub fn estimate(&self, text: &str) -> TextEstimate {
        let words = tokens(text);
        let mut scored = Vec::new();
        let mut unknown = Vec::new();
        let mut negated = 0usize;
        let mut hedges = 0usize;
        for w in &words {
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
            let Some(v) = self.vectors.get(&key) else {
                unknown.push(w.clone());
                negated = negated.saturating_sub(1);
                continue;
            };
            let v = unit(v);
            let mut valence =
                (dot(&v, &self.valence_axis) - self.valence_stats.0) / self.valence_stats.1;
            let arousal =
                (dot(&v, &self.arousal_axis) - self.arousal_stats.0) / self.arousal_stats.1;
            if negated > 0 {
                valence = -valence;
                negated -= 1;
            }
            scored.push(WordAffect {
                word: key,
                valence,
                arousal,
            });
        }
        let weighted = |f: fn(&WordAffect) -> f64| {
            let (mut num, mut den) = (0.0, 0.0);
            for w in &scored {
                let x = f(w);
                let weight = x * x;
                num += weight * x;
                den += weight;
            }
            if den > 0.0 { num / den } else { 0.0 }
        };
        let exclamations = text.matches('!').count().min(2) as f64;
        let valence = (VALENCE_GAIN * weighted(|w| w.valence)).tanh();
        let arousal = (1.0 / (1.0 + (-AROUSAL_GAIN * weighted(|w| w.arousal)).exp())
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
            let confidence = (coverage - doubt).clamp(0.0, 1.0);
            let reason = format!(
                "{} of {} content words known{}",
                scored.len(),
                content,
                if hedges + unsure > 0 {
                    format!(", {} hedge(s)", hedges + unsure)
                } else {
                    String::new()
                }
            );
            (confidence, reason)
        };
        TextEstimate {
            sample: AffectSample {
                valence: if valence.is_finite() { valence } else { 0.0 },
                arousal: if arousal.is_finite() { arousal } else { 0.5 },
                confidence,
                // One expert: no spread between experts to report.
                disagreement: 0.0,
            },
            words: scored,
            unknown,
            confidence_reason,
        }
    }
}

/// The word-vector estimate reads the text only; per-modality features are for the trained
/// estimator and are ignored here. It never fails.
impl AffectEstimator for TextAffect {
    fn name(&self) -> &str {
        "text"
    }

    fn estimate(&self, input: &AffectInput<'_>) -> Result<AffectSample, AffectError> {
        Ok(TextAffect::estimate(self, input.text).sample)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> TextAffect {
        TextAffect::embedded()
    }

    #[test]
    fn praise_words_are_positive_and_complaints_negative() {
        let m = model();
        let happy = m.estimate("I got it right, this is great!").sample;
        let upset = m
            .estimate("This is way too hard, I keep getting it wrong.")
            .sample;
        let plain = m.estimate("I think the answer is three quarters").sample;
        assert!(
            happy.valence > 0.0 && upset.valence < 0.0,
            "{happy:?} {upset:?}"
        );
        assert!(happy.valence > plain.valence && plain.valence > upset.valence);
        assert!(happy.valence - upset.valence > 0.4, "{happy:?} {upset:?}");
    }

    #[test]
    fn anger_is_more_activated_than_boredom() {
        let m = model();
        let angry = m
            .estimate("I'm so frustrated and angry, I hate this!")
            .sample;
        let bored = m.estimate("whatever, I'm bored and tired").sample;
        let excited = m.estimate("I'm so excited!").sample.arousal;
        let calm = m.estimate("I'm so excited").sample.arousal;
        assert!(excited > calm, "an exclamation mark raises arousal");
        assert!(
            bored.arousal < angry.arousal - 0.3,
            "{bored:?} vs {angry:?}"
        );
    }

    #[test]
    fn negation_flips_valence() {
        let m = model();
        let good = m.estimate("this is good").sample.valence;
        let not_good = m.estimate("this is not good").sample.valence;
        assert!(good > 0.0 && not_good < 0.0, "{good} vs {not_good}");
    }

    #[test]
    fn hedges_and_empty_text_lower_confidence() {
        let m = model();
        assert!(m.estimate("um I don't know").sample.confidence < 0.5);
        let empty = m.estimate("");
        assert_eq!(empty.sample.confidence, 0.0);
        assert_eq!(empty.sample.valence, 0.0);
        assert!(
            m.estimate("I think the answer is three quarters")
                .sample
                .confidence
                > 0.5
        );
    }

    #[test]
    fn estimates_stay_in_range_for_any_text() {
        let m = model();
        for text in ["!!!!!!", "zzqx wqq", "good good good good good", "hate!!!"] {
            let s = m.estimate(text).sample;
            assert!((-1.0..=1.0).contains(&s.valence), "{text}: {s:?}");
            assert!((0.0..=1.0).contains(&s.arousal), "{text}: {s:?}");
            assert!((0.0..=1.0).contains(&s.confidence), "{text}: {s:?}");
            assert!((0.0..=2.0).contains(&s.disagreement), "{text}: {s:?}");
        }
    }
}
