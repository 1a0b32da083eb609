//! Two semantic axes of the word vectors (SemAxis, An et al. 2018): valence runs from the mean
//! of negative seed words to the mean of positive ones, arousal from calm to activated seeds.
//! A word's score is its cosine with the axis, standardised over the whole vocabulary. The
//! lexicon estimator reads these for the words its lexicon lacks and for arousal; on their own
//! they were the embedded estimator before it (kept as the measured baseline).

use engine_core::speech::WordVectors;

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

/// The two axes and the vocabulary's statistics on them.
#[derive(Debug, Clone)]
pub(crate) struct Axes {
    valence: Vec<f32>,
    arousal: Vec<f32>,
    /// Mean and standard deviation of every vocabulary word's cosine with each axis.
    valence_stats: (f64, f64),
    arousal_stats: (f64, f64),
}

/// The seed words of one axis that the vectors do not know at all.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the word vectors know none of the seed words {seeds:?}")]
pub struct MissingSeeds {
    seeds: Vec<&'static str>,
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

impl Axes {
    /// The axes over the given vectors; every seed list must have a word in them.
    pub(crate) fn new(vectors: &WordVectors) -> Result<Axes, MissingSeeds> {
        for seeds in [&POSITIVE[..], &NEGATIVE, &ACTIVATED, &CALM] {
            if seeds.iter().all(|w| vectors.get(w).is_none()) {
                return Err(MissingSeeds {
                    seeds: seeds.to_vec(),
                });
            }
        }
        let valence = axis(vectors, &POSITIVE, &NEGATIVE);
        let arousal = axis(vectors, &ACTIVATED, &CALM);
        let stats = |axis: &[f32]| {
            // Sorted, so that the sums do not depend on the vocabulary's hash order.
            let mut scores: Vec<f64> = vectors.iter().map(|(_, v)| dot(&unit(v), axis)).collect();
            scores.sort_by(f64::total_cmp);
            let n = scores.len().max(1) as f64;
            let mean = scores.iter().sum::<f64>() / n;
            let var = scores.iter().map(|s| (s - mean).powi(2)).sum::<f64>() / n;
            (mean, var.sqrt().max(1e-9))
        };
        Ok(Axes {
            valence_stats: stats(&valence),
            arousal_stats: stats(&arousal),
            valence,
            arousal,
        })
    }

    /// A word's standardised (valence, arousal), if the vectors know it.
    pub(crate) fn score(&self, vectors: &WordVectors, word: &str) -> Option<(f64, f64)> {
        let v = unit(vectors.get(word)?);
        Some((
            (dot(&v, &self.valence) - self.valence_stats.0) / self.valence_stats.1,
            (dot(&v, &self.arousal) - self.arousal_stats.0) / self.arousal_stats.1,
        ))
    }
}

/// The average of scores weighted by how far each sits from neutral, so that "great" or
/// "hate" are not drowned out by the words around them.
pub(crate) fn weighted_mean(scores: impl Iterator<Item = f64>) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for x in scores {
        num += x * x * x;
        den += x * x;
    }
    if den > 0.0 { num / den } else { 0.0 }
}
