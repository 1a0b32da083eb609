//! The progress bar every long command shows (training, synthesis, packing, evaluation).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps labelled `what`, with the rate, elapsed time, time left and a message.
pub fn bar(len: usize, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} {{per_sec}} [{{elapsed_precise}} < {{eta_precise}}] {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// The engine's stage reports drawn as one bar per stage, cleared when the stage ends.
#[derive(Default)]
pub struct StageBars {
    current: Option<ProgressBar>,
}

impl engine::experiments::seeded_ablation::StageProgress for StageBars {
    fn begin(&mut self, label: &str, total: usize) {
        self.end();
        self.current = Some(bar(total, label));
    }

    fn advance(&mut self, done: usize) {
        if let Some(b) = &self.current {
            b.set_position(done as u64);
        }
    }

    fn end(&mut self) {
        if let Some(b) = self.current.take() {
            b.finish_and_clear();
        }
    }
}
