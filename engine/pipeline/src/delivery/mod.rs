//! Delivery: an utterance sent to the robot window by window, each the moment it is final,
//! as typed [`Message`]s into a [`Sink`] (the qi runner, a dry run that prints the calls, a
//! [`Recorder`] for tests). The front ends (`rgvlmd play`, the studio) choose the sink; the
//! timing and the safety of every window are decided here, and so is listening while
//! delivering (`listen`): events decided by the executive's rules and acted on through the
//! sink; and the loops that deliver an utterance, a tutoring session and a lesson (`turns`).

mod listen;
mod message;
mod turns;

use std::ops::ControlFlow;

pub use listen::{Heard, Listener, LiveTurn, Replan, Replanned, TurnEnd, Until, read_rules, watch};
pub use message::{
    Begin, BezierCall, BezierHandle, Cut, Finish, Message, MotionCall, MotionWindow, Posture,
    Spoken, WindowIndex, WindowStart,
};
pub use turns::{
    DeliverySettings, Listening, Note, Robot, TurnDelivery, Voice, deliver_lesson, deliver_session,
    deliver_utterance,
};

use crate::pipeline::{Outcome, PipelineError, Session, StreamedWindow};
use engine_robot::robot::{
    ExportFormat, Nao, NaoTrajectory, RobotError, angle_interpolation, ensure_safe_for,
};

/// NAOqi's angleInterpolation eases in and out of a two-key move: its peak speed is taken as
/// this many times the mean, as for the Bezier export, when the start and finish moves are
/// timed. (The streamed windows have a key every frame and are checked at the mean speed
/// between keys, as every NAOqi export is.)
pub const EASED_PEAK: f64 = 1.5;

