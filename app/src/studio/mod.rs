//! The studio (eframe + egui): a BVH clip on a human skeleton and its NAO retargeting side by
//! side, a timeline, joint-limit warnings, NAO joint curves, and the engine's retargeting
//! controls, and gesture generation: a learner's sentence or valence/arousal sliders, the policy
//! thresholds, a hand-chosen act, the plan's segment acts and the sampling knobs regenerate the
//! motion through the engine's pipeline when a control is released. Work longer than a frame
//! (loading, retargeting, generation) runs on a worker thread; the last result stays on screen
//! until the new one is ready.

pub mod file_dialog;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::{Duration, Instant};

use eframe::egui_wgpu;
use egui::{Color32, Pos2, Sense, Stroke, Vec2};
use engine::diffusion::SampleOptions;
use engine::motion::{self, Clip};
use engine::pipeline::{Session, SessionConfig};
use engine::policy::{AffectSample, Decision, TeachingAct};
use engine::reasoning::Plan;
use engine::robot::{LimitKind, Nao, RetargetConfig, Retargeted, Retargeter, UPPER_BODY};

use crate::render::{OrbitCamera, Renderer, View, cli::frame_views};

/// A loaded clip and what the engine made of it.
#[derive(Clone)]
pub struct Loaded {
    /// Where it came from.
    pub path: PathBuf,
    /// The clip.
    pub clip: Arc<Clip>,
    /// Its skeleton family.
    pub family: String,
    /// Retargeting result with the limit report.
    pub result: Arc<Retargeted>,
}

type JobResult = Result<Loaded, String>;

/// A background job and when it started.
struct Job {
    receiver: Receiver<JobResult>,
    started: Instant,
    what: String,
    /// The request's number (see `Studio::requests`).
    request: u64,
    /// The clip a retargeting job re-targets; its result is stale once another clip is shown.
    source: Option<Arc<Clip>>,
}

/// What the generation controls ask for; applied to the session when a job starts.
#[derive(Debug, Clone, PartialEq)]
pub struct Generation {
    /// The learner's sentence.
    pub text: String,
    /// The valence/arousal sliders replace the text estimate.
    pub use_sliders: bool,
    /// A hand-chosen act (None: the policy's).
    pub act: Option<TeachingAct>,
    /// Sampling knobs.
    pub sample: SampleOptions,
    /// An edited plan (another act on a segment); None: the reasoner's.
    pub plan: Option<Plan>,
}

impl Default for Generation {
    fn default() -> Self {
        Generation {
            text: crate::demo::DEFAULT_LEARNER_TEXT.to_string(),
            use_sliders: false,
            act: None,
            sample: SampleOptions::default(),
            plan: None,
        }
    }
}

/// What the last generation decided, for the panel.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The policy's decision (or the hand-chosen act).
    pub decision: Decision,
    /// The plan the motion was generated for.
    pub plan: Plan,
    /// Time of each pipeline stage that ran.
    pub stages: Vec<(&'static str, Duration)>,
}

type GenerationResult = Result<(Loaded, Generated), String>;

/// A generation running on the worker, which holds the session meanwhile.
struct GenerationJob {
    receiver: Receiver<(Option<Box<Session>>, GenerationResult)>,
    /// When the change that started it was made.
    requested: Instant,
    /// The settings it runs with.
    settings: Generation,
    /// The request's number (see `Studio::requests`).
    request: u64,
}

/// The studio's state; the UI reads and edits it.
pub struct Studio {
    nao: Nao,
    renderer: Option<Renderer>,
    texture: Option<(egui::TextureId, [u32; 2])>,
    /// The clip on screen.
    pub loaded: Option<Loaded>,
    /// The last error, shown until dismissed or replaced.
    pub message: Option<String>,
    job: Option<Job>,
    /// Retargeting settings (the engine's controls that exist today).
    pub config: RetargetConfig,
    /// Playback time, seconds.
    pub time: f64,
    /// Playing.
    pub playing: bool,
    /// Loop at the end.
    pub looping: bool,
    /// Playback speed factor (0.1 to 4).
    pub speed: f64,
    /// Cameras follow the character.
    pub follow: bool,
    cameras: Option<[OrbitCamera; 2]>,
    /// Joint whose curve is shown (index in UPPER_BODY).
    pub curve_joint: usize,
    /// Valence and arousal set by hand (the affect stage overridden), for the policy panel.
    pub affect: (f64, f64),
    /// Policy thresholds being tuned.
    pub thresholds: engine::policy::Thresholds,
    path_input: String,
    last_frame: Option<Instant>,
    measure: Option<Measure>,
    dialog: Option<file_dialog::FileDialog>,
    /// The generation controls.
    pub generation: Generation,
    /// The last generation's decisions.
    pub generated: Option<Generated>,
    /// Control release to new motion on screen, for the last generation.
    pub last_regeneration: Option<Duration>,
    /// Where the export button writes.
    pub export_dir: String,
    /// What the last export wrote.
    pub export_status: Option<String>,
    /// A robot other than the embedded NAO was loaded: generated motion is retargeted to it.
    custom_robot: bool,
    session: Option<Box<Session>>,
    generation_job: Option<GenerationJob>,
    /// A change waits for generation since this instant.
    pending: Option<Instant>,
    /// The settings the motion on screen was generated with.
    shown_settings: Option<Generation>,
    /// Background requests made so far (loads, retargetings, generations), numbering them.
    requests: u64,
    /// The number of the request whose result is on screen.
    shown_request: u64,
}

