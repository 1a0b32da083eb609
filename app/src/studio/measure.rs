//! The frame-rate harness (`rgvlmd studio FILE --measure SECONDS`): plays the clip for the
//! first half with nothing in the background, then keeps a retargeting job running for the
//! second half, and reports the frame rates of both halves.

use std::time::Instant;

use super::state::State;

/// A frame-rate measurement in progress.
pub struct Measure {
    started: Option<Instant>,
    seconds: f64,
    idle: Vec<f64>,
    busy: Vec<f64>,
    regenerations: usize,
    /// A job was running at the end of the previous frame: the interval since counts as busy.
    was_busy: bool,
}

impl Measure {
    /// A measurement of `seconds`, starting once a clip is on screen.
    pub fn new(seconds: f64) -> Measure {
        Measure {
            started: None,
            seconds,
            idle: Vec::new(),
            busy: Vec::new(),
            regenerations: 0,
            was_busy: false,
        }
    }

    /// Records one frame interval (keeping a retargeting running in the second half); returns
    /// the report when the measurement is over.
    pub fn frame(&mut self, state: &mut State, interval: Option<f64>) -> Option<String> {
        // The measurement starts once a clip is on screen.
        state.loaded.as_ref()?;
        let started = *self.started.get_or_insert_with(Instant::now);
        let elapsed = started.elapsed().as_secs_f64();
        if let Some(dt) = interval {
            if self.was_busy {
                self.busy.push(dt)
            } else if elapsed < self.seconds / 2.0 {
                self.idle.push(dt)
            }
        }
        if elapsed >= self.seconds {
            return Some(format!(
                "{}\n{} ({} regenerations)",
                rate_summary("playing, idle", &self.idle),
                rate_summary("playing while retargeting runs", &self.busy),
                self.regenerations
            ));
        }
        let regenerate = elapsed >= self.seconds / 2.0;
        if regenerate {
            self.regenerations += 1;
        }
        self.was_busy = regenerate;
        if regenerate && !state.busy() {
            state.regenerate();
        }
        None
    }
}

/// Frame count, mean rate and 95th-percentile frame time of `intervals` (seconds).
fn rate_summary(label: &str, intervals: &[f64]) -> String {
    if intervals.is_empty() {
        return format!("{label}: no frames");
    }
    let mut sorted = intervals.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
    let p95 = sorted[((sorted.len() - 1) as f64 * 0.95).round() as usize];
    format!(
        "{label}: {} frames, {:.1} frames/s mean, 95% of frames within {:.1} ms ({:.1} frames/s)",
        sorted.len(),
        1.0 / mean,
        p95 * 1000.0,
        1.0 / p95
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_summary_gives_the_mean_rate_and_the_95th_percentile_frame_time() {
        let mut intervals = vec![0.02; 19];
        intervals.push(0.1);
        let summary = rate_summary("idle", &intervals);
        assert!(
            summary.starts_with("idle: 20 frames, 41.7 frames/s mean"),
            "{summary}"
        );
        assert!(
            summary.contains("within 20.0 ms (50.0 frames/s)"),
            "{summary}"
        );
        assert_eq!(rate_summary("busy", &[]), "busy: no frames");
    }
}
