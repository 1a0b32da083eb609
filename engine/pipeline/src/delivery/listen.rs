//! Listening while delivering (`rgvlmd play --listen`): events (JSON lines on standard input
//! or a local Unix socket) arrive during a turn, each is decided by `engine_robot::executive`'s
//! rules, logged with its reason and timing, and acted on through the sink: a cut (motion
//! killed now, speech stopped at the end of its word), a reactive gesture from the posture the
//! robot is in, or a replanned turn streamed from there.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

use super::{
    Cut, DeliveryError, Message, MotionCall, MotionWindow, Posture, Sink, WindowIndex, WindowStart,
    wall_now,
};
use crate::pipeline::Session;
use engine_core::speech::Word;
use engine_perception::policy::AffectSample;
use engine_robot::executive::{Action, Event, Executive, Rules, Ruling, cut_time, parse_event};
use engine_robot::executive::{posture_at, reactive_gesture};

/// One line that arrived, with when.
struct Incoming {
    line: String,
    at: Instant,
    wall: f64,
}

/// Where events come from: a thread reading lines into a channel.
pub struct Listener {
    lines: Receiver<Incoming>,
    /// Lines read so far (for messages).
    count: usize,
    /// Whether the source has closed (nothing more will come).
    closed: bool,
}

impl Listener {
    /// Listens on standard input (`stdin`) or on a Unix socket at the path given (created
    /// here; every connection's lines are read).
    pub fn open(source: &str) -> Result<Listener, DeliveryError> {
        let (send, lines) = channel();
        let forward = move |reader: Box<dyn BufRead + Send>,
                            send: std::sync::mpsc::Sender<Incoming>| {
            for line in reader.lines().map_while(Result::ok) {
                let incoming = Incoming {
                    line,
                    at: Instant::now(),
                    wall: wall_now(),
                };
                if send.send(incoming).is_err() {
                    break;
                }
            }
        };
        if source == "stdin" || source == "-" {
            std::thread::spawn(move || forward(Box::new(BufReader::new(std::io::stdin())), send));
        } else {
            let path = PathBuf::from(source);
            if path.exists() {
                return Err(DeliveryError::Listen(format!(
                    "{}: the path exists; give a new socket path (or stdin)",
                    path.display()
                )));
            }
            let socket = std::os::unix::net::UnixListener::bind(&path).map_err(|e| {
                DeliveryError::Listen(format!("{}: cannot create the socket: {e}", path.display()))
            })?;
            std::thread::spawn(move || {
                for stream in socket.incoming().map_while(Result::ok) {
                    let send = send.clone();
                    std::thread::spawn(move || forward(Box::new(BufReader::new(stream)), send));
                }
            });
        }
        Ok(Listener {
            lines,
            count: 0,
            closed: false,
        })
    }

    fn next(&mut self, wait: Duration) -> Option<Incoming> {
        match self.lines.recv_timeout(wait) {
            Ok(line) => {
                self.count += 1;
                Some(line)
            }
            Err(RecvTimeoutError::Timeout) => None,
            Err(RecvTimeoutError::Disconnected) => {
                // The source has closed: nothing more will come, but the turn goes on.
                self.closed = true;
                std::thread::sleep(wait);
                None
            }
        }
    }

    /// Reports the lines that came after the delivery ended: each as a refusal, into `log`
    /// too.
    pub fn after_the_turn(&mut self, log: &mut Vec<Value>, heard: &mut dyn FnMut(Heard)) {
        while let Some(incoming) = self.next(Duration::ZERO) {
            heard(Heard::Refused(format!(
                "executive: event {} after the turn ended, ignored: {}",
                self.count,
                incoming.line.trim()
            )));
            log.push(json!({
                "wall": incoming.wall,
                "line": incoming.line,
                "decision": "ignored: the turn had ended",
            }));
        }
    }
}

