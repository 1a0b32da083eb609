//! The executive and its reactive pathway (paper section 2): while a teaching turn is being
//! delivered, events arrive (a learner's line or interjection, an affect sample, a command),
//! and for each the executive decides, by rules that are data, whether the plan goes on, a
//! short reactive gesture answers at once, the deliberative layer (the affect policy, the
//! reasoner, speech and motion) replans the turn from where the robot is, or the robot stops.
//!
//! It also makes what a switch needs: the reactive gestures, built from the robot's posture
//! and held to its joint, velocity, head-coupling and clearance limits by the same safety
//! layer as the generated motion; the posture the robot has reached at a moment of the
//! delivery; and the moment the speech may be cut (the end of the word being said).

use serde::Deserialize;

use crate::robot::{LimitEnforcer, Nao, NaoTrajectory, RobotError, check_continuation};
use engine_core::speech::Word;

/// An event during a delivery.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Something the learner said (an interjection is a short one).
    Learner {
        /// The words.
        text: String,
    },
    /// A valence/arousal sample from an affect stream.
    Affect {
        /// Valence in [-1, 1].
        valence: f64,
        /// Arousal in [0, 1].
        arousal: f64,
    },
    /// An explicit command.
    Command(OperatorCommand),
}

/// A command an operator can give.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OperatorCommand {
    /// Stop the robot.
    Stop,
    /// Go on with the plan.
    Continue,
    /// Replan the turn now.
    Replan,
}

impl OperatorCommand {
    /// The command's name in events and rules.
    pub fn name(self) -> &'static str {
        match self {
            OperatorCommand::Stop => "stop",
            OperatorCommand::Continue => "continue",
            OperatorCommand::Replan => "replan",
        }
    }

    fn parse(name: &str) -> Option<OperatorCommand> {
        [
            OperatorCommand::Stop,
            OperatorCommand::Continue,
            OperatorCommand::Replan,
        ]
        .into_iter()
        .find(|c| c.name() == name)
    }
}

/// Why an event line or a rules file is refused.
#[derive(Debug, thiserror::Error)]
pub enum ExecutiveError {
    /// An event line that is not one of the three kinds, or a field out of range.
    #[error("{0}")]
    Event(String),
    /// A rules file that does not parse or names an unknown action, gesture or command.
    #[error("{file}: {message}")]
    Rules {
        /// The rules file.
        file: String,
        /// What is wrong, with the rule's name.
        message: String,
    },
}

/// The event kinds, for messages.
const EVENT_KINDS: &str = "learner, affect, command";

/// Reads one event line: `{"kind": "learner", "text": ...}`, `{"kind": "affect", "valence":
/// v, "arousal": a}` or `{"kind": "command", "command": "stop" | "continue" | "replan"}`.
pub fn parse_event(line: &str) -> Result<Event, ExecutiveError> {
    let value: serde_json::Value = serde_json::from_str(line)
        .map_err(|e| ExecutiveError::Event(format!("not a JSON object: {e}")))?;
    let kind = value["kind"]
        .as_str()
        .ok_or_else(|| ExecutiveError::Event(format!("no \"kind\" (one of {EVENT_KINDS})")))?;
    let number = |field: &str, range: std::ops::RangeInclusive<f64>| {
        value[field]
            .as_f64()
            .filter(|v| range.contains(v))
            .ok_or_else(|| {
                ExecutiveError::Event(format!(
                    "{kind} event: \"{field}\" must be a number in [{}, {}]",
                    range.start(),
                    range.end()
                ))
            })
    };
    match kind {
        "learner" => {
            let text = value["text"]
                .as_str()
                .filter(|t| !t.trim().is_empty())
                .ok_or_else(|| {
                    ExecutiveError::Event(
                        "learner event: \"text\" must be the learner's words".into(),
                    )
                })?;
            Ok(Event::Learner {
                text: text.to_string(),
            })
        }
        "affect" => Ok(Event::Affect {
            valence: number("valence", -1.0..=1.0)?,
            arousal: number("arousal", 0.0..=1.0)?,
        }),
        "command" => {
            let name = value["command"].as_str().unwrap_or("");
            OperatorCommand::parse(name)
                .map(Event::Command)
                .ok_or_else(|| {
                    ExecutiveError::Event(format!(
                        "command event: unknown command {name:?} (stop, continue or replan)"
                    ))
                })
        }
        other => Err(ExecutiveError::Event(format!(
            "unknown event kind {other:?} (one of {EVENT_KINDS})"
        ))),
    }
}

