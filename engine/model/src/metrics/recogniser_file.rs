//! An act recogniser saved with what it applies to: the gesture representation it reads, the
//! window length it was fitted on and the corpus it learnt from. Tools that have no corpus at
//! hand (the studio's A/B view) load it to say which act a generated gesture shows.

use serde::{Deserialize, Serialize};

use super::{ActRecogniser, window_features};
use engine_core::acts::ACTS;
use engine_core::motion::gesture::Representation;

/// Format name of recogniser files.
pub const RECOGNISER_FORMAT: &str = "rgvlmd-act-recogniser";
/// Layout version of recogniser files.
pub const RECOGNISER_VERSION: u32 = 1;

/// The recogniser fitted on the default model's corpus (`rgvlmd eval recogniser`).
const EMBEDDED: &str = include_str!("../../../../assets/models/act-recogniser.json");

/// A recogniser file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedRecogniser {
    /// Always [`RECOGNISER_FORMAT`].
    pub format: String,
    /// Always [`RECOGNISER_VERSION`].
    pub version: u32,
    /// What it was fitted on (the corpus file and its split).
    pub corpus: String,
    /// The gesture joints of the representation it reads, in column order.
    pub joints: Vec<String>,
    /// Frames per second of that representation.
    pub fps: f64,
    /// Frames per window it was fitted on and judges.
    pub window: usize,
    /// Training windows.
    pub windows: usize,
    /// Share of held-out corpus windows it recognised.
    pub held_out_accuracy: f64,
    /// The fitted recogniser (on [`window_features`] of normalised gesture rows).
    pub recogniser: ActRecogniser,
}

/// What the recogniser says about a stretch of motion, judged window by window.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// The act most windows show.
    pub act: usize,
    /// Windows that show it.
    pub votes: usize,
    /// Windows judged.
    pub windows: usize,
    /// Mean class probabilities over the windows.
    pub probabilities: [f64; ACTS],
}

/// A recogniser file that cannot be used: the file and why.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct RecogniserFileError {
    /// The file (or "the embedded act recogniser").
    pub file: String,
    /// What is wrong.
    pub message: String,
}

impl SavedRecogniser {
    /// The embedded recogniser of the default model's corpus.
    pub fn embedded() -> Result<SavedRecogniser, RecogniserFileError> {
        SavedRecogniser::from_json(EMBEDDED, "the embedded act recogniser")
    }

    /// Reads a recogniser file's text (`source` names it in messages), checking its format and
    /// that its weights fit its representation.
    pub fn from_json(text: &str, source: &str) -> Result<SavedRecogniser, RecogniserFileError> {
        let bad = |message: String| RecogniserFileError {
            file: source.to_string(),
            message,
        };
        let saved: SavedRecogniser = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
        if saved.format != RECOGNISER_FORMAT || saved.version != RECOGNISER_VERSION {
            return Err(bad(format!(
                "format {} v{}, expected {RECOGNISER_FORMAT} v{RECOGNISER_VERSION}",
                saved.format, saved.version
            )));
        }
        if saved.window < 2 {
            return Err(bad(format!("window of {} frames", saved.window)));
        }
        let features = engine_core::motion::gesture::gesture_columns(saved.joints.len()) * 3;
        if let Some(problem) = saved.recogniser.shape_problem(features, ACTS) {
            return Err(bad(problem));
        }
        Ok(saved)
    }

    /// The file's text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Why it cannot judge motion of representation `r`, or None.
    pub fn difference(&self, r: &Representation) -> Option<String> {
        if r.joints != self.joints {
            Some(format!(
                "it reads {} joints ({}...), the motion has {}",
                self.joints.len(),
                self.joints.first().map_or("", String::as_str),
                r.joints.len()
            ))
        } else if (r.fps - self.fps).abs() > 1e-6 {
            Some(format!(
                "it reads {} fps, the motion is {} fps",
                self.fps, r.fps
            ))
        } else {
            None
        }
    }

    /// Judges normalised gesture rows (`frames x dim`) in windows of its length, half a window
    /// apart (one window over the whole motion when it is shorter).
    pub fn verdict(&self, rows: &[f32], dim: usize) -> Verdict {
        let frames = rows.len() / dim.max(1);
        let window = self.window.min(frames.max(1));
        let hop = (window / 2).max(1);
        let mut starts: Vec<usize> = (0..=frames.saturating_sub(window)).step_by(hop).collect();
        if starts.is_empty() {
            starts.push(0);
        }
        let mut votes = [0usize; ACTS];
        let mut probabilities = [0.0; ACTS];
        for &start in &starts {
            let end = (start + window).min(frames);
            let p = self
                .recogniser
                .probabilities(&window_features(&rows[start * dim..end * dim], dim));
            let best = (0..ACTS)
                .max_by(|&a, &b| p[a].total_cmp(&p[b]))
                .unwrap_or(0);
            votes[best] += 1;
            for (sum, v) in probabilities.iter_mut().zip(&p) {
                *sum += v / starts.len() as f64;
            }
        }
        let act = (0..ACTS)
            .max_by(|&a, &b| {
                votes[a]
                    .cmp(&votes[b])
                    .then(probabilities[a].total_cmp(&probabilities[b]))
            })
            .unwrap_or(0);
        Verdict {
            act,
            votes: votes[act],
            windows: starts.len(),
            probabilities,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_recogniser_reads_the_default_models_motion() {
        let saved = SavedRecogniser::embedded().unwrap();
        let model =
            crate::diffusion::RapidMotion::default_model(&crate::diffusion::default_device())
                .unwrap();
        assert_eq!(saved.difference(&model.meta.representation), None);
        assert!(
            saved.held_out_accuracy > 1.0 / ACTS as f64,
            "{}",
            saved.held_out_accuracy
        );
    }

    #[test]
    fn damaged_files_are_refused_with_the_reason() {
        let saved = SavedRecogniser::embedded().unwrap();
        let mut short = saved.clone();
        short.recogniser = ActRecogniser::fit(&[vec![0.0; 3], vec![1.0; 3]], &[0, 1], ACTS);
        let e = SavedRecogniser::from_json(&short.to_json(), "r.json")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("r.json: 3 means"), "{e}");
        let e = SavedRecogniser::from_json("{\"format\": 1}", "r.json")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("r.json: "), "{e}");
        let mut other = saved.to_json();
        other = other.replacen(RECOGNISER_FORMAT, "something-else", 1);
        let e = SavedRecogniser::from_json(&other, "r.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected rgvlmd-act-recogniser v1"), "{e}");
    }

    #[test]
    fn a_verdict_counts_windows_and_names_the_majority() {
        let saved = SavedRecogniser::embedded().unwrap();
        let dim = engine_core::motion::gesture::gesture_columns(saved.joints.len());
        let frames = saved.window * 2;
        let rows = vec![0.0f32; frames * dim];
        let v = saved.verdict(&rows, dim);
        assert_eq!(v.windows, 3, "windows at 0, w/2 and w");
        assert!(v.votes >= 1 && v.votes <= v.windows);
        let total: f64 = v.probabilities.iter().sum();
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        let short = saved.verdict(&rows[..10 * dim], dim);
        assert_eq!(short.windows, 1);
    }
}
