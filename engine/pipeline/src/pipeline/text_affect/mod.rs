//! Valence and arousal of a learner's sentence from its words alone, for when no audio or face
//! features (and no trained estimator) are at hand: the embedded default of the pipeline, which
//! the demo, the studio's "learner says" box, `play --tutor` and the lessons read.
//!
//! Valence is VADER's (Hutto and Gilbert, 2014): the lexicon's rating of each word, with the
//! lesson phrases it lacks ("give up", "got it"), degree adverbs, capitals, negation, a
//! contrastive "but" and the punctuation, normalised into (-1, 1). Words the lexicon lacks read
//! their SemAxis valence from the word vectors, shrunk. Typos and held letters are mapped back
//! to known words first. Arousal, which VADER does not rate, is a logistic of the words'
//! SemAxis arousal, the strength of the feeling, exclamation and question marks, stress
//! (capitals, held letters, boosters) and interjections. Confidence falls with hedges ("um",
//! "I don't know", "maybe") and with words nobody knows: the policy's `unclear` rule then
//! fires, as it would on a low gate confidence. The weights are [`TextAffectSettings`], tuned
//! on the dev half of `assets/affect/learner_lines.tsv` (`rgvlmd affect eval --text-lines`).

mod baseline;
mod lexicon;
mod rules;
mod semaxis;
mod spelling;

pub use lexicon::LexiconError;
pub use semaxis::MissingSeeds;

use engine_core::speech::{WordVectors, typed_words};
use engine_perception::affect::{AffectError, AffectEstimator, AffectInput, AffectSample};
use lexicon::Lexicon;
use rules::Token;
use semaxis::Axes;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Words that carry no affect of their own.
const FUNCTION_WORDS: [&str; 61] = [
    "a", "an", "the", "is", "it", "to", "of", "and", "or", "in", "on", "at", "we", "you", "i",
    "that", "this", "be", "are", "for", "with", "as", "let", "me", "my", "i'm", "it's", "was",
    "do", "does", "did", "have", "has", "had", "what", "how", "why", "when", "where", "which",
    "who", "can", "could", "will", "would", "should", "these", "those", "they", "them", "there",
    "then", "if", "one", "its", "our", "your", "us", "am", "been", "just",
];
/// Hedges and fillers: the learner is unsure.
const HEDGES: [&str; 10] = [
    "um", "uh", "hmm", "erm", "maybe", "guess", "perhaps", "dunno", "unsure", "probably",
];
/// Phrases of uncertainty, over the resolved words.
const UNSURE_PHRASES: [&str; 3] = ["don't know", "not sure", "no idea"];
/// A SemAxis valence (standardised) must reach this to count for a word the lexicon lacks.
const VECTOR_VALENCE_FLOOR: f64 = 1.0;

/// Errors of the text affect.
#[derive(Debug, thiserror::Error)]
pub enum TextAffectError {
    /// The word vectors lack every seed word of an axis.
    #[error(transparent)]
    Seeds(#[from] MissingSeeds),
    /// A lexicon file that does not parse.
    #[error(transparent)]
    Lexicon(#[from] LexiconError),
    /// A settings file that does not parse.
    #[error("{source_name}: {message}")]
    Settings {
        /// The file.
        source_name: String,
        /// What is wrong.
        message: String,
    },
}

/// The weights of the estimate, tuned on the dev half of the labelled learner lines.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TextAffectSettings {
    /// Lexicon-scale valence per standardised SemAxis valence, for words the lexicon lacks
    /// (0: the lexicon and phrases alone).
    pub vector_gain: f64,
    /// Arousal logit of a plain statement.
    pub arousal_bias: f64,
    /// Logit per unit of the words' SemAxis arousal.
    pub arousal_words: f64,
    /// Logit per unit of the strength of the feeling (|valence|).
    pub arousal_intensity: f64,
    /// Logit per exclamation mark (at most four).
    pub arousal_exclamation: f64,
    /// Logit of a question: a learner asking is engaged.
    pub arousal_question: f64,
    /// Logit per stress mark: a word in capitals, a held letter, a booster on a feeling.
    pub arousal_emphasis: f64,
    /// Logit per unit of the interjections' own arousal ("ugh" +1, "meh" -1).
    pub arousal_interjection: f64,
    /// How much the share of hedged words lowers confidence.
    pub hedge_doubt: f64,
}

impl Default for TextAffectSettings {
    /// The weights `rgvlmd affect text-eval --tune` chose on the dev half (see
    /// `assets/affect/report.md`): the lexicon alone for valence; for arousal the strength of
    /// the feeling, the marks and the interjections, without the vectors' arousal or stress.
    fn default() -> Self {
        TextAffectSettings {
            vector_gain: 0.0,
            arousal_bias: -2.0,
            arousal_words: 0.0,
            arousal_intensity: 1.0,
            arousal_exclamation: 1.5,
            arousal_question: 1.0,
            arousal_emphasis: 0.0,
            arousal_interjection: 1.0,
            hedge_doubt: 1.0,
        }
    }
}

impl TextAffectSettings {
    /// Parses a TOML file's text (the fields of this struct, each optional); `source` names
    /// it in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<TextAffectSettings, TextAffectError> {
        toml::from_str(text).map_err(|e| TextAffectError::Settings {
            source_name: source.to_string(),
            message: e.to_string(),
        })
    }