/// A frame-rate measurement run (`rgvlmd studio FILE --measure SECONDS`): plays the clip for
/// the first half with nothing in the background, then keeps a retargeting job running for the
/// second half, and prints the frame rates of both halves before closing the window.
struct Measure {
    started: Option<Instant>,
    seconds: f64,
    idle: Vec<f64>,
    busy: Vec<f64>,
    regenerations: usize,
    /// A job was running at the end of the previous frame: the interval since counts as busy.
    was_busy: bool,
}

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

impl Studio {
    /// A studio drawing with `renderer` (None: no 3D view, for machines without a GPU adapter).
    pub fn new(renderer: Option<Renderer>) -> Studio {
        Studio {
            nao: Nao::embedded().expect("the embedded NAO URDF is valid"),
            renderer,
            texture: None,
            loaded: None,
            message: None,
            job: None,
            config: RetargetConfig::default(),
            time: 0.0,
            playing: false,
            looping: true,
            speed: 1.0,
            follow: false,
            cameras: None,
            curve_joint: 2,
            affect: (0.0, 0.3),
            thresholds: engine::policy::Thresholds::default(),
            path_input: String::new(),
            last_frame: None,
            measure: None,
            dialog: None,
            generation: Generation::default(),
            generated: None,
            last_regeneration: None,
            export_dir: "export".into(),
            export_status: None,
            custom_robot: false,
            session: None,
            generation_job: None,
            pending: None,
            shown_settings: None,
            requests: 0,
            shown_request: 0,
        }
    }

    /// Starts a frame-rate measurement of `seconds` (see [`Measure`]).
    pub fn measure(&mut self, seconds: f64) {
        self.playing = true;
        self.measure = Some(Measure {
            started: None,
            seconds,
            idle: Vec::new(),
            busy: Vec::new(),
            regenerations: 0,
            was_busy: false,
        });
    }

    /// Records one frame interval of a measurement; returns the report when it is over.
    fn measure_frame(&mut self, interval: Option<f64>) -> Option<String> {
        let loaded = self.loaded.is_some();
        let m = self.measure.as_mut()?;
        if !loaded {
            return None;
        }
        let started = *m.started.get_or_insert_with(Instant::now);
        let elapsed = started.elapsed().as_secs_f64();
        if let Some(dt) = interval {
            if m.was_busy {
                m.busy.push(dt)
            } else if elapsed < m.seconds / 2.0 {
                m.idle.push(dt)
            }
        }
        if elapsed >= m.seconds {
            let report = format!(
                "{}\n{} ({} regenerations)",
                rate_summary("playing, idle", &m.idle),
                rate_summary("playing while retargeting runs", &m.busy),
                m.regenerations
            );
            self.measure = None;
            return Some(report);
        }
        let regenerate = elapsed >= m.seconds / 2.0;
        if regenerate {
            m.regenerations += 1;
        }
        m.was_busy = regenerate;
        if regenerate && !self.busy() {
            self.regenerate();
        }
        None
    }

