//! The state's research-bench actions: choosing and opening models, the A/B comparison, and
//! the valence/arousal trace with its saved thresholds. Generation itself stays in
//! `background.rs`; these only change what the next generation asks for.

use std::path::{Path, PathBuf};

use super::compare::{CompareSettings, Comparison};
use super::export_panel::write_motion;
use super::jobs::Loaded;
use super::models::ModelEntry;
use super::state::State;
use super::trace::{Trace, save_thresholds};
use crate::rerun_log::RecordedSide;

impl State {
    /// The menu entry generation uses.
    pub fn model_entry(&self) -> &ModelEntry {
        &self.models[self.model.min(self.models.len() - 1)]
    }

    /// Generates with menu entry `index` from now on (regenerating the gesture on screen).
    pub fn select_model(&mut self, index: usize) {
        if index < self.models.len() && index != self.model {
            self.model = index;
            self.generation.settings.overrides.plan = None;
            self.request_generation();
        }
    }

    /// Adds a model file to the menu and generates with it; a file that is not a model of this
    /// pipeline leaves everything as it was and says why.
    pub fn open_model(&mut self, path: &Path) {
        match ModelEntry::open(path) {
            Ok(entry) => {
                let index = match self
                    .models
                    .iter()
                    .position(|m| m.path.as_deref() == Some(path))
                {
                    Some(i) => {
                        self.models[i] = entry;
                        // The file may have changed: the session reloads it.
                        if self.session_model == i {
                            self.session_model = usize::MAX;
                        }
                        i
                    }
                    None => {
                        self.models.push(entry);
                        self.models.len() - 1
                    }
                };
                self.model = index;
                self.message = None;
                self.request_generation();
            }
            Err(e) => self.message = Some(format!("model not opened: {e}")),
        }
    }

    /// Adds a checked model to the menu and chooses it for the next generation.
    pub fn add_model(&mut self, entry: ModelEntry) {
        self.models.push(entry);
        self.model = self.models.len() - 1;
    }

    /// Opens a valence/arousal trace; a bad file leaves the open trace and says why.
    pub fn open_trace(&mut self, path: &Path) {
        match Trace::open(path) {
            Ok(trace) => {
                self.trace = Some(trace);
                self.message = None;
            }
            Err(e) => self.message = Some(format!("trace not opened: {e}")),
        }
    }

    /// Opens a file by its kind: a model (`.safetensors`), a trace (`.csv`) or a BVH clip.
    pub fn open_any(&mut self, path: PathBuf) {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("safetensors") => self.open_model(&path),
            Some("csv") => self.open_trace(&path),
            Some("toml") => self.open_lesson(&path),
            _ => self.open(path),
        }
    }

    /// Saves the thresholds to the policy path.
    pub fn save_policy(&mut self) {
        let path = PathBuf::from(self.policy_path.trim());
        self.policy_status = Some(
            match save_thresholds(&self.generation.settings.thresholds, &path) {
                Ok(_) => format!("saved {}", path.display()),
                Err(e) => format!("not saved: {e}"),
            },
        );
    }

    /// Turns the A/B comparison on (B: the next model of the menu with A's settings) or off.
    pub fn set_comparing(&mut self, on: bool) {
        if on == self.compare.is_some() {
            return;
        }
        self.cameras = None;
        if on {
            self.compare = Some(CompareSettings {
                model: (self.model + 1) % self.models.len(),
                sample: self.generation.settings.sample.clone(),
            });
            self.request_generation();
        } else {
            self.compare = None;
            self.comparison = None;
        }
    }

    /// Writes both sides of the comparison (BVH and NAO files) into `dir/A` and `dir/B`;
    /// returns how many files were written.
    pub fn export_comparison(&self, dir: &Path) -> Result<usize, String> {
        let Some(comparison) = self.shown_comparison() else {
            return Err("no comparison to export: turn A/B on and generate".into());
        };
        let mut written = 0;
        for (side, name) in comparison.sides.iter().zip(["A", "B"]) {
            written += write_motion(
                &dir.join(name),
                &side.clip,
                self.nao(),
                &side.result.trajectory,
            )?
            .len();
        }
        Ok(written)
    }

    /// Writes the A/B pair on screen and the open trace (decided with the current
    /// thresholds) as a rerun recording, so a session can be shared.
    pub fn record_session(&mut self, path: &Path) -> Result<(), String> {
        let thresholds = self.generation.settings.thresholds.clone();
        let decisions = self
            .trace
            .as_mut()
            .map(|t| t.decisions(&thresholds).to_vec());
        let sides: Vec<RecordedSide> = self
            .shown_comparison()
            .map(|c| {
                c.sides
                    .iter()
                    .zip(["A", "B"])
                    .map(|(side, name)| RecordedSide {
                        name,
                        summary: format!("{}; {}; {}", side.label, side.verdict, side.safety),
                        trajectory: &side.result.trajectory,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let trace = self
            .trace
            .as_ref()
            .zip(decisions.as_deref())
            .map(|(t, d)| (t.samples.as_slice(), d));
        if sides.is_empty() && trace.is_none() {
            return Err("nothing to record: turn A/B on or open a trace".into());
        }
        crate::rerun_log::log_studio_session(path, &sides, trace).map_err(|e| format!("{e:#}"))
    }

    /// The comparison on screen, while the A/B view is on.
    pub fn shown_comparison(&self) -> Option<&Comparison> {
        self.compare.as_ref().and(self.comparison.as_ref())
    }

    /// Swaps A and B: their models and settings, and the two sides on screen (no new
    /// generation: the same two gestures change places).
    pub fn swap_ab(&mut self) {
        let Some(compare) = self.compare.as_mut() else {
            return;
        };
        std::mem::swap(&mut self.model, &mut compare.model);
        std::mem::swap(&mut self.generation.settings.sample, &mut compare.sample);
        // The noise seed is shared: A keeps the one on screen.
        self.generation.settings.sample.seed = compare.sample.seed;
        if let Some(comparison) = self.comparison.as_mut() {
            comparison.swap();
            let a = &comparison.sides[0];
            if let Some(loaded) = self.loaded.as_mut() {
                *loaded = Loaded {
                    clip: a.clip.clone(),
                    result: a.result.clone(),
                    ..loaded.clone()
                };
            }
        }
        if let Some(settings) = self.shown_settings.as_mut() {
            settings.settings.sample = self.generation.settings.sample.clone();
        }
    }
}
