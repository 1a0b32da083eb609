//! The deliveries a front end runs: one utterance, a tutoring session that answers the
//! learner line after line, and a lesson turn after turn. Each goes through a [`Robot`] that
//! opens a sink for it and closes it after (the qi runner, a dry run, a recorder); the
//! speech call, the streamed motion, listening while delivering and the saved files are
//! decided here, and what happens is told to the front end as [`Note`]s, which it shows.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::{
    Begin, DeliveryError, Finish, Heard, Listener, LiveTurn, Message, MotionWindow, Posture, Sink,
    Spoken, StreamTiming, Streamed, TurnEnd, Until, keys_of, safe_speeds, stream, watch,
};
use crate::pipeline::Session;
use crate::pipeline::bundle::{BundleParts, write_bundle};
use crate::pipeline::lesson::{Lesson, turn_dir};
use engine_core::acts::TeachingAct;
use engine_core::speech::{Audio, Word};
use engine_perception::reasoning::Plan;
use engine_robot::executive::Executive;

/// Who speaks an utterance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Voice {
    /// The robot's own TTS: `ALTextToSpeech.say` with the plan's text.
    Robot,
    /// The project's synthesised WAV through `ALAudioPlayer` (word timings match the gesture).
    Project,
    /// A recording given with the turn, as recorded, through `ALAudioPlayer`.
    Recorded,
}

impl Voice {
    /// Every voice, in the order the command line lists them.
    pub const ALL: [Voice; 3] = [Voice::Robot, Voice::Project, Voice::Recorded];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Voice::Robot => "robot",
            Voice::Project => "project",
            Voice::Recorded => "recorded",
        }
    }

    /// The voice of a name.
    pub fn from_name(name: &str) -> Option<Voice> {
        Voice::ALL.into_iter().find(|v| v.name() == name)
    }
}

/// How one utterance is spoken and kept.
#[derive(Debug, Clone)]
pub struct TurnDelivery {
    /// Who speaks.
    pub voice: Voice,
    /// The recording the recorded voice plays.
    pub recorded: Option<PathBuf>,
    /// The folder the delivery is saved in (the export bundle and `windows.json`).
    pub save: Option<PathBuf>,
}

/// What a person chose for every delivery of a run.
#[derive(Debug, Clone)]
pub struct DeliverySettings {
    /// The robot's address, named in the begin message.
    pub robot: String,
    /// Seconds from the speech call to the first motion call (negative: motion first).
    pub speech_offset: f64,
    /// Where the robot finds a WAV it plays; none: the local path.
    pub robot_wav: Option<String>,
    /// What the robot does afterwards; none: back to the posture it had.
    pub finish: Option<Finish>,
}

/// The executive's part of a delivery: where events come from, the rules that decide them,
/// and the log of every decision.
pub struct Listening {
    /// The events' source.
    pub listener: Listener,
    /// The rules.
    pub executive: Executive,
    /// Every event with its decision, reason and timing.
    pub log: Vec<Value>,
}

/// What a delivery tells its front end as it happens.
#[derive(Debug, Clone, PartialEq)]
pub enum Note {
    /// The plan and its speech are ready and the speech call is sent.
    Prepared {
        /// The act the plan teaches with.
        act: TeachingAct,
        /// The speech's length (s).
        speech_seconds: f64,
        /// Who speaks it.
        voice: Voice,
        /// Since the request.
        after: Duration,
    },
    /// The first motion window went out.
    FirstWindow {
        /// Its frames.
        frames: usize,
        /// Since the request.
        after: Duration,
    },
    /// Every window of the turn is generated and sent.
    Generated {
        /// Windows sent.
        windows: usize,
        /// Since the request.
        after: Duration,
    },
    /// A replanned turn's plan and speech are ready and its speech call is sent.
    Replanned {
        /// The new act.
        act: TeachingAct,
        /// The new speech's length (s).
        speech_seconds: f64,
        /// Since the cut.
        after: Duration,
    },
    /// A tutoring session is ready and waits for the learner's first line.
    Waiting,
    /// The executive handed the delivery back.
    Watched(TurnEnd, Until),
    /// What the executive heard.
    Heard(Heard),
    /// A lesson's turn begins (counted from 1).
    Turn {
        /// The turn's number.
        number: usize,
        /// Turns in the lesson.
        count: usize,
        /// The turn in words.
        summary: String,
    },
    /// Every turn of a lesson was delivered.
    LessonDelivered {
        /// Turns delivered.
        count: usize,
        /// The lesson file.
        path: PathBuf,
    },
}

