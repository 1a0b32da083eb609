//! Learners' typing: letters held down ("soooo", "boored") and words one keystroke off
//! ("undrstand", "imposible"), mapped back to a word the estimator knows. The edits a typo
//! takes are the ones hands make: a letter left out, doubled in or two swapped, and one vowel
//! for another in a long word ("denominater"). A consonant for another is left alone: it turns
//! real words the vocabulary lacks into others ("raining" into "gaining").

/// The known word a typed one stands for, if it is unknown itself: first with runs of a
/// repeated letter squeezed, then any word one typing edit away. `rank` says whether a word is known and how much to prefer it (lower is
/// better); ties go to the alphabetically first.
pub(crate) fn correct(word: &str, rank: &dyn Fn(&str) -> Option<usize>) -> Option<String> {
    if rank(word).is_some() || !word.chars().all(|c| c.is_ascii_lowercase()) {
        return None;
    }
    for squeezed in [squeeze(word, 2), squeeze(word, 1)] {
        if squeezed != word && rank(&squeezed).is_some() {
            return Some(squeezed);
        }
    }
    if word.len() < 4 || inflects_known(word, rank) {
        return None;
    }
    let mut best: Option<(usize, String)> = None;
    for candidate in one_edit_away(word) {
        if let Some(r) = rank(&candidate) {
            let better = match &best {
                None => true,
                Some((b, w)) => r < *b || (r == *b && candidate < *w),
            };
            if better {
                best = Some((r, candidate));
            }
        }
    }
    best.map(|(_, w)| w)
}

/// Whether a word is a regular inflection of a known one ("raining" of "rain", "making" of
/// "make", "stopped" of "stop"): a real word the vocabulary lacks, not a typo, so that it is
/// not read as a known word one edit away ("raining" as "ruining").
fn inflects_known(word: &str, rank: &dyn Fn(&str) -> Option<usize>) -> bool {
    ["ing", "ed", "es", "s", "er", "ly"].iter().any(|suffix| {
        let Some(stem) = word.strip_suffix(suffix).filter(|s| s.len() >= 3) else {
            return false;
        };
        let mut doubled = stem.chars().rev();
        let undoubled = match (doubled.next(), doubled.next()) {
            (Some(a), Some(b)) if a == b && !is_vowel(a) => Some(&stem[..stem.len() - 1]),
            _ => None,
        };
        rank(stem).is_some()
            || rank(&format!("{stem}e")).is_some()
            || undoubled.is_some_and(|u| rank(u).is_some())
    })
}

/// True when a letter is held down three times or more ("sooo"), a sign of stress.
pub(crate) fn is_elongated(word: &str) -> bool {
    let chars: Vec<char> = word.chars().collect();
    chars
        .windows(3)
        .any(|w| w[0].is_alphabetic() && w[0] == w[1] && w[1] == w[2])
}

/// Runs of one letter cut to at most `longest`.
fn squeeze(word: &str, longest: usize) -> String {
    let mut out = String::new();
    let mut run = 0;
    let mut last = None;
    for c in word.chars() {
        run = if Some(c) == last { run + 1 } else { 1 };
        last = Some(c);
        if run <= longest {
            out.push(c);
        }
    }
    out
}

/// Shortest word in which one vowel may stand for another.
const VOWEL_SWAP_MIN_LEN: usize = 6;

fn is_vowel(c: char) -> bool {
    matches!(c, 'a' | 'e' | 'i' | 'o' | 'u')
}

/// Every string one deletion, swap, insertion of a lower-case letter, or (in a long word) one
/// vowel for another away.
fn one_edit_away(word: &str) -> Vec<String> {
    let chars: Vec<char> = word.chars().collect();
    let n = chars.len();
    let with = |f: &dyn Fn(&mut Vec<char>)| {
        let mut c = chars.clone();
        f(&mut c);
        c.into_iter().collect::<String>()
    };
    let mut out = Vec::new();
    for i in 0..n {
        out.push(with(&|c| {
            c.remove(i);
        }));
        if i + 1 < n {
            out.push(with(&|c| c.swap(i, i + 1)));
        }
        if n >= VOWEL_SWAP_MIN_LEN && is_vowel(chars[i]) {
            for vowel in ['a', 'e', 'i', 'o', 'u'] {
                out.push(with(&|c| c[i] = vowel));
            }
        }
    }
    for i in 0..=n {
        for letter in 'a'..='z' {
            out.push(with(&|c| c.insert(i, letter)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rank(word: &str) -> Option<usize> {
        [
            "so",
            "bored",
            "yes",
            "understand",
            "wrong",
            "long",
            "impossible",
            "denominator",
            "flop",
            "gaining",
            "rain",
            "ruining",
            "make",
            "stop",
            "stoped",
        ]
        .iter()
        .position(|w| *w == word)
    }

    #[test]
    fn held_letters_and_one_keystroke_typos_find_their_word() {
        assert_eq!(correct("soooo", &rank).as_deref(), Some("so"));
        assert_eq!(correct("boored", &rank).as_deref(), Some("bored"));
        assert_eq!(correct("yesss", &rank).as_deref(), Some("yes"));
        assert_eq!(correct("undrstand", &rank).as_deref(), Some("understand"));
        assert_eq!(correct("imposible", &rank).as_deref(), Some("impossible"));
        assert_eq!(
            correct("rong", &rank).as_deref(),
            Some("wrong"),
            "the better-ranked of two words one edit away"
        );
    }

    #[test]
    fn known_short_and_far_words_are_left_alone() {
        assert_eq!(correct("wrong", &rank), None);
        assert_eq!(correct("xyz", &rank), None);
        assert_eq!(correct("fracshun", &rank), None);
        assert_eq!(correct("3/4", &rank), None);
        assert_eq!(
            correct("denominater", &rank).as_deref(),
            Some("denominator")
        );
        assert_eq!(correct("flip", &rank), None, "a vowel swap in a short word");
        assert_eq!(
            correct("raining", &rank),
            None,
            "an inflection of a known word"
        );
        assert_eq!(correct("makeing", &rank), None, "make + ing");
        assert_eq!(
            correct("stopping", &rank),
            None,
            "stop, its consonant doubled, + ing"
        );
        assert_eq!(
            correct("stoped", &rank),
            None,
            "a known word is never corrected"
        );
    }

    #[test]
    fn three_repeated_letters_are_elongation_two_are_not() {
        assert!(is_elongated("sooo"));
        assert!(!is_elongated("too"));
        assert!(!is_elongated("111"));
    }
}
