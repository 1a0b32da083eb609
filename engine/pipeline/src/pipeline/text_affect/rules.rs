//! The sentence rules of VADER (Hutto and Gilbert, 2014) over words whose valence is already
//! known: degree adverbs that raise or damp the word after them, capitals that stress it, a
//! negation within the three words before it, a contrastive "but", and the exclamation and
//! question marks. The constants are VADER's published ones; the implementation is ours.

/// Rise of a word's intensity after a booster ("really", "so").
pub(crate) const BOOST: f64 = 0.293;
/// Rise of a word's intensity written in capitals among words that are not.
pub(crate) const CAPS_BOOST: f64 = 0.733;
/// Factor of a negated word's valence.
pub(crate) const NEGATION_SCALE: f64 = -0.74;
/// Intensity added per exclamation mark (at most four count).
const EXCLAMATION_BOOST: f64 = 0.292;
/// Intensity added per question mark when there are two or three.
const QUESTION_BOOST: f64 = 0.18;
/// Intensity added for four question marks or more.
const MANY_QUESTIONS_BOOST: f64 = 0.96;
/// The constant of the sum's normalisation into (-1, 1).
const NORMALISATION: f64 = 15.0;
/// Weights of the words before and after a contrastive "but".
const BEFORE_BUT: f64 = 0.5;
const AFTER_BUT: f64 = 1.5;

/// Degree adverbs that raise the next words' intensity.
const BOOSTERS: [&str; 40] = [
    "absolutely",
    "amazingly",
    "awfully",
    "completely",
    "considerably",
    "deeply",
    "enormously",
    "entirely",
    "especially",
    "exceptionally",
    "extremely",
    "fully",
    "greatly",
    "highly",
    "hugely",
    "incredibly",
    "intensely",
    "majorly",
    "more",
    "most",
    "particularly",
    "purely",
    "quite",
    "really",
    "remarkably",
    "so",
    "such",
    "substantially",
    "super",
    "thoroughly",
    "too",
    "totally",
    "tremendously",
    "truly",
    "unbelievably",
    "unusually",
    "utterly",
    "very",
    "way",
    "literally",
];
/// Degree adverbs that damp the next words' intensity.
const DAMPENERS: [&str; 16] = [
    "almost",
    "barely",
    "hardly",
    "kinda",
    "less",
    "little",
    "marginally",
    "occasionally",
    "partly",
    "scarcely",
    "slightly",
    "somewhat",
    "sorta",
    "bit",
    "fairly",
    "pretty",
];
/// Words that negate what follows them.
const NEGATIONS: [&str; 30] = [
    "not", "never", "none", "nope", "nor", "nothing", "nowhere", "neither", "without", "cannot",
    "cant", "dont", "doesnt", "didnt", "isnt", "wasnt", "arent", "werent", "wont", "wouldnt",
    "couldnt", "shouldnt", "havent", "hasnt", "hadnt", "aint", "rarely", "seldom", "despite",
    "nobody",
];

/// One word of a sentence, as the rules see it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Token {
    /// Lower case, apostrophes straightened, spelling resolved.
    pub key: String,
    /// Written in capitals (two letters or more).
    pub caps: bool,
}

/// The sentence's score from its words' valences (on the lexicon's -4..4 scale).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Scored {
    /// Each word's valence after the rules, zero for words without one.
    pub valences: Vec<f64>,
    /// The sum of those and the punctuation's emphasis.
    pub sum: f64,
    /// `sum` normalised into (-1, 1): VADER's compound score.
    pub compound: f64,
    /// Boosters and capitals that stressed a valenced word.
    pub emphasis: usize,
}

/// True for a word that negates what follows.
pub(crate) fn is_negation(key: &str) -> bool {
    NEGATIONS.contains(&key) || key.ends_with("n't")
}

/// The booster's signed step, if the word is a degree adverb.
pub(crate) fn booster(key: &str) -> Option<f64> {
    if BOOSTERS.contains(&key) {
        Some(BOOST)
    } else if DAMPENERS.contains(&key) {
        Some(-BOOST)
    } else {
        None
    }
}

/// Exclamation marks in a text, at most four counted.
pub(crate) fn exclamations(text: &str) -> usize {
    text.matches('!').count().min(4)
}