impl Note {
    /// The note as a line for a person (`rgvlmd play` prints it; the studio shows it); none
    /// for a turn that simply ran to its end.
    pub fn describe(&self) -> Option<String> {
        let ms = |d: &Duration| d.as_secs_f64() * 1000.0;
        Some(match self {
            Note::Prepared {
                act,
                speech_seconds,
                voice,
                after,
            } => format!(
                "play: {} ({speech_seconds:.2} s of speech, {} voice); plan ready after {:.0} ms",
                act.name(),
                voice.name(),
                ms(after)
            ),
            Note::FirstWindow { frames, after } => format!(
                "play: first window ({frames} frames) generated {:.0} ms after the request",
                ms(after)
            ),
            Note::Generated { windows, after } => format!(
                "play: all {windows} windows generated {:.0} ms after the request",
                ms(after)
            ),
            Note::Replanned {
                act,
                speech_seconds,
                after,
            } => format!(
                "play: replanned to {} ({speech_seconds:.2} s of speech), plan ready {:.0} ms after the cut",
                act.name(),
                ms(after)
            ),
            Note::Waiting => {
                "play: the robot is ready; waiting for the learner's first line".into()
            }
            Note::Watched(TurnEnd::Ended, Until::TurnEnds) => {
                "play: the executive ended the turn".into()
            }
            Note::Watched(TurnEnd::Ended, Until::SessionEnds) => {
                "play: the executive ended the session".into()
            }
            Note::Watched(TurnEnd::Finished, Until::SessionEnds) => {
                "play: the input ended; the session is over".into()
            }
            Note::Watched(TurnEnd::Finished, Until::TurnEnds) => return None,
            Note::Heard(Heard::Switch(line) | Heard::Refused(line)) => line.clone(),
            Note::Turn {
                number,
                count,
                summary,
            } => format!("play: turn {number} of {count}: {summary}"),
            Note::LessonDelivered { count, path } => {
                format!("play: delivered all {count} turns of {}", path.display())
            }
        })
    }

    /// Whether the note is a refusal (a line that was not an event, or came too late), which
    /// a terminal front end writes to standard error.
    pub fn is_refusal(&self) -> bool {
        matches!(self, Note::Heard(Heard::Refused(_)))
    }
}

/// Where a front end's deliveries go: a sink opened for each delivery and closed after its
/// last message (waiting for the robot's report, or, when the delivery failed, stopping the
/// robot safely first). The front end's own error type carries its context.
pub trait Robot {
    /// The sink a delivery sends into.
    type Sink: Sink;
    /// The front end's error.
    type Error: From<DeliveryError>;
    /// Opens the sink of one delivery.
    fn open(&mut self) -> Result<Self::Sink, Self::Error>;
    /// Closes it: `delivered` is how the delivery went; the result says how it ended.
    fn close(
        &mut self,
        sink: Self::Sink,
        delivered: Result<(), Self::Error>,
    ) -> Result<(), Self::Error>;
    /// The error with where it happened (a lesson's file and turn) in front.
    fn context(&self, error: Self::Error, place: String) -> Self::Error;
}

/// Runs `deliver` on a sink the robot opens, and closes it with the outcome.
fn on_robot<R: Robot>(
    robot: &mut R,
    deliver: impl FnOnce(&mut R::Sink) -> Result<(), DeliveryError>,
) -> Result<(), R::Error> {
    let mut sink = robot.open()?;
    let delivered = deliver(&mut sink).map_err(R::Error::from);
    robot.close(sink, delivered)
}

