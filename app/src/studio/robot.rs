//! The studio's delivery of the clip on screen to NAO: where it sends, what the last dry run or
//! delivery said, and a delivery running on a thread of its own through the qi runner (so the
//! studio stays live while the robot plays).

use std::sync::mpsc::{Receiver, TryRecvError, channel};

use engine::delivery::{Message, Sink as _};

use crate::qi_runner::{QiSink, wait_for_runner};

/// The robot row's own state: where it sends and what the last delivery said.
pub struct RobotDelivery {
    /// The robot's address.
    pub address: String,
    /// What the last dry run or delivery reported, one line each.
    pub report: Vec<String>,
    /// A delivery in progress: its report arrives here when it is over.
    running: Option<Receiver<Result<String, String>>>,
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

    /// Takes a finished delivery's report, if one is over.
    pub fn pump(&mut self) {
        let Some(running) = &self.running else { return };
        let line = match running.try_recv() {
            Ok(Ok(done)) => done,
            Ok(Err(why)) => format!("not delivered: {why}"),
            Err(TryRecvError::Empty) => return,
            Err(TryRecvError::Disconnected) => "the delivery thread ended without a report".into(),
        };
        self.report.push(line);
        self.running = None;
    }
}

impl RobotDelivery {
    /// Sends `messages` to the robot at `address` through the qi runner, on its own thread;
    /// its report arrives through [`RobotDelivery::pump`].
    pub fn start(&mut self, address: String, messages: Vec<Message>) {
        let (send, running) = channel();
        self.report = vec![format!("delivering to {address} ...")];
        self.running = Some(running);
        std::thread::spawn(move || {
            let delivered = (|| -> anyhow::Result<String> {
                let mut sink = QiSink::runner(&address)?;
                for m in &messages {
                    sink.send(m)?;
                }
                let ending = wait_for_runner(&mut sink, engine::delivery::wall_now())?;
                Ok(match ending.interrupted {
                    Some(why) => format!("stopped: {why}"),
                    None => format!("delivered: {}", ending.delivered),
                })
            })();
            let _ = send.send(delivered.map_err(|e| format!("{e:#}")));
        });
    }
}
