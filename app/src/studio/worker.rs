//! The studio's one background worker: every job (loading a file, retargeting, generating)
//! runs on a thread of its own, numbered by the request that started it, and its result comes
//! back marked current or stale, so that a slow old answer never replaces a newer one on screen.
//!
//! Jobs run in lanes (what a request replaces): a request supersedes the requests of its lane
//! made before it. A stale result is still handed back, since it may carry something the state
//! needs again (the pipeline session a generation ran on); the state only does not show it.

use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::{Duration, Instant};

/// The number of a request, in the order the requests were made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct RequestId(u64);

/// Whether a finished job's result may replace what is on screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Freshness {
    /// Nothing newer was asked in its lane, nor shown: show it.
    Current,
    /// A newer request of the same lane was made meanwhile: nobody waits for this answer.
    Superseded,
    /// The result of a newer request (of any lane) is already on screen.
    Outdated,
}

/// A job that has ended.
#[derive(Debug)]
pub struct Finished<K, T> {
    /// The request that started it.
    pub request: RequestId,
    /// Its lane.
    pub lane: K,
    /// What it returned; None when it ended without a result (it panicked).
    pub output: Option<T>,
    /// Whether the result is still wanted.
    pub freshness: Freshness,
}

/// A job on its thread.
struct Running<K, T> {
    request: RequestId,
    lane: K,
    label: String,
    started: Instant,
    superseded: bool,
    receiver: Receiver<T>,
}

/// Runs jobs in the background and hands their results back with their freshness.
pub struct Worker<K, T> {
    running: Vec<Running<K, T>>,
    /// Requests made so far.
    requests: u64,
    /// The newest request whose result is on screen (0: none yet).
    shown: u64,
}

impl<K, T> Default for Worker<K, T> {
    fn default() -> Self {
        Worker {
            running: Vec::new(),
            requests: 0,
            shown: 0,
        }
    }
}

