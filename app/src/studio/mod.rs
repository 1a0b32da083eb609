//! The studio (eframe + egui): a BVH clip on a human skeleton and its NAO retargeting side by
//! side, a timeline, joint-limit warnings, NAO joint curves, and the engine's retargeting
//! controls, and gesture generation: a learner's sentence or valence/arousal sliders, the policy
//! thresholds, a hand-chosen act, the plan's segment acts and the sampling knobs regenerate the
//! motion through the engine's pipeline when a control is released. Work longer than a frame
//! (loading, retargeting, generation) runs on the background worker; the last result stays on
//! screen until the new one is ready.
//!
//! Built as state, one worker and panels: [`State`] (`state.rs`, its jobs in `background.rs`
//! and `jobs.rs`) holds everything shown and knows no egui; `worker::Worker` runs every job
//! with numbered requests and drops stale results; each panel is a function of the state in a
//! file of its own; [`Studio`] is the window around them. The pipeline session the state holds
//! is the one owner of the robot and the retargeting settings.

mod audio;
mod authoring;
mod authoring_panel;
mod background;
pub mod compare;
mod compare_panel;
mod editing;
mod export_panel;
pub mod file_dialog;
mod generation_panel;
mod jobs;
mod measure;
pub mod models;
mod playback_panel;
mod policy_panel;
mod research;
mod retargeting_panel;
mod robot;
mod robot_panel;
mod state;
mod timeline_panel;
mod top_bar;
pub mod trace;
mod trace_panel;
mod viewport;
mod warnings_panel;
mod widgets;
mod worker;

use std::ops::{Deref, DerefMut};
use std::path::{Path, PathBuf};
use std::time::Instant;

use eframe::egui_wgpu;

pub use jobs::{Generated, Generation, Loaded};
pub use state::State;

use crate::render::Renderer;
use measure::Measure;
use viewport::Viewport;

/// The studio window: the state, and what only the window has (the 3D viewport, the file
/// dialog, the frame clock and a frame-rate measurement). It dereferences to its [`State`], so
/// tests and scripts drive the studio as the panels do.
pub struct Studio {
    state: State,
    viewport: Viewport,
    dialog: Option<file_dialog::FileDialog>,
    last_frame: Option<Instant>,
    measure: Option<Measure>,
}

impl Deref for Studio {
    type Target = State;

    fn deref(&self) -> &State {
        &self.state
    }
}

impl DerefMut for Studio {
    fn deref_mut(&mut self) -> &mut State {
        &mut self.state
    }
}

impl Studio {
    /// A studio drawing with `renderer` (None: no 3D view, for machines without a GPU adapter).
    pub fn new(renderer: Option<Renderer>) -> Studio {
        Studio {
            state: State::new(),
            viewport: Viewport::new(renderer),
            dialog: None,
            last_frame: None,
            measure: None,
        }
    }

    /// The eframe constructor: shares eframe's wgpu device with the scene renderer.
    pub fn from_creation_context(
        cc: &eframe::CreationContext<'_>,
        file: Option<PathBuf>,
    ) -> Studio {
        Studio::with_robot(cc, file, None)
    }

    /// Draws NAO in `look` in the 3D view and in exported pictures.
    pub fn set_nao_look(&mut self, look: crate::render::nao_look::NaoLook) {
        if let Some(renderer) = self.viewport.renderer.as_mut() {
            renderer.set_nao_look(look.clone());
        }
        self.state.look = look;
    }

    /// The eframe constructor with a robot URDF other than the embedded NAO.
    pub fn with_robot(
        cc: &eframe::CreationContext<'_>,
        file: Option<PathBuf>,
        urdf: Option<PathBuf>,
    ) -> Studio {
        let renderer = cc.wgpu_render_state.as_ref().map(|rs| {
            Renderer::with_device(rs.device.clone(), rs.queue.clone(), rs.adapter.get_info())
        });
        let mut studio = Studio::new(renderer);
        if let Some(urdf) = urdf {
            studio.load_urdf(&urdf);
        }
        if let Some(file) = file {
            studio.open_any(file);
        }
        studio
    }