    /// The eframe constructor: shares eframe's wgpu device with the scene renderer.
    pub fn from_creation_context(
        cc: &eframe::CreationContext<'_>,
        file: Option<PathBuf>,
    ) -> Studio {
        Studio::with_robot(cc, file, None)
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
            studio.open(file);
        }
        studio
    }

    /// Switches to the robot of a URDF file (it must have NAO's upper-body joints); on failure
    /// the current robot stays and the reason is shown.
    pub fn load_urdf(&mut self, path: &Path) {
        let loaded = engine::robot::RobotModel::from_urdf_file(path).and_then(Nao::from_model);
        match loaded {
            Ok(nao) => {
                self.nao = nao;
                self.custom_robot = true;
                self.regenerate();
            }
            Err(e) => self.message = Some(format!("robot not changed: {e}")),
        }
    }

    /// Opens the file dialog on a folder.
    pub fn open_dialog_at(&mut self, folder: &Path) {
        self.dialog = Some(file_dialog::FileDialog::new(Some(folder)));
    }

    /// True while a background job runs.
    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    /// Loads and retargets a BVH file in the background.
    pub fn open(&mut self, path: PathBuf) {
        self.path_input = path.display().to_string();
        let config = self.config.clone();
        let nao = self.nao.clone();
        let what = format!("loading {}", path.display());
        self.spawn(what, None, move || {
            let clip = motion::read_bvh_file(&path).map_err(|e| e.to_string())?;
            if clip.frame_count() == 0 {
                return Err(format!("{}: the clip has no frames", path.display()));
            }
            retarget_job(path, Arc::new(clip), nao, config)
        });
    }

    /// Retargets the current clip again with the current settings, in the background.
    pub fn regenerate(&mut self) {
        let Some(loaded) = &self.loaded else { return };
        let (path, clip) = (loaded.path.clone(), loaded.clip.clone());
        let config = self.config.clone();
        let nao = self.nao.clone();
        let source = Some(clip.clone());
        self.spawn("retargeting".into(), source, move || {
            retarget_job(path, clip, nao, config)
        });
    }

    fn spawn(
        &mut self,
        what: String,
        source: Option<Arc<Clip>>,
        work: impl FnOnce() -> JobResult + Send + 'static,
    ) {
        let (sender, receiver) = channel();
        std::thread::spawn(move || {
            let _ = sender.send(work());
        });
        self.requests += 1;
        self.job = Some(Job {
            receiver,
            started: Instant::now(),
            what,
            request: self.requests,
            source,
        });
    }

    /// Whether a result of request `request` (re-targeting `source`, if any) may replace the
    /// clip on screen: not when a newer request's result is shown, nor when the clip it
    /// re-targets has been replaced meanwhile.
    fn still_wanted(&self, request: u64, source: Option<&Arc<Clip>>) -> bool {
        let same_clip = match (source, &self.loaded) {
            (Some(s), Some(l)) => Arc::ptr_eq(s, &l.clip),
            (Some(_), None) => false,
            (None, _) => true,
        };
        request >= self.shown_request && same_clip
    }

    /// Takes a finished job's result; returns true when one arrived.
    pub fn poll_job(&mut self) -> bool {
        let Some(job) = &self.job else { return false };
        match job.receiver.try_recv() {
            Ok(Ok(_)) if !self.still_wanted(job.request, job.source.as_ref()) => {
                // A stale retargeting of a clip no longer shown: retarget the current one.
                let retarget = job.source.is_some();
                self.job = None;
                if retarget {
                    self.regenerate();
                }
                true
            }
            Ok(Ok(loaded)) => {
                self.shown_request = job.request;
                let new_clip = self
                    .loaded
                    .as_ref()
                    .is_none_or(|l| !Arc::ptr_eq(&l.clip, &loaded.clip));
                if new_clip {
                    self.time = 0.0;
                    self.cameras = None;
                }
                self.loaded = Some(loaded);
                self.message = None;
                self.job = None;
                true
            }
            Ok(Err(message)) => {
                self.message = Some(message);
                self.job = None;
                true
            }
            Err(TryRecvError::Empty) => false,
            Err(TryRecvError::Disconnected) => {
                self.message = Some("the background job stopped without a result".into());
                self.job = None;
                true
            }
        }
    }

    /// Blocks until the running job (if any) finishes; for tests and scripts.
    pub fn wait_for_job(&mut self) {
        while self.job.is_some() {
            if !self.poll_job() {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        }
    }

    /// Asks for new motion from the current generation controls. Requests made while a
    /// generation runs are merged into one follow-up generation with the latest settings (the
    /// debounce: a burst of releases costs one extra run, not one each).
    pub fn request_generation(&mut self) {
        self.pending.get_or_insert_with(Instant::now);
    }

    /// True while a generation waits or runs.
    pub fn generating(&self) -> bool {
        self.pending.is_some() || self.generation_job.is_some()
    }

    /// The settings of a generation as the session sees them.
    fn session_settings(&self) -> (Generation, engine::policy::Thresholds, Option<AffectSample>) {
        let g = self.generation.clone();
        let affect = g
            .use_sliders
            .then(|| AffectSample::new(self.affect.0, self.affect.1));
        (g, self.thresholds.clone(), affect)
    }

    /// Takes a finished generation and starts a waiting one; returns true when motion arrived.
    pub fn pump_generation(&mut self) -> bool {
        let mut arrived = false;
        if let Some(job) = &self.generation_job {
            match job.receiver.try_recv() {
                Ok((session, result)) => {
                    let job = self.generation_job.take().expect("a job is running");
                    self.session = session;
                    match result {
                        // A file opened after this generation began stays on screen.
                        Ok(_) if !self.still_wanted(job.request, None) => {}
                        Ok((loaded, generated)) => {
                            self.shown_request = job.request;
                            let duration = loaded.clip.duration();
                            let first = self.loaded.is_none();
                            self.loaded = Some(loaded);
                            if first {
                                self.cameras = None;
                            }
                            self.time = self.time.min(duration);
                            self.generated = Some(generated);
                            self.shown_settings = Some(job.settings);
                            self.last_regeneration = Some(job.requested.elapsed());
                            self.message = None;
                        }
                        Err(message) => self.message = Some(message),
                    }
                    arrived = true;
                }
                Err(TryRecvError::Empty) => {}
                Err(TryRecvError::Disconnected) => {
                    self.generation_job = None;
                    self.message = Some("the generation stopped without a result".into());
                }
            }
        }
        if let Some(since) = self.pending
            && self.generation_job.is_none()
        {
            self.pending = None;
            self.start_generation(since);
        }
        arrived
    }

    fn start_generation(&mut self, requested: Instant) {
        let (settings, thresholds, affect) = self.session_settings();
        let session = self.session.take();
        let config = self.config.clone();
        let robot = self.custom_robot.then(|| self.nao.clone());
        let (sender, receiver) = channel();
        let job_settings = settings.clone();
        std::thread::spawn(move || {
            let mut session = match session {
                Some(s) => s,
                None => match Session::embedded(SessionConfig::default()) {
                    Ok(s) => Box::new(s),
                    Err(e) => {
                        let _ = sender.send((None, Err(e.to_string())));
                        return;
                    }
                },
            };
            let result = generate(&mut session, &settings, thresholds, affect, robot, config);
            let _ = sender.send((Some(session), result));
        });
        self.requests += 1;
        self.generation_job = Some(GenerationJob {
            receiver,
            requested,
            settings: job_settings,
            request: self.requests,
        });
    }

    /// Blocks until every requested generation is on screen; for tests and scripts.
    pub fn wait_for_generation(&mut self) {
        while self.generating() {
            if !self.pump_generation() {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }

    /// Writes the motion on screen as BVH, NAO exports and a screenshot into `dir`.
    pub fn export(&mut self, dir: &Path) -> Result<Vec<PathBuf>, String> {
        let Some(l) = self.loaded.clone() else {
            return Err("nothing to export: open or generate a clip first".into());
        };
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        let bvh = dir.join("gesture.bvh");
        motion::write_bvh_file(&l.clip, &bvh).map_err(|e| e.to_string())?;
        let mut written = vec![bvh];
        for (name, format) in [
            ("nao.json", engine::robot::ExportFormat::Naoqi),
            ("nao_bezier.json", engine::robot::ExportFormat::Bezier),
            ("nao.py", engine::robot::ExportFormat::Python),
        ] {
            let path = dir.join(name);
            engine::robot::export_file(&self.nao, &l.result.trajectory, format, &path)
                .map_err(|e| e.to_string())?;
            written.push(path);
        }
        let views = self.views();
        if let Some(renderer) = self.renderer.as_mut() {
            let image = renderer
                .render(&views, 1280, 720)
                .map_err(|e| e.to_string())?;
            let path = dir.join("screenshot.png");
            crate::render::cli::save_png(&image, &path).map_err(|e| format!("{e:#}"))?;
            written.push(path);
        }
        Ok(written)
    }

    /// The frame shown at the current time.
    pub fn frame(&self) -> usize {
        match &self.loaded {
            Some(l) => ((self.time * l.clip.fps()).round() as usize).min(l.clip.frame_count() - 1),
            None => 0,
        }
    }

    /// Advances playback by `dt` seconds of wall time.
    pub fn advance(&mut self, dt: f64) {
        let Some(l) = &self.loaded else { return };
        if !self.playing {
            return;
        }
        let duration = l.clip.duration();
        self.time += dt * self.speed;
        if self.time > duration {
            if self.looping && duration > 0.0 {
                self.time %= duration;
            } else {
                self.time = duration;
                self.playing = false;
            }
        }
    }

    /// Steps one frame forward or back.
    pub fn step_frame(&mut self, delta: i64) {
        let Some(l) = &self.loaded else { return };
        let frame = (self.frame() as i64 + delta).clamp(0, l.clip.frame_count() as i64 - 1);
        self.time = frame as f64 * l.clip.frame_time();
        self.playing = false;
    }

    fn views(&mut self) -> Vec<View> {
        let Some(l) = &self.loaded else {
            return Vec::new();
        };
        let frame = self.frame();
        let mut views = frame_views(&l.clip, &self.nao, &l.result, frame);
        let cameras = self
            .cameras
            .get_or_insert([views[0].camera, views[1].camera]);
        if self.follow {
            let pose = motion::forward_kinematics(
                l.clip.skeleton(),
                l.clip.frame(frame).unwrap_or_default(),
            );
            let root = pose.positions[0].as_vec3();
            cameras[0].target.x = root.x;
            cameras[0].target.z = root.z;
        }
        views[0].camera = cameras[0];
        views[1].camera = cameras[1];
        views
    }

    /// Draws the side-by-side viewport and handles orbit (drag), pan (shift or secondary
    /// drag) and zoom (scroll) on it.
    fn viewport_ui(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        let size = ui.available_size().max(Vec2::splat(16.0));
        let ppp = ui.ctx().pixels_per_point();
        let pixels = [(size.x * ppp).round() as u32, (size.y * ppp).round() as u32];
        let views = self.views();
        let (Some(renderer), Some(rs)) = (self.renderer.as_mut(), render_state) else {
            ui.centered_and_justified(|ui| ui.label("no 3D view: no graphics adapter"));
            return;
        };
        if views.is_empty() {
            ui.centered_and_justified(|ui| {
                ui.label("Open a BVH file (type its path above, or drop it on the window)")
            });
            return;
        }
        if let Err(e) = renderer.draw(&views, pixels[0], pixels[1]) {
            self.message = Some(e.to_string());
            return;
        }
        let Some(texture) = renderer.frame_texture() else {
            return;
        };
        let view = texture.create_view(&Default::default());
        let mut egui_renderer = rs.renderer.write();
        let id = match self.texture {
            Some((id, size)) if size == pixels => {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    &rs.device,
                    &view,
                    wgpu::FilterMode::Linear,
                    id,
                );
                id
            }
            Some((id, _)) => {
                egui_renderer.update_egui_texture_from_wgpu_texture(
                    &rs.device,
                    &view,
                    wgpu::FilterMode::Linear,
                    id,
                );
                self.texture = Some((id, pixels));
                id
            }
            None => {
                let id = egui_renderer.register_native_texture(
                    &rs.device,
                    &view,
                    wgpu::FilterMode::Linear,
                );
                self.texture = Some((id, pixels));
                id
            }
        };
        drop(egui_renderer);
        let response = ui.add(egui::Image::new((id, size)).sense(Sense::click_and_drag()));
        let Some(cameras) = self.cameras.as_mut() else {
            return;
        };
        let side = match response.hover_pos() {
            Some(p) if p.x > response.rect.center().x => 1,
            _ => 0,
        };
        if response.dragged() {
            let d = response.drag_delta();
            let pan = ui.input(|i| i.modifiers.shift)
                || response.dragged_by(egui::PointerButton::Secondary);
            let camera = &mut cameras[side];
            if pan {
                camera.pan(-d.x / size.y, d.y / size.y);
            } else {
                camera.orbit(-d.x * 0.01, d.y * 0.01);
            }
        }
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                cameras[side].zoom((-scroll * 0.002).exp());
            }
        }
    }

    fn controls_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Playback");
        ui.horizontal(|ui| {
            if ui
                .button(if self.playing { "Pause" } else { "Play" })
                .clicked()
            {
                self.playing = !self.playing;
            }
            if ui
                .button("< frame")
                .on_hover_text("previous frame")
                .clicked()
            {
                self.step_frame(-1);
            }
            if ui.button("frame >").on_hover_text("next frame").clicked() {
                self.step_frame(1);
            }
        });
        ui.checkbox(&mut self.looping, "Loop");
        ui.checkbox(&mut self.follow, "Camera follows the character");
        ui.add(
            egui::Slider::new(&mut self.speed, 0.1..=4.0)
                .logarithmic(true)
                .text("speed"),
        );
        ui.separator();
        ui.heading("Retargeting");
        let mut changed = false;
        let r = ui.add(
            egui::Slider::new(&mut self.config.speed_fraction, 0.1..=2.0 / 3.0)
                .text("velocity fraction"),
        );
        changed |= released(&r);
        let r = ui.add(
            egui::Slider::new(&mut self.config.default_hand_open, 0.0..=1.0)
                .text("hand open (no fingers)"),
        );
        changed |= released(&r);
        changed |= ui
            .checkbox(&mut self.config.refine, "refine where limits bind")
            .changed();
        if changed {
            self.regenerate();
        }
        ui.separator();
        self.warnings_ui(ui);
        ui.separator();
        self.policy_ui(ui);
    }

    /// The teaching-act policy on hand-set valence and arousal: the act and the rule that
    /// fired update as the sliders and thresholds move.
    fn policy_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Teaching-act policy");
        let slider = |ui: &mut egui::Ui, value: &mut f64, range, text| {
            released(&ui.add(egui::Slider::new(value, range).text(text)))
        };
        let mut affect_released = slider(ui, &mut self.affect.0, -1.0..=1.0, "valence");
        affect_released |= slider(ui, &mut self.affect.1, 0.0..=1.0, "arousal");
        let t = &mut self.thresholds;
        let mut thresholds_released =
            slider(ui, &mut t.positive_valence, 0.0..=1.0, "positive valence");
        thresholds_released |= slider(ui, &mut t.negative_valence, -1.0..=0.0, "negative valence");
        thresholds_released |= slider(ui, &mut t.high_arousal, 0.0..=1.0, "high arousal");
        thresholds_released |= slider(ui, &mut t.low_arousal, 0.0..=1.0, "low arousal");
        ui.checkbox(
            &mut self.generation.use_sliders,
            "the sliders drive the generation",
        );
        if (affect_released && self.generation.use_sliders)
            || (thresholds_released && self.generated.is_some())
        {
            self.generation.plan = None;
            self.request_generation();
        }
        let decision = self.policy_decision();
        ui.label(format!("act: {}", decision.act));
        ui.small(format!("{}: {}", decision.rule, decision.reason));
    }

    /// The generation controls: sentence, act, sampling knobs, the plan's segment acts, and
    /// what the last generation decided.
    fn generation_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Gesture generation");
        let mut changed = false;
        let label = ui.label("learner says");
        let edit = ui
            .add(egui::TextEdit::multiline(&mut self.generation.text).desired_rows(2))
            .labelled_by(label.id);
        if edit.lost_focus() {
            changed |= self
                .shown_settings
                .as_ref()
                .is_none_or(|s| s.text != self.generation.text);
        }
        let act_name = self.generation.act.map_or("policy decides", |a| a.name());
        egui::ComboBox::from_label("teaching act")
            .selected_text(act_name)
            .show_ui(ui, |ui| {
                changed |= ui
                    .selectable_value(&mut self.generation.act, None, "policy decides")
                    .clicked();
                for act in TeachingAct::ALL {
                    changed |= ui
                        .selectable_value(&mut self.generation.act, Some(act), act.name())
                        .clicked();
                }
            });
        let o = &mut self.generation.sample;
        let mut knob_released = false;
        let mut watch = |r: egui::Response| {
            knob_released |= released(&r);
        };
        watch(ui.add(egui::Slider::new(&mut o.steps, 1..=50).text("DDIM steps")));
        watch(ui.add(egui::Slider::new(&mut o.guidance, 1.0..=8.0).text("guidance")));
        let mut lambda_c = o.lambda_c.unwrap_or(1.0);
        let mut lambda_f = o.lambda_f.unwrap_or(1.0);
        let rc = ui.add(egui::Slider::new(&mut lambda_c, 0.0..=3.0).text("lambda_c (clip act)"));
        let rf = ui.add(egui::Slider::new(&mut lambda_f, 0.0..=3.0).text("lambda_f (frame act)"));
        if rc.changed() {
            o.lambda_c = Some(lambda_c);
        }
        if rf.changed() {
            o.lambda_f = Some(lambda_f);
        }
        watch(rc);
        watch(rf);
        watch(ui.add(egui::Slider::new(&mut o.seed, 0..=99).text("noise seed")));
        changed |= knob_released;
        if let Some(g) = self.generated.clone() {
            ui.label(format!(
                "act: {} ({})",
                g.decision.act.name(),
                g.decision.rule
            ));
            ui.small("plan segments (change an act to edit the schedule):");
            let mut plan = self.generation.plan.clone().unwrap_or(g.plan.clone());
            let mut edited = false;
            for (i, segment) in plan.segments.iter_mut().enumerate() {
                ui.horizontal(|ui| {
                    egui::ComboBox::from_id_salt(("segment act", i))
                        .selected_text(segment.act.name())
                        .width(90.0)
                        .show_ui(ui, |ui| {
                            for act in TeachingAct::ALL {
                                edited |= ui
                                    .selectable_value(&mut segment.act, act, act.name())
                                    .clicked();
                            }
                        });
                    ui.small(&segment.text);
                });
            }
            if edited {
                // The clip act must be one of the segments' (plan validation): it follows the
                // first segment when the edit removed it.
                if !plan.segments.iter().any(|s| s.act == plan.act)
                    && let Some(first) = plan.segments.first()
                {
                    plan.act = first.act;
                    // A hand-chosen act follows the edit (else the edit would be dropped for
                    // a plan of the chosen act).
                    if self.generation.act.is_some() {
                        self.generation.act = Some(plan.act);
                    }
                }
                self.generation.plan = Some(plan);
                changed = true;
            }
            let stages: Vec<String> = g
                .stages
                .iter()
                .map(|(n, t)| format!("{n} {:.0} ms", t.as_secs_f64() * 1000.0))
                .collect();
            ui.small(format!("ran: {}", stages.join(", ")));
        }
        if let Some(t) = self.last_regeneration {
            ui.small(format!(
                "release to new motion: {:.0} ms",
                t.as_secs_f64() * 1000.0
            ));
        }
        ui.horizontal(|ui| {
            if ui.button("Generate").clicked() {
                changed = true;
            }
            if self.generating() {
                ui.spinner();
            }
        });
        if changed {
            if self.generation.plan.as_ref().is_some_and(|p| {
                self.generation.act.is_some_and(|a| a != p.act)
                    || self
                        .shown_settings
                        .as_ref()
                        .is_some_and(|s| s.text != self.generation.text)
            }) {
                // A new act or sentence asks for a new plan.
                self.generation.plan = None;
            }
            self.request_generation();
        }
        ui.horizontal(|ui| {
            let label = ui.label("export to");
            ui.add(egui::TextEdit::singleline(&mut self.export_dir).desired_width(120.0))
                .labelled_by(label.id);
            if ui.button("Export").clicked() {
                let dir = PathBuf::from(self.export_dir.trim());
                match self.export(&dir) {
                    Ok(files) => {
                        self.export_status = Some(format!(
                            "exported {} files to {}",
                            files.len(),
                            dir.display()
                        ));
                    }
                    Err(e) => self.message = Some(e),
                }
            }
        });
        if let Some(status) = &self.export_status {
            ui.small(status);
        }
    }

    /// The policy's decision for the hand-set affect, as a steady state (no trend).
    pub fn policy_decision(&self) -> engine::policy::Decision {
        let mut policy = engine::policy::Policy::new(self.thresholds.clone());
        policy.step(engine::policy::AffectSample::new(
            self.affect.0,
            self.affect.1,
        ))
    }

    fn warnings_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Joint-limit warnings");
        let Some(l) = &self.loaded else { return };
        let report = &l.result.report;
        if report.is_clean() {
            ui.label("The safety layer changed nothing.");
            return;
        }
        for (name, frames, worst) in report.summary() {
            ui.colored_label(
                Color32::from_rgb(200, 30, 20),
                format!("{name}: {frames} frames, up to {:.1}°", worst.to_degrees()),
            );
        }
        let fps = l.clip.fps();
        let mut jump = None;
        egui::ScrollArea::vertical()
            .max_height(180.0)
            .show(ui, |ui| {
                let mut last = None;
                for e in &report.events {
                    if last == Some((e.frame, e.joint)) {
                        continue;
                    }
                    last = Some((e.frame, e.joint));
                    let kind = match e.kind {
                        LimitKind::Position => "range",
                        LimitKind::Velocity => "speed",
                        LimitKind::HeadCoupling => "coupling",
                    };
                    let text = format!(
                        "{:>7.2}s {} {kind}",
                        e.frame as f64 / fps,
                        UPPER_BODY[e.joint]
                    );
                    if ui.small_button(text).clicked() {
                        jump = Some(e.frame);
                    }
                }
            });
        if let Some(frame) = jump {
            self.time = frame as f64 / fps;
            self.playing = false;
        }
    }

    fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let Some(l) = &self.loaded else { return };
        let duration = l.clip.duration();
        let frames = l.clip.frame_count();
        ui.horizontal(|ui| {
            ui.label(format!("frame {} / {}", self.frame(), frames - 1));
            ui.spacing_mut().slider_width = (ui.available_width() - 120.0).max(100.0);
            if ui
                .add(
                    egui::Slider::new(&mut self.time, 0.0..=duration.max(1e-6))
                        .suffix(" s")
                        .text("time"),
                )
                .dragged()
            {
                self.playing = false;
            }
        });
        ui.horizontal(|ui| {
            egui::ComboBox::from_label("NAO joint")
                .selected_text(UPPER_BODY[self.curve_joint])
                .show_ui(ui, |ui| {
                    for (k, name) in UPPER_BODY.iter().enumerate() {
                        ui.selectable_value(&mut self.curve_joint, k, *name);
                    }
                });
            ui.label("grey: before the safety layer, blue: delivered, red lines: joint limits");
        });
        self.curve_ui(ui);
    }

    /// The selected joint's angle over the clip, raw and delivered, with its limits and the
    /// playhead; clicking sets the time.
    fn curve_ui(&mut self, ui: &mut egui::Ui) {
        let Some(l) = &self.loaded else { return };
        let (response, painter) = ui.allocate_painter(
            Vec2::new(ui.available_width(), 110.0),
            Sense::click_and_drag(),
        );
        let rect = response.rect;
        painter.rect_filled(rect, 2.0, Color32::from_gray(250));
        let k = self.curve_joint;
        let limits = self.nao.limits[k];
        let (lo, hi) = (limits.lower - 0.1, limits.upper + 0.1);
        let frames = l.clip.frame_count().max(2);
        let to_screen = |f: usize, v: f64| -> Pos2 {
            let x = rect.left() + rect.width() * f as f32 / (frames - 1) as f32;
            let y = rect.bottom() - rect.height() * ((v.clamp(lo, hi) - lo) / (hi - lo)) as f32;
            Pos2::new(x, y)
        };
        for bound in [limits.lower, limits.upper] {
            painter.line_segment(
                [to_screen(0, bound), to_screen(frames - 1, bound)],
                Stroke::new(1.0, Color32::from_rgb(220, 60, 50)),
            );
        }
        let raw: Vec<Pos2> = l
            .result
            .raw
            .iter()
            .enumerate()
            .map(|(f, a)| to_screen(f, a[k]))
            .collect();
        let safe: Vec<Pos2> = l
            .result
            .trajectory
            .angles()
            .iter()
            .enumerate()
            .map(|(f, a)| to_screen(f, a[k]))
            .collect();
        painter.add(egui::Shape::line(
            raw,
            Stroke::new(1.0, Color32::from_gray(150)),
        ));
        painter.add(egui::Shape::line(
            safe,
            Stroke::new(1.5, Color32::from_rgb(40, 100, 200)),
        ));
        let x = to_screen(self.frame(), 0.0).x;
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(1.0, Color32::BLACK),
        );
        if let Some(p) = response.interact_pointer_pos() {
            let f =
                ((p.x - rect.left()) / rect.width()).clamp(0.0, 1.0) as f64 * (frames - 1) as f64;
            self.time = f.round() * l.clip.frame_time();
            self.playing = false;
        }
    }

    fn top_bar_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let label = ui.label("BVH file");
            let edit = ui
                .add(egui::TextEdit::singleline(&mut self.path_input).desired_width(360.0))
                .labelled_by(label.id);
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Open").clicked() || enter {
                let path = PathBuf::from(self.path_input.trim());
                self.open(path);
            }
            if ui.button("Browse...").clicked() {
                let folder = self
                    .loaded
                    .as_ref()
                    .and_then(|l| l.path.parent().map(Path::to_path_buf));
                self.dialog = Some(file_dialog::FileDialog::new(folder.as_deref()));
            }
            if let Some(job) = &self.job {
                ui.spinner();
                ui.label(format!(
                    "{} ({:.1} s)",
                    job.what,
                    job.started.elapsed().as_secs_f64()
                ));
            }
            if let Some(l) = &self.loaded {
                ui.separator();
                ui.label(format!(
                    "{} | {} | {} joints | {} frames at {:.1} fps | {:.2} s",
                    l.path
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    l.family,
                    l.clip.skeleton().len(),
                    l.clip.frame_count(),
                    l.clip.fps(),
                    l.clip.duration()
                ));
            }
        });
        if let Some(message) = self.message.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(Color32::from_rgb(190, 20, 20), format!("Error: {message}"));
                if ui.small_button("dismiss").clicked() {
                    self.message = None;
                }
            });
        }
    }

    /// The whole window.
    pub fn ui(&mut self, ui: &mut egui::Ui, render_state: Option<&egui_wgpu::RenderState>) {
        self.poll_job();
        self.pump_generation();
        let dropped: Vec<PathBuf> = ui.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        if let Some(path) = dropped.into_iter().next() {
            self.open(path);
        }
        let now = Instant::now();
        let interval = self.last_frame.map(|last| (now - last).as_secs_f64());
        if let Some(dt) = interval {
            self.advance(dt.min(0.1));
        }
        self.last_frame = Some(now);
        if let Some(report) = self.measure_frame(interval) {
            println!("{report}");
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
        egui::Panel::top("top bar").show(ui, |ui| self.top_bar_ui(ui));
        if let Some(dialog) = self.dialog.as_mut() {
            match dialog.show(ui.ctx()) {
                Some(Ok(path)) => {
                    self.dialog = None;
                    self.open(path);
                }
                Some(Err(())) => self.dialog = None,
                None => {}
            }
        }
        egui::Panel::left("controls")
            .default_size(260.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.controls_ui(ui));
            });
        egui::Panel::right("generation")
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.generation_ui(ui));
            });
        egui::Panel::bottom("timeline").show(ui, |ui| self.timeline_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| self.viewport_ui(ui, render_state));
        if self.playing || self.job.is_some() || self.generating() || self.measure.is_some() {
            ui.ctx().request_repaint();
        }
    }
}