impl<K: Copy + PartialEq, T: Send + 'static> Worker<K, T> {
    /// An idle worker.
    pub fn new() -> Worker<K, T> {
        Worker::default()
    }

    /// Starts `work` on a thread of its own, superseding the earlier requests of `lane`;
    /// `label` says what it does while it runs.
    pub fn submit(
        &mut self,
        lane: K,
        label: impl Into<String>,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> RequestId {
        for job in self.running.iter_mut().filter(|j| j.lane == lane) {
            job.superseded = true;
        }
        let (sender, receiver) = channel();
        std::thread::spawn(move || {
            let _ = sender.send(work());
        });
        self.requests += 1;
        let request = RequestId(self.requests);
        self.running.push(Running {
            request,
            lane,
            label: label.into(),
            started: Instant::now(),
            superseded: false,
            receiver,
        });
        request
    }

    /// Takes one finished job, the oldest request first; None while every job still runs.
    pub fn poll(&mut self) -> Option<Finished<K, T>> {
        let (index, output) =
            self.running.iter().enumerate().find_map(|(index, job)| {
                match job.receiver.try_recv() {
                    Ok(output) => Some((index, Some(output))),
                    Err(TryRecvError::Disconnected) => Some((index, None)),
                    Err(TryRecvError::Empty) => None,
                }
            })?;
        let job = self.running.remove(index);
        let freshness = if job.superseded {
            Freshness::Superseded
        } else if job.request.0 < self.shown {
            Freshness::Outdated
        } else {
            Freshness::Current
        };
        Some(Finished {
            request: job.request,
            lane: job.lane,
            output,
            freshness,
        })
    }

    /// Records that the result of `request` is on screen: results of older requests that
    /// arrive later are outdated.
    pub fn show(&mut self, request: RequestId) {
        self.shown = self.shown.max(request.0);
    }

    /// What the newest request of `lane` does and how long it has run, while it runs (a
    /// superseded request is no longer waited for).
    pub fn running(&self, lane: K) -> Option<(&str, Duration)> {
        self.running
            .iter()
            .rev()
            .find(|j| j.lane == lane && !j.superseded)
            .map(|j| (j.label.as_str(), j.started.elapsed()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::Sender;

    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Lane {
        Files,
        Motion,
    }

    /// A job that returns `value` once its gate is opened.
    fn gated(worker: &mut Worker<Lane, u32>, lane: Lane, value: u32) -> (RequestId, Sender<()>) {
        let (open, gate) = channel::<()>();
        let request = worker.submit(lane, format!("job {value}"), move || {
            let _ = gate.recv();
            value
        });
        (request, open)
    }

    fn next(worker: &mut Worker<Lane, u32>) -> Finished<Lane, u32> {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            if let Some(finished) = worker.poll() {
                return finished;
            }
            assert!(Instant::now() < deadline, "no job finished");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    #[test]
    fn requests_are_numbered_in_order_and_results_carry_their_number() {
        let mut worker = Worker::new();
        let (first, open_first) = gated(&mut worker, Lane::Files, 1);
        let (second, open_second) = gated(&mut worker, Lane::Motion, 2);
        assert!(first < second);
        assert!(worker.poll().is_none(), "both still run");
        open_second.send(()).unwrap();
        let finished = next(&mut worker);
        assert_eq!(finished.request, second);
        assert_eq!(finished.lane, Lane::Motion);
        assert_eq!(finished.output, Some(2));
        assert_eq!(finished.freshness, Freshness::Current);
        open_first.send(()).unwrap();
        assert_eq!(next(&mut worker).request, first);
        assert!(worker.poll().is_none());
    }

    #[test]
    fn an_older_result_arriving_after_a_newer_request_of_its_lane_is_dropped() {
        let mut worker = Worker::new();
        let (old, open_old) = gated(&mut worker, Lane::Files, 1);
        let (new, open_new) = gated(&mut worker, Lane::Files, 2);
        open_old.send(()).unwrap();
        let finished = next(&mut worker);
        assert_eq!(finished.request, old);
        assert_eq!(finished.output, Some(1), "the output still comes back");
        assert_eq!(finished.freshness, Freshness::Superseded);
        open_new.send(()).unwrap();
        let finished = next(&mut worker);
        assert_eq!(
            (finished.request, finished.freshness),
            (new, Freshness::Current)
        );
    }

    #[test]
    fn a_result_older_than_the_one_shown_is_dropped() {
        let mut worker = Worker::new();
        let (old, open_old) = gated(&mut worker, Lane::Motion, 1);
        let (new, open_new) = gated(&mut worker, Lane::Files, 2);
        open_new.send(()).unwrap();
        let finished = next(&mut worker);
        assert_eq!(
            (finished.request, finished.freshness),
            (new, Freshness::Current)
        );
        worker.show(finished.request);
        open_old.send(()).unwrap();
        let finished = next(&mut worker);
        assert_eq!(
            (finished.request, finished.freshness),
            (old, Freshness::Outdated)
        );
        // A newer request than the one shown is current again.
        let (newest, open_newest) = gated(&mut worker, Lane::Motion, 3);
        open_newest.send(()).unwrap();
        let finished = next(&mut worker);
        assert_eq!(
            (finished.request, finished.freshness),
            (newest, Freshness::Current)
        );
    }

    #[test]
    fn running_names_the_newest_request_of_a_lane_until_it_ends() {
        let mut worker = Worker::new();
        assert!(worker.running(Lane::Files).is_none());
        let (_, open_old) = gated(&mut worker, Lane::Files, 1);
        let (_, open_new) = gated(&mut worker, Lane::Files, 2);
        assert_eq!(worker.running(Lane::Files).map(|r| r.0), Some("job 2"));
        assert!(worker.running(Lane::Motion).is_none());
        open_new.send(()).unwrap();
        next(&mut worker);
        assert!(
            worker.running(Lane::Files).is_none(),
            "the superseded job is not waited for"
        );
        open_old.send(()).unwrap();
        assert_eq!(next(&mut worker).freshness, Freshness::Superseded);
    }

    #[test]
    fn a_job_that_panics_ends_without_a_result() {
        let mut worker: Worker<Lane, u32> = Worker::new();
        let request = worker.submit(Lane::Motion, "panics", || panic!("a failing job"));
        let finished = next(&mut worker);
        assert_eq!(finished.request, request);
        assert_eq!(finished.output, None);
    }
}
