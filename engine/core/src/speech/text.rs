//! Frame-aligned text features (paper 3.4.2): per motion frame, the vector of the word being
//! spoken plus a no-word flag. Vectors come from word2vec / fastText `.vec` text files; the
//! embedded default is a 10,070-word subset of GloVe 6B 50-d (assets/vectors), and a 300-d
//! fastText file gives the paper's 301 dimensions.
//!
//! A word missing from the vocabulary still counts as speech (flag 0) with a zero vector, and
//! is listed in `TextFeatures::missing` so callers can report it.

use super::{SpeechError, Word, align::word_per_frame};
use std::collections::HashMap;
use std::path::Path;

/// The embedded GloVe 6B 50-d subset.
pub const EMBEDDED_VECTORS: &str =
    include_str!("../../../../assets/vectors/glove-6b-50d-subset.vec");

/// A vocabulary of word vectors.
#[derive(Debug, Clone, PartialEq)]
pub struct WordVectors {
    /// Vector size.
    pub dim: usize,
    index: HashMap<String, usize>,
    data: Vec<f32>,
}

/// The words of a typed line as typed: split at spaces and punctuation, with apostrophes
/// inside a word (curly or straight) and the slash of a fraction ("3/4") kept, and the case
/// kept. The text affect and the template reasoner read a learner's line through it.
pub fn typed_words(text: &str) -> Vec<String> {
    text.replace(['\u{2019}', '`'], "'")
        .split(|c: char| !(c.is_alphanumeric() || c == '\'' || c == '/'))
        .map(|w| w.trim_matches(['\'', '/']).to_string())
        .filter(|w| !w.is_empty())
        .collect()
}

/// The lookup key of a word: lower case, surrounding punctuation removed.
pub fn vocabulary_key(word: &str) -> String {
    word.trim_matches(|c: char| !c.is_alphanumeric() && c != '\'')
        .trim_matches('\'')
        .to_lowercase()
}

impl WordVectors {
    /// The embedded GloVe subset.
    pub fn embedded() -> WordVectors {
        WordVectors::parse_vec(EMBEDDED_VECTORS, "embedded GloVe subset")
            .unwrap_or_else(|e| panic!("the embedded vectors are broken: {e}"))
    }

    /// Reads a word2vec / fastText text file.
    pub fn read_vec(path: &Path) -> Result<WordVectors, SpeechError> {
        let text = std::fs::read_to_string(path).map_err(|e| SpeechError::Data {
            file: path.display().to_string(),
            line: 0,
            message: e.to_string(),
        })?;
        WordVectors::parse_vec(&text, &path.display().to_string())
    }

    /// Parses word2vec / fastText text: an optional `count dim` header, then `word v1 .. vD`
    /// lines. Every line must have the same dimension; a repeated word keeps its first vector.
    pub fn parse_vec(text: &str, source: &str) -> Result<WordVectors, SpeechError> {
        let bad = |line: usize, message: String| SpeechError::Data {
            file: source.to_string(),
            line,
            message,
        };
        let mut lines = text.lines().enumerate().peekable();
        let mut dim = None;
        let mut declared = None;
        if let Some((_, first)) = lines.peek() {
            let parts: Vec<&str> = first.split_whitespace().collect();
            if let [n, d] = parts[..]
                && let (Ok(n), Ok(d)) = (n.parse::<usize>(), d.parse::<usize>())
            {
                dim = Some(d);
                declared = Some(n);
                lines.next();
            }
        }
        let mut index = HashMap::new();
        let mut data = Vec::new();
        for (i, line) in lines {
            if line.trim().is_empty() {
                continue;
            }
            let mut parts = line.split(' ').filter(|p| !p.is_empty());
            let word = parts.next().unwrap_or_default();
            let values: Vec<f32> = parts
                .map(|p| {
                    p.parse::<f32>()
                        .map_err(|_| bad(i + 1, format!("{p:?} is not a number")))
                })
                .collect::<Result<_, _>>()?;
            let d = *dim.get_or_insert(values.len());
            if values.len() != d || d == 0 {
                return Err(bad(
                    i + 1,
                    format!("{} values for {word:?}, expected {d}", values.len()),
                ));
            }
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(bad(i + 1, format!("{v} in the vector of {word:?}")));
            }
            let key = vocabulary_key(word);
            if key.is_empty() || index.contains_key(&key) {
                continue;
            }
            index.insert(key, index.len());
            data.extend(values);
        }
        let Some(dim) = dim.filter(|_| !index.is_empty()) else {
            return Err(bad(0, "no word vectors".into()));
        };
        if let Some(n) = declared
            && n < index.len()
        {
            return Err(bad(
                1,
                format!(
                    "the header declares {n} words, the file has {}",
                    index.len()
                ),
            ));
        }
        Ok(WordVectors { dim, index, data })
    }

    /// Words in the vocabulary.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True when there are no words.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// Every vector of the vocabulary, in no particular order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &[f32])> {
        self.index
            .iter()
            .map(|(w, &i)| (w.as_str(), &self.data[i * self.dim..(i + 1) * self.dim]))
    }

    /// A word's place in the file (0 first): in a frequency-ordered file such as GloVe's, how
    /// common it is.
    pub fn rank(&self, word: &str) -> Option<usize> {
        self.index.get(&vocabulary_key(word)).copied()
    }

    /// The vector of a word (case and surrounding punctuation ignored).
    pub fn get(&self, word: &str) -> Option<&[f32]> {
        let i = *self.index.get(&vocabulary_key(word))?;
        Some(&self.data[i * self.dim..(i + 1) * self.dim])
    }
}