/// Generates the session's utterance and delivers it window by window: the robot readied
/// while the speech is synthesised, the speech call, each window as it is generated, the
/// executive listening to the end of the turn (with `listening`), the saved files.
pub fn deliver_utterance<R: Robot>(
    robot: &mut R,
    settings: &DeliverySettings,
    (session, turn): (&mut Session, &TurnDelivery),
    listening: Option<&mut Listening>,
    (request, note): (Instant, &mut dyn FnMut(Note)),
) -> Result<(), R::Error> {
    on_robot(robot, |sink| {
        let sent = utterance(settings, (session, turn), listening, sink, (request, note))?;
        sink.send(&Message::End)?;
        if let Some(dir) = &turn.save {
            // After a replan the bundle is the replanned turn's; windows.json keeps every call.
            save_delivery(dir, &sent, session)?;
        }
        Ok(())
    })
}

/// A tutoring session: the robot readied once, the first turn spoken when the session has
/// the learner's line (else the robot waits, ready), then every line the executive hears
/// answered from the posture the robot is in, until a stop or the end of the input.
pub fn deliver_session<R: Robot>(
    robot: &mut R,
    settings: &DeliverySettings,
    (session, turn): (&mut Session, &TurnDelivery),
    listening: &mut Listening,
    (first_line, note): (bool, &mut dyn FnMut(Note)),
) -> Result<(), R::Error> {
    on_robot(robot, |sink| {
        let speed_fraction = session.config().retarget.speed_fraction;
        let start = ready_the_robot(settings, session, sink)?;
        let mut sent = Vec::new();
        // The first turn's WAV stays until the session is over: the robot may load it late.
        let mut temporary = Vec::new();
        let mut live = LiveTurn {
            session: &mut *session,
            start,
            keys: Vec::new(),
            speech_at: 0.0,
            words: Vec::new(),
            speech_seconds: 0.0,
            speed_fraction,
        };
        if first_line {
            let (_, first, words, seconds) = replan_turn(
                (settings, turn),
                live.session,
                sink,
                start,
                &mut temporary,
                note,
            )?;
            sent = first;
            live.words = words;
            live.speech_seconds = seconds;
        } else {
            note(Note::Waiting);
        }
        let watched = (&mut sent, Until::SessionEnds);
        listen_while_delivering(settings, turn, live, sink, listening, watched, note)?;
        sink.send(&Message::End)?;
        if let Some(dir) = &turn.save
            && !sent.is_empty()
        {
            save_delivery(dir, &sent, session)?;
        }
        Ok(())
    })
}

/// Delivers every turn of a lesson in order, each from a fresh start of the robot's sink; a
/// turn with a recording is spoken by it, the others by `voice` (the robot's TTS when none).
/// An interrupted or failed turn ends the lesson; its error names the lesson and the turn.
pub fn deliver_lesson<R: Robot>(
    robot: &mut R,
    settings: &DeliverySettings,
    (lesson, path, session): (&Lesson, &Path, &mut Session),
    (voice, save): (Option<Voice>, Option<&Path>),
    mut listening: Option<&mut Listening>,
    note: &mut dyn FnMut(Note),
) -> Result<(), R::Error> {
    let count = lesson.turns.len();
    for (i, turn) in lesson.turns.iter().enumerate() {
        note(Note::Turn {
            number: i + 1,
            count,
            summary: turn.summary(),
        });
        let place = || format!("{}: turn {} (line {})", path.display(), i + 1, turn.line);
        let in_turn = |e: DeliveryError| robot.context(e.into(), place());
        turn.apply(session).map_err(|e| in_turn(e.into()))?;
        let voice = match (&turn.recording, voice) {
            (Some(_), _) => Voice::Recorded,
            (None, Some(Voice::Recorded)) => {
                let why = "the recorded voice, but the turn has no recording (speech = ...)";
                return Err(in_turn(DeliveryError::Speech(why.into())));
            }
            (None, v) => v.unwrap_or(Voice::Robot),
        };
        let delivery = TurnDelivery {
            voice,
            recorded: turn.recording.as_ref().map(|r| r.path.clone()),
            save: save.map(|d| turn_dir(d, i)),
        };
        let turn_of = (&mut *session, &delivery);
        let mut told = |n| note(n);
        let request: (Instant, &mut dyn FnMut(Note)) = (Instant::now(), &mut told);
        deliver_utterance(robot, settings, turn_of, listening.as_deref_mut(), request)
            .map_err(|e| robot.context(e, place()))?;
        session.commit_turn();
    }
    note(Note::LessonDelivered {
        count,
        path: path.to_path_buf(),
    });
    Ok(())
}

