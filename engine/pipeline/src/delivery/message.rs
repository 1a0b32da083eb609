//! The messages of a delivery, typed: what the robot is asked to do and when. JSON appears
//! only where a message crosses into the qi runner ([`Message::to_json`]), so that the loops
//! that send and read them back never parse their own output.

use serde::Deserialize;
use serde_json::{Value, json};

use engine_robot::robot::{AngleInterpolation, UPPER_BODY};

/// A posture in [`UPPER_BODY`] order.
pub type Posture = [f64; 14];

/// What the robot does once the delivery is over or interrupted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Finish {
    /// Back to the posture it had before, then its previous stiffness.
    Previous,
    /// `ALMotion.rest()`: the rest posture, stiffness off.
    Rest,
    /// Stay in the last posture with stiffness on.
    Hold,
}

impl Finish {
    /// Every finish, by the names [`Finish::name`] gives.
    pub const ALL: [Finish; 3] = [Finish::Previous, Finish::Rest, Finish::Hold];

    /// The finish of a name ("previous", "rest" or "hold"), as flags and files spell it.
    pub fn from_name(name: &str) -> Option<Finish> {
        Finish::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The runner protocol's word for it.
    pub fn name(self) -> &'static str {
        match self {
            Finish::Previous => "previous",
            Finish::Rest => "rest",
            Finish::Hold => "hold",
        }
    }
}

/// The first message of a delivery.
#[derive(Debug, Clone, PartialEq)]
pub struct Begin {
    /// The robot's address.
    pub robot: String,
    /// The start posture the robot moves to first (none: it starts where it is, for a file).
    pub start: Option<Posture>,
    /// Per-joint mean speeds (rad/s) for the start and finish moves.
    pub velocity: Vec<f64>,
    /// What happens afterwards.
    pub finish: Finish,
}

/// Who speaks a turn's words.
#[derive(Debug, Clone, PartialEq)]
pub enum Spoken {
    /// The robot's TTS (`ALTextToSpeech.say`) with this text.
    Tts(String),
    /// `ALAudioPlayer` playing the WAV at this path, as the robot sees it.
    Audio(String),
}

/// When a window starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindowStart {
    /// Seconds from the synchronised start.
    At(f64),
    /// The moment it arrives (a reactive gesture).
    Now,
}

/// Which window a message carries.
#[derive(Debug, Clone, PartialEq)]
pub enum WindowIndex {
    /// The n-th window of a streamed utterance (0 first).
    Streamed(usize),
    /// A reactive gesture, by name.
    Reactive(String),
}

/// `[interpolation type, dTime, dAngle]` of a Choregraphe Bezier key.
pub type BezierHandle = (i64, f64, f64);

/// The `angleInterpolationBezier` arguments of an export file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct BezierCall {
    /// Joint names.
    pub names: Vec<String>,
    /// One list of key times per joint.
    pub times: Vec<Vec<f64>>,
    /// One list of keys per joint: angle, left handle, right handle.
    pub keys: Vec<Vec<(f64, BezierHandle, BezierHandle)>>,
}

/// The motion call a window makes.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionCall {
    /// `ALMotion.angleInterpolation`, absolute angles.
    Angles(AngleInterpolation),
    /// `ALMotion.angleInterpolationBezier`.
    Bezier(BezierCall),
}

impl MotionCall {
    /// The runner's name for the call.
    pub fn kind(&self) -> &'static str {
        match self {
            MotionCall::Angles(_) => "angleInterpolation",
            MotionCall::Bezier(_) => "angleInterpolationBezier",
        }
    }

    /// Keys in the call, and the time of its last key.
    pub fn extent(&self) -> (usize, f64) {
        let times = match self {
            MotionCall::Angles(c) => &c.time_lists,
            MotionCall::Bezier(c) => &c.times,
        };
        let last = times
            .iter()
            .filter_map(|t| t.last().copied())
            .fold(0.0, f64::max);
        (times.first().map_or(0, Vec::len), last)
    }
}

