//! Lessons: a teacher's sequence of teaching turns in one TOML file, read and checked before
//! anything is generated, and applied turn by turn to one [`Session`] (so the policy's
//! smoothing carries from turn to turn, as in a real exchange).
//!
//! The format (version 1), every path relative to the lesson file:
//!
//! ```toml
//! format = "rgvlmd-lesson"
//! version = 1
//! title = "Fractions, first steps"   # optional
//! topic = "fractions"                # optional, the reasoner's topic
//!
//! [[turn]]                           # the policy picks the act for the learner's line
//! learner = "um, I don't really get it"
//!
//! [[turn]]                           # a teacher's script: an authored plan
//! learner = "so is a half bigger?"   # optional here
//! act = "explain"                    # optional: the clip's act (default: the first segment's)
//! script = [
//!   { act = "explain", text = "A fraction names equal parts of one whole." },
//!   { act = "checkin", text = "Does that make sense so far?" },
//! ]
//!
//! [[turn]]                           # optionally in the teacher's own voice
//! learner = "I got it right!"
//! speech = "voice/well_done.wav"
//! words = "voice/well_done.TextGrid"
//! ```
//!
//! A turn may also force the act (`act` without a script) or give `valence` and `arousal`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{Overrides, PipelineError, Session, SessionSettings};
use engine_core::acts::TeachingAct;
use engine_core::speech::{Recording, read_recording};
use engine_perception::policy::{AffectSample, Policy};
use engine_perception::reasoning::{Plan, PlanSource, Segment};

/// The `format` value of a lesson file.
pub const LESSON_FORMAT: &str = "rgvlmd-lesson";
/// The lesson file version this code reads and writes.
pub const LESSON_VERSION: u32 = 1;

/// Why a lesson cannot be used: the file, and the line or turn.
#[derive(Debug, thiserror::Error)]
pub enum LessonError {
    /// The file cannot be read.
    #[error("{file}: {message}")]
    Read {
        /// The lesson file.
        file: String,
        /// What went wrong.
        message: String,
    },
    /// Not a lesson of this format (TOML syntax, an unknown field, a wrong type or version).
    #[error("{file}: line {line}: {message}")]
    Format {
        /// The lesson file.
        file: String,
        /// 1-based line (0 when the problem is not on one line).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A turn that cannot be delivered.
    #[error("{file}: turn {turn} (line {line}): {message}")]
    Turn {
        /// The lesson file.
        file: String,
        /// 1-based turn.
        turn: usize,
        /// The line the turn starts on.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// One segment of a teacher's script, as the file holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptSegment {
    /// The act's name.
    pub act: String,
    /// Its words.
    pub text: String,
}

/// A turn as the file holds it.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnFile {
    /// What the learner says (the policy answers it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learner: Option<String>,
    /// The act, instead of the policy's (with a script: the clip's act).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub act: Option<String>,
    /// Valence instead of the estimate (with `arousal`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub valence: Option<f64>,
    /// Arousal instead of the estimate (with `valence`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arousal: Option<f64>,
    /// A teacher's script: the plan, segment by segment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub script: Option<Vec<ScriptSegment>>,
    /// A recorded voice (WAV), relative to the lesson file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speech: Option<PathBuf>,
    /// The recording's word alignment (TextGrid, Gentle JSON or tsv).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub words: Option<PathBuf>,
}

/// The file as TOML holds it; turns keep their place for messages.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LessonFile {
    format: String,
    version: u32,
    #[serde(default)]
    title: Option<String>,
    #[serde(default)]
    topic: Option<String>,
    #[serde(default, rename = "turn")]
    turns: Vec<toml::Spanned<TurnFile>>,
}

