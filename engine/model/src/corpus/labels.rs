//! Pseudo teaching-act labels from transcripts (paper 3.5): documented regular expressions per
//! act (assets/config/act_patterns.toml) tag the words of each sentence, giving a per-word act,
//! hence a per-frame schedule, and a clip label by majority.

use super::CorpusError;
use engine_core::acts::TeachingAct;
use engine_core::speech::Word;
use serde::Deserialize;
use std::collections::BTreeMap;

/// The embedded default patterns.
pub const DEFAULT_PATTERNS_TOML: &str = include_str!("../../../../assets/config/act_patterns.toml");

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PatternFile {
    priority: Vec<String>,
    patterns: BTreeMap<String, Vec<String>>,
}

/// Compiled act patterns.
#[derive(Debug, Clone)]
pub struct ActPatterns {
    priority: Vec<TeachingAct>,
    patterns: Vec<(TeachingAct, regex::Regex)>,
}

/// Per-word acts and the clip label.
#[derive(Debug, Clone, PartialEq)]
pub struct ActLabels {
    /// One act per word.
    pub words: Vec<TeachingAct>,
    /// The act of most words (ties: pattern priority).
    pub clip: TeachingAct,
}

impl Default for ActPatterns {
    fn default() -> Self {
        ActPatterns::from_toml(DEFAULT_PATTERNS_TOML, "assets/config/act_patterns.toml")
            .unwrap_or_else(|e| panic!("the embedded act patterns are broken: {e}"))
    }
}

impl ActPatterns {
    /// Parses a pattern file; unknown acts, bad expressions and unknown keys are errors.
    pub fn from_toml(text: &str, source: &str) -> Result<ActPatterns, CorpusError> {
        let bad = |m: String| CorpusError::Config {
            file: source.to_string(),
            message: m,
        };
        let file: PatternFile = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        let act = |name: &str| {
            TeachingAct::parse(name).ok_or_else(|| bad(format!("unknown teaching act {name:?}")))
        };
        let priority = file
            .priority
            .iter()
            .map(|n| act(n))
            .collect::<Result<Vec<_>, _>>()?;
        for a in TeachingAct::ALL {
            if !priority.contains(&a) {
                return Err(bad(format!("priority lacks {}", a.name())));
            }
        }
        let mut patterns = Vec::new();
        for (name, list) in &file.patterns {
            let a = act(name)?;
            for p in list {
                let re = regex::Regex::new(p)
                    .map_err(|e| bad(format!("pattern {p:?} of {name}: {e}")))?;
                patterns.push((a, re));
            }
        }
        Ok(ActPatterns { priority, patterns })
    }

    fn rank(&self, act: TeachingAct) -> usize {
        self.priority
            .iter()
            .position(|&a| a == act)
            .unwrap_or(usize::MAX)
    }

    /// Labels the words of a transcript.
    pub fn label(&self, words: &[Word]) -> ActLabels {
        // The lower-cased transcript with each word's byte span.
        let mut text = String::new();
        let mut spans = Vec::with_capacity(words.len());
        for w in words {
            if !text.is_empty() {
                text.push(' ');
            }
            let start = text.len();
            text.push_str(&w.text.to_lowercase());
            spans.push(start..text.len());
        }
        let mut hits: Vec<Vec<TeachingAct>> = vec![Vec::new(); words.len()];
        for (act, re) in &self.patterns {
            for m in re.find_iter(&text) {
                for (i, span) in spans.iter().enumerate() {
                    if span.start < m.end() && m.start() < span.end {
                        hits[i].push(*act);
                    }
                }
            }
        }
        let mut acts = vec![TeachingAct::Neutral; words.len()];
        let mut start = 0;
        for i in 0..words.len() {
            let ends = words[i].text.ends_with(['.', '?', '!']) || i + 1 == words.len();
            if !ends {
                continue;
            }
            let mut count: BTreeMap<usize, (usize, TeachingAct)> = BTreeMap::new();
            for h in &hits[start..=i] {
                for &a in h {
                    count.entry(self.rank(a)).or_insert((0, a)).0 += 1;
                }
            }
            let chosen = count
                .iter()
                .max_by(|(ra, (ca, _)), (rb, (cb, _))| ca.cmp(cb).then(rb.cmp(ra)))
                .map_or(TeachingAct::Neutral, |(_, (_, a))| *a);
            acts[start..=i].fill(chosen);
            start = i + 1;
        }
        ActLabels {
            clip: self.majority(&acts),
            words: acts,
        }
    }

