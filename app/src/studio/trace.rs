//! A valence/arousal trace for tuning the policy's thresholds on a whole session: the samples
//! of a CSV (the one `rgvlmd policy run` reads), re-decided whenever a threshold changes, the
//! share of each act, and the thresholds saved as a `policy.toml` that `policy run` and the
//! demo read. No egui here (the plot is `trace_panel.rs`).

use std::path::{Path, PathBuf};

use engine::policy::{AffectSample, Decision, Thresholds, decide_all};

/// A trace and its decisions under the thresholds last asked for.
pub struct Trace {
    /// The file it came from.
    pub path: PathBuf,
    /// One sample per sentence.
    pub samples: Vec<AffectSample>,
    decided_with: Option<Thresholds>,
    decisions: Vec<Decision>,
}

impl Trace {
    /// Reads a trace CSV (header with `valence` and `arousal`, optional `confidence` and
    /// `disagreement`); a bad row is an error naming the file and the line.
    pub fn open(path: &Path) -> Result<Trace, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let samples = engine::policy::read_affect_csv(&text, &path.display().to_string())
            .map_err(|e| e.to_string())?;
        if samples.is_empty() {
            return Err(format!("{}: no samples after the header", path.display()));
        }
        Ok(Trace {
            path: path.to_path_buf(),
            samples,
            decided_with: None,
            decisions: Vec::new(),
        })
    }

    /// The decision of every sentence under `thresholds` (re-decided only when they changed).
    pub fn decisions(&mut self, thresholds: &Thresholds) -> &[Decision] {
        if self.decided_with.as_ref() != Some(thresholds) {
            self.decisions = decide_all(thresholds, &self.samples);
            self.decided_with = Some(thresholds.clone());
        }
        &self.decisions
    }

    /// The share of sentences given each act, in [`TeachingAct::ALL`] order.
    pub fn shares(&mut self, thresholds: &Thresholds) -> [f64; 8] {
        let decisions = self.decisions(thresholds);
        let mut shares = [0.0; 8];
        for d in decisions {
            shares[d.act.index()] += 1.0 / decisions.len() as f64;
        }
        shares
    }
}

/// Writes `thresholds` as a `policy.toml` (atomically), refusing thresholds that do not hold
/// together; returns what was written.
pub fn save_thresholds(thresholds: &Thresholds, path: &Path) -> Result<String, String> {
    thresholds
        .validate(&path.display().to_string())
        .map_err(|e| e.to_string())?;
    let text = thresholds.to_toml();
    engine::io::write_atomic(path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace(rows: &str) -> Result<Trace, String> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        std::fs::write(&path, rows).unwrap();
        Trace::open(&path)
    }

    #[test]
    fn a_threshold_change_re_decides_the_trace() {
        let mut t = trace("valence,arousal\n0.5,0.5\n0.5,0.5\n0.5,0.5\n").unwrap();
        let mut thresholds = Thresholds {
            positive_valence: 0.9,
            ..Thresholds::default()
        };
        let before = t.shares(&thresholds);
        thresholds.positive_valence = 0.3;
        let after = t.shares(&thresholds);
        assert_ne!(before, after);
        assert!((after.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_bad_row_names_the_file_and_line() {
        let e = trace("valence,arousal\n0.1,0.2\n0.3,lots\n").err().unwrap();
        assert!(e.contains("trace.csv: line 3"), "{e}");
        let e = trace("valence,arousal\n").err().unwrap();
        assert!(e.contains("no samples"), "{e}");
    }
}
