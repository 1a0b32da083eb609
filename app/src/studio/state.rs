//! What the studio shows and how it is being looked at, without the window: the clip on screen,
//! playback and the timeline, the selected joint and the cameras, the generation controls, the
//! pipeline session and the background worker. The panels read and edit it; nothing here knows
//! egui, so it is tested on its own. The jobs it runs are in `background.rs`.

use std::time::{Duration, Instant};

use engine::pipeline::{Session, SessionConfig};
use engine::robot::{Nao, RetargetConfig};

use super::audio::SpeechPlayer;
use super::authoring::{Drafts, History, LessonState};
use super::compare::{CompareSettings, Comparison};
use super::jobs::{Generated, Generation, JobOutput, Loaded, RobotSettings};
use super::models::ModelEntry;
use super::trace::Trace;
use super::worker::Worker;
use crate::render::nao_look::NaoLook;
use crate::render::{OrbitCamera, View, frames::frame_views};

/// The worker's lanes: a request replaces the earlier requests of its lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lane {
    /// Opening a file or retargeting a file's clip again.
    File,
    /// A run of the pipeline session.
    Generation,
}

/// Where the pipeline session is.
pub(super) enum SessionPlace {
    /// Between generations: the studio reads and changes it.
    Home(Box<Session>),
    /// A generation runs on it. Its robot and retargeting settings as it left, read-only: the
    /// controls that change them wait for it, and the view still draws the robot meanwhile.
    Lent(Box<RobotSettings>),
}

/// The studio's state; the panels read and edit it.
pub struct State {
    /// The clip on screen.
    pub loaded: Option<Loaded>,
    /// How NAO is drawn (`--nao-meshes`).
    pub look: NaoLook,
    /// The last error, shown until dismissed or replaced.
    pub message: Option<String>,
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
    /// Joint whose curve is shown (index in UPPER_BODY).
    pub curve_joint: usize,
    /// The two views' cameras; None: framed anew around the next clip drawn.
    pub(super) cameras: Option<[OrbitCamera; 2]>,
    /// The path typed in the top bar.
    pub path_input: String,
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
    /// Delivery of the clip on screen to the robot (a dry run or the qi runner).
    pub robot: super::robot::RobotDelivery,
    /// The pipeline session: the one owner of the robot and the retargeting settings.
    pub(super) session: SessionPlace,
    /// Runs every job: file loads, retargetings and generations.
    pub(super) worker: Worker<Lane, JobOutput>,
    /// A change waits for generation since this instant.
    pub(super) pending: Option<Instant>,
    /// The settings the motion on screen was generated with.
    pub(super) shown_settings: Option<Generation>,
    /// Retargetings run so far (files and the session's retarget stage).
    pub(super) retargetings: usize,
    /// The model menu: the shipped models, then files opened.
    pub models: Vec<ModelEntry>,
    /// The menu entry generation uses (side A of a comparison).
    pub model: usize,
    /// The menu entry the session holds now.
    pub(super) session_model: usize,
    /// Side B's settings while the A/B comparison is on.
    pub compare: Option<CompareSettings>,
    /// The last comparison's two sides.
    pub comparison: Option<Comparison>,
    /// The A/B view shows the human skeletons instead of the two NAOs.
    pub ab_show_human: bool,
    /// The valence/arousal trace being tuned on, if one is open.
    pub trace: Option<Trace>,
    /// Where the thresholds are saved.
    pub policy_path: String,
    /// What the last save of the thresholds did.
    pub policy_status: Option<String>,
    /// The speech of the clip on screen, and the clock playback follows.
    pub speech: SpeechPlayer,
    /// The lesson open, and the turn shown.
    pub lesson: Option<LessonState>,
    /// Undo and redo of the generation settings (the plan's edits among them).
    pub history: History,
    /// The words being typed into the plan's segment boxes.
    pub drafts: Drafts,
}

impl Default for State {
    fn default() -> Self {
        State::new()
    }
}

impl State {
    /// A studio with nothing on screen, on a session of the embedded models and robot.
    pub fn new() -> State {
        let session = Session::embedded(SessionConfig::default())
            .expect("the embedded models and NAO URDF are valid");
        State {
            loaded: None,
            look: NaoLook::Procedural,
            message: None,
            time: 0.0,
            playing: false,
            looping: true,
            speed: 1.0,
            follow: false,
            curve_joint: 2,
            cameras: None,
            path_input: String::new(),
            generation: Generation::default(),
            generated: None,
            last_regeneration: None,
            export_dir: "export".into(),
            export_status: None,
            robot: Default::default(),
            session: SessionPlace::Home(Box::new(session)),
            worker: Worker::new(),
            pending: None,
            shown_settings: None,
            retargetings: 0,
            models: ModelEntry::shipped(),
            model: 0,
            session_model: 0,
            compare: None,
            comparison: None,
            ab_show_human: false,
            trace: None,
            policy_path: "policy.toml".into(),
            policy_status: None,
            speech: SpeechPlayer::silent("no sound device opened"),
            lesson: None,
            history: History::default(),
            drafts: Drafts::default(),
        }
    }