    /// The TOML text of these settings.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

/// Where a word's valence came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum WordSource {
    /// The VADER lexicon.
    Lexicon,
    /// A lesson phrase ("give up"), shown under its first word.
    Phrase,
    /// The word vectors' SemAxis score.
    Vectors,
}

/// One word's contribution, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct WordAffect {
    /// The word, normalised (a phrase: its words joined).
    pub word: String,
    /// Its valence after the sentence's rules (negation, boosters, "but"), on the lexicon's
    /// -4..4 scale; SemAxis z-scores in the baseline.
    pub valence: f64,
    /// Its standardised SemAxis arousal (0 where the vectors do not know it).
    pub arousal: f64,
    /// Where the valence came from.
    pub source: WordSource,
}

/// A sentence's estimate with the words that drove it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextEstimate {
    /// The estimate the policy reads.
    pub sample: AffectSample,
    /// Words that carried valence, with their scores.
    pub words: Vec<WordAffect>,
    /// Content words nobody knows.
    pub unknown: Vec<String>,
    /// Typed words read as others: (as typed, as read).
    pub corrected: Vec<(String, String)>,
    /// Why the confidence is what it is.
    pub confidence_reason: String,
}

/// What a word is to the estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Function,
    Negation,
    Booster,
    Hedge,
    Number,
    Content,
    /// A later word of a phrase, whose valence sits on its first word.
    InPhrase,
}

/// A sentence read once, before any weight applies: the tuner scores one analysis under many
/// settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TextAnalysis {
    text: String,
    tokens: Vec<Token>,
    kinds: Vec<Kind>,
    /// Lexicon or phrase valence of each word.
    lexical: Vec<Option<(f64, WordSource)>>,
    /// SemAxis (valence, arousal) of each content word the vectors know.
    axes: Vec<Option<(f64, f64)>>,
    /// The interjections' own arousal, summed.
    interjection_arousal: f64,
    elongated: usize,
    unsure: usize,
    unknown: Vec<String>,
    corrected: Vec<(String, String)>,
}

/// The text affect model: the lexicon and the two standardised axes over the embedded word
/// vectors. The vectors are shared, so a clone (the pipeline keeps one for its text report and
/// one as its default estimator) costs no copy of them.
#[derive(Debug, Clone)]
pub struct TextAffect {
    vectors: Arc<WordVectors>,
    axes: Arc<Axes>,
    lexicon: Arc<Lexicon>,
    /// The weights in use.
    pub settings: TextAffectSettings,
}

/// A text estimate's sample: a value that is not finite reads as neutral, and one expert has
/// no spread between experts to report.
fn text_sample(valence: f64, arousal: f64, confidence: f64) -> AffectSample {
    AffectSample {
        valence: if valence.is_finite() { valence } else { 0.0 },
        arousal: if arousal.is_finite() { arousal } else { 0.5 },
        confidence,
        disagreement: 0.0,
    }
}

fn is_number(key: &str) -> bool {
    key.chars().any(|c| c.is_ascii_digit())
        && key
            .chars()
            .all(|c| c.is_ascii_digit() || c == '/' || c == '.')
}