/// The punctuation's emphasis, added in the direction of the sum.
fn punctuation_emphasis(text: &str) -> f64 {
    let questions = text.matches('?').count();
    let question = match questions {
        0 | 1 => 0.0,
        2 | 3 => questions as f64 * QUESTION_BOOST,
        _ => MANY_QUESTIONS_BOOST,
    };
    exclamations(text) as f64 * EXCLAMATION_BOOST + question
}

/// Applies the rules to words (a negation reaches three words ahead; "no" only the next) whose own valences are `base` (zero: none) and normalises.
pub(crate) fn score(tokens: &[Token], base: &[f64], text: &str) -> Scored {
    let some_caps = tokens.iter().any(|t| t.caps) && !tokens.iter().all(|t| t.caps);
    let mut emphasis = 0;
    let mut valences: Vec<f64> = (0..tokens.len())
        .map(|i| {
            let mut v = base[i];
            if v == 0.0 {
                return 0.0;
            }
            let sign = v.signum();
            if some_caps && tokens[i].caps {
                v += sign * CAPS_BOOST;
                emphasis += 1;
            }
            let mut negated = false;
            for (distance, scale) in [(1usize, 1.0), (2, 0.95), (3, 0.9)] {
                let Some(before) = i.checked_sub(distance).map(|j| &tokens[j]) else {
                    break;
                };
                if base[i - distance] == 0.0
                    && let Some(step) = booster(&before.key)
                {
                    let caps = if some_caps && before.caps {
                        CAPS_BOOST
                    } else {
                        0.0
                    };
                    v += sign * (step + caps) * scale;
                    emphasis += usize::from(step > 0.0);
                }
                negated |= is_negation(&before.key) || (distance == 1 && before.key == "no");
            }
            if negated { v * NEGATION_SCALE } else { v }
        })
        .collect();
    if let Some(but) = tokens.iter().rposition(|t| t.key == "but") {
        for (i, v) in valences.iter_mut().enumerate() {
            *v *= if i < but { BEFORE_BUT } else { AFTER_BUT };
        }
    }
    let words: f64 = valences.iter().sum();
    let sum = if words == 0.0 {
        0.0
    } else {
        words + words.signum() * punctuation_emphasis(text)
    };
    Scored {
        valences,
        sum,
        compound: sum / (sum * sum + NORMALISATION).sqrt(),
        emphasis,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tokens(words: &[&str]) -> Vec<Token> {
        words
            .iter()
            .map(|w| Token {
                key: w.to_lowercase(),
                caps: w.len() > 1 && w.chars().all(|c| c.is_uppercase()),
            })
            .collect()
    }

    #[test]
    fn a_negation_within_three_words_flips_and_shrinks_a_valence() {
        let t = tokens(&["not", "very", "good"]);
        let s = score(&t, &[0.0, 0.0, 1.9], "not very good");
        let expected = (1.9 + BOOST) * NEGATION_SCALE;
        assert!((s.valences[2] - expected).abs() < 1e-12, "{s:?}");
        let far = tokens(&["not", "a", "b", "c", "good"]);
        let s = score(&far, &[0.0, 0.0, 0.0, 0.0, 1.9], "");
        assert_eq!(s.valences[4], 1.9, "four words away is out of reach");
    }

    #[test]
    fn boosters_capitals_and_exclamations_raise_intensity_in_the_words_direction() {
        let plain = score(&tokens(&["bad"]), &[-2.5], "bad");
        let boosted = score(&tokens(&["really", "bad"]), &[0.0, -2.5], "really bad");
        let shouted = score(&tokens(&["this", "is", "BAD"]), &[0.0, 0.0, -2.5], "");
        let exclaimed = score(&tokens(&["bad"]), &[-2.5], "bad!!");
        assert!(boosted.compound < plain.compound);
        assert!(shouted.valences[2] < -2.5 - 0.7);
        assert!(exclaimed.compound < plain.compound);
        assert!((-1.0..0.0).contains(&exclaimed.compound));
    }

    #[test]
    fn the_words_after_but_weigh_three_times_those_before() {
        let t = tokens(&["good", "but", "hard"]);
        let s = score(&t, &[2.0, 0.0, -1.0], "good but hard");
        assert_eq!(s.valences, vec![1.0, 0.0, -1.5]);
        assert!(s.compound < 0.0);
    }
}