/// A short gesture of the reactive set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gesture {
    /// Two small nods: "I hear you".
    Nod,
    /// Both palms down, pressed gently twice: "calm down, no hurry".
    CalmingPalmDown,
    /// Arms lowered, the head turned to the learner: the robot stops and listens.
    PauseAndLook,
    /// One open palm offered: "go on".
    GoOn,
}

impl Gesture {
    /// The gesture's name in rules and logs.
    pub fn name(self) -> &'static str {
        match self {
            Gesture::Nod => "nod",
            Gesture::CalmingPalmDown => "calming_palm_down",
            Gesture::PauseAndLook => "pause_and_look",
            Gesture::GoOn => "go_on",
        }
    }
}

/// What the executive does about an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// The plan goes on.
    Continue,
    /// A reactive gesture now (the speech stops at the end of its word), then the robot
    /// holds and listens: the turn ends there.
    React(Gesture),
    /// The turn is replanned from where the robot is: the policy's new act, a new plan,
    /// speech and motion.
    Replan,
    /// The robot stops (the speech at the end of its word) and finishes the turn.
    Stop,
}

impl Action {
    /// The action in words, for logs.
    pub fn describe(self) -> String {
        match self {
            Action::Continue => "continue".into(),
            Action::React(g) => format!("react ({})", g.name()),
            Action::Replan => "replan".into(),
            Action::Stop => "stop".into(),
        }
    }

    /// Whether the action changes the delivery.
    pub fn switches(self) -> bool {
        self != Action::Continue
    }
}

/// One rule as the file holds it: conditions (all that are given must hold) and an action.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rule {
    /// The rule's name, in logs.
    pub name: String,
    /// A learner's line that holds one of these phrases (whole words, any case).
    #[serde(default)]
    pub learner_says: Option<Vec<String>>,
    /// Any learner's line.
    #[serde(default)]
    pub learner: Option<bool>,
    /// An affect sample with valence below this.
    #[serde(default)]
    pub valence_below: Option<f64>,
    /// An affect sample with valence above this.
    #[serde(default)]
    pub valence_above: Option<f64>,
    /// An affect sample with arousal above this.
    #[serde(default)]
    pub arousal_above: Option<f64>,
    /// An affect sample with arousal below this.
    #[serde(default)]
    pub arousal_below: Option<f64>,
    /// This command.
    #[serde(default)]
    pub command: Option<String>,
    /// continue, react, replan or stop.
    pub action: String,
    /// The gesture of a react action.
    #[serde(default)]
    pub gesture: Option<Gesture>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RulesFile {
    version: u32,
    refractory: f64,
    rule: Vec<Rule>,
}

/// The executive's rules, in order (the first that matches decides), and the refractory
/// time after a switch during which further switches are declined (a flood of events
/// does not shake the robot).
#[derive(Debug, Clone)]
pub struct Rules {
    /// Seconds after a switch during which react and replan decisions become continue.
    pub refractory: f64,
    rules: Vec<(Rule, Action)>,
}

/// The rules shipped beside `policy.toml`.
const EMBEDDED_RULES: &str = include_str!("../../../assets/config/executive.toml");

impl Rules {
    /// The shipped rules (`assets/config/executive.toml`).
    pub fn embedded() -> Rules {
        Rules::parse(EMBEDDED_RULES, "assets/config/executive.toml")
            .expect("the shipped executive rules are valid")
    }

    /// Rules from a TOML file's text; `source` names it in errors.
    pub fn parse(text: &str, source: &str) -> Result<Rules, ExecutiveError> {
        let bad = |message: String| ExecutiveError::Rules {
            file: source.to_string(),
            message,
        };
        let file: RulesFile = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        if file.version != 1 {
            return Err(bad(format!(
                "version {}: this program reads version 1",
                file.version
            )));
        }
        if !(file.refractory.is_finite() && (0.0..=30.0).contains(&file.refractory)) {
            return Err(bad(format!(
                "refractory {} must be 0 to 30 seconds",
                file.refractory
            )));
        }
        let rules = file
            .rule
            .into_iter()
            .map(|r| {
                let action = match (r.action.as_str(), r.gesture) {
                    ("continue", None) => Action::Continue,
                    ("react", Some(g)) => Action::React(g),
                    ("react", None) => {
                        return Err(bad(format!(
                            "rule {:?}: a react action names its gesture (nod, calming_palm_down, pause_and_look, go_on)",
                            r.name
                        )));
                    }
                    ("replan", None) => Action::Replan,
                    ("stop", None) => Action::Stop,
                    (a, Some(_)) if a != "react" => {
                        return Err(bad(format!(
                            "rule {:?}: only a react action has a gesture",
                            r.name
                        )));
                    }
                    (other, _) => {
                        return Err(bad(format!(
                            "rule {:?}: unknown action {other:?} (continue, react, replan or stop)",
                            r.name
                        )));
                    }
                };
                if let Some(c) = &r.command
                    && OperatorCommand::parse(c).is_none()
                {
                    return Err(bad(format!(
                        "rule {:?}: unknown command {c:?} (stop, continue or replan)",
                        r.name
                    )));
                }
                Ok((r, action))
            })
            .collect::<Result<Vec<_>, ExecutiveError>>()?;
        Ok(Rules {
            refractory: file.refractory,
            rules,
        })
    }
}