    /// The act of most entries (ties: priority); neutral for none.
    pub fn majority(&self, acts: &[TeachingAct]) -> TeachingAct {
        let mut count = [0usize; 8];
        for a in acts {
            count[a.index()] += 1;
        }
        TeachingAct::ALL
            .into_iter()
            .filter(|a| count[a.index()] > 0)
            .max_by(|a, b| {
                count[a.index()]
                    .cmp(&count[b.index()])
                    .then(self.rank(*b).cmp(&self.rank(*a)))
            })
            .unwrap_or(TeachingAct::Neutral)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use TeachingAct::*;

    fn words(text: &str) -> Vec<Word> {
        text.split_whitespace()
            .enumerate()
            .map(|(i, w)| Word {
                text: w.into(),
                start: i as f64 * 0.3,
                end: i as f64 * 0.3 + 0.25,
            })
            .collect()
    }

    #[test]
    fn sentences_take_the_act_of_their_matches() {
        let p = ActPatterns::default();
        let cases: [(&str, &[TeachingAct], TeachingAct); 5] = [
            (
                "Well done, that is exactly right. Now try a harder one.",
                &[
                    Praise, Praise, Praise, Praise, Praise, Praise, Challenge, Challenge,
                    Challenge, Challenge, Challenge,
                ],
                Praise,
            ),
            ("Take your time.", &[SlowDown, SlowDown, SlowDown], SlowDown),
            ("Does that make sense?", &[Checkin; 4], Checkin),
            ("The weather was nice.", &[Neutral; 4], Neutral),
            (
                "Let me explain it step by step. Are you with me?",
                &[
                    Explain, Explain, Explain, Explain, Explain, Explain, Explain, Checkin,
                    Checkin, Checkin, Checkin,
                ],
                Explain,
            ),
        ];
        for (text, expected, clip) in cases {
            let l = p.label(&words(text));
            assert_eq!(l.words, expected, "{text}");
            assert_eq!(l.clip, clip, "{text}");
        }
    }

    #[test]
    fn every_template_sentence_is_labelled_with_its_own_act() {
        use engine_perception::reasoning::{Reasoner, Request, TemplateReasoner};
        let p = ActPatterns::default();
        let mut r = TemplateReasoner::new(9);
        let (mut right, mut total) = (0, 0);
        for i in 0..400 {
            let plan = r.plan(&Request {
                act: TeachingAct::ALL[i % 8],
                learner_text: "I added the tops".into(),
                topic: "fractions".into(),
                valence: 0.0,
                arousal: 0.5,
            });
            let w: Vec<Word> = words(&plan.speech);
            let truth: Vec<TeachingAct> = plan.words().iter().map(|w| w.act).collect();
            let l = p.label(&w);
            right += l.words.iter().zip(&truth).filter(|(a, b)| a == b).count();
            total += truth.len();
        }
        let agreement = right as f64 / total as f64;
        assert!(agreement > 0.9, "word agreement {agreement}");
    }

    #[test]
    fn bad_pattern_files_are_named() {
        let e = ActPatterns::from_toml("priority = []\n[patterns]\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.toml") && e.contains("priority lacks praise"),
            "{e}"
        );
        let full = "priority = [\"slow_down\", \"checkin\", \"praise\", \"challenge\", \"hint\", \"explain\", \"unclear\", \"neutral\"]\n";
        let e = ActPatterns::from_toml(&format!("{full}[patterns]\ncheer = [\"x\"]\n"), "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown teaching act \"cheer\""), "{e}");
        let e = ActPatterns::from_toml(&format!("{full}[patterns]\npraise = [\"(\"]\n"), "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pattern \"(\" of praise"), "{e}");
    }
}
