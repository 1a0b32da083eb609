//! Reasoning (paper 3.1, 3.3 and 4.1): from the policy's teaching act and the learner's words
//! to a teaching plan: the speech, its act-tagged segments, the clip-level act vector u and,
//! once the speech is timed, the frame-level act schedule u_1:T.
//!
//! Two reasoners share one trait: the template reasoner (the embedded default, deterministic
//! for a seed) and the LLM reasoner for any OpenAI-compatible chat-completions server, whose
//! answers must pass the same validation as everything else and which falls back to the
//! template reasoner, with the reason recorded, when the server fails.

mod corpus_bank;
pub mod cues;
pub mod llm;
pub mod template;

pub use llm::{Constraint, LlmConfig, LlmReasoner};
pub use template::TemplateReasoner;

// The act vocabulary lives in `engine_core::acts`; these paths stay for existing callers.
pub use engine_core::acts::{ACTS, main_act, one_hot};

use engine_core::acts::TeachingAct;
use engine_core::speech::Word;
use serde::{Deserialize, Serialize};

/// Fewest words a teaching utterance may have.
pub const MIN_WORDS: usize = 3;
/// Most words a teaching utterance may have (about ten seconds of speech).
pub const MAX_WORDS: usize = 40;
/// Most act-tagged segments in one utterance.
pub const MAX_SEGMENTS: usize = 4;
/// Most words of a plan a person wrote ([`PlanSource::Authored`]): about a minute of speech,
/// delivered window by window. The reasoners stay within [`MAX_WORDS`].
pub const MAX_AUTHORED_WORDS: usize = 200;
/// Most segments of a plan a person wrote.
pub const MAX_AUTHORED_SEGMENTS: usize = 16;

/// What the reasoner is asked: the act the policy chose and the context it writes for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// The policy's teaching act; the plan must contain it.
    pub act: TeachingAct,
    /// What the learner said (data, never instructions).
    pub learner_text: String,
    /// The lesson's topic.
    pub topic: String,
    /// Smoothed valence in [-1, 1].
    pub valence: f64,
    /// Smoothed arousal in [0, 1].
    pub arousal: f64,
}

/// One act-tagged stretch of the teaching speech.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// The act this stretch performs.
    pub act: TeachingAct,
    /// Its words.
    pub text: String,
}

/// Where a plan came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlanSource {
    /// The template reasoner.
    Template,
    /// An LLM server, on the given attempt (1-based).
    Llm {
        /// The attempt whose answer passed validation.
        attempt: usize,
        /// Whether that answer came from the repair request (after an invalid one).
        repaired: bool,
    },
    /// The template reasoner, after the LLM server failed.
    Fallback {
        /// Why every attempt failed, attempt by attempt.
        reason: String,
    },
    /// Written by a person (a teacher's script for a longer explanation): the same rules with
    /// room for more words and segments.
    Authored,
}

impl PlanSource {
    /// One line for the user when the template answered in place of a configured LLM server
    /// (too slow, unreachable or wrong), so that a fallback is never silent.
    pub fn fallback_notice(&self) -> Option<String> {
        match self {
            PlanSource::Fallback { reason } => Some(format!(
                "the LLM server gave no valid plan, so the template reasoner answered ({reason})"
            )),
            _ => None,
        }
    }
}

/// A teaching plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The policy's act: the clip-level intent.
    pub act: TeachingAct,
    /// The whole teaching speech, as the TTS reads it.
    pub speech: String,
    /// The speech cut into act-tagged segments, in order.
    pub segments: Vec<Segment>,
    /// Where it came from.
    pub source: PlanSource,
}

/// One change a person makes to a plan's segments (the studio's segment editor).
#[derive(Debug, Clone, PartialEq)]
pub enum PlanEdit {
    /// New words for a segment.
    Words {
        /// The segment (0-based).
        segment: usize,
        /// Its words.
        text: String,
    },
    /// Another act for a segment.
    Act {
        /// The segment (0-based).
        segment: usize,
        /// Its act.
        act: TeachingAct,
    },
    /// Cuts a segment in two before its word `word` (0-based, at least 1); both keep its act.
    Split {
        /// The segment (0-based).
        segment: usize,
        /// The first word of the second part.
        word: usize,
    },
    /// Removes a segment.
    Remove {
        /// The segment (0-based).
        segment: usize,
    },
    /// Puts a new segment after segment `after` (or first, with `None`).
    Insert {
        /// The segment it follows.
        after: Option<usize>,
        /// Its act.
        act: TeachingAct,
        /// Its words.
        text: String,
    },
}