/// One utterance up to its last window (and, with `listening`, the executive's turn): the
/// windows sent.
fn utterance(
    settings: &DeliverySettings,
    (session, turn): (&mut Session, &TurnDelivery),
    listening: Option<&mut Listening>,
    sink: &mut dyn Sink,
    (request, note): (Instant, &mut dyn FnMut(Note)),
) -> Result<Vec<MotionWindow>, DeliveryError> {
    let speed_fraction = session.config().retarget.speed_fraction;
    // The robot gets ready (stiffness, start posture) while the speech is synthesised.
    let start = ready_the_robot(settings, session, sink)?;
    let (plan, utterance) = session.prepare()?;
    let prepared = request.elapsed();
    if let Some(dir) = &turn.save {
        save_prepared(dir, &plan, &utterance.audio)?;
    }
    let (speech_at, motion_at) = if settings.speech_offset >= 0.0 {
        (0.0, settings.speech_offset)
    } else {
        (-settings.speech_offset, 0.0)
    };
    // The synthesised speech: kept in the save folder, or, when the robot plays it, in a
    // temporary file kept to the end.
    let (wav, temporary_wav) = speech_wav_path(turn.save.as_deref(), turn.voice)?;
    if let Some(file) = &temporary_wav {
        engine_core::speech::write_wav(file.path(), &utterance.audio)?;
    }
    let speech = speech_message(settings, turn, &plan, wav.as_deref(), speech_at)?;
    sink.send(&speech)?;
    note(Note::Prepared {
        act: plan.act,
        speech_seconds: utterance.audio.duration(),
        voice: turn.voice,
        after: prepared,
    });
    let timing = StreamTiming {
        motion_at,
        speed_fraction,
    };
    let streamed = stream_turn(session, start, timing, (prepared, sink), note)?;
    let mut sent = streamed.windows;
    if streamed.outcome.is_none() {
        return Err(DeliveryError::Interrupted("interrupted".into()));
    }
    note(Note::Generated {
        windows: sent.len(),
        after: request.elapsed(),
    });
    if let Some(listening) = listening {
        let live = LiveTurn {
            session: &mut *session,
            start,
            keys: Vec::new(),
            speech_at,
            words: utterance.words.clone(),
            speech_seconds: utterance.audio.duration(),
            speed_fraction,
        };
        let watched = (&mut sent, Until::TurnEnds);
        listen_while_delivering(settings, turn, live, sink, listening, watched, note)?;
    }
    Ok(sent)
}

/// Sends the delivery's first message: stiffness on, the move to the posture the motion is
/// generated from (returned), the finish; the robot moves while the first turn is prepared.
fn ready_the_robot(
    settings: &DeliverySettings,
    session: &mut Session,
    sink: &mut dyn Sink,
) -> Result<Posture, DeliveryError> {
    let start = session.start_posture()?;
    sink.send(&Message::Begin(Begin {
        robot: settings.robot.clone(),
        start: Some(start),
        velocity: safe_speeds(session.nao(), session.config().retarget.speed_fraction),
        finish: settings.finish.unwrap_or(Finish::Previous),
    }))?;
    Ok(start)
}