/// A checked turn, ready to apply to a session.
#[derive(Debug, Clone, PartialEq)]
pub struct Turn {
    /// The line the turn starts on in its file (0 for a turn made in memory).
    pub line: usize,
    /// The turn as written (what a save writes back).
    pub file: TurnFile,
    /// The learner's line (empty when the turn has none).
    pub learner: String,
    /// The act forced on the policy.
    pub act: Option<TeachingAct>,
    /// The hand-set affect.
    pub affect: Option<AffectSample>,
    /// The authored plan of a script.
    pub plan: Option<Plan>,
    /// The recorded voice, read and checked.
    pub recording: Option<Arc<Recording>>,
}

/// A checked lesson.
#[derive(Debug, Clone, PartialEq)]
pub struct Lesson {
    /// The lesson file (messages, and the folder turns' paths are relative to).
    pub source: PathBuf,
    /// Its title (the file's name when it gives none).
    pub title: String,
    /// The reasoner's topic, when the lesson sets one.
    pub topic: Option<String>,
    /// The turns, in order.
    pub turns: Vec<Turn>,
}

/// The folder of turn `index` (0-based) in a lesson's output: `turn_01`, `turn_02`, ...
pub fn turn_dir(out: &Path, index: usize) -> PathBuf {
    out.join(format!("turn_{:02}", index + 1))
}