/// What a running delivery is, for the executive: where it started, what it sent, what it
/// says.
pub struct LiveTurn<'a> {
    /// The session that generated it (and replans it).
    pub session: &'a mut Session,
    /// The posture the delivery started from.
    pub start: Posture,
    /// Every key sent so far: (seconds from the synchronised start, posture).
    pub keys: Vec<(f64, Posture)>,
    /// When the speech starts, from the synchronised start.
    pub speech_at: f64,
    /// The speech's words and their times.
    pub words: Vec<Word>,
    /// The speech's length.
    pub speech_seconds: f64,
    /// The share of NAO's velocity limits the motion may use.
    pub speed_fraction: f64,
}

/// How long the executive listens.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Until {
    /// Until the turn is over: its last key and its speech are past, or the executive ended it.
    TurnEnds,
    /// Turn after turn (`play --tutor`): between turns the rules still decide each event (a
    /// learner's line starts the next turn from the robot's posture), until a stop or, once
    /// the robot is idle, the end of the input.
    SessionEnds,
}

/// What the executive heard worth telling a person, as it happened.
#[derive(Debug, Clone, PartialEq)]
pub enum Heard {
    /// An event switched what the robot does (a stop, a gesture, a replan).
    Switch(String),
    /// A line that was not an event, or came after the turn.
    Refused(String),
}

/// What the executive left the delivery with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TurnEnd {
    /// The plan ran to its end.
    Finished,
    /// The executive ended the turn early (a reactive gesture or a stop).
    Ended,
}

/// The rules of a rules file (`--executive FILE`), or the shipped ones.
pub fn read_rules(path: Option<&Path>) -> Result<Rules, DeliveryError> {
    match path {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| DeliveryError::Listen(format!("cannot read {}: {e}", p.display())))?;
            Ok(Rules::parse(&text, &p.display().to_string())?)
        }
        None => Ok(Rules::embedded()),
    }
}

/// What a replanned turn hands back: the keys sent (from the rebased start), its words and
/// the speech's length.
pub type Replanned = (Vec<(f64, Posture)>, Vec<Word>, f64);

/// A replanned turn's generation, handed back to the front end: the session holds the new
/// input; the front end prepares the plan and speech, sends the speech and streams the
/// motion from the posture given.
pub type Replan<'f> =
    dyn FnMut(&mut Session, &mut dyn Sink, Posture) -> Result<Replanned, DeliveryError> + 'f;