/// Why a delivery stopped.
#[derive(Debug, thiserror::Error)]
pub enum DeliveryError {
    /// The sink would not take a message (the runner ended, a pipe closed).
    #[error("{0}")]
    Sink(String),
    /// Ctrl-C or SIGTERM stopped the delivery; the robot is brought to a safe stop (the
    /// binary exits with status 130 for it).
    #[error("{0}")]
    Interrupted(String),
    /// Generating or checking the motion failed.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// The events' source cannot be opened or read (a socket path, a rules file).
    #[error("{0}")]
    Listen(String),
    /// The executive's rules or an event are malformed.
    #[error(transparent)]
    Executive(#[from] engine_robot::executive::ExecutiveError),
    /// A reactive gesture could not be made safe from the robot's posture.
    #[error(transparent)]
    Robot(#[from] engine_robot::robot::RobotError),
    /// A replanned turn (its plan, speech file, speech call or motion) failed.
    #[error("the replanned turn: {0}")]
    Replan(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The speech cannot be sent as the voice asks: no WAV or recording, or a file the robot
    /// cannot be pointed at.
    #[error("{0}")]
    Speech(String),
    /// The synthesised speech could not be written.
    #[error(transparent)]
    Wav(#[from] engine_core::speech::SpeechError),
    /// The delivery's export bundle could not be written.
    #[error(transparent)]
    Bundle(#[from] crate::pipeline::bundle::BundleError),
    /// A file of the saved delivery could not be written.
    #[error("cannot write {}: {message}", path.display())]
    Save {
        /// The file or folder.
        path: std::path::PathBuf,
        /// Why.
        message: String,
    },
}

/// Where a delivery's messages go.
pub trait Sink {
    /// Takes one message (sends it, prints its calls, or keeps it).
    fn send(&mut self, message: &Message) -> Result<(), DeliveryError>;
    /// The wall time (s, [`wall_now`]'s clock) of the synchronised start, once known; none
    /// before the first window and after a rebasing cut until the next turn's first window.
    fn clock(&mut self) -> Option<f64>;
}

/// A sink that keeps every message: the delivery as data, for tests and previews. Its clock
/// starts at the first window, as a dry run's does.
#[derive(Debug, Default)]
pub struct Recorder {
    /// Every message, in order.
    pub messages: Vec<Message>,
    clock: Option<f64>,
}

impl Sink for Recorder {
    fn send(&mut self, message: &Message) -> Result<(), DeliveryError> {
        match message {
            Message::Window(_) if self.clock.is_none() => self.clock = Some(wall_now()),
            Message::Cut(c) if c.rebase => self.clock = None,
            _ => {}
        }
        self.messages.push(message.clone());
        Ok(())
    }

    fn clock(&mut self) -> Option<f64> {
        self.clock
    }
}

/// Seconds since the Unix epoch: the clock the runner stamps its events with, and the one
/// delivery times are compared on.
pub fn wall_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The per-joint mean speeds (rad/s) the runner may use for its start and finish moves.
pub fn safe_speeds(nao: &Nao, speed_fraction: f64) -> Vec<f64> {
    nao.limits
        .iter()
        .map(|l| l.velocity * speed_fraction / EASED_PEAK)
        .collect()
}

/// The window message of one streamed window, timed from the synchronised start; its
/// trajectory is checked against the velocity limits at `speed_fraction`.
pub fn window_message(
    window: &StreamedWindow,
    motion_at: f64,
    speed_fraction: f64,
) -> Result<MotionWindow, DeliveryError> {
    let call = angle_interpolation(&window.trajectory(speed_fraction)?);
    Ok(MotionWindow {
        index: WindowIndex::Streamed(window.index),
        start: WindowStart::At(motion_at + window.first_frame as f64 * window.frame_time),
        first_frame: Some(window.first_frame),
        named: false,
        call: MotionCall::Angles(call),
    })
}

/// How a turn's motion is streamed.
#[derive(Debug, Clone, Copy)]
pub struct StreamTiming {
    /// Seconds from the synchronised start to the first motion call.
    pub motion_at: f64,
    /// The share of NAO's velocity limits a window may use.
    pub speed_fraction: f64,
}

/// What a streamed turn sent.
#[derive(Debug)]
pub struct Streamed {
    /// The session's outcome; none when the run was interrupted.
    pub outcome: Option<Outcome>,
    /// The windows, as sent.
    pub windows: Vec<MotionWindow>,
}

impl Streamed {
    /// Every key sent, timed from the synchronised start.
    pub fn keys(&self) -> Vec<(f64, Posture)> {
        keys_of(&self.windows)
    }
}

/// Every key of streamed windows, in order, timed from the synchronised start.
pub fn keys_of(windows: &[MotionWindow]) -> Vec<(f64, Posture)> {
    windows.iter().flat_map(|w| w.keys(0.0)).collect()
}

/// Generates the session's motion from `start`, sending each window the moment it is final;
/// `sent` sees each piece once its window is sent (a front end reports the first one's
/// latency as it happens).
pub fn stream(
    session: &mut Session,
    start: Posture,
    timing: StreamTiming,
    sink: &mut dyn Sink,
    sent: &mut dyn FnMut(&StreamedWindow),
) -> Result<Streamed, DeliveryError> {
    let mut windows = Vec::new();
    let mut failure = None;
    let outcome = session.run_streaming(start, &mut |piece| {
        let message =
            window_message(piece, timing.motion_at, timing.speed_fraction).and_then(|w| {
                sink.send(&Message::Window(w.clone()))?;
                Ok(w)
            });
        match message {
            Ok(w) => {
                sent(piece);
                windows.push(w);
                ControlFlow::Continue(())
            }
            Err(e) => {
                failure = Some(e);
                ControlFlow::Break(())
            }
        }
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(Streamed { outcome, windows })
}

/// The messages that play a whole trajectory on the robot (the studio's clip on screen):
/// begin with the move to its first posture, one window from the synchronised start, end.
/// The trajectory is checked against every limit first, as an export file is.
pub fn trajectory_messages(
    robot: &str,
    nao: &Nao,
    trajectory: &NaoTrajectory,
    finish: Finish,
) -> Result<Vec<Message>, DeliveryError> {
    ensure_safe_for(nao, trajectory, ExportFormat::Naoqi)?;
    let start = trajectory
        .angles()
        .first()
        .copied()
        .ok_or_else(|| RobotError::Trajectory("the trajectory has no postures".into()))?;
    Ok(vec![
        Message::Begin(Begin {
            robot: robot.to_string(),
            start: Some(start),
            velocity: safe_speeds(nao, trajectory.speed_fraction()),
            finish,
        }),
        Message::Window(MotionWindow {
            index: WindowIndex::Streamed(0),
            start: WindowStart::At(0.0),
            first_frame: Some(0),
            named: false,
            call: MotionCall::Angles(angle_interpolation(trajectory)),
        }),
        Message::End,
    ])
}