/// Lower-case words of a text, for phrase matching.
fn words(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric() && c != '\'')
        .filter(|w| !w.is_empty())
        .map(str::to_lowercase)
        .collect()
}

fn holds_phrase(text: &[String], phrase: &str) -> bool {
    let phrase = words(phrase);
    !phrase.is_empty() && text.windows(phrase.len()).any(|w| w == phrase.as_slice())
}

impl Rule {
    fn matches(&self, event: &Event) -> bool {
        let learner_rule = self.learner_says.is_some() || self.learner == Some(true);
        let affect_rule = self.valence_below.is_some()
            || self.valence_above.is_some()
            || self.arousal_above.is_some()
            || self.arousal_below.is_some();
        match event {
            Event::Learner { text } => {
                let said = words(text);
                learner_rule
                    && !affect_rule
                    && self.command.is_none()
                    && self
                        .learner_says
                        .as_ref()
                        .is_none_or(|phrases| phrases.iter().any(|p| holds_phrase(&said, p)))
            }
            Event::Affect { valence, arousal } => {
                affect_rule
                    && !learner_rule
                    && self.command.is_none()
                    && self.valence_below.is_none_or(|t| *valence < t)
                    && self.valence_above.is_none_or(|t| *valence > t)
                    && self.arousal_above.is_none_or(|t| *arousal > t)
                    && self.arousal_below.is_none_or(|t| *arousal < t)
            }
            Event::Command(c) => self.command.as_deref() == Some(c.name()),
        }
    }
}

/// What the executive decided about one event, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Ruling {
    /// The action.
    pub action: Action,
    /// The rule that decided (or why none did).
    pub rule: String,
    /// Why, in words.
    pub reason: String,
}

/// Decides what each event during a delivery does.
#[derive(Debug, Clone)]
pub struct Executive {
    rules: Rules,
    last_switch: Option<f64>,
}

impl Executive {
    /// An executive with these rules.
    pub fn new(rules: Rules) -> Executive {
        Executive {
            rules,
            last_switch: None,
        }
    }

    /// The decision about `event` arriving at `at` seconds on a clock that runs on through
    /// the whole delivery (`play` gives the wall clock: a replan restarts the turn's own
    /// clock, and the refractory time must not restart with it).
    pub fn decide(&mut self, event: &Event, at: f64) -> Ruling {
        let found = self.rules.rules.iter().find(|(r, _)| r.matches(event));
        let (mut action, rule, mut reason) = match found {
            Some((r, a)) => (*a, r.name.clone(), format!("rule {:?}", r.name)),
            None => (
                Action::Continue,
                "none".to_string(),
                "no rule matches: the plan goes on".to_string(),
            ),
        };
        let forced = matches!(event, Event::Command(OperatorCommand::Stop));
        if let Some(last) = self.last_switch
            && action.switches()
            && !forced
            && at - last < self.rules.refractory
        {
            reason = format!(
                "{reason} asked to {}, declined: {:.2} s after the last switch, within the \
                 refractory {:.2} s",
                action.describe(),
                at - last,
                self.rules.refractory
            );
            action = Action::Continue;
        }
        if action.switches() {
            self.last_switch = Some(at);
        }
        Ruling {
            action,
            rule,
            reason,
        }
    }
}

/// The moment at or after `at` (seconds into the speech) where the speech may be cut: the
/// end of the word being said, or `at` itself between words.
pub fn cut_time(words: &[Word], at: f64) -> f64 {
    words
        .iter()
        .find(|w| w.start <= at && at < w.end)
        .map_or(at, |w| w.end)
}