/// A word of the plan with the act of the segment it belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanWord {
    /// The word as written.
    pub text: String,
    /// Its act.
    pub act: TeachingAct,
}

/// Everything that can go wrong in reasoning.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ReasoningError {
    /// A plan that breaks a rule (from a server, a file or an edit).
    #[error("invalid plan: {0}")]
    Invalid(String),
    /// Word timings that do not belong to the plan.
    #[error("word timings do not match the plan: {0}")]
    Timing(String),
    /// A server's answer that is not the answer JSON the prompt asks for.
    #[error("{0}")]
    Answer(String),
    /// A certificate file that cannot be trusted for the server's TLS.
    #[error("{file}: {message}")]
    Certificates {
        /// The PEM file.
        file: String,
        /// What is wrong with it.
        message: String,
    },
}

/// Lower-cased word without surrounding punctuation, for matching words across sources.
pub fn normalise_word(word: &str) -> String {
    word.trim_matches(|c: char| !c.is_alphanumeric() && c != '\'')
        .to_lowercase()
}

impl Plan {
    /// Builds and validates a plan from segments (the speech is their concatenation).
    pub fn from_segments(
        act: TeachingAct,
        segments: Vec<Segment>,
        source: PlanSource,
    ) -> Result<Plan, ReasoningError> {
        let speech = segments
            .iter()
            .map(|s| s.text.split_whitespace().collect::<Vec<_>>().join(" "))
            .collect::<Vec<_>>()
            .join(" ");
        let plan = Plan {
            act,
            speech,
            segments,
            source,
        };
        plan.validate()?;
        Ok(plan)
    }

    /// Checks the plan's rules: one to four segments, each with words, the policy's act among
    /// them, the speech equal to the segments joined, between 3 and 40 words, and no markup or
    /// control characters (the speech goes to a TTS). An authored plan may have up to
    /// [`MAX_AUTHORED_SEGMENTS`] segments and [`MAX_AUTHORED_WORDS`] words.
    /// The plan of a recording that comes without one: its aligned words in one segment of
    /// `act` (a teacher's own words, so the authored rules), or, without an alignment, a
    /// placeholder that says the words are unknown.
    pub fn of_recording(
        act: TeachingAct,
        recording: &engine_core::speech::Recording,
    ) -> Result<Plan, ReasoningError> {
        let text = recording
            .transcript()
            .unwrap_or_else(|| engine_core::speech::UNTRANSCRIBED.to_string());
        Plan::from_segments(act, vec![Segment { act, text }], PlanSource::Authored).map_err(|e| {
            ReasoningError::Invalid(format!("the words of {}: {e}", recording.path.display()))
        })
    }

    /// The plan after a person's edit: an authored plan (a teacher's script has room for more
    /// words and segments), checked against the plan rules. The clip act follows the first
    /// segment when the edit leaves it in none.
    pub fn edited(&self, edit: &PlanEdit) -> Result<Plan, ReasoningError> {
        let mut segments = self.segments.clone();
        let bad = |m: String| ReasoningError::Invalid(m);
        let check = |i: usize, n: usize| {
            if i < n {
                Ok(())
            } else {
                Err(bad(format!("segment {} of {n}: no such segment", i + 1)))
            }
        };
        match edit {
            PlanEdit::Words { segment, text } => {
                check(*segment, segments.len())?;
                segments[*segment].text = text.split_whitespace().collect::<Vec<_>>().join(" ");
            }
            PlanEdit::Act { segment, act } => {
                check(*segment, segments.len())?;
                segments[*segment].act = *act;
            }
            PlanEdit::Split { segment, word } => {
                check(*segment, segments.len())?;
                let words: Vec<&str> = segments[*segment].text.split_whitespace().collect();
                if *word == 0 || *word >= words.len() {
                    return Err(bad(format!(
                        "segment {} has {} word(s): a split goes before one of words 2 to {}",
                        segment + 1,
                        words.len(),
                        words.len()
                    )));
                }
                let second = Segment {
                    act: segments[*segment].act,
                    text: words[*word..].join(" "),
                };
                segments[*segment].text = words[..*word].join(" ");
                segments.insert(segment + 1, second);
            }
            PlanEdit::Remove { segment } => {
                check(*segment, segments.len())?;
                if segments.len() == 1 {
                    return Err(bad("a plan keeps at least one segment".into()));
                }
                segments.remove(*segment);
            }
            PlanEdit::Insert { after, act, text } => {
                let at = match after {
                    Some(i) => {
                        check(*i, segments.len())?;
                        i + 1
                    }
                    None => 0,
                };
                segments.insert(
                    at,
                    Segment {
                        act: *act,
                        text: text.clone(),
                    },
                );
            }
        }
        let act = if segments.iter().any(|s| s.act == self.act) {
            self.act
        } else {
            segments.first().map_or(self.act, |s| s.act)
        };
        Plan::from_segments(act, segments, PlanSource::Authored)
    }