    /// Plays the speech on the default sound device from now on (or says there is none).
    pub fn open_sound(&mut self) {
        let audio = self.speech.audio().cloned();
        self.speech = SpeechPlayer::open();
        self.speech.set_speed(self.speed);
        self.speech.load(audio, self.time);
    }

    /// Starts or stops playback, sound and motion together.
    pub fn set_playing(&mut self, playing: bool) {
        self.playing = playing;
        if playing {
            self.speech.set_speed(self.speed);
            self.speech.play(self.time);
        } else {
            self.speech.pause();
        }
    }

    /// Changes the playback speed of sound and motion.
    pub fn set_speed(&mut self, speed: f64) {
        self.speed = speed.clamp(0.1, 4.0);
        self.speech.set_speed(self.speed);
    }

    /// Hands the speech of the clip on screen to the player (after a new clip arrives).
    pub(super) fn load_speech(&mut self) {
        let audio = self.loaded.as_ref().and_then(|l| l.speech.clone());
        self.speech.load(audio, self.time);
    }

    /// The robot motion is retargeted to: the session's.
    pub fn nao(&self) -> &Nao {
        match &self.session {
            SessionPlace::Home(session) => session.nao(),
            SessionPlace::Lent(robot) => &robot.nao,
        }
    }

    /// The retargeting settings in use: the session's.
    pub fn retarget_config(&self) -> &RetargetConfig {
        match &self.session {
            SessionPlace::Home(session) => &session.config().retarget,
            SessionPlace::Lent(robot) => &robot.retarget,
        }
    }

    /// Whether the robot and the retargeting settings can change now without waiting: not
    /// while a generation has the session.
    pub fn robot_settings_editable(&self) -> bool {
        matches!(self.session, SessionPlace::Home(_))
    }

    /// The session's robot and retargeting settings, for a file job.
    pub(super) fn robot_settings(&self) -> RobotSettings {
        match &self.session {
            SessionPlace::Home(session) => RobotSettings::of(session),
            SessionPlace::Lent(robot) => RobotSettings::clone(robot),
        }
    }

    /// How many retargetings the studio has run (a file's clip, or the session's retarget
    /// stage): each change of a setting retargets the clip on screen once.
    pub fn retargetings(&self) -> usize {
        self.retargetings
    }

    /// The settings the motion on screen was generated with.
    pub fn shown_settings(&self) -> Option<&Generation> {
        self.shown_settings.as_ref()
    }

    /// The frame shown at the current time.
    pub fn frame(&self) -> usize {
        match &self.loaded {
            Some(l) => ((self.time * l.clip.fps()).round() as usize).min(l.clip.frame_count() - 1),
            None => 0,
        }
    }

    /// Advances playback by `dt` seconds of wall time: the frame follows the speech's clock
    /// (the sound device's position while it plays), wrapping or stopping at the clip's end.
    pub fn advance(&mut self, dt: f64) {
        let Some(l) = &self.loaded else { return };
        if !self.playing {
            return;
        }
        let duration = l.clip.duration();
        self.time = self.speech.advance(dt);
        if self.time > duration {
            if self.looping && duration > 0.0 {
                self.time %= duration;
                self.speech.seek(self.time);
            } else {
                self.time = duration;
                self.set_playing(false);
            }
        }
    }

    /// Steps one frame forward or back.
    pub fn step_frame(&mut self, delta: i64) {
        let Some(l) = &self.loaded else { return };
        let frame = (self.frame() as i64 + delta).clamp(0, l.clip.frame_count() as i64 - 1);
        self.seek(frame as f64 * l.clip.frame_time());
    }

    /// Shows the clip on screen at `time` and pauses (a click on the curve or a warning, the
    /// time slider): the sound moves there too.
    pub fn seek(&mut self, time: f64) {
        self.time = time;
        self.set_playing(false);
        self.speech.seek(time);
    }