impl TextAffect {
    /// The model over the given word vectors and the embedded lexicon; the seed words must be
    /// in the vectors.
    pub fn new(vectors: WordVectors) -> Result<TextAffect, TextAffectError> {
        Ok(TextAffect {
            axes: Arc::new(Axes::new(&vectors)?),
            vectors: Arc::new(vectors),
            lexicon: Arc::new(Lexicon::embedded()),
            settings: TextAffectSettings::default(),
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
        self.score(&self.analyse(text), &self.settings)
    }

    /// The estimator before the lexicon (SemAxis scores alone), kept as the baseline that
    /// `affect eval --text-lines` measures beside this one.
    pub fn baseline_estimate(&self, text: &str) -> TextEstimate {
        baseline::estimate(&self.axes, &self.vectors, text)
    }

    /// How strongly to prefer a known word as a typo's reading (lower first): lexicon and
    /// lesson words, then the vectors' words by frequency.
    fn known_rank(&self, key: &str) -> Option<usize> {
        if self.lexicon.valence(key).is_some() || lexicon::is_lesson_word(key) {
            return Some(0);
        }
        self.vectors.rank(key).map(|r| r + 1)
    }

    fn kind(key: &str) -> Kind {
        if is_number(key) {
            Kind::Number
        } else if rules::is_negation(key) {
            Kind::Negation
        } else if rules::booster(key).is_some() {
            Kind::Booster
        } else if HEDGES.contains(&key) {
            Kind::Hedge
        } else if FUNCTION_WORDS.contains(&key) {
            Kind::Function
        } else {
            Kind::Content
        }
    }

    /// The resolved words of a sentence: chat spellings expanded, typos read as known words.
    fn resolve(&self, text: &str) -> (Vec<Token>, Vec<(String, String)>, usize) {
        let mut tokens: Vec<Token> = Vec::new();
        let mut corrected = Vec::new();
        let mut elongated = 0;
        for typed in typed_words(text) {
            let caps = typed.chars().filter(|c| c.is_alphabetic()).count() > 1
                && typed.chars().all(|c| !c.is_lowercase());
            let key = typed.to_lowercase();
            elongated += usize::from(spelling::is_elongated(&key));
            let read = (Self::kind(&key) == Kind::Content)
                .then(|| spelling::correct(&key, &|w| self.known_rank(w)))
                .flatten();
            let key = match read {
                Some(read) => {
                    corrected.push((key, read.clone()));
                    read
                }
                None => key,
            };
            if let Some(previous) = tokens.last_mut()
                && key == "of"
                && (previous.key == "kind" || previous.key == "sort")
            {
                // "kind of", "sort of": the dampeners "kinda", "sorta", not the word "kind".
                previous.key.push('a');
                continue;
            }
            match lexicon::chat_expansion(&key) {
                Some(words) => tokens.extend(words.split(' ').map(|w| Token {
                    key: w.to_string(),
                    caps,
                })),
                None => tokens.push(Token { key, caps }),
            }
        }
        (tokens, corrected, elongated)
    }

    /// Reads a sentence: its words, what each is, their lexicon and vector scores.
    pub fn analyse(&self, text: &str) -> TextAnalysis {
        let (tokens, corrected, elongated) = self.resolve(text);
        let keys: Vec<&str> = tokens.iter().map(|t| t.key.as_str()).collect();
        let mut kinds: Vec<Kind> = keys.iter().map(|k| Self::kind(k)).collect();
        let mut lexical = vec![None; tokens.len()];
        let mut i = 0;
        while i < keys.len() {
            if let Some((len, valence)) = lexicon::phrase_at(&keys[i..]) {
                lexical[i] = Some((valence, WordSource::Phrase));
                kinds[i] = Kind::Content;
                kinds[i + 1..i + len].fill(Kind::InPhrase);
                i += len;
                continue;
            }
            if matches!(kinds[i], Kind::Content | Kind::Hedge) || keys[i] == "no" {
                lexical[i] = self
                    .lexicon
                    .valence(keys[i])
                    .map(|v| (v, WordSource::Lexicon));
            }
            i += 1;
        }
        // "no" before a feeling negates it ("no good"); alone it is the lexicon's "no".
        for i in 0..keys.len() {
            if keys[i] == "no" && lexical[i].is_some_and(|(_, s)| s == WordSource::Lexicon) {
                kinds[i] = Kind::Negation;
                if (i + 1..(i + 4).min(keys.len())).any(|j| lexical[j].is_some()) {
                    lexical[i] = None;
                }
            }
        }
        let axes = (0..keys.len())
            .map(|i| {
                (kinds[i] == Kind::Content)
                    .then(|| self.axes.score(&self.vectors, keys[i]))
                    .flatten()
            })
            .collect::<Vec<_>>();
        let unknown = (0..keys.len())
            .filter(|&i| kinds[i] == Kind::Content && lexical[i].is_none() && axes[i].is_none())
            .map(|i| keys[i].to_string())
            .collect();
        let joined = keys.join(" ");
        TextAnalysis {
            text: text.to_string(),
            interjection_arousal: keys.iter().filter_map(|k| lexicon::word_arousal(k)).sum(),
            unsure: UNSURE_PHRASES
                .iter()
                .filter(|p| joined.contains(*p))
                .count(),
            tokens,
            kinds,
            lexical,
            axes,
            elongated,
            unknown,
            corrected,
        }
    }

    /// The estimate of an analysed sentence under `settings`.
    pub fn score(&self, a: &TextAnalysis, settings: &TextAffectSettings) -> TextEstimate {
        let base: Vec<f64> = (0..a.tokens.len())
            .map(|i| match (a.lexical[i], a.axes[i]) {
                (Some((v, _)), _) => v,
                (None, Some((z, _))) if z.abs() >= VECTOR_VALENCE_FLOOR => settings.vector_gain * z,
                _ => 0.0,
            })
            .collect();
        let scored = rules::score(&a.tokens, &base, &a.text);
        let valence = scored.compound;
        let words = self.word_report(a, &scored.valences);
        let word_arousal =
            semaxis::weighted_mean(a.axes.iter().flatten().map(|&(_, arousal)| arousal));
        let logit = settings.arousal_bias
            + settings.arousal_words * word_arousal
            + settings.arousal_intensity * valence.abs()
            + settings.arousal_exclamation * rules::exclamations(&a.text) as f64
            + settings.arousal_question * f64::from(u8::from(a.text.contains('?')))
            + settings.arousal_emphasis
                * (scored.emphasis + a.elongated + a.tokens.iter().filter(|t| t.caps).count())
                    as f64
            + settings.arousal_interjection * a.interjection_arousal;
        let arousal = 1.0 / (1.0 + (-logit).exp());
        let (confidence, confidence_reason) = self.confidence(a, valence, settings);
        TextEstimate {
            sample: text_sample(valence, arousal, confidence),
            words,
            unknown: a.unknown.clone(),
            corrected: a.corrected.clone(),
            confidence_reason,
        }
    }

    /// The words that carried valence, phrases under their words joined.
    fn word_report(&self, a: &TextAnalysis, valences: &[f64]) -> Vec<WordAffect> {
        (0..a.tokens.len())
            .filter(|&i| valences[i] != 0.0)
            .map(|i| {
                let phrase_len = 1 + a.kinds[i + 1..]
                    .iter()
                    .take_while(|k| **k == Kind::InPhrase)
                    .count();
                let word = a.tokens[i..i + phrase_len]
                    .iter()
                    .map(|t| t.key.as_str())
                    .collect::<Vec<_>>()
                    .join(" ");
                WordAffect {
                    word,
                    valence: valences[i],
                    arousal: a.axes[i].map_or(0.0, |(_, arousal)| arousal),
                    source: a.lexical[i].map_or(WordSource::Vectors, |(_, s)| s),
                }
            })
            .collect()
    }

    /// Confidence: the share of content words known, lowered by the share of hedged words
    /// unless the feeling is strong; and why.
    fn confidence(
        &self,
        a: &TextAnalysis,
        valence: f64,
        settings: &TextAffectSettings,
    ) -> (f64, String) {
        let count = |k: Kind| a.kinds.iter().filter(|x| **x == k).count();
        let content = count(Kind::Content) + count(Kind::Number);
        let hedges = count(Kind::Hedge);
        let known = content - a.unknown.len();
        if a.tokens.is_empty() || (content > 0 && known == 0 && hedges + a.unsure == 0) {
            return (0.0, "no word the estimator reads".to_string());
        }
        let coverage = if content == 0 {
            1.0
        } else {
            known as f64 / content as f64
        };
        let share = (hedges + 2 * a.unsure) as f64 / (content + hedges).max(1) as f64;
        let doubt = (settings.hedge_doubt * share * (1.0 - valence.abs())).min(1.0);
        let confidence = (coverage * (1.0 - doubt)).clamp(0.0, 1.0);
        let mut reason = format!("{known} of {content} content words known");
        if hedges + a.unsure > 0 {
            reason += &format!(", {} hedge(s)", hedges + a.unsure);
        }
        if !a.corrected.is_empty() {
            let read: Vec<String> = a
                .corrected
                .iter()
                .map(|(typed, read)| format!("{typed} as {read}"))
                .collect();
            reason += &format!(", read {}", read.join(", "));
        }
        (confidence, reason)
    }
}

/// The text estimate reads the text only; per-modality features are for the trained estimator
/// and are ignored here. It never fails.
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
    use engine_core::acts::TeachingAct;
    use engine_perception::policy::{Policy, Thresholds};

    fn model() -> TextAffect {
        TextAffect::embedded()
    }

    fn act(text: &str) -> TeachingAct {
        let sample = model().estimate(text).sample;
        Policy::new(Thresholds::default()).step(sample).act
    }

    #[test]
    fn the_lines_issue_51_found_misread_are_read_as_a_teacher_would() {
        let m = model();
        assert_ne!(act("I give up, this makes no sense"), TeachingAct::Praise);
        assert!(m.estimate("I give up, this makes no sense").sample.valence < -0.3);
        let boring = m.estimate("this is so boring").sample;
        assert!(
            boring.valence < -0.05 && boring.confidence >= 0.5,
            "{boring:?}"
        );
        assert!(m.estimate("ugh, again?").sample.valence < -0.05);
        let proud = m.estimate("yes! I got it right!").sample;
        assert!(proud.valence > 0.3, "{proud:?}");
        assert_eq!(act("yes! I got it right!"), TeachingAct::Praise);
        assert_ne!(
            act("I think I finally get it, but that last fraction question was really hard."),
            TeachingAct::Praise
        );
    }

    #[test]
    fn being_stuck_reluctance_and_a_bare_ok_are_read_as_a_teacher_would() {
        let m = model();
        let v = |t: &str| m.estimate(t).sample.valence;
        assert!(v("I know the rule but I can't use it") < -0.05);
        assert!(v("i cant do the second step") < -0.05);
        assert!(v("do we have to do this again?") < -0.05);
        assert!(v("that was simple") > 0.05);
        assert!(v("ok").abs() <= 0.05, "a bare ok acknowledges");
        assert!(v("ok, I get it now") > 0.05);
        assert!(
            v("I'm so sleepy today") < -0.05,
            "sleepy is not read as sleep"
        );
        assert!(v("I added the tops and kept the bottom").abs() <= 0.05);
        assert!(v("I like fractions but these ones are hard") < -0.05);
        assert!(
            v("I guess so, not sure").abs() <= 0.05,
            "a hedge is no feeling"
        );
        assert!(v("bring it on!") > 0.05);
    }

    #[test]
    fn negation_contrast_and_marks_change_the_reading() {
        let m = model();
        let v = |t: &str| m.estimate(t).sample.valence;
        assert!(v("this is good") > 0.05 && v("this is not good") < -0.05);
        assert!(v("not bad") > 0.0, "a negated complaint is mild praise");
        assert!(
            v("I liked it but it was awful") < 0.0,
            "the clause after but weighs more"
        );
        assert!(v("this is bad!!") < v("this is bad"));
        let a = |t: &str| m.estimate(t).sample.arousal;
        assert!(a("I hate this!") > a("I hate this"));
        assert!(a("meh, whatever") < a("the answer is seven"));
        assert!(a("ugh this is so annoying!") > Thresholds::default().high_arousal);
    }

    #[test]
    fn typos_and_held_letters_are_read_as_their_words() {
        let e = model().estimate("yesss i got it rite!!");
        assert!(e.sample.valence > 0.3, "{e:?}");
        let e = model().estimate("this is imposible");
        assert!(
            e.corrected
                .contains(&("imposible".to_string(), "impossible".to_string())),
            "{e:?}"
        );
    }

    #[test]
    fn hedges_and_empty_text_lower_confidence() {
        let m = model();
        assert!(m.estimate("um I don't know").sample.confidence < 0.5);
        assert!(m.estimate("maybe?").sample.confidence < 0.5);
        let empty = m.estimate("");
        assert_eq!(empty.sample.confidence, 0.0);
        assert_eq!(empty.sample.valence, 0.0);
        assert!(m.estimate("zzqx wqq").sample.confidence < 0.5);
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
        for text in [
            "!!!!!!",
            "zzqx wqq",
            "good good good good good",
            "HATE!!!",
            "no no no no",
            "kind of",
            "of",
            "'/'",
        ] {
            for s in [m.estimate(text).sample, m.baseline_estimate(text).sample] {
                assert!((-1.0..=1.0).contains(&s.valence), "{text}: {s:?}");
                assert!((0.0..=1.0).contains(&s.arousal), "{text}: {s:?}");
                assert!((0.0..=1.0).contains(&s.confidence), "{text}: {s:?}");
            }
        }
    }

    #[test]
    fn settings_read_from_toml_and_refuse_unknown_fields() {
        let s = TextAffectSettings::from_toml("vector_gain = 0.5\n", "mine.toml").unwrap();
        assert_eq!(s.vector_gain, 0.5);
        assert_eq!(s.arousal_bias, TextAffectSettings::default().arousal_bias);
        let e = TextAffectSettings::from_toml("gain = 1\n", "mine.toml").unwrap_err();
        assert!(e.to_string().starts_with("mine.toml: "), "{e}");
        let back = TextAffectSettings::from_toml(&s.to_toml(), "again").unwrap();
        assert_eq!(back, s);
    }
}
