//! Word alignments: Praat TextGrid (long and short text formats), Gentle JSON and the
//! `start end word` tsv used by DiffuseStyleGesture, into one list of timed words.

use serde::Deserialize;

use super::SpeechError;

/// One aligned word.
#[derive(Debug, Clone, PartialEq)]
pub struct Word {
    /// The word as written in the transcript.
    pub text: String,
    /// Start, seconds.
    pub start: f64,
    /// End, seconds.
    pub end: f64,
}

fn bad(source: &str, line: usize, message: impl Into<String>) -> SpeechError {
    SpeechError::Alignment {
        file: source.to_string(),
        line,
        message: message.into(),
    }
}

/// Checks times: finite, start before end, words in order without overlap.
pub fn validate(words: &[Word], source: &str) -> Result<(), SpeechError> {
    for (i, w) in words.iter().enumerate() {
        if !(w.start.is_finite() && w.end.is_finite() && w.start >= 0.0 && w.start < w.end) {
            return Err(bad(
                source,
                0,
                format!(
                    "word {} {:?}: times {}..{} must be finite, non-negative and increasing",
                    i + 1,
                    w.text,
                    w.start,
                    w.end
                ),
            ));
        }
        if i > 0 && w.start < words[i - 1].end - 1e-6 {
            return Err(bad(
                source,
                0,
                format!(
                    "word {} {:?} starts at {} before word {} {:?} ends at {}",
                    i + 1,
                    w.text,
                    w.start,
                    i,
                    words[i - 1].text,
                    words[i - 1].end
                ),
            ));
        }
    }
    Ok(())
}

/// Checks that no word runs past the end of the audio.
pub fn check_within(words: &[Word], duration: f64, source: &str) -> Result<(), SpeechError> {
    match words.iter().find(|w| w.end > duration + 1e-3) {
        Some(w) => Err(bad(
            source,
            0,
            format!(
                "word {:?} ends at {} s, after the audio's {duration:.3} s",
                w.text, w.end
            ),
        )),
        None => Ok(()),
    }
}

/// Writes words as `start end word` lines, the tsv `read_tsv` reads (times to the millisecond).
pub fn format_tsv(words: &[Word]) -> String {
    words
        .iter()
        .map(|w| format!("{:.3}\t{:.3}\t{}\n", w.start, w.end, w.text))
        .collect()
}

/// Praat TextGrid (long text format) with one interval tier `words`; the gaps between words
/// are empty intervals, as Praat and the Montreal Forced Aligner write them.
pub fn format_textgrid(words: &[Word], duration: f64) -> String {
    let end = words.last().map_or(duration, |w| w.end.max(duration));
    let mut intervals: Vec<(f64, f64, &str)> = Vec::new();
    let mut t = 0.0;
    for w in words {
        if w.start > t + 1e-9 {
            intervals.push((t, w.start, ""));
        }
        intervals.push((w.start, w.end, w.text.as_str()));
        t = w.end;
    }
    if end > t + 1e-9 {
        intervals.push((t, end, ""));
    }
    let mut out = format!(
        "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = {end}\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"words\"\n        xmin = 0\n        xmax = {end}\n        intervals: size = {}\n",
        intervals.len()
    );
    for (i, (a, b, text)) in intervals.iter().enumerate() {
        out.push_str(&format!(
            "        intervals [{}]:\n            xmin = {a}\n            xmax = {b}\n            text = \"{}\"\n",
            i + 1,
            text.replace('"', "\"\"")
        ));
    }
    out
}

/// Reads `start end word` lines (white-space separated; blank lines skipped).
pub fn read_tsv(text: &str, source: &str) -> Result<Vec<Word>, SpeechError> {
    let mut words = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        if fields.len() < 3 {
            return Err(bad(
                source,
                line_no,
                format!("expected `start end word`, found {line:?}"),
            ));
        }
        let time = |s: &str, what: &str| {
            s.parse::<f64>().map_err(|_| {
                bad(
                    source,
                    line_no,
                    format!("expected the {what} time in seconds, found {s:?}"),
                )
            })
        };
        words.push(Word {
            start: time(fields[0], "start")?,
            end: time(fields[1], "end")?,
            text: fields[2..].join(" "),
        });
    }
    validate(&words, source)?;
    Ok(words)
}

#[derive(Deserialize)]
struct GentleWord {
    word: String,
    case: String,
    start: Option<f64>,
    end: Option<f64>,
}

#[derive(Deserialize)]
struct Gentle {
    words: Vec<GentleWord>,
}

/// Reads a Gentle alignment (JSON). Words Gentle could not find in the audio are skipped.
pub fn read_gentle_json(text: &str, source: &str) -> Result<Vec<Word>, SpeechError> {
    let gentle: Gentle = serde_json::from_str(text)
        .map_err(|e| bad(source, e.line(), format!("not a Gentle alignment: {e}")))?;
    let words: Vec<Word> = gentle
        .words
        .into_iter()
        .filter(|w| w.case == "success")
        .filter_map(|w| {
            Some(Word {
                text: w.word,
                start: w.start?,
                end: w.end?,
            })
        })
        .collect();
    validate(&words, source)?;
    Ok(words)
}