/// Whether a control was let go this frame: a drag ended, or a change not made by dragging
/// (a click, the keyboard, typing): the moment a setting regenerates.
fn released(r: &egui::Response) -> bool {
    r.drag_stopped() || (r.changed() && !r.dragged())
}

fn retarget_job(path: PathBuf, clip: Arc<Clip>, nao: Nao, config: RetargetConfig) -> JobResult {
    let roles = motion::detect_family(clip.skeleton()).map_err(|e| e.to_string())?;
    let family = roles.family.to_string();
    let retargeter =
        Retargeter::new(nao, clip.skeleton(), roles, config).map_err(|e| e.to_string())?;
    let result = retargeter.retarget(&clip).map_err(|e| e.to_string())?;
    Ok(Loaded {
        path,
        clip,
        family,
        result: Arc::new(result),
    })
}

/// Runs the pipeline with the studio's settings (on the worker thread).
fn generate(
    session: &mut Session,
    settings: &Generation,
    thresholds: engine::policy::Thresholds,
    affect: Option<AffectSample>,
    robot: Option<Nao>,
    config: RetargetConfig,
) -> GenerationResult {
    session.set_learner_text(&settings.text);
    session.set_affect(affect);
    session.set_act(settings.act);
    session
        .set_thresholds(thresholds)
        .map_err(|e| e.to_string())?;
    session
        .set_plan(settings.plan.clone())
        .map_err(|e| e.to_string())?;
    session.set_sample_options(settings.sample.clone());
    let outcome = session.run().map_err(|e| e.to_string())?;
    let stages = session
        .log()
        .ran
        .iter()
        .filter_map(|s| session.log().time(*s).map(|t| (s.name(), t)))
        .collect();
    let clip = Arc::new(outcome.clip);
    // The studio's robot and retargeting settings may differ from the session's defaults.
    let result = if config == session.config().retarget && robot.is_none() {
        Arc::new(outcome.retargeted)
    } else {
        let nao = robot.unwrap_or_else(|| session.nao().clone());
        let roles = motion::detect_family(clip.skeleton()).map_err(|e| e.to_string())?;
        let r = Retargeter::new(nao, clip.skeleton(), roles, config).map_err(|e| e.to_string())?;
        Arc::new(r.retarget(&clip).map_err(|e| e.to_string())?)
    };
    Ok((
        Loaded {
            path: PathBuf::from(format!("generated {}", outcome.decision.act.name())),
            clip,
            family: "RAPID-Motion".into(),
            result,
        },
        Generated {
            decision: outcome.decision,
            plan: outcome.plan,
            stages,
        },
    ))
}

impl eframe::App for Studio {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let render_state = frame.wgpu_render_state().cloned();
        Studio::ui(self, ui, render_state.as_ref());
    }
}

/// Opens the studio window (`rgvlmd studio [FILE]`).
pub fn run(file: Option<&Path>, urdf: Option<&Path>, measure: Option<f64>) -> anyhow::Result<()> {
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
    let file = file.map(Path::to_path_buf);
    let urdf = urdf.map(Path::to_path_buf);
    eframe::run_native(
        "RG-VLMD Studio",
        options,
        Box::new(move |cc| {
            let mut studio = Studio::with_robot(cc, file, urdf);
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
        .and_then(|s| crate::render::cli::parse_size(&s).ok())
        .map_or([1400.0, 860.0], |(w, h)| [w as f32, h as f32])
}