/// Hands the turn on the robot to the executive until it is over: every event decided and
/// acted on; `sent` gains the calls of a replanned turn.
fn listen_while_delivering(
    settings: &DeliverySettings,
    turn: &TurnDelivery,
    mut live: LiveTurn<'_>,
    sink: &mut dyn Sink,
    listening: &mut Listening,
    (sent, until): (&mut Vec<MotionWindow>, Until),
    note: &mut dyn FnMut(Note),
) -> Result<(), DeliveryError> {
    live.keys = keys_of(sent);
    let mut temporary = Vec::new();
    // The replanned turn and the executive's words both tell the front end as they happen.
    let note = std::cell::RefCell::new(note);
    let mut replan = |session: &mut Session, sink: &mut dyn Sink, from| {
        let mut told = |n| (note.borrow_mut())(n);
        let replanned = replan_turn(
            (settings, turn),
            session,
            sink,
            from,
            &mut temporary,
            &mut told,
        );
        let (keys, more, words, seconds) =
            replanned.map_err(|e| DeliveryError::Replan(e.into()))?;
        sent.extend(more);
        Ok((keys, words, seconds))
    };
    let listened = (
        &mut listening.listener,
        &mut listening.executive,
        &mut listening.log,
    );
    let mut heard = |h: Heard| (note.borrow_mut())(Note::Heard(h));
    let watched = watch(&mut live, sink, listened, (&mut replan, &mut heard), until)?;
    (note.borrow_mut())(Note::Watched(watched, until));
    Ok(())
}

/// What a replanned turn sent: the keys (from the rebased start), the windows, the words and
/// the speech's length.
type ReplannedTurn = (Vec<(f64, Posture)>, Vec<MotionWindow>, Vec<Word>, f64);

/// A new turn after a rebasing cut (a replan, or a session's next answer): the policy's new
/// decision, its plan and speech (the robot's voice when the recording cannot say the new
/// words), the speech sent to start with the motion, and the motion streamed from `from`.
fn replan_turn(
    (settings, turn): (&DeliverySettings, &TurnDelivery),
    session: &mut Session,
    sink: &mut dyn Sink,
    from: Posture,
    temporary: &mut Vec<tempfile::NamedTempFile>,
    note: &mut dyn FnMut(Note),
) -> Result<ReplannedTurn, DeliveryError> {
    let started = Instant::now();
    let (plan, utterance) = session.prepare()?;
    let voice = match turn.voice {
        Voice::Recorded => Voice::Robot,
        v => v,
    };
    let wav = match voice {
        Voice::Project => {
            let file = temporary_wav("rgvlmd-replan")?;
            engine_core::speech::write_wav(file.path(), &utterance.audio)?;
            let path = file.path().to_path_buf();
            temporary.push(file);
            Some(path)
        }
        _ => None,
    };
    let spoken = TurnDelivery {
        voice,
        recorded: None,
        save: None,
    };
    sink.send(&speech_message(
        settings,
        &spoken,
        &plan,
        wav.as_deref(),
        0.0,
    )?)?;
    note(Note::Replanned {
        act: plan.act,
        speech_seconds: utterance.audio.duration(),
        after: started.elapsed(),
    });
    let timing = StreamTiming {
        motion_at: 0.0,
        speed_fraction: session.config().retarget.speed_fraction,
    };
    let streamed = stream_turn(session, from, timing, (started.elapsed(), sink), note)?;
    Ok((
        streamed.keys(),
        streamed.windows,
        utterance.words,
        utterance.audio.duration(),
    ))
}

/// A new temporary WAV file, kept until it is dropped.
fn temporary_wav(prefix: &str) -> Result<tempfile::NamedTempFile, DeliveryError> {
    tempfile::Builder::new()
        .prefix(prefix)
        .suffix(".wav")
        .tempfile()
        .map_err(|e| DeliveryError::Speech(format!("cannot create a temporary WAV: {e}")))
}