/// Reads and checks a lesson file: every turn's act, script and recording, before anything
/// is generated.
pub fn read_lesson(path: &Path) -> Result<Lesson, LessonError> {
    let text = std::fs::read_to_string(path).map_err(|e| LessonError::Read {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_lesson(&text, path)
}

/// [`read_lesson`] on the text of the file at `path`.
pub fn parse_lesson(text: &str, path: &Path) -> Result<Lesson, LessonError> {
    let file = path.display().to_string();
    let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
    let parsed: LessonFile = toml::from_str(text).map_err(|e| LessonError::Format {
        file: file.clone(),
        line: e.span().map_or(0, |s| line_of(s.start)),
        message: e.message().to_string(),
    })?;
    let format_error = |message: String| LessonError::Format {
        file: file.clone(),
        line: 0,
        message,
    };
    if parsed.format != LESSON_FORMAT {
        return Err(format_error(format!(
            "format {:?}: expected {LESSON_FORMAT:?}",
            parsed.format
        )));
    }
    if parsed.version != LESSON_VERSION {
        return Err(format_error(format!(
            "version {}: this program reads version {LESSON_VERSION}",
            parsed.version
        )));
    }
    if parsed.turns.is_empty() {
        return Err(format_error("the lesson has no turns ([[turn]])".into()));
    }
    let base = folder_of(path);
    let turns = parsed
        .turns
        .into_iter()
        .enumerate()
        .map(|(i, spanned)| {
            let line = line_of(spanned.span().start);
            check_turn(spanned.into_inner(), line, base).map_err(|problem| LessonError::Turn {
                file: file.clone(),
                turn: i + 1,
                line,
                message: problem.to_string(),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let title = parsed.title.unwrap_or_else(|| {
        path.file_stem()
            .map_or("lesson".into(), |s| s.to_string_lossy().into_owned())
    });
    Ok(Lesson {
        source: path.to_path_buf(),
        title,
        topic: parsed.topic,
        turns,
    })
}

/// The folder a lesson file's paths are relative to.
fn folder_of(path: &Path) -> &Path {
    path.parent().unwrap_or(Path::new("."))
}

/// What is wrong with one turn (the lesson's error adds the file and the turn).
#[derive(Debug, thiserror::Error)]
pub enum TurnProblem {
    /// Neither a learner line nor a script.
    #[error("a turn needs a learner line (learner = ...) or a script (script = [...])")]
    Empty,
    /// A field naming no teaching act.
    #[error("{field} {name:?} is not a teaching act; expected one of {}", TeachingAct::ALL.map(|a| a.name()).join(", "))]
    UnknownAct {
        /// The field ("act", "script segment 2: act").
        field: String,
        /// The name given.
        name: String,
    },
    /// Valence or arousal out of range.
    #[error(transparent)]
    Affect(#[from] engine_perception::policy::PolicyError),
    /// Only one of valence and arousal.
    #[error("valence and arousal go together: give both or neither")]
    HalfAffect,
    /// A script without segments.
    #[error("the script has no segments")]
    EmptyScript,
    /// A script that is no valid plan.
    #[error("script: {0}")]
    Script(engine_perception::reasoning::ReasoningError),
    /// An alignment without its recording.
    #[error("words = ... is the alignment of a recording: give speech = ... too")]
    WordsWithoutSpeech,
    /// A recording (or its alignment) that cannot be read.
    #[error(transparent)]
    Recording(#[from] engine_core::speech::SpeechError),
    /// A script whose words are not the recording's.
    #[error("the script's words are not the recording's: {0}")]
    WordsMismatch(engine_perception::reasoning::ReasoningError),
}

fn parse_act(name: &str, field: &str) -> Result<TeachingAct, TurnProblem> {
    TeachingAct::parse(name).ok_or_else(|| TurnProblem::UnknownAct {
        field: field.to_string(),
        name: name.to_string(),
    })
}

/// Checks one turn of a file whose paths are relative to `base`.
pub fn check_turn(file: TurnFile, line: usize, base: &Path) -> Result<Turn, TurnProblem> {
    let learner = file.learner.clone().unwrap_or_default();
    if learner.trim().is_empty() && file.script.is_none() {
        return Err(TurnProblem::Empty);
    }
    let act = file
        .act
        .as_deref()
        .map(|a| parse_act(a, "act"))
        .transpose()?;
    let affect = match (file.valence, file.arousal) {
        (Some(v), Some(a)) => {
            let sample = AffectSample::new(v, a);
            Policy::validate_sample(&sample, 0)?;
            Some(sample)
        }
        (None, None) => None,
        _ => return Err(TurnProblem::HalfAffect),
    };
    let plan = match &file.script {
        Some(segments) => {
            let segments = segments
                .iter()
                .enumerate()
                .map(|(i, s)| {
                    Ok(Segment {
                        act: parse_act(&s.act, &format!("script segment {}: act", i + 1))?,
                        text: s.text.clone(),
                    })
                })
                .collect::<Result<Vec<_>, TurnProblem>>()?;
            let clip_act = act
                .or(segments.first().map(|s| s.act))
                .ok_or(TurnProblem::EmptyScript)?;
            Some(
                Plan::from_segments(clip_act, segments, PlanSource::Authored)
                    .map_err(TurnProblem::Script)?,
            )
        }
        None => None,
    };
    if file.words.is_some() && file.speech.is_none() {
        return Err(TurnProblem::WordsWithoutSpeech);
    }
    let recording = match &file.speech {
        Some(wav) => {
            let words = file.words.as_ref().map(|w| base.join(w));
            let recording = read_recording(&base.join(wav), words.as_deref())?;
            if let (Some(plan), Some(words)) = (&plan, &recording.words) {
                plan.check_words(words)
                    .map_err(TurnProblem::WordsMismatch)?;
            }
            Some(Arc::new(recording))
        }
        None => None,
    };
    Ok(Turn {
        line,
        file,
        learner,
        act,
        affect,
        plan,
        recording,
    })
}

impl Turn {
    /// `base` with this turn's learner line and hand-set values (affect, act, plan,
    /// recording) in place of its own: every hand-set value of the turn before is released.
    /// An act is forced only on a turn without a script; a conditioning act, which no turn
    /// sets, stays as `base` has it.
    pub fn settings(&self, base: SessionSettings) -> SessionSettings {
        let overrides = Overrides {
            conditioning_act: base.overrides.conditioning_act,
            ..Overrides::default()
        };
        SessionSettings {
            learner_text: self.learner.clone(),
            overrides,
            ..base
        }
        .with_affect(self.affect)
        .with_act(self.act.filter(|_| self.plan.is_none()))
        .with_plan(self.plan.clone())
        .with_recording(self.recording.clone())
    }

    /// Sets the session up for this turn ([`Turn::settings`] over the session's own).
    pub fn apply(&self, session: &mut Session) -> Result<(), PipelineError> {
        session.apply(&self.settings(session.settings()))
    }

    /// A one-line description: the learner's line, or the script's first words.
    pub fn summary(&self) -> String {
        let text = match &self.plan {
            Some(p) => format!("script: {}", p.speech),
            None => format!("learner: {}", self.learner),
        };
        let mut short: String = text.chars().take(60).collect();
        if short.len() < text.len() {
            short.push_str("...");
        }
        short
    }
}

impl Lesson {
    /// The folder its turns' paths (recordings, alignments) are relative to.
    pub fn folder(&self) -> &Path {
        folder_of(&self.source)
    }

    /// The lesson file's text (format version 1) for these turns, as [`read_lesson`] reads it.
    pub fn to_toml(&self) -> String {
        #[derive(Serialize)]
        struct Out<'a> {
            format: &'a str,
            version: u32,
            title: &'a str,
            #[serde(skip_serializing_if = "Option::is_none")]
            topic: Option<&'a str>,
            turn: Vec<&'a TurnFile>,
        }
        let out = Out {
            format: LESSON_FORMAT,
            version: LESSON_VERSION,
            title: &self.title,
            topic: self.topic.as_deref(),
            turn: self.turns.iter().map(|t| &t.file).collect(),
        };
        toml::to_string(&out).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Lesson, LessonError> {
        parse_lesson(text, Path::new("lesson.toml"))
    }

    const HEAD: &str = "format = \"rgvlmd-lesson\"\nversion = 1\n";

    #[test]
    fn turns_are_read_with_their_acts_and_scripts() {
        let lesson = parse(&format!(
            "{HEAD}title = \"t\"\n\n[[turn]]\nlearner = \"I don't get it\"\n\n[[turn]]\nscript = [\n  {{ act = \"explain\", text = \"A half is one of two equal parts.\" }},\n  {{ act = \"checkin\", text = \"Does that make sense?\" }},\n]\n"
        ))
        .unwrap();
        assert_eq!(lesson.turns.len(), 2);
        assert_eq!(lesson.turns[0].learner, "I don't get it");
        assert_eq!(lesson.turns[0].line, 5);
        let plan = lesson.turns[1].plan.as_ref().unwrap();
        assert_eq!(plan.act, TeachingAct::Explain);
        assert_eq!(plan.segments.len(), 2);
        assert_eq!(lesson.turns[1].line, 8);
        // What a save writes reads back the same.
        let again = parse(&lesson.to_toml()).unwrap();
        assert_eq!(
            again.turns.iter().map(|t| &t.file).collect::<Vec<_>>(),
            lesson.turns.iter().map(|t| &t.file).collect::<Vec<_>>()
        );
    }

    #[test]
    fn bad_lessons_name_the_line_or_turn() {
        let e = parse(&format!(
            "{HEAD}\n[[turn]]\nlearner = \"hi\"\nvoice = \"x\"\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("lesson.toml: line 6:") && e.contains("voice"),
            "{e}"
        );
        let e = parse(&format!(
            "{HEAD}\n[[turn]]\nlearner = \"hi\"\n\n[[turn]]\nact = \"hint\"\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("lesson.toml: turn 2 (line 7):") && e.contains("learner line"),
            "{e}"
        );
        let e = parse(&format!(
            "{HEAD}\n[[turn]]\nlearner = \"hi\"\nact = \"shout\"\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("turn 1") && e.contains("\"shout\""), "{e}");
        let e = parse("format = \"rgvlmd-lesson\"\nversion = 2\n[[turn]]\nlearner = \"hi\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("version 2"), "{e}");
        let e = parse(&format!(
            "{HEAD}\n[[turn]]\nlearner = \"hi\"\nspeech = \"missing.wav\"\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("turn 1") && e.contains("missing.wav"), "{e}");
    }
}