/// The posture commanded at `t` seconds into a delivery whose keys are `keys` (time from the
/// synchronised start, posture), starting from `start`: the keys interpolated linearly, held
/// after the last.
pub fn posture_at(start: [f64; 14], keys: &[(f64, [f64; 14])], t: f64) -> [f64; 14] {
    let mut before = (0.0, start);
    for &(time, posture) in keys {
        if time >= t {
            let span = time - before.0;
            let w = if span > 1e-9 {
                ((t - before.0) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return std::array::from_fn(|j| before.1[j] + w * (posture[j] - before.1[j]));
        }
        before = (time, posture);
    }
    before.1
}

/// Joint values (UPPER_BODY order) a gesture moves to; `None` keeps the joint where it is.
type Pose = [Option<f64>; 14];

const LISTEN_ARMS: [(usize, f64); 12] = [
    (2, 1.40),
    (3, 0.15),
    (4, -1.20),
    (5, -0.50),
    (6, 0.0),
    (7, 0.30),
    (8, 1.40),
    (9, -0.15),
    (10, 1.20),
    (11, 0.50),
    (12, 0.0),
    (13, 0.30),
];

fn pose(values: &[(usize, f64)]) -> Pose {
    let mut p = [None; 14];
    for &(j, v) in values {
        p[j] = Some(v);
    }
    p
}

/// The gesture's waypoints: (seconds from its start, pose).
fn waypoints(gesture: Gesture) -> Vec<(f64, Pose)> {
    let head = |pitch: f64| [(0, 0.0), (1, pitch)];
    match gesture {
        Gesture::PauseAndLook => {
            let mut p: Vec<(usize, f64)> = LISTEN_ARMS.to_vec();
            p.extend(head(-0.10));
            vec![(0.6, pose(&p)), (1.6, pose(&p))]
        }
        Gesture::Nod => vec![
            (0.3, pose(&head(0.22))),
            (0.6, pose(&head(-0.02))),
            (0.9, pose(&head(0.20))),
            (1.3, pose(&head(0.0))),
        ],
        Gesture::CalmingPalmDown => {
            let arms = |pitch: f64| {
                vec![
                    (2, pitch),
                    (3, 0.25),
                    (4, -1.60),
                    (5, -0.60),
                    (6, 0.0),
                    (7, 0.9),
                    (8, pitch),
                    (9, -0.25),
                    (10, 1.60),
                    (11, 0.60),
                    (12, 0.0),
                    (13, 0.9),
                ]
            };
            vec![
                (0.6, pose(&arms(0.85))),
                (1.0, pose(&arms(1.05))),
                (1.4, pose(&arms(0.85))),
                (1.8, pose(&arms(1.05))),
            ]
        }
        Gesture::GoOn => {
            let offer = [
                (8, 0.55),
                (9, -0.35),
                (10, 1.55),
                (11, 0.45),
                (12, 1.2),
                (13, 0.95),
            ];
            let mut p: Vec<(usize, f64)> = offer.to_vec();
            p.extend(head(0.0));
            vec![(0.6, pose(&p)), (1.4, pose(&p))]
        }
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// A reactive gesture as one `angleInterpolation` call started at `from`, the posture the
/// robot is in: keys every `1 / fps` seconds, eased from `from` through the gesture's poses,
/// every key passed through the safety layer started at `from` (joint, velocity at
/// `speed_fraction` of NAO's limits, head coupling, clearance), and the result checked as a
/// continuation of `from`.
pub fn reactive_gesture(
    gesture: Gesture,
    from: [f64; 14],
    nao: &Nao,
    speed_fraction: f64,
    fps: f64,
) -> Result<NaoTrajectory, RobotError> {
    let frame_time = 1.0 / fps;
    let points = waypoints(gesture);
    let end = points.last().map_or(0.0, |p| p.0);
    // Absolute waypoints: each pose's unset joints keep the value before them.
    let mut absolute = vec![(0.0, from)];
    for (t, p) in &points {
        let held = absolute.last().map_or(from, |a| a.1);
        let next: [f64; 14] = std::array::from_fn(|j| p[j].unwrap_or(held[j]));
        absolute.push((*t, next));
    }
    let mut enforcer = LimitEnforcer::new(nao, frame_time, speed_fraction, Some(from))?;
    let frames = (end * fps).ceil() as usize;
    let mut times = Vec::with_capacity(frames);
    let mut angles = Vec::with_capacity(frames);
    for k in 1..=frames {
        let t = k as f64 * frame_time;
        let i = absolute
            .windows(2)
            .position(|w| t <= w[1].0)
            .unwrap_or(absolute.len() - 2);
        let (a, b) = (absolute[i], absolute[i + 1]);
        let w = smoothstep((t - a.0) / (b.0 - a.0).max(1e-9));
        let raw: [f64; 14] = std::array::from_fn(|j| a.1[j] + w * (b.1[j] - a.1[j]));
        times.push(t);
        angles.push(enforcer.push(&raw));
    }
    let trajectory = NaoTrajectory::new(times, angles, speed_fraction)?;
    let violations = check_continuation(nao, from, &trajectory, 1.0);
    if let Some(v) = violations.first() {
        return Err(RobotError::Trajectory(format!(
            "the {} gesture from this posture breaks a limit: {v:?}",
            gesture.name()
        )));
    }
    Ok(trajectory)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_are_read_and_bad_lines_say_what_is_wrong() {
        assert_eq!(
            parse_event(r#"{"kind": "learner", "text": "wait"}"#).unwrap(),
            Event::Learner {
                text: "wait".into()
            }
        );
        assert_eq!(
            parse_event(r#"{"kind":"command","command":"stop"}"#).unwrap(),
            Event::Command(OperatorCommand::Stop)
        );
        for (line, expected) in [
            ("wait", "not a JSON object"),
            (r#"{"kind": "gesture"}"#, "unknown event kind \"gesture\""),
            (
                r#"{"kind": "affect", "valence": 3, "arousal": 0.5}"#,
                "\"valence\" must be a number in [-1, 1]",
            ),
            (
                r#"{"kind": "command", "command": "jump"}"#,
                "unknown command",
            ),
            (r#"{"text": "hi"}"#, "no \"kind\""),
        ] {
            let e = parse_event(line).unwrap_err().to_string();
            assert!(e.contains(expected), "{line}: {e}");
        }
    }

    #[test]
    fn the_shipped_rules_answer_interjections_affect_and_commands() {
        let mut ex = Executive::new(Rules::embedded());
        let learner = |t: &str| Event::Learner { text: t.into() };
        assert_eq!(
            ex.decide(&learner("Wait, I'm lost"), 1.0).action,
            Action::React(Gesture::PauseAndLook)
        );
        // Within the refractory time a second switch is declined, with the reason.
        let d = ex.decide(
            &Event::Affect {
                valence: -0.7,
                arousal: 0.8,
            },
            1.2,
        );
        assert_eq!(d.action, Action::Continue);
        assert!(d.reason.contains("refractory"), "{}", d.reason);
        // A stop always passes.
        assert_eq!(
            ex.decide(&Event::Command(OperatorCommand::Stop), 1.3)
                .action,
            Action::Stop
        );
        let mut ex = Executive::new(Rules::embedded());
        assert_eq!(
            ex.decide(
                &Event::Affect {
                    valence: -0.7,
                    arousal: 0.8
                },
                5.0
            )
            .action,
            Action::Replan
        );
        assert_eq!(
            ex.decide(
                &Event::Affect {
                    valence: 0.3,
                    arousal: 0.4
                },
                9.0
            )
            .action,
            Action::Continue
        );
        // "waiting" is not "wait": phrases match whole words.
        let mut ex = Executive::new(Rules::embedded());
        assert_ne!(
            ex.decide(&learner("I was waiting for this"), 1.0).action,
            Action::React(Gesture::PauseAndLook)
        );
    }

    #[test]
    fn bad_rules_name_the_rule() {
        let e = Rules::parse(
            "version = 1\nrefractory = 1\n[[rule]]\nname = \"x\"\nlearner = true\naction = \"react\"\n",
            "r.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("\"x\"") && e.contains("gesture"), "{e}");
        let e = Rules::parse(
            "version = 1\nrefractory = 1\n[[rule]]\nname = \"y\"\nlearner = true\naction = \"dance\"\n",
            "r.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("unknown action \"dance\""), "{e}");
    }

    #[test]
    fn the_speech_is_cut_at_the_end_of_the_word_being_said() {
        let w = |t: &str, s, e| Word {
            text: t.into(),
            start: s,
            end: e,
        };
        let words = [w("one", 0.1, 0.4), w("two", 0.5, 0.9)];
        assert_eq!(cut_time(&words, 0.2), 0.4);
        assert_eq!(cut_time(&words, 0.45), 0.45);
        assert_eq!(cut_time(&words, 0.5), 0.9);
        assert_eq!(cut_time(&words, 2.0), 2.0);
    }

    #[test]
    fn the_posture_at_a_moment_interpolates_the_keys() {
        let a = [0.0; 14];
        let mut b = [0.0; 14];
        b[0] = 1.0;
        let keys = [(1.0, b)];
        assert_eq!(posture_at(a, &keys, 0.5)[0], 0.5);
        assert_eq!(posture_at(a, &keys, 3.0)[0], 1.0);
    }
}