/// One motion window.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionWindow {
    /// Which window.
    pub index: WindowIndex,
    /// When it starts.
    pub start: WindowStart,
    /// The motion frame of its first key (streamed windows).
    pub first_frame: Option<usize>,
    /// Whether the joint names travel with the call (a file's call names its own joints;
    /// generated windows use the begin message's).
    pub named: bool,
    /// The call.
    pub call: MotionCall,
}

impl MotionWindow {
    /// Its keys as postures, timed from the synchronised start (`now` stands for a reactive
    /// window's arrival); none for a Bezier call, whose curve the robot interpolates.
    pub fn keys(&self, now: f64) -> Vec<(f64, Posture)> {
        let MotionCall::Angles(call) = &self.call else {
            return Vec::new();
        };
        let at = match self.start {
            WindowStart::At(t) => t,
            WindowStart::Now => now,
        };
        let Some(times) = call.time_lists.first() else {
            return Vec::new();
        };
        times
            .iter()
            .enumerate()
            .map(|(k, t)| {
                let mut posture = [0.0; 14];
                for (p, angles) in posture.iter_mut().zip(&call.angle_lists) {
                    *p = angles[k];
                }
                (at + t, posture)
            })
            .collect()
    }
}

/// A cut: the motion killed now, the speech stopped at `speech_stop_at` (its word's end;
/// none: now).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cut {
    /// When the speech stops, from the synchronised start.
    pub speech_stop_at: Option<f64>,
    /// Whether the next window starts a new clock (a replanned turn).
    pub rebase: bool,
}

/// One message of the delivery protocol (see `assets/nao/play_runner.py`).
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// Stiffness on, the start move, the finish to come.
    Begin(Begin),
    /// The speech call and when it is made.
    Speech {
        /// Seconds from the synchronised start.
        at: f64,
        /// Who speaks.
        spoken: Spoken,
    },
    /// A motion window.
    Window(MotionWindow),
    /// Motion killed, speech stopped.
    Cut(Cut),
    /// No more messages: finish when the last call is over.
    End,
    /// Stop now, safely.
    Stop,
}

impl Message {
    /// One line saying what the message asks of the robot, for a dry run's list.
    pub fn describe(&self) -> String {
        match self {
            Message::Begin(b) => format!(
                "begin: {} joints stiff{}, then {} at the end",
                UPPER_BODY.len(),
                if b.start.is_some() {
                    ", eased to the start posture"
                } else {
                    ""
                },
                b.finish.name()
            ),
            Message::Speech { at, spoken } => match spoken {
                Spoken::Tts(text) => format!("{at:7.3} s ALTextToSpeech.say({text:?})"),
                Spoken::Audio(path) => format!("{at:7.3} s ALAudioPlayer.play({path})"),
            },
            Message::Window(w) => {
                let (keys, last) = w.call.extent();
                let at = match w.start {
                    WindowStart::At(t) => format!("{t:7.3} s"),
                    WindowStart::Now => "    now".into(),
                };
                format!(
                    "{at} ALMotion.{}({keys} keys over {last:.3} s)",
                    w.call.kind()
                )
            }
            Message::Cut(c) => format!(
                "cut: motion killed, speech stopped {}",
                c.speech_stop_at
                    .map_or("now".into(), |t| format!("at {t:.3} s"))
            ),
            Message::End => "end: the finish once the last call is over".into(),
            Message::Stop => "stop: the robot stopped safely now".into(),
        }
    }

    /// The message as the runner reads it: one JSON object.
    pub fn to_json(&self) -> Value {
        match self {
            Message::Begin(b) => json!({
                "op": "begin",
                "robot": b.robot,
                "names": UPPER_BODY,
                "start": b.start,
                "velocity": b.velocity,
                "finish": b.finish.name(),
            }),
            Message::Speech { at, spoken } => match spoken {
                Spoken::Tts(text) => {
                    json!({"op": "speech", "at": at, "service": "ALTextToSpeech", "text": text})
                }
                Spoken::Audio(path) => {
                    json!({"op": "speech", "at": at, "service": "ALAudioPlayer", "path": path})
                }
            },
            Message::Window(w) => window_json(w),
            Message::Cut(c) => {
                json!({"op": "cut", "speech_stop_at": c.speech_stop_at, "rebase": c.rebase})
            }
            Message::End => json!({"op": "end"}),
            Message::Stop => json!({"op": "stop"}),
        }
    }
}

