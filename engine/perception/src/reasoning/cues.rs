//! What a learner's line gives the template reasoner to talk about: the quantities they named
//! (in words, as a TTS should say them), the operation, the thing they are stuck on or asking
//! about, and a claim of two quantities being equal ("two quarters make a half").

use engine_core::speech::typed_words;

/// The cues of one line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LearnerCues {
    /// Quantities in words ("two quarters", "one half", "seven"), in the order said.
    pub quantities: Vec<String>,
    /// The operation as a noun ("addition", "simplifying").
    pub operation: Option<&'static str>,
    /// What the learner is stuck on or asking about ("the denominator", "photosynthesis").
    pub focus: Option<String>,
    /// Two quantities said to be equal, as a clause ("two quarters is the same as one half").
    pub claim: Option<String>,
}

const SMALL_NUMBERS: [&str; 21] = [
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
    "twenty",
];
/// Denominators in words, singular and plural, from 2.
const PARTS: [(&str, &str); 11] = [
    ("half", "halves"),
    ("third", "thirds"),
    ("quarter", "quarters"),
    ("fifth", "fifths"),
    ("sixth", "sixths"),
    ("seventh", "sevenths"),
    ("eighth", "eighths"),
    ("ninth", "ninths"),
    ("tenth", "tenths"),
    ("eleventh", "elevenths"),
    ("twelfth", "twelfths"),
];
/// Words of an operation and the operation's noun.
const OPERATIONS: [(&str, &str); 22] = [
    ("add", "addition"),
    ("adding", "addition"),
    ("added", "addition"),
    ("plus", "addition"),
    ("sum", "addition"),
    ("subtract", "subtraction"),
    ("subtracting", "subtraction"),
    ("minus", "subtraction"),
    ("multiply", "multiplication"),
    ("multiplying", "multiplication"),
    ("times", "multiplication"),
    ("divide", "division"),
    ("dividing", "division"),
    ("divided", "division"),
    ("remainder", "division"),
    ("simplify", "simplifying"),
    ("simplest", "simplifying"),
    ("flip", "dividing by a fraction"),
    ("bigger", "comparing"),
    ("smaller", "comparing"),
    ("compare", "comparing"),
    ("denominator", "common denominators"),
];
/// Words after which the learner names what they mean.
const FOCUS_MARKERS: [&str; 13] = [
    "on",
    "about",
    "understand",
    "get",
    "explain",
    "with",
    "is",
    "mean",
    "does",
    "simplify",
    "up",
    "do",
    "find",
];
/// Words that start a noun phrase.
const DETERMINERS: [&str; 7] = ["the", "a", "an", "this", "that", "my", "these"];
/// Words a focus never is: feelings, fillers and the little words of a sentence.
const NOT_FOCUS: &[&str] = &[
    "i",
    "it",
    "me",
    "you",
    "we",
    "this",
    "that",
    "is",
    "are",
    "was",
    "be",
    "so",
    "too",
    "very",
    "really",
    "hard",
    "easy",
    "wrong",
    "right",
    "good",
    "bad",
    "stupid",
    "boring",
    "confusing",
    "same",
    "kind",
    "again",
    "still",
    "now",
    "just",
    "not",
    "no",
    "don't",
    "can't",
    "what",
    "how",
    "why",
    "do",
    "does",
    "did",
    "to",
    "of",
    "and",
    "or",
    "but",
    "in",
    "on",
    "at",
    "for",
    "with",
    "one",
    "ones",
    "thing",
    "it's",
    "i'm",
    "all",
    "more",
    "some",
    "any",
    "make",
    "sense",
    "there",
    "when",
    "if",
    "because",
    "after",
    "before",
    "work",
    "works",
    "means",
    "please",
];

/// A number or fraction in words: "2/4" as "two quarters", "1/2" as "one half", "7" as "seven".
pub fn spoken_quantity(token: &str) -> Option<String> {
    let number = |s: &str| -> Option<usize> { s.parse().ok() };
    let words = |n: usize| {
        SMALL_NUMBERS
            .get(n)
            .map_or(n.to_string(), |w| w.to_string())
    };
    if let Some((top, bottom)) = token.split_once('/') {
        let (n, d) = (number(top)?, number(bottom)?);
        let (one, many) = PARTS.get(d.checked_sub(2)?)?;
        return Some(format!("{} {}", words(n), if n == 1 { one } else { many }));
    }
    number(token).map(words)
}

/// Quantities said in words: a number word (or "a") before a part ("two quarters", "a half").
fn worded_quantity(words: &[String], i: usize) -> Option<(String, usize)> {
    let count = words.get(i)?;
    let part = words.get(i + 1)?;
    let count = if count == "a" {
        "one"
    } else {
        SMALL_NUMBERS.iter().find(|w| **w == count)?
    };
    PARTS
        .iter()
        .any(|(one, many)| part == one || part == many)
        .then(|| (format!("{count} {part}"), 2))
}