/// Reads the word tier of a Praat TextGrid (long or short text format): the tier named
/// `words` (any case), else the first interval tier. Empty intervals (pauses) are skipped.
pub fn read_textgrid(text: &str, source: &str) -> Result<Vec<Word>, SpeechError> {
    let text = text.trim_start_matches('\u{feff}');
    if !text.contains("ooTextFile") {
        return Err(bad(
            source,
            1,
            "not a Praat TextGrid (no `File type = \"ooTextFile\"` header)",
        ));
    }
    let mut values = TextGridValues {
        tokens: textgrid_tokens(text),
        pos: 0,
        source,
    };
    values.string("the file type")?;
    values.string("the object class")?;
    values.number("xmin")?;
    values.number("xmax")?;
    let (line, exists) = values.next("the tiers flag")?;
    if exists != "exists" {
        return Err(bad(
            source,
            line,
            format!("expected `<exists>` or `tiers? <exists>`, found {exists:?}"),
        ));
    }
    let tiers = values.number("the tier count")? as usize;
    let mut chosen: Option<Vec<Word>> = None;
    for _ in 0..tiers {
        let (class, name, words) = values.tier()?;
        if class == "IntervalTier" && (chosen.is_none() || name.eq_ignore_ascii_case("words")) {
            let is_words = name.eq_ignore_ascii_case("words");
            chosen = Some(words);
            if is_words {
                break;
            }
        }
    }
    let words = chosen.ok_or_else(|| bad(source, 0, "the TextGrid has no interval tier"))?;
    validate(&words, source)?;
    Ok(words)
}

/// The values of a TextGrid with their line numbers. Both formats are a sequence of values
/// (numbers, quoted strings, flags) after the header; the long format labels them
/// (`xmin = 0`), the short format does not. Quoted strings keep their opening quote, so that
/// a string can be told from a bare value.
fn textgrid_tokens(text: &str) -> Vec<(usize, String)> {
    let mut tokens: Vec<(usize, String)> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut rest = line.trim();
        if let Some(flag) = rest.strip_prefix("tiers?") {
            rest = flag.trim();
        } else if rest.starts_with('"') {
            // A bare value (short format); a quoted label may itself contain `=`.
        } else if let Some((_, value)) = rest.split_once('=') {
            rest = value.trim();
        } else if rest.ends_with(':')
            || rest.starts_with("item [")
            || rest.starts_with("intervals [")
            || rest.starts_with("points [")
        {
            continue;
        }
        while !rest.is_empty() {
            if let Some(stripped) = rest.strip_prefix('"') {
                let (value, end) = quoted_value(stripped);
                tokens.push((n + 1, format!("\"{value}")));
                rest = stripped[end.min(stripped.len())..].trim_start();
            } else {
                let (value, tail) = rest.split_once(char::is_whitespace).unwrap_or((rest, ""));
                // `<exists>` and `<absent>` flags become bare words.
                let value = value.trim_start_matches('<').trim_end_matches('>');
                tokens.push((n + 1, value.to_string()));
                rest = tail.trim_start();
            }
        }
    }
    tokens
}

/// The string at the start of `text` (after its opening quote) up to the closing quote, and
/// the byte offset just past that quote (the text's length when it is unterminated). Praat
/// doubles a quote inside a string.
fn quoted_value(text: &str) -> (String, usize) {
    let mut value = String::new();
    let mut chars = text.char_indices().peekable();
    let mut end = text.len();
    while let Some((i, c)) = chars.next() {
        if c == '"' {
            if chars.peek().is_some_and(|(_, d)| *d == '"') {
                value.push('"');
                chars.next();
            } else {
                end = i + 1;
                break;
            }
        } else {
            value.push(c);
        }
    }
    (value, end)
}

/// A cursor over a TextGrid's values; errors name the value expected and its line.
struct TextGridValues<'a> {
    tokens: Vec<(usize, String)>,
    pos: usize,
    source: &'a str,
}