    /// Starts a frame-rate measurement of `seconds` (see `measure.rs`).
    pub fn measure(&mut self, seconds: f64) {
        self.state.set_playing(true);
        self.measure = Some(Measure::new(seconds));
    }

    /// Opens the file dialog on a folder.
    pub fn open_dialog_at(&mut self, folder: &Path) {
        self.dialog = Some(file_dialog::FileDialog::new(Some(folder)));
    }

    /// Writes the motion on screen as BVH, NAO exports and a screenshot into `dir`, with the plan,
    /// the speech and a preview video for a generated clip.
    pub fn export(&mut self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        export_panel::export(&mut self.state, self.viewport.renderer.as_mut(), dir)
    }

    /// Delivers what is on screen to the robot at the robot row's address, as "Play on robot"
    /// does: a generated turn speaks and moves, a file's clip moves. The delivery runs on its
    /// own thread; [`Studio::wait_for_robot`] waits for its report.
    pub fn play_on_robot(&mut self) {
        robot_panel::play(&mut self.state);
    }

    /// Waits until the delivery on the robot is over (the session back home), then returns
    /// what it reported, one line each.
    pub fn wait_for_robot(&mut self) -> Vec<String> {
        while self.state.robot.busy() {
            std::thread::sleep(std::time::Duration::from_millis(10));
            self.state.pump();
        }
        self.state.robot.report.clone()
    }

    /// The calls a dry run of the clip on screen lists, one line each (the robot row's "Dry
    /// run"); an error when nothing is on screen or the clip is not safe for the robot.
    pub fn dry_run_on_robot(&mut self) -> Result<Vec<String>, String> {
        let address = self.state.robot.address.trim().to_string();
        robot_panel::dry_run(&self.state, &address)
    }

    /// The whole window.
    pub fn ui(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        self.state.pump();
        let dropped: Vec<PathBuf> = ui.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        for path in dropped {
            self.state.open_any(path);
        }
        let typing = ui.ctx().egui_wants_keyboard_input();
        if !typing && ui.input(|i| i.key_pressed(egui::Key::X)) {
            self.state.swap_ab();
        }
        if !typing {
            let (undo, redo) = ui.input_mut(|i| {
                let redo = i.consume_key(
                    egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                    egui::Key::Z,
                );
                (i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z), redo)
            });
            if undo {
                self.state.undo();
            }
            if redo {
                self.state.redo();
            }
        }
        self.tick(ui.ctx());
        egui::Panel::top("top bar").show(ui, |ui| {
            if top_bar::top_bar_ui(&mut self.state, ui) {
                let folder = self.state.loaded.as_ref().and_then(|l| l.path.parent());
                self.dialog = Some(file_dialog::FileDialog::new(folder));
            }
        });
        self.dialog_ui(ui.ctx());
        let (state, viewport) = (&mut self.state, &mut self.viewport);
        egui::Panel::left("controls")
            .default_size(260.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| controls_ui(state, ui));
            });
        egui::Panel::right("generation")
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    generation_panel::generation_ui(state, ui);
                    ui.separator();
                    compare_panel::compare_ui(state, ui);
                    ui.separator();
                    export_panel::export_ui(state, viewport.renderer.as_mut(), ui);
                    ui.separator();
                    robot_panel::robot_ui(state, ui);
                });
            });
        egui::Panel::bottom("timeline").show(ui, |ui| timeline_panel::timeline_ui(state, ui));
        egui::CentralPanel::default().show(ui, |ui| {
            viewport.ui(state, ui, render_state);
            compare_panel::side_labels(state, ui);
        });
        trace_panel::trace_ui(state, ui.ctx());
        if self.state.playing
            || self.state.busy()
            || self.state.generating()
            || self.state.robot.busy()
            || self.measure.is_some()
        {
            ui.ctx().request_repaint();
        }
    }

    /// Advances playback by the time since the last frame, and feeds a running measurement
    /// (closing the window when it is over).
    fn tick(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        let interval = self.last_frame.map(|last| (now - last).as_secs_f64());
        if let Some(dt) = interval {
            self.state.advance(dt.min(0.1));
        }
        self.last_frame = Some(now);
        let report = self
            .measure
            .as_mut()
            .and_then(|m| m.frame(&mut self.state, interval));
        if let Some(report) = report {
            self.measure = None;
            println!("{report}");
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// The file dialog, while open: a chosen file is opened.
    fn dialog_ui(&mut self, ctx: &egui::Context) {
        let Some(dialog) = self.dialog.as_mut() else {
            return;
        };
        match dialog.show(ctx) {
            Some(Ok(path)) => {
                self.dialog = None;
                self.state.open_any(path);
            }
            Some(Err(())) => self.dialog = None,
            None => {}
        }
    }
}

/// The left-hand panel: playback, retargeting, limit warnings and the policy.
fn controls_ui(state: &mut State, ui: &mut egui::Ui) {
    playback_panel::playback_ui(state, ui);
    ui.separator();
    retargeting_panel::retargeting_ui(state, ui);
    ui.separator();
    warnings_panel::warnings_ui(state, ui);
    ui.separator();
    policy_panel::policy_ui(state, ui);
}

impl eframe::App for Studio {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let render_state = frame.wgpu_render_state().cloned();
        Studio::ui(self, ui, render_state.as_ref());
    }
}