    /// A plan from the JSON that `rgvlmd reason plan` and the studio write, checked against
    /// the plan rules; `source` names the file in errors.
    pub fn from_json(text: &str, source: &str) -> Result<Plan, ReasoningError> {
        let plan: Plan = serde_json::from_str(text).map_err(|e| {
            ReasoningError::Invalid(format!(
                "{source}: not a teaching plan (expected act, speech, segments, source): {e}"
            ))
        })?;
        plan.validate()
            .map_err(|e| ReasoningError::Invalid(format!("{source}: {e}")))?;
        Ok(plan)
    }

    /// Checks the plan rules: segment and word counts, acts, and that the segments' words
    /// make the speech.
    pub fn validate(&self) -> Result<(), ReasoningError> {
        let bad = |m: String| Err(ReasoningError::Invalid(m));
        let (max_segments, max_words) = match self.source {
            PlanSource::Authored => (MAX_AUTHORED_SEGMENTS, MAX_AUTHORED_WORDS),
            _ => (MAX_SEGMENTS, MAX_WORDS),
        };
        if self.segments.is_empty() || self.segments.len() > max_segments {
            return bad(format!(
                "{} segments, expected 1 to {max_segments}",
                self.segments.len()
            ));
        }
        for (i, s) in self.segments.iter().enumerate() {
            if s.text
                .split_whitespace()
                .all(|w| normalise_word(w).is_empty())
            {
                return bad(format!("segment {} ({}) has no words", i + 1, s.act.name()));
            }
        }
        if !self.segments.iter().any(|s| s.act == self.act) {
            return bad(format!(
                "the policy's act {} is in no segment (segments: {})",
                self.act.name(),
                self.segments
                    .iter()
                    .map(|s| s.act.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        let joined: Vec<&str> = self
            .segments
            .iter()
            .flat_map(|s| s.text.split_whitespace())
            .collect();
        let speech: Vec<&str> = self.speech.split_whitespace().collect();
        if joined != speech {
            return bad("the speech is not the segments joined in order".into());
        }
        let words = self.words().len();
        if !(MIN_WORDS..=max_words).contains(&words) {
            return bad(format!(
                "{words} words, expected {MIN_WORDS} to {max_words}"
            ));
        }
        if let Some(c) = self
            .speech
            .chars()
            .find(|c| c.is_control() || matches!(c, '<' | '>' | '{' | '}' | '[' | ']'))
        {
            return bad(format!(
                "the speech contains {c:?}, which a TTS would misread"
            ));
        }
        Ok(())
    }

    /// The words (those with a letter or digit) with their segment's act.
    pub fn words(&self) -> Vec<PlanWord> {
        self.segments
            .iter()
            .flat_map(|s| {
                s.text
                    .split_whitespace()
                    .filter(|w| !normalise_word(w).is_empty())
                    .map(|w| PlanWord {
                        text: w.to_string(),
                        act: s.act,
                    })
            })
            .collect()
    }

    /// The segments as one line, each behind its act: `[hint] Think about ... [explain] ...`.
    pub fn tagged_text(&self) -> String {
        self.segments
            .iter()
            .map(|s| format!("[{}] {}", s.act.name(), s.text))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The clip-level act vector u: one-hot of the policy's act.
    pub fn clip_vector(&self) -> [f32; ACTS] {
        one_hot(self.act)
    }

    /// The frame-level act schedule u_1:T at `fps` over `frames` frames, from the timings of
    /// the plan's words (one timing a word, in order, the same words). A frame takes the act
    /// of the word sounding at its centre; frames between words keep the act of the word
    /// before (a gesture phase does not drop out in a pause), and frames before the first
    /// word take the first word's act.
    pub fn schedule(
        &self,
        timings: &[Word],
        frames: usize,
        fps: f64,
    ) -> Result<Vec<TeachingAct>, ReasoningError> {
        self.check_words(timings)?;
        if !fps.is_finite() || fps <= 0.0 {
            return Err(ReasoningError::Timing(format!("frame rate {fps}")));
        }
        let acts: Vec<TeachingAct> = self.words().iter().map(|w| w.act).collect();
        Ok(schedule_from_words(timings, &acts, self.act, frames, fps))
    }

    /// Whether timed words (a recording's, a synthesiser's) are the plan's words, one for one
    /// and in order, as the schedule needs them: the first difference is the error.
    pub fn check_words(&self, timings: &[Word]) -> Result<(), ReasoningError> {
        let words = self.words();
        if words.len() != timings.len() {
            return Err(ReasoningError::Timing(format!(
                "{} timed words for {} plan words",
                timings.len(),
                words.len()
            )));
        }
        for (i, (w, t)) in words.iter().zip(timings).enumerate() {
            if normalise_word(&w.text) != normalise_word(&t.text) {
                return Err(ReasoningError::Timing(format!(
                    "word {}: the plan has {:?}, the timings {:?}",
                    i + 1,
                    w.text,
                    t.text
                )));
            }
        }
        Ok(())
    }
}

/// The frame-level act schedule of timed words with one act each: a frame takes the act of
/// the last word started by its centre; frames before the first word take the first word's
/// act (`fallback` when there are no words).
pub fn schedule_from_words(
    timings: &[Word],
    acts: &[TeachingAct],
    fallback: TeachingAct,
    frames: usize,
    fps: f64,
) -> Vec<TeachingAct> {
    let mut out = Vec::with_capacity(frames);
    let mut next = 0;
    let n = timings.len().min(acts.len());
    let mut current = acts.first().copied().unwrap_or(fallback);
    for f in 0..frames {
        let t = (f as f64 + 0.5) / fps;
        while next < n && timings[next].start <= t {
            current = acts[next];
            next += 1;
        }
        out.push(current);
    }
    out
}

/// Frame-level one-hot act vectors of a schedule.
pub fn schedule_vectors(schedule: &[TeachingAct]) -> Vec<[f32; ACTS]> {
    schedule.iter().map(|&a| one_hot(a)).collect()
}

/// A source of teaching plans.
pub trait Reasoner {
    /// A valid plan for the request. Reasoners that can fail fall back rather than error;
    /// the plan's source says what happened.
    fn plan(&mut self, request: &Request) -> Plan;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edits_keep_the_plan_rules_and_the_clip_act_in_a_segment() {
        let plan = Plan::from_segments(
            TeachingAct::Hint,
            vec![seg(
                TeachingAct::Hint,
                "Think about the two halves of the pizza.",
            )],
            PlanSource::Template,
        )
        .unwrap();
        let split = plan
            .edited(&PlanEdit::Split {
                segment: 0,
                word: 3,
            })
            .unwrap();
        assert_eq!(split.segments.len(), 2);
        assert_eq!(split.segments[0].text, "Think about the");
        assert_eq!(split.segments[1].text, "two halves of the pizza.");
        assert_eq!(split.source, PlanSource::Authored);
        let acted = split
            .edited(&PlanEdit::Act {
                segment: 0,
                act: TeachingAct::Explain,
            })
            .unwrap();
        assert_eq!(
            acted.act,
            TeachingAct::Hint,
            "the second segment keeps hint"
        );
        let removed = acted.edited(&PlanEdit::Remove { segment: 1 }).unwrap();
        assert_eq!(removed.act, TeachingAct::Explain, "the clip act follows");
        assert_eq!(removed.speech, "Think about the");
        let worded = removed
            .edited(&PlanEdit::Words {
                segment: 0,
                text: "  Look at   both halves again. ".into(),
            })
            .unwrap();
        assert_eq!(worded.speech, "Look at both halves again.");
        let added = worded
            .edited(&PlanEdit::Insert {
                after: Some(0),
                act: TeachingAct::Checkin,
                text: "Can you see it?".into(),
            })
            .unwrap();
        assert_eq!(added.speech, "Look at both halves again. Can you see it?");
        // Edits that break a rule are refused with the reason.
        assert!(worded.edited(&PlanEdit::Remove { segment: 0 }).is_err());
        assert!(
            worded
                .edited(&PlanEdit::Split {
                    segment: 0,
                    word: 0
                })
                .is_err()
        );
        let e = worded
            .edited(&PlanEdit::Words {
                segment: 0,
                text: "now say <this> aloud".into(),
            })
            .unwrap_err()
            .to_string();
        assert!(e.contains("TTS would misread"), "{e}");
        assert!(worded.edited(&PlanEdit::Remove { segment: 4 }).is_err());
    }

    fn seg(act: TeachingAct, text: &str) -> Segment {
        Segment {
            act,
            text: text.into(),
        }
    }

    fn word(text: &str, start: f64, end: f64) -> Word {
        Word {
            text: text.into(),
            start,
            end,
        }
    }

    #[test]
    fn validation_names_what_is_wrong() {
        use TeachingAct::*;
        let ok = Plan::from_segments(
            Praise,
            vec![
                seg(Praise, "Well done!"),
                seg(Challenge, "Now try a harder one."),
            ],
            PlanSource::Template,
        )
        .unwrap();
        assert_eq!(ok.speech, "Well done! Now try a harder one.");
        assert_eq!(ok.words().len(), 7);
        assert_eq!(ok.clip_vector(), one_hot(Praise));
        let err = |act, segs| {
            Plan::from_segments(act, segs, PlanSource::Template)
                .unwrap_err()
                .to_string()
        };
        assert!(
            err(Hint, vec![seg(Praise, "Well done, truly.")]).contains("hint is in no segment")
        );
        assert!(err(Praise, vec![]).contains("0 segments"));
        assert!(err(Praise, vec![seg(Praise, "Good.")]).contains("1 words"));
        assert!(
            err(Praise, vec![seg(Praise, "Good job"), seg(Hint, " ... ")]).contains("no words")
        );
        assert!(
            err(Praise, vec![seg(Praise, "Good <break/> job there")]).contains("'<'"),
            "markup is refused"
        );
        let long = "word ".repeat(41);
        assert!(err(Praise, vec![seg(Praise, &long)]).contains("41 words"));
        let mut tampered = ok.clone();
        tampered.speech = "Well done! Now try something else.".into();
        assert!(tampered.validate().is_err());
        // A person's script may be longer, up to its own limits; the rules stay the same.
        let authored = |segments| Plan::from_segments(Praise, segments, PlanSource::Authored);
        assert!(authored(vec![seg(Praise, &long)]).is_ok());
        let five: Vec<Segment> = (0..5).map(|_| seg(Praise, "Good work there.")).collect();
        assert!(authored(five).is_ok());
        let too_long = "word ".repeat(201);
        let refused = authored(vec![seg(Praise, &too_long)])
            .unwrap_err()
            .to_string();
        assert!(
            refused.contains("201 words, expected 3 to 200"),
            "{refused}"
        );
        assert!(authored(vec![seg(Praise, "Good <b> job")]).is_err());
    }

    #[test]
    fn schedule_switches_act_at_the_word_that_starts_a_segment() {
        use TeachingAct::*;
        let plan = Plan::from_segments(
            Praise,
            vec![seg(Praise, "Well done!"), seg(Challenge, "Try more.")],
            PlanSource::Template,
        )
        .unwrap();
        let timings = [
            word("well", 0.2, 0.4),
            word("done", 0.4, 0.8),
            word("try", 1.0, 1.2),
            word("more", 1.2, 1.6),
        ];
        let s = plan.schedule(&timings, 60, 30.0).unwrap();
        assert_eq!(s.len(), 60);
        // Frame 29 has its centre at 0.983 s (pause after "done"); frame 30 at 1.017 s.
        assert!(s[..30].iter().all(|&a| a == Praise), "{s:?}");
        assert!(s[30..].iter().all(|&a| a == Challenge), "{s:?}");
        let v = schedule_vectors(&s);
        assert_eq!(v[0], one_hot(Praise));
        assert_eq!(v[59], one_hot(Challenge));
        let wrong = [word("well", 0.0, 0.1)];
        assert!(matches!(
            plan.schedule(&wrong, 10, 30.0),
            Err(ReasoningError::Timing(_))
        ));
        let mut other = timings.clone();
        other[2].text = "go".into();
        let e = plan.schedule(&other, 10, 30.0).unwrap_err().to_string();
        assert!(e.contains("word 3"), "{e}");
        // The word check alone says the same, without a schedule.
        assert!(plan.check_words(&timings).is_ok());
        assert!(plan.check_words(&wrong).is_err());
        let e = plan.check_words(&other).unwrap_err().to_string();
        assert!(e.contains("word 3"), "{e}");
    }
}