/// Writes the plan and its speech into the save folder (created here) through the export
/// bundle, before any motion exists.
fn save_prepared(dir: &Path, plan: &Plan, audio: &Audio) -> Result<(), DeliveryError> {
    let parts = BundleParts {
        plan: Some(plan),
        audio: Some(audio),
        ..BundleParts::default()
    };
    write_bundle(dir, &parts)?;
    Ok(())
}

/// Where the synthesised speech is written: the save folder's `speech.wav`, a temporary file
/// (returned too, so that it lives to the end) when the project voice plays it, or nowhere.
fn speech_wav_path(
    save: Option<&Path>,
    voice: Voice,
) -> Result<(Option<PathBuf>, Option<tempfile::NamedTempFile>), DeliveryError> {
    Ok(match (save, voice) {
        (Some(dir), _) => (Some(dir.join("speech.wav")), None),
        (None, Voice::Project) => {
            let file = temporary_wav("rgvlmd-speech")?;
            (Some(file.path().to_path_buf()), Some(file))
        }
        (None, Voice::Robot | Voice::Recorded) => (None, None),
    })
}

/// The speech message: the robot's TTS saying the plan's text, or ALAudioPlayer playing the
/// WAV at the path the robot sees.
fn speech_message(
    settings: &DeliverySettings,
    turn: &TurnDelivery,
    plan: &Plan,
    wav: Option<&Path>,
    speech_at: f64,
) -> Result<Message, DeliveryError> {
    let robot_path = |local: &Path| -> Result<String, DeliveryError> {
        match &settings.robot_wav {
            Some(p) => Ok(p.clone()),
            None => std::fs::canonicalize(local)
                .map(|p| p.display().to_string())
                .map_err(|e| {
                    DeliveryError::Speech(format!("cannot find {}: {e}", local.display()))
                }),
        }
    };
    let spoken = match turn.voice {
        Voice::Robot => Spoken::Tts(plan.speech.clone()),
        Voice::Project => {
            let local = wav.ok_or_else(|| {
                DeliveryError::Speech("the project voice has no synthesised WAV".into())
            })?;
            Spoken::Audio(robot_path(local)?)
        }
        Voice::Recorded => {
            let local = turn.recorded.as_deref().ok_or_else(|| {
                DeliveryError::Speech("the recorded voice has no recording".into())
            })?;
            Spoken::Audio(robot_path(local)?)
        }
    };
    Ok(Message::Speech {
        at: speech_at,
        spoken,
    })
}

/// Streams the session's motion from `start` into the sink, telling when the first window
/// went out (`prepared`: when the plan and speech were ready, from the request).
fn stream_turn(
    session: &mut Session,
    start: Posture,
    timing: StreamTiming,
    (prepared, sink): (Duration, &mut dyn Sink),
    note: &mut dyn FnMut(Note),
) -> Result<Streamed, DeliveryError> {
    stream(session, start, timing, sink, &mut |piece| {
        if piece.index == 0 {
            note(Note::FirstWindow {
                frames: piece.angles.len(),
                after: prepared + piece.ready_after,
            });
        }
    })
}

/// Writes each call as sent (`windows.json`, the runner's messages) and the export bundle of
/// the delivered turn (the plan, speech, gesture, the whole delivered trajectory as every NAO
/// export, the Choregraphe project), as the demo and `lesson render` write it.
fn save_delivery(
    dir: &Path,
    sent: &[MotionWindow],
    session: &Session,
) -> Result<(), DeliveryError> {
    let failed = |path: &Path, e: &dyn std::fmt::Display| DeliveryError::Save {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(|e| failed(dir, &e))?;
    let messages: Vec<Value> = sent
        .iter()
        .map(|w| Message::Window(w.clone()).to_json())
        .collect();
    let windows = Value::Array(messages).to_string();
    let path = dir.join("windows.json");
    engine_core::io::write_atomic(&path, windows.as_bytes()).map_err(|e| failed(&path, &e))?;
    session.write_bundle(dir)?;
    Ok(())
}