/// What the studio opens with (`rgvlmd studio`): a file, a robot, a model and a trace, each
/// already read where it can fail.
pub struct Launch {
    /// A BVH clip (or model or trace file) to open.
    pub file: Option<PathBuf>,
    /// A robot URDF instead of the embedded NAO.
    pub urdf: Option<PathBuf>,
    /// A model to add to the menu and generate with.
    pub model: Option<models::ModelEntry>,
    /// A valence/arousal trace to tune the thresholds on.
    pub trace: Option<trace::Trace>,
    /// Seconds of a frame-rate measurement, then close.
    pub measure: Option<f64>,
    /// A recorded voice to generate for instead of the TTS.
    pub recording: Option<std::sync::Arc<engine::speech::Recording>>,
    /// How NAO is drawn (the official meshes of `--nao-meshes`, or procedural).
    pub look: crate::render::nao_look::NaoLook,
}

/// Opens the studio window (`rgvlmd studio [FILE]`).
pub fn run(launch: Launch) -> anyhow::Result<()> {
    let Launch {
        file,
        urdf,
        model,
        trace,
        measure,
        recording,
        look,
    } = launch;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("RG-VLMD Studio")
            .with_inner_size(window_size())
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            // The 3D view keeps the GPU busy: let frames queue, and do not wait for vblank
            // where the platform offers that (software rasterisers gain most).
            surface: egui_wgpu::SurfaceConfig {
                present_mode: wgpu::PresentMode::AutoNoVsync,
                desired_maximum_frame_latency: Some(2),
            },
            ..Default::default()
        },
        ..Default::default()
    };
    eframe::run_native(
        "RG-VLMD Studio",
        options,
        Box::new(move |cc| {
            let mut studio = Studio::with_robot(cc, file, urdf);
            studio.set_nao_look(look);
            if let Some(model) = model {
                studio.add_model(model);
            }
            studio.trace = trace;
            studio.generation.settings.overrides.recording = recording;
            studio.open_sound();
            if let Some(seconds) = measure {
                studio.measure(seconds);
            }
            Ok(Box::new(studio))
        }),
    )
    .map_err(|e| {
        anyhow::anyhow!("cannot open the studio window: {e} (a display is needed: X11 or Wayland)")
    })
}

/// The window size: `RGVLMD_STUDIO_SIZE=WIDTHxHEIGHT`, or 1400x860.
fn window_size() -> [f32; 2] {
    std::env::var("RGVLMD_STUDIO_SIZE")
        .ok()
        .and_then(|s| crate::render::frames::parse_size(&s).ok())
        .map_or([1400.0, 860.0], |(w, h)| [w as f32, h as f32])
}