/// Text features, one row per frame: the word vector, then the no-word flag.
#[derive(Debug, Clone, PartialEq)]
pub struct TextFeatures {
    /// `frames x (dim + 1)`.
    pub rows: Vec<Vec<f32>>,
    /// Words not in the vocabulary (zero vectors), as written, each once.
    pub missing: Vec<String>,
}

/// Builds the text features of timed words at `fps` over `frames` frames: a frame whose centre
/// lies in a word's interval gets that word's vector and flag 0; other frames a zero vector
/// and flag 1.
pub fn text_features(
    words: &[Word],
    vectors: &WordVectors,
    fps: f64,
    frames: usize,
) -> TextFeatures {
    let per_frame = word_per_frame(words, fps, frames);
    let mut missing: Vec<String> = Vec::new();
    for w in words {
        if vectors.get(&w.text).is_none() && !missing.contains(&w.text) {
            missing.push(w.text.clone());
        }
    }
    let rows = per_frame
        .iter()
        .map(|slot| {
            let mut row = vec![0.0f32; vectors.dim + 1];
            match slot {
                Some(i) => {
                    if let Some(v) = vectors.get(&words[*i].text) {
                        row[..vectors.dim].copy_from_slice(v);
                    }
                }
                None => row[vectors.dim] = 1.0,
            }
            row
        })
        .collect();
    TextFeatures { rows, missing }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vec_files_with_and_without_header_and_bad_lines() {
        let v = WordVectors::parse_vec("2 3\nHello 1 2 3\nworld 4 5 6\n", "a.vec").unwrap();
        assert_eq!((v.len(), v.dim), (2, 3));
        assert_eq!(v.get("hello,").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(v.get("World!").unwrap(), [4.0, 5.0, 6.0]);
        assert!(v.get("nope").is_none());
        let plain = WordVectors::parse_vec("a 1 2\nb 3 4\n", "b.vec").unwrap();
        assert_eq!(plain.dim, 2);
        let e = WordVectors::parse_vec("a 1 2\nb 3\n", "c.vec")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.vec: line 2") && e.contains("expected 2"),
            "{e}"
        );
        let e = WordVectors::parse_vec("a 1 x\n", "d.vec")
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"x\" is not a number"), "{e}");
        assert!(WordVectors::parse_vec("", "e.vec").is_err());
        let e = WordVectors::parse_vec("1 2\na 1 2\nb 3 4\n", "f.vec")
            .unwrap_err()
            .to_string();
        assert!(e.contains("declares 1 words"), "{e}");
    }

    #[test]
    fn embedded_glove_holds_real_vectors() {
        let v = WordVectors::embedded();
        assert_eq!(v.dim, 50);
        assert!(v.len() > 10_000);
        // GloVe 6B 50-d "the" begins 0.418 0.24968 -0.41242.
        assert_eq!(&v.get("The").unwrap()[..3], [0.418, 0.24968, -0.41242]);
        let cos = |a: &str, b: &str| {
            let (x, y) = (v.get(a).unwrap(), v.get(b).unwrap());
            let dot: f32 = x.iter().zip(y).map(|(p, q)| p * q).sum();
            let n = |z: &[f32]| z.iter().map(|p| p * p).sum::<f32>().sqrt();
            dot / (n(x) * n(y))
        };
        assert!(cos("good", "great") > cos("good", "river"));
        for word in ["fractions", "denominator", "praise"] {
            assert!(v.get(word).is_some(), "{word}");
        }
    }

    #[test]
    fn frames_take_the_vector_of_the_word_they_fall_in() {
        let v = WordVectors::parse_vec("good 1 0\njob 0 1\n", "v").unwrap();
        let words = [
            Word {
                text: "Good".into(),
                start: 0.1,
                end: 0.3,
            },
            Word {
                text: "zorp".into(),
                start: 0.3,
                end: 0.4,
            },
            Word {
                text: "job!".into(),
                start: 0.5,
                end: 0.7,
            },
        ];
        let f = text_features(&words, &v, 10.0, 8);
        let expected: [[f32; 3]; 8] = [
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        assert_eq!(f.rows, expected.map(|r| r.to_vec()).to_vec());
        assert_eq!(f.missing, ["zorp"]);
    }
}
