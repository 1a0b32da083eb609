//! A small file dialog drawn with egui: browse folders and pick a BVH file. (The maintained
//! egui file-dialog crate targets egui 0.36; this one keeps the studio on one egui version.)

use std::path::{Path, PathBuf};

/// An open dialog: the folder shown and its entries.
pub struct FileDialog {
    folder: PathBuf,
    entries: Vec<(String, PathBuf, bool)>,
    error: Option<String>,
}

impl FileDialog {
    /// A dialog showing `folder` (or the working directory).
    pub fn new(folder: Option<&Path>) -> FileDialog {
        let folder = folder
            .map(Path::to_path_buf)
            .or_else(|| std::env::current_dir().ok())
            .unwrap_or_else(|| PathBuf::from("."));
        let mut dialog = FileDialog {
            folder,
            entries: Vec::new(),
            error: None,
        };
        dialog.refresh();
        dialog
    }

    /// Reads the folder: sub-folders first, then the files the studio opens (`.bvh` clips,
    /// `.safetensors` models, `.csv` traces, `.toml` lessons), each sorted by name.
    fn refresh(&mut self) {
        self.entries.clear();
        self.error = None;
        match std::fs::read_dir(&self.folder) {
            Ok(read) => {
                for entry in read.flatten() {
                    let path = entry.path();
                    let is_dir = path.is_dir();
                    let is_bvh = path.extension().is_some_and(|e| {
                        ["bvh", "safetensors", "csv", "toml"]
                            .iter()
                            .any(|k| e.eq_ignore_ascii_case(k))
                    });
                    let name = entry.file_name().to_string_lossy().into_owned();
                    if (is_dir || is_bvh) && !name.starts_with('.') {
                        self.entries.push((name, path, is_dir));
                    }
                }
                self.entries
                    .sort_by(|a, b| b.2.cmp(&a.2).then_with(|| a.0.cmp(&b.0)));
            }
            Err(e) => self.error = Some(format!("{}: {e}", self.folder.display())),
        }
    }

    /// Draws the dialog; returns the chosen file, or `Err(())` when it was cancelled.
    pub fn show(&mut self, ctx: &egui::Context) -> Option<Result<PathBuf, ()>> {
        let mut result = None;
        let mut open = true;
        egui::Window::new("Open a BVH file")
            .open(&mut open)
            .collapsible(false)
            .default_size([460.0, 420.0])
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    if ui.button("Up").clicked()
                        && let Some(parent) = self.folder.parent()
                    {
                        self.folder = parent.to_path_buf();
                        self.refresh();
                    }
                    ui.label(self.folder.display().to_string());
                });
                if let Some(e) = &self.error {
                    ui.colored_label(egui::Color32::from_rgb(190, 20, 20), e);
                }
                ui.separator();
                let mut go = None;
                egui::ScrollArea::vertical()
                    .max_height(320.0)
                    .show(ui, |ui| {
                        for (name, path, is_dir) in &self.entries {
                            let label = if *is_dir {
                                format!("[folder] {name}")
                            } else {
                                name.clone()
                            };
                            if ui.selectable_label(false, label).clicked() {
                                go = Some((path.clone(), *is_dir));
                            }
                        }
                        if self.entries.is_empty() {
                            ui.label("no folders, .bvh, .safetensors, .csv or .toml files here");
                        }
                    });
                match go {
                    Some((path, true)) => {
                        self.folder = path;
                        self.refresh();
                    }
                    Some((path, false)) => result = Some(Ok(path)),
                    None => {}
                }
                if ui.button("Cancel").clicked() {
                    result = Some(Err(()));
                }
            });
        if !open {
            result = Some(Err(()));
        }
        result
    }
}
