//! What the text affect knows of single words and short phrases: the VADER lexicon (Hutto and
//! Gilbert, 2014; MIT licence, `assets/affect/`), 7,500 English words, emoticons and slang with
//! the mean valence of ten raters on a -4..4 scale; the phrases of a lesson that lexicon lacks
//! ("give up", "got it", "makes sense"); interjections with their arousal; and the chat
//! spellings learners type.

use std::collections::HashMap;

/// The VADER lexicon as shipped by its authors: a word, its mean rating, their spread and the
/// ten ratings, tab-separated.
const VADER_LEXICON: &str = include_str!("../../../../../assets/affect/vader_lexicon.txt");

/// Words and phrases of a lesson with their valence on the lexicon's scale, written for this
/// project: phrases carry their meaning only together; some words mean more or other in a
/// lesson than the lexicon gives them ("understand", "right" as in correct, "simple" as in
/// easy, "hard" as in difficult, "tops" and "bottom" as a fraction's parts, a hedged "not
/// sure" as no feeling); some the lexicon lacks ("sleepy", "tedious"); and an "ok" or a
/// "please" in a lesson acknowledges rather than approves: alone each stays under the neutral
/// band (+-0.05 compound). They take precedence over the lexicon.
const PHRASES: [(&[&str], f64); 46] = [
    (&["ok"], 0.15),
    (&["okay"], 0.15),
    (&["please"], 0.1),
    (&["understand"], 1.2),
    (&["simple"], 1.0),
    (&["hard"], -1.0),
    (&["sleepy"], -1.0),
    (&["tedious"], -1.5),
    (&["number"], 0.0),
    (&["numbers"], 0.0),
    (&["top"], 0.0),
    (&["tops"], 0.0),
    (&["bottom"], 0.0),
    (&["not", "sure"], 0.0),
    (&["doesn't", "match"], -1.2),
    (&["don't", "match"], -1.2),
    (&["doesn't", "add", "up"], -1.2),
    (&["bring", "it", "on"], 1.8),
    (&["bring", "on"], 1.5),
    (&["next", "level"], 1.0),
    (&["do", "we", "have", "to"], -1.2),
    (&["do", "i", "have", "to"], -1.2),
    (&["more", "of", "these"], -0.6),
    (&["right"], 1.4),
    (&["give", "up"], -2.0),
    (&["no", "sense"], -1.8),
    (&["no", "idea"], -1.2),
    (&["make", "sense"], 1.5),
    (&["makes", "sense"], 1.5),
    (&["got", "it"], 1.8),
    (&["get", "it"], 1.4),
    (&["figured", "it", "out"], 2.0),
    (&["see", "it", "now"], 1.6),
    (&["understand", "it", "now"], 1.8),
    (&["got", "it", "wrong"], -1.8),
    (&["get", "it", "wrong"], -1.6),
    (&["too", "hard"], -1.8),
    (&["too", "fast"], -1.5),
    (&["too", "easy"], 1.0),
    (&["went", "wrong"], -1.5),
    (&["doesn't", "work"], -1.5),
    (&["it", "worked"], 1.8),
    (&["thank", "goodness"], 2.0),
    (&["freaking", "out"], -2.2),
    (&["mixing", "up"], -1.2),
    (&["oh", "good"], 1.9),
];

/// "can't", "cannot" and "couldn't" before one of these verbs say the learner is stuck ("I
/// can't do the second step"), which negation alone cannot read: the verbs carry no feeling.
const INABILITY: ([&str; 3], [&str; 10], f64) = (
    ["can't", "cannot", "couldn't"],
    [
        "do", "use", "solve", "figure", "remember", "work", "find", "finish", "follow", "see",
    ],
    -1.5,
);

/// Interjections and words of arousal the word vectors read poorly: +1 raises, -1 lowers.
const AROUSAL_WORDS: [(&str, f64); 25] = [
    ("ugh", 1.0),
    ("argh", 1.0),
    ("yay", 1.0),
    ("wow", 1.0),
    ("woohoo", 1.0),
    ("hooray", 1.0),
    ("omg", 1.0),
    ("yes", 0.5),
    ("awesome", 0.5),
    ("panicking", 1.0),
    ("stressed", 1.0),
    ("mad", 1.0),
    ("angry", 1.0),
    ("furious", 1.0),
    ("hate", 0.5),
    ("meh", -1.0),
    ("whatever", -1.0),
    ("bored", -1.0),
    ("boring", -1.0),
    ("tired", -1.0),
    ("sleepy", -1.0),
    ("dull", -1.0),
    ("tedious", -1.0),
    ("phew", -0.5),
    ("relief", -0.5),
];

/// Chat spellings and the words they stand for.
const CHAT: [(&str, &str); 15] = [
    ("idk", "i don't know"),
    ("dunno", "don't know"),
    ("im", "i'm"),
    ("dont", "don't"),
    ("cant", "can't"),
    ("wont", "won't"),
    ("doesnt", "doesn't"),
    ("didnt", "didn't"),
    ("thx", "thanks"),
    ("ty", "thank you"),
    ("u", "you"),
    ("ur", "your"),
    ("wat", "what"),
    ("rite", "right"),
    ("pls", "please"),
];