/// The quantities of a line with the word index each starts at.
fn quantities(words: &[String]) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    let mut i = 0;
    while i < words.len() {
        if let Some((q, len)) = worded_quantity(words, i) {
            found.push((i, q));
            i += len;
            continue;
        }
        if let Some(q) = spoken_quantity(&words[i]) {
            found.push((i, q));
        }
        i += 1;
    }
    found
}

/// A number, a fraction or a word of one ("seven", "halves").
fn is_quantity_word(word: &str) -> bool {
    spoken_quantity(word).is_some()
        || SMALL_NUMBERS.contains(&word)
        || PARTS
            .iter()
            .any(|(one, many)| word == *one || word == *many)
}

/// The noun phrase after a marker: an optional determiner and up to three words that could
/// name a thing.
fn focus(words: &[String]) -> Option<String> {
    let phrase_at = |start: usize| -> Option<String> {
        let (det, from) = match words.get(start) {
            Some(w) if DETERMINERS.contains(&w.as_str()) => (Some("the"), start + 1),
            _ => (None, start),
        };
        let nouns: Vec<&str> = words[from.min(words.len())..]
            .iter()
            .take_while(|w| !NOT_FOCUS.contains(&w.as_str()) && !is_quantity_word(w))
            .take(3)
            .map(String::as_str)
            .collect();
        if nouns.is_empty() || nouns.iter().all(|w| w.len() < 4) {
            return None;
        }
        let phrase = nouns.join(" ");
        Some(match det {
            Some(d) => format!("{d} {phrase}"),
            None => phrase,
        })
    };
    words
        .iter()
        .enumerate()
        .filter(|(_, w)| FOCUS_MARKERS.contains(&w.as_str()))
        .find_map(|(i, _)| phrase_at(i + 1))
        .or_else(|| {
            words
                .iter()
                .enumerate()
                .filter(|(_, w)| DETERMINERS.contains(&w.as_str()))
                .find_map(|(i, _)| phrase_at(i))
        })
}

/// Reads the cues of a learner's line.
pub fn learner_cues(text: &str) -> LearnerCues {
    let words = typed_words(&text.to_lowercase());
    let found = quantities(&words);
    let equal_words = ["equals", "is", "make", "makes", "same", "="];
    let claim = found.windows(2).find_map(|pair| {
        let between = &words[pair[0].0 + 1..pair[1].0];
        between
            .iter()
            .any(|w| equal_words.contains(&w.as_str()))
            .then(|| format!("{} is the same as {}", pair[0].1, pair[1].1))
    });
    LearnerCues {
        quantities: found.into_iter().map(|(_, q)| q).collect(),
        operation: words
            .iter()
            .find_map(|w| OPERATIONS.iter().find(|(k, _)| k == w).map(|(_, n)| *n)),
        focus: focus(&words),
        claim,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fractions_and_numbers_are_said_in_words() {
        assert_eq!(spoken_quantity("2/4").as_deref(), Some("two quarters"));
        assert_eq!(spoken_quantity("1/2").as_deref(), Some("one half"));
        assert_eq!(spoken_quantity("5/8").as_deref(), Some("five eighths"));
        assert_eq!(spoken_quantity("7").as_deref(), Some("seven"));
        assert_eq!(spoken_quantity("42").as_deref(), Some("42"));
        assert_eq!(spoken_quantity("3/1"), None);
        assert_eq!(spoken_quantity("x/4"), None);
    }

    #[test]
    fn a_line_gives_its_quantities_claim_operation_and_focus() {
        let c = learner_cues("two quarters make a half!");
        assert_eq!(c.quantities, vec!["two quarters", "one half"]);
        assert_eq!(
            c.claim.as_deref(),
            Some("two quarters is the same as one half")
        );
        let c = learner_cues("I'm confused about the denominator when I add 1/3 and 1/4");
        assert_eq!(c.focus.as_deref(), Some("the denominator"));
        assert_eq!(c.operation, Some("common denominators"));
        assert_eq!(c.quantities, vec!["one third", "one quarter"]);
        assert_eq!(c.claim, None);
        let c = learner_cues("how does photosynthesis work?");
        assert_eq!(c.focus.as_deref(), Some("photosynthesis"));
        let c = learner_cues("I'm stuck on the second step.");
        assert_eq!(c.focus.as_deref(), Some("the second step"));
        assert_eq!(learner_cues("this is so boring"), LearnerCues::default());
    }
}
