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