/// The word lexicon and the phrase tables.
#[derive(Debug, Clone)]
pub(crate) struct Lexicon {
    valence: HashMap<String, f64>,
}

/// A lexicon line that does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}: line {line}: {message}")]
pub struct LexiconError {
    source_name: String,
    line: usize,
    message: String,
}

impl Lexicon {
    /// Reads VADER's format: a token, a tab, its mean valence; further columns ignored.
    pub(crate) fn parse(text: &str, source: &str) -> Result<Lexicon, LexiconError> {
        let mut valence = HashMap::new();
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let bad = |message: String| LexiconError {
                source_name: source.to_string(),
                line: i + 1,
                message,
            };
            let mut fields = line.split('\t');
            let word = fields.next().unwrap_or_default();
            let mean = fields
                .next()
                .ok_or_else(|| bad(format!("expected `word<TAB>mean`, found {line:?}")))?;
            let mean: f64 = mean
                .trim()
                .parse()
                .map_err(|_| bad(format!("the mean valence must be a number, found {mean:?}")))?;
            if !(-4.0..=4.0).contains(&mean) {
                return Err(bad(format!(
                    "the mean valence must be in [-4, 4], found {mean}"
                )));
            }
            valence.insert(word.to_string(), mean);
        }
        Ok(Lexicon { valence })
    }

    /// The lexicon shipped with the engine.
    pub(crate) fn embedded() -> Lexicon {
        Lexicon::parse(VADER_LEXICON, "assets/affect/vader_lexicon.txt")
            .unwrap_or_else(|e| panic!("the embedded VADER lexicon is broken: {e}"))
    }

    /// A word's (or emoticon's) mean valence.
    pub(crate) fn valence(&self, word: &str) -> Option<f64> {
        self.valence.get(word).copied()
    }
}

/// The longest phrase starting at `keys[0]`, a stated inability included: its length and
/// valence.
pub(crate) fn phrase_at(keys: &[&str]) -> Option<(usize, f64)> {
    let (negators, verbs, valence) = INABILITY;
    let inability = (keys.len() >= 2 && negators.contains(&keys[0]) && verbs.contains(&keys[1]))
        .then_some((2, valence));
    PHRASES
        .iter()
        .filter(|(words, _)| keys.len() >= words.len() && keys[..words.len()] == **words)
        .max_by_key(|(words, _)| words.len())
        .map(|(words, valence)| (words.len(), *valence))
        .or(inability)
}

/// Whether a word is one the lesson tables rate (a one-word phrase or an arousal word), so
/// that the typing reader leaves it as it is.
pub(crate) fn is_lesson_word(key: &str) -> bool {
    PHRASES
        .iter()
        .any(|(words, _)| words.len() == 1 && words[0] == key)
        || word_arousal(key).is_some()
}

/// The arousal a word carries of its own, if it is one of the table's.
pub(crate) fn word_arousal(key: &str) -> Option<f64> {
    AROUSAL_WORDS
        .iter()
        .find(|(w, _)| *w == key)
        .map(|(_, a)| *a)
}

/// The words a chat spelling stands for.
pub(crate) fn chat_expansion(key: &str) -> Option<&'static str> {
    CHAT.iter().find(|(w, _)| *w == key).map(|(_, e)| *e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_lexicon_holds_the_words_learners_use() {
        let l = Lexicon::embedded();
        assert!(l.valence("boring").unwrap() < -1.0);
        assert!(l.valence("yay").unwrap() > 2.0);
        assert!(l.valence("ugh").unwrap() < -1.0);
        assert!(l.valence("meh").unwrap() < 0.0);
        assert!(l.valence(":)").unwrap() > 1.0);
        assert!(l.valence.len() > 7000);
    }

    #[test]
    fn a_bad_line_is_named_with_its_number() {
        let e = Lexicon::parse("good\t1.9\nbad\tvery\n", "mine.txt").unwrap_err();
        assert_eq!(e.line, 2);
        assert!(e.to_string().contains("mine.txt: line 2"), "{e}");
        let e = Lexicon::parse("good\t9\n", "mine.txt").unwrap_err();
        assert!(e.to_string().contains("[-4, 4]"), "{e}");
        assert!(Lexicon::parse("lonely\n", "mine.txt").is_err());
    }

    #[test]
    fn the_longest_phrase_wins() {
        assert_eq!(phrase_at(&["got", "it", "wrong", "again"]), Some((3, -1.8)));
        assert_eq!(phrase_at(&["got", "it"]), Some((2, 1.8)));
        assert_eq!(phrase_at(&["got"]), None);
    }

    #[test]
    fn a_stated_inability_is_a_phrase_and_a_negated_wish_is_not() {
        assert_eq!(phrase_at(&["can't", "do", "it"]), Some((2, -1.5)));
        assert_eq!(phrase_at(&["cannot", "solve"]), Some((2, -1.5)));
        assert_eq!(phrase_at(&["can't", "wait"]), None);
        assert_eq!(
            phrase_at(&["do", "we", "have", "to", "go"]),
            Some((4, -1.2))
        );
    }

    #[test]
    fn lesson_words_are_known_to_the_typing_reader() {
        assert!(is_lesson_word("sleepy") && is_lesson_word("tops") && is_lesson_word("meh"));
        assert!(!is_lesson_word("give") && !is_lesson_word("sleepyy"));
    }
}