impl TextGridValues<'_> {
    /// The next value and its line.
    fn next(&mut self, what: &str) -> Result<(usize, String), SpeechError> {
        let t = self.tokens.get(self.pos).cloned().ok_or_else(|| {
            bad(
                self.source,
                0,
                format!("the file ends where {what} was expected"),
            )
        })?;
        self.pos += 1;
        Ok(t)
    }

    /// The next value, a number.
    fn number(&mut self, what: &str) -> Result<f64, SpeechError> {
        let (line, t) = self.next(what)?;
        t.parse::<f64>().map_err(|_| {
            bad(
                self.source,
                line,
                format!("expected {what} (a number), found {t:?}"),
            )
        })
    }

    /// The next value, a quoted string (without its quotes).
    fn string(&mut self, what: &str) -> Result<String, SpeechError> {
        let (line, t) = self.next(what)?;
        t.strip_prefix('"').map(str::to_string).ok_or_else(|| {
            bad(
                self.source,
                line,
                format!("expected {what} (a quoted string), found {t:?}"),
            )
        })
    }

    /// The next tier: its class, its name and, for an interval tier, its non-empty
    /// intervals as words (a point tier's points are read and dropped).
    fn tier(&mut self) -> Result<(String, String, Vec<Word>), SpeechError> {
        let class = self.string("a tier class")?;
        let name = self.string("a tier name")?;
        self.number("the tier xmin")?;
        self.number("the tier xmax")?;
        let count = self.number("the interval count")? as usize;
        let mut words = Vec::new();
        for _ in 0..count {
            if class == "IntervalTier" {
                let start = self.number("an interval xmin")?;
                let end = self.number("an interval xmax")?;
                let label = self.string("an interval text")?;
                if !label.trim().is_empty() {
                    words.push(Word {
                        text: label.trim().to_string(),
                        start,
                        end,
                    });
                }
            } else {
                self.number("a point time")?;
                self.string("a point mark")?;
            }
        }
        Ok((class, name, words))
    }
}

/// For each frame at `fps`, the index of the word whose interval holds the frame's centre.
pub fn word_per_frame(words: &[Word], fps: f64, frames: usize) -> Vec<Option<usize>> {
    let mut out = vec![None; frames];
    for (k, slot) in out.iter_mut().enumerate() {
        let t = (k as f64 + 0.5) / fps;
        *slot = words.iter().position(|w| t >= w.start && t < w.end);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const LONG: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = 2.0\ntiers? <exists>\nsize = 2\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"phones\"\n        xmin = 0\n        xmax = 2.0\n        intervals: size = 1\n        intervals [1]:\n            xmin = 0\n            xmax = 2.0\n            text = \"x\"\n    item [2]:\n        class = \"IntervalTier\"\n        name = \"words\"\n        xmin = 0\n        xmax = 2.0\n        intervals: size = 3\n        intervals [1]:\n            xmin = 0\n            xmax = 0.5\n            text = \"\"\n        intervals [2]:\n            xmin = 0.5\n            xmax = 1.1\n            text = \"well\"\n        intervals [3]:\n            xmin = 1.1\n            xmax = 2.0\n            text = \"say \"\"done\"\"\"\n";

    const SHORT: &str = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n2.0\n<exists>\n1\n\"IntervalTier\"\n\"words\"\n0\n2.0\n2\n0.5\n1.1\n\"well\"\n1.1\n2.0\n\"done\"\n";

    #[test]
    fn written_textgrids_read_back() {
        let words = vec![
            Word {
                text: "say".into(),
                start: 0.25,
                end: 0.5,
            },
            Word {
                text: "\"hi\"".into(),
                start: 0.5,
                end: 0.875,
            },
        ];
        let text = format_textgrid(&words, 1.5);
        assert_eq!(read_textgrid(&text, "w.TextGrid").unwrap(), words);
        assert!(text.contains("intervals: size = 4"), "{text}");
    }

    #[test]
    fn textgrid_long_and_short_formats() {
        let long = read_textgrid(LONG, "a.TextGrid").unwrap();
        assert_eq!(
            long.iter().map(|w| w.text.as_str()).collect::<Vec<_>>(),
            ["well", "say \"done\""]
        );
        assert_eq!((long[0].start, long[0].end), (0.5, 1.1));
        let short = read_textgrid(SHORT, "b.TextGrid").unwrap();
        assert_eq!(short.len(), 2);
        assert_eq!(
            (short[1].text.as_str(), short[1].start, short[1].end),
            ("done", 1.1, 2.0)
        );
        let e = read_textgrid(&SHORT.replace("1.1\n\"well\"", "x\n\"well\""), "b.TextGrid")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("b.TextGrid") && e.contains("line 14") && e.contains("a number"),
            "{e}"
        );
        assert!(
            read_textgrid("hello", "c")
                .unwrap_err()
                .to_string()
                .contains("not a Praat TextGrid")
        );
    }

    #[test]
    fn overlaps_and_bad_lines_are_refused() {
        let e = read_tsv("0.0 0.5 a\n0.4 0.9 b\n", "w.tsv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("starts at 0.4 before word 1"), "{e}");
        let e = read_tsv("0.0 x a\n", "w.tsv").unwrap_err().to_string();
        assert!(e.contains("w.tsv: line 1") && e.contains("end time"), "{e}");
        let words = read_tsv("0.0 0.5 a\n", "w.tsv").unwrap();
        assert!(
            check_within(&words, 0.3, "w.tsv")
                .unwrap_err()
                .to_string()
                .contains("after the audio")
        );
    }

    #[test]
    fn frames_map_to_the_word_covering_their_centre() {
        let words = vec![
            Word {
                text: "a".into(),
                start: 0.1,
                end: 0.2,
            },
            Word {
                text: "b".into(),
                start: 0.2,
                end: 0.5,
            },
        ];
        let f = word_per_frame(&words, 10.0, 6);
        assert_eq!(f, vec![None, Some(0), Some(1), Some(1), Some(1), None]);
    }
}
