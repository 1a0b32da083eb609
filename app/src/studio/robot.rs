//! The studio's delivery to NAO: where it sends, what the last dry run or delivery said, and a
//! delivery running on a thread of its own through the qi runner (so the studio stays live
//! while the robot plays): the clip on screen as it is, or the turn the session generated,
//! speech and motion, through `engine::delivery` as `rgvlmd play` delivers it.

use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Instant;

use engine::delivery::{
    DeliverySettings, Message, Note, Robot as _, Sink as _, TurnDelivery, deliver_utterance,
};
use engine::pipeline::Session;

use crate::qi_runner::QiRobot;

/// What a delivery thread hands back: its lines, and the session a turn was delivered from.
struct Delivered {
    lines: Vec<String>,
    session: Option<Box<Session>>,
}

/// The robot row's own state: where it sends and what the last delivery said.
pub struct RobotDelivery {
    /// The robot's address.
    pub address: String,
    /// What the last dry run or delivery reported, one line each.
    pub report: Vec<String>,
    /// A delivery in progress: its report arrives here when it is over.
    running: Option<Receiver<Delivered>>,
}

impl Default for RobotDelivery {
    fn default() -> Self {
        RobotDelivery {
            address: "tcp://127.0.0.1:9559".into(),
            report: Vec::new(),
            running: None,
        }
    }
}

impl RobotDelivery {
    /// Whether a delivery is in progress.
    pub fn busy(&self) -> bool {
        self.running.is_some()
    }

    /// Takes a finished delivery's report, if one is over, and hands back the session a turn
    /// was delivered from.
    pub fn pump(&mut self) -> Option<Box<Session>> {
        let running = self.running.as_ref()?;
        let delivered = match running.try_recv() {
            Ok(delivered) => delivered,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => Delivered {
                lines: vec!["the delivery thread ended without a report".into()],
                session: None,
            },
        };
        self.report.extend(delivered.lines);
        self.running = None;
        delivered.session
    }

    /// Sends `messages` (the clip on screen) to the robot at `address` through the qi runner,
    /// on its own thread; its report arrives through [`RobotDelivery::pump`].
    pub fn start(&mut self, address: String, messages: Vec<Message>) {
        self.report = vec![format!("delivering to {address} ...")];
        self.on_thread(address, move |robot, _| {
            let delivered = robot.open().and_then(|mut sink| {
                let sent = messages.iter().try_for_each(|m| sink.send(m));
                robot.close(sink, sent.map_err(anyhow::Error::from))
            });
            (delivered, None)
        });
    }

    /// Delivers the session's turn (its plan spoken by `turn`'s voice, its motion streamed
    /// window by window) to the robot at `address`, on its own thread; the session comes back
    /// through [`RobotDelivery::pump`].
    pub fn start_turn(&mut self, address: String, mut session: Box<Session>, turn: TurnDelivery) {
        self.report = vec![format!("delivering the turn to {address} ...")];
        let settings = DeliverySettings {
            robot: address.clone(),
            speech_offset: 0.0,
            robot_wav: None,
            finish: None,
        };
        self.on_thread(address, move |robot, note| {
            let turn_of = (session.as_mut(), &turn);
            let delivered =
                deliver_utterance(robot, &settings, turn_of, None, (Instant::now(), note));
            (delivered, Some(session))
        });
    }

    /// Runs `deliver` on a thread with the qi robot at `address`; what it said (its notes and
    /// the robot's report), how it ended and the session it had arrive through
    /// [`RobotDelivery::pump`].
    fn on_thread(
        &mut self,
        address: String,
        deliver: impl FnOnce(
            &mut QiRobot,
            &mut dyn FnMut(Note),
        ) -> (anyhow::Result<()>, Option<Box<Session>>)
        + Send
        + 'static,
    ) {
        let (send, running) = channel();
        self.running = Some(running);
        std::thread::spawn(move || {
            let (said, heard) = channel();
            let mut robot = QiRobot::new(&address, false, Box::new(move |l| drop(said.send(l))));
            let mut lines = Vec::new();
            let (result, session) = deliver(&mut robot, &mut |n: Note| lines.extend(n.describe()));
            drop(robot);
            lines.extend(heard.try_iter());
            if let Err(e) = result {
                lines.push(format!("not delivered: {e:#}"));
            }
            let _ = send.send(Delivered { lines, session });
        });
    }
}