    /// The two views of the current frame, with the cameras as the user left them (the
    /// character's camera following it when asked).
    pub fn views(&mut self) -> Vec<View> {
        let Some(l) = &self.loaded else {
            return Vec::new();
        };
        let frame = self.frame();
        let mut views = match self.shown_comparison() {
            Some(c) => c.views(self.nao(), frame, self.ab_show_human, &self.look),
            None => frame_views(&l.clip, self.nao(), &l.result, frame, &self.look),
        };
        let cameras = self
            .cameras
            .get_or_insert([views[0].camera, views[1].camera]);
        if self.follow {
            let pose = engine::motion::forward_kinematics(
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
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::*;

    fn sample() -> PathBuf {
        PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/motion/mocapbank_sample.bvh"
        ))
    }

    fn with_sample() -> State {
        let mut state = State::new();
        state.open(sample());
        state.wait_for_job();
        assert!(state.loaded.is_some(), "{:?}", state.message);
        state
    }

    #[test]
    fn playback_advances_only_while_playing_and_loops_or_stops_at_the_end() {
        let mut state = with_sample();
        let duration = state.loaded.as_ref().unwrap().clip.duration();
        state.advance(1.0);
        assert_eq!(state.time, 0.0, "paused: the time stands");
        state.set_speed(2.0);
        state.set_playing(true);
        state.advance(0.25);
        assert!((state.time - 0.5).abs() < 1e-12);
        state.advance(duration / 2.0);
        assert!((state.time - 0.5).abs() < 1e-9, "looped: {}", state.time);
        assert!(state.playing);
        state.looping = false;
        state.advance(duration);
        assert_eq!(state.time, duration);
        assert!(!state.playing, "stopped at the end");
    }

    #[test]
    fn frame_steps_and_seeks_stay_in_the_clip_and_pause() {
        let mut state = with_sample();
        let last = state.loaded.as_ref().unwrap().clip.frame_count() - 1;
        state.set_playing(true);
        state.step_frame(-1);
        assert_eq!(state.frame(), 0);
        assert!(!state.playing);
        state.step_frame(3);
        assert_eq!(state.frame(), 3);
        state.step_frame(10_000);
        assert_eq!(state.frame(), last);
        state.set_playing(true);
        state.seek(0.5);
        assert_eq!((state.time, state.playing), (0.5, false));
        state.time = 1e9;
        assert_eq!(state.frame(), last);
    }

    #[test]
    fn a_files_clip_is_retargeted_with_the_sessions_settings_once_per_change() {
        let mut state = with_sample();
        assert_eq!(state.retargetings(), 1);
        let mut config = state.retarget_config().clone();
        config.speed_fraction = 0.25;
        state.set_retarget_config(config.clone());
        assert_eq!(
            state.retarget_config(),
            &config,
            "the session's, the one copy"
        );
        state.regenerate();
        assert!(state.busy());
        state.wait_for_job();
        assert_eq!(state.retargetings(), 2);
        let loaded = state.loaded.as_ref().unwrap();
        assert_eq!(loaded.result.trajectory.speed_fraction(), 0.25);
    }

    #[test]
    fn settings_out_of_range_are_refused_and_the_session_keeps_its_own() {
        let mut state = State::new();
        let before = state.retarget_config().clone();
        state.set_retarget_config(RetargetConfig {
            speed_fraction: 0.9,
            ..before.clone()
        });
        let message = state.message.clone().unwrap_or_default();
        assert!(message.contains("speed_fraction"), "{message}");
        assert_eq!(state.retarget_config(), &before);
    }

    #[test]
    fn a_file_still_loading_is_dropped_for_a_newer_one() {
        let mut state = State::new();
        state.open(PathBuf::from("/no/such/file.bvh"));
        state.open(sample());
        state.wait_for_job();
        assert_eq!(
            state.message, None,
            "the older request's error is not shown"
        );
        assert!(state.loaded.is_some());
    }

    #[test]
    fn a_generation_lends_the_session_and_retargets_its_motion_once() {
        let mut state = State::new();
        state.generation.settings.sample.steps = 1;
        state.request_generation();
        state.pump();
        assert!(state.generating());
        assert!(
            !state.robot_settings_editable(),
            "the generation has the session"
        );
        state.wait_for_generation();
        assert!(state.robot_settings_editable(), "the session is back");
        assert!(state.loaded.as_ref().is_some_and(|l| l.generated));
        assert_eq!(state.retargetings(), 1);
        let ran = |state: &State| -> Vec<&'static str> {
            let generated = state.generated.as_ref().unwrap();
            generated.stages.iter().map(|s| s.0).collect()
        };
        assert_eq!(
            ran(&state),
            [
                "affect",
                "policy",
                "reasoning",
                "speech",
                "features",
                "motion",
                "retarget"
            ],
            "a regeneration runs every stage once, all in the session"
        );
        // A retargeting change reruns the session's retarget stage alone.
        let mut config = state.retarget_config().clone();
        config.default_hand_open = 0.9;
        state.set_retarget_config(config);
        state.regenerate();
        state.wait_for_generation();
        assert_eq!(state.retargetings(), 2);
        assert_eq!(ran(&state), ["retarget"]);
    }
}