fn window_json(w: &MotionWindow) -> Value {
    let mut v = json!({
        "op": "window",
        "index": match &w.index {
            WindowIndex::Streamed(i) => json!(i),
            WindowIndex::Reactive(name) => json!(format!("reactive {name}")),
        },
        "at": match w.start {
            WindowStart::At(t) => json!(t),
            WindowStart::Now => json!("now"),
        },
        "kind": w.call.kind(),
    });
    if let Some(f) = w.first_frame {
        v["first_frame"] = json!(f);
    }
    match &w.call {
        MotionCall::Angles(c) => {
            if w.named {
                v["names"] = json!(c.names);
            }
            v["angleLists"] = json!(c.angle_lists);
            v["timeLists"] = json!(c.time_lists);
        }
        MotionCall::Bezier(c) => {
            v["names"] = json!(c.names);
            v["times"] = json!(c.times);
            v["keys"] = json!(c.keys);
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angles(times: Vec<f64>) -> AngleInterpolation {
        AngleInterpolation {
            names: UPPER_BODY.iter().map(|s| s.to_string()).collect(),
            angle_lists: (0..14)
                .map(|j| times.iter().map(|t| j as f64 + t).collect())
                .collect(),
            time_lists: vec![times; 14],
            is_absolute: true,
        }
    }

    #[test]
    fn a_windows_keys_are_its_postures_at_its_start_plus_each_time() {
        let w = MotionWindow {
            index: WindowIndex::Streamed(2),
            start: WindowStart::At(1.5),
            first_frame: Some(45),
            named: false,
            call: MotionCall::Angles(angles(vec![0.1, 0.2])),
        };
        let keys = w.keys(99.0);
        assert_eq!(keys.len(), 2);
        assert!((keys[1].0 - 1.7).abs() < 1e-12);
        assert!((keys[1].1[3] - 3.2).abs() < 1e-12);
        let reactive = MotionWindow {
            start: WindowStart::Now,
            ..w.clone()
        };
        assert!((reactive.keys(4.0)[0].0 - 4.1).abs() < 1e-12);
        assert_eq!(w.call.extent(), (2, 0.2));
    }

    #[test]
    fn the_runner_reads_each_message_in_its_protocols_fields() {
        let w = Message::Window(MotionWindow {
            index: WindowIndex::Reactive("nod".into()),
            start: WindowStart::Now,
            first_frame: None,
            named: false,
            call: MotionCall::Angles(angles(vec![0.5])),
        })
        .to_json();
        assert_eq!(w["op"], "window");
        assert_eq!(w["index"], "reactive nod");
        assert_eq!(w["at"], "now");
        assert_eq!(w["kind"], "angleInterpolation");
        assert!(w.get("names").is_none() && w.get("first_frame").is_none());
        assert_eq!(w["angleLists"][2][0], 2.5);
        let cut = Message::Cut(Cut {
            speech_stop_at: None,
            rebase: true,
        })
        .to_json();
        assert!(cut["speech_stop_at"].is_null() && cut["rebase"] == true);
        let begin = Message::Begin(Begin {
            robot: "tcp://nao:9559".into(),
            start: None,
            velocity: vec![1.0; 14],
            finish: Finish::Rest,
        })
        .to_json();
        assert!(begin["start"].is_null());
        assert_eq!(begin["names"][0], UPPER_BODY[0]);
        assert_eq!(begin["finish"], "rest");
        let say = Message::Speech {
            at: 0.25,
            spoken: Spoken::Tts("Hello".into()),
        }
        .to_json();
        assert_eq!(say["service"], "ALTextToSpeech");
        assert_eq!(say["text"], "Hello");
    }
}