/// Listens while the turn is delivered (and, with [`Until::SessionEnds`], between turns):
/// decides each event, logs it, and acts; returns when the turn (or the session) is over.
pub fn watch(
    turn: &mut LiveTurn<'_>,
    sink: &mut dyn Sink,
    listening: (&mut Listener, &mut Executive, &mut Vec<Value>),
    (replan, heard): (&mut Replan<'_>, &mut dyn FnMut(Heard)),
    until: Until,
) -> Result<TurnEnd, DeliveryError> {
    let (listener, executive, log) = listening;
    loop {
        let clock = sink.clock();
        if turn_over(turn, clock, until) && (until == Until::TurnEnds || listener.closed) {
            return Ok(TurnEnd::Finished);
        }
        let Some(incoming) = listener.next(Duration::from_millis(5)) else {
            continue;
        };
        let at = clock.map_or(0.0, |c| incoming.wall - c);
        let event = match parse_event(&incoming.line) {
            Ok(e) => e,
            Err(why) => {
                heard(Heard::Refused(format!(
                    "executive: line {}: not an event ({why}): {}",
                    listener.count,
                    incoming.line.trim()
                )));
                log.push(
                    json!({"wall": incoming.wall, "at": at, "line": incoming.line, "error": why.to_string()}),
                );
                continue;
            }
        };
        // The refractory time runs on the wall clock: a replan restarts the delivery's clock.
        let decision = executive.decide(&event, incoming.wall);
        let mut entry = json!({
            "wall": incoming.wall,
            "at": at,
            "line": incoming.line,
            "action": decision.action.describe(),
            "rule": decision.rule,
            "reason": decision.reason,
        });
        if decision.action.switches() {
            heard(Heard::Switch(format!(
                "executive: {at:.2} s {} -> {} ({})",
                incoming.line.trim(),
                decision.action.describe(),
                decision.reason
            )));
        }
        let outcome = act(turn, sink, &event, &decision, clock, replan)?;
        entry["first_call_ms"] = json!(incoming.at.elapsed().as_secs_f64() * 1000.0);
        log.push(entry);
        let session_goes_on =
            until == Until::SessionEnds && !matches!(decision.action, Action::Stop);
        if let Some(outcome) = outcome
            && !session_goes_on
        {
            return Ok(outcome);
        }
    }
}

/// Whether the turn's last key and its speech are past; before the first turn of a session,
/// the robot is idle.
fn turn_over(turn: &LiveTurn<'_>, clock: Option<f64>, until: Until) -> bool {
    let end = turn
        .keys
        .last()
        .map_or(0.0, |k| k.0)
        .max(turn.speech_at + turn.speech_seconds);
    match clock {
        Some(c) => wall_now() - c > end + 0.2,
        None => until == Until::SessionEnds && turn.keys.is_empty(),
    }
}

/// Carries out one decision; `Some` when the turn ends here.
fn act(
    turn: &mut LiveTurn<'_>,
    sink: &mut dyn Sink,
    event: &Event,
    decision: &Ruling,
    clock: Option<f64>,
    replan: &mut Replan<'_>,
) -> Result<Option<TurnEnd>, DeliveryError> {
    let now = clock.map_or(0.0, |c| wall_now() - c);
    let posture = posture_at(turn.start, &turn.keys, now);
    let speech_now = now - turn.speech_at;
    let stop_at = (speech_now >= 0.0 && speech_now < turn.speech_seconds)
        .then(|| turn.speech_at + cut_time(&turn.words, speech_now));
    match decision.action {
        Action::Continue => Ok(None),
        Action::Stop => {
            sink.send(&Message::Cut(Cut {
                speech_stop_at: stop_at,
                rebase: false,
            }))?;
            Ok(Some(TurnEnd::Ended))
        }
        Action::React(gesture) => {
            let nao = turn.session.nao().clone();
            let trajectory = reactive_gesture(gesture, posture, &nao, turn.speed_fraction, 30.0)?;
            sink.send(&Message::Cut(Cut {
                speech_stop_at: stop_at,
                rebase: false,
            }))?;
            let window = MotionWindow {
                index: WindowIndex::Reactive(gesture.name().to_string()),
                start: WindowStart::Now,
                first_frame: None,
                named: false,
                call: MotionCall::Angles(engine_robot::robot::angle_interpolation(&trajectory)),
            };
            sink.send(&Message::Window(window.clone()))?;
            // What the robot does from now on: the gesture, then it holds (a session's next
            // turn starts from the gesture's last posture).
            turn.keys.retain(|k| k.0 <= now);
            turn.keys.extend(window.keys(now));
            turn.speech_seconds = stop_at.map_or_else(
                || speech_now.clamp(0.0, turn.speech_seconds),
                |s| s - turn.speech_at,
            );
            Ok(Some(TurnEnd::Ended))
        }
        Action::Replan => {
            // The turn so far enters the policy's history; the event is the new input, and
            // the policy decides the act and the reasoner writes the plan anew.
            turn.session.commit_turn();
            turn.session.set_plan(None)?;
            turn.session.set_act(None);
            turn.session.set_recording(None);
            match event {
                Event::Learner { text } => {
                    turn.session.set_affect(None);
                    turn.session.set_learner_text(text);
                }
                Event::Affect { valence, arousal } => turn
                    .session
                    .set_affect(Some(AffectSample::new(*valence, *arousal))),
                Event::Command(_) => {}
            }
            // The new turn's speech and motion start together with its first window, and
            // not before the old speech has stopped at its word's end.
            sink.send(&Message::Cut(Cut {
                speech_stop_at: stop_at,
                rebase: true,
            }))?;
            let (keys, words, seconds) = replan(turn.session, sink, posture)?;
            turn.start = posture;
            turn.keys = keys;
            turn.words = words;
            turn.speech_at = 0.0;
            turn.speech_seconds = seconds;
            Ok(None)
        }
    }
}
