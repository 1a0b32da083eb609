//! The state's background work: what each request hands to the worker, and what becomes of a
//! result when it comes back (shown, dropped as stale, or redone on the clip now on screen).
//! Generated motion is retargeted by the session alone, once per change; a file's clip is
//! retargeted with the session's robot and settings.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use engine::motion::Clip;
use engine::pipeline::{Session, SessionConfig};
use engine::robot::{Nao, RetargetConfig, RobotModel};

use super::jobs::{self, GenerationRequest, GenerationRun, JobOutput, Loaded};
use super::state::{Lane, SessionPlace, State};
use super::worker::{Freshness, RequestId};

impl State {
    /// Loads and retargets a BVH file in the background.
    pub fn open(&mut self, path: PathBuf) {
        self.path_input = path.display().to_string();
        let robot = self.robot_settings();
        let label = format!("loading {}", path.display());
        self.worker
            .submit(Lane::File, label, move || jobs::open_file(path, robot));
    }

    /// Retargets the clip on screen again with the session's robot and settings, in the
    /// background: a generated clip by the session (which reruns only the stages a change
    /// touched: after a retargeting change, its retarget stage alone), a file's clip on its own.
    pub fn regenerate(&mut self) {
        let Some(loaded) = &self.loaded else { return };
        if loaded.generated {
            self.request_generation();
            return;
        }
        let (path, clip) = (loaded.path.clone(), loaded.clip.clone());
        let robot = self.robot_settings();
        self.worker.submit(Lane::File, "retargeting", move || {
            jobs::retarget_file(path, clip, robot)
        });
    }

    /// True while a file is being loaded or retargeted.
    pub fn busy(&self) -> bool {
        self.worker.running(Lane::File).is_some()
    }

    /// What the file job does and how long it has run, while one runs.
    pub fn file_job(&self) -> Option<(&str, Duration)> {
        self.worker.running(Lane::File)
    }

    /// Blocks until no file job runs; for tests and scripts.
    pub fn wait_for_job(&mut self) {
        while self.busy() {
            if !self.pump() {
                std::thread::sleep(Duration::from_millis(5));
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
        self.pending.is_some() || self.worker.running(Lane::Generation).is_some()
    }

    /// Blocks until every requested generation is on screen; for tests and scripts.
    pub fn wait_for_generation(&mut self) {
        while self.generating() {
            if !self.pump() {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    }

    /// Takes the finished jobs' results and starts a waiting generation once the session is
    /// free; returns true when a result arrived.
    pub fn pump(&mut self) -> bool {
        if let Some(session) = self.robot.pump() {
            // A turn delivered to the robot hands the session back.
            self.session = SessionPlace::Home(session);
        }
        let arrived = self.receive_finished();
        if let Some(since) = self.pending
            && self.robot_settings_editable()
        {
            self.pending = None;
            self.start_generation(since);
        }
        arrived
    }

    /// Switches to the robot of a URDF file (it must have NAO's upper-body joints); on failure
    /// the current robot stays and the reason is shown.
    pub fn load_urdf(&mut self, path: &Path) {
        match RobotModel::from_urdf_file(path).and_then(Nao::from_model) {
            Ok(nao) => match self.session_at_home() {
                Some(session) => {
                    session.set_nao(nao);
                    self.regenerate();
                }
                None => self.message = Some(NO_SESSION.into()),
            },
            Err(e) => self.message = Some(format!("robot not changed: {e}")),
        }
    }

    /// Changes the session's retargeting settings (waiting for a running generation to hand
    /// the session back); the clip on screen is retargeted by [`State::regenerate`].
    pub fn set_retarget_config(&mut self, config: RetargetConfig) {
        let changed = match self.session_at_home() {
            Some(session) => session
                .set_retarget_config(config)
                .map_err(|e| e.to_string()),
            None => Err(NO_SESSION.into()),
        };
        if let Err(message) = changed {
            self.message = Some(message);
        }
    }

    /// The session, once a generation running on it has handed it back.
    fn session_at_home(&mut self) -> Option<&mut Session> {
        while !self.robot_settings_editable() && self.worker.running(Lane::Generation).is_some() {
            if !self.receive_finished() {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        match &mut self.session {
            SessionPlace::Home(session) => Some(session),
            SessionPlace::Lent(_) => None,
        }
    }

    fn receive_finished(&mut self) -> bool {
        let mut arrived = false;
        while let Some(finished) = self.worker.poll() {
            arrived = true;
            match finished.output {
                Some(JobOutput::File {
                    source,
                    result,
                    retargetings,
                }) => {
                    self.retargetings += retargetings;
                    self.receive_file(finished.request, finished.freshness, source, result);
                }
                Some(JobOutput::Generation(run)) => {
                    let GenerationRun {
                        session,
                        request,
                        result,
                        retargetings,
                        session_model,
                    } = *run;
                    self.retargetings += retargetings;
                    if let Some(index) = session_model {
                        self.session_model = index;
                    }
                    self.session = SessionPlace::Home(session);
                    self.receive_generation(finished.request, finished.freshness, request, result);
                }
                None => self.job_lost(finished.lane, finished.freshness),
            }
        }
        arrived
    }

    fn receive_file(
        &mut self,
        request: RequestId,
        freshness: Freshness,
        source: Option<Arc<Clip>>,
        result: Result<Loaded, String>,
    ) {
        if freshness == Freshness::Superseded {
            return;
        }
        match result {
            Ok(_) if freshness == Freshness::Outdated || !self.shows(source.as_ref()) => {
                // A stale retargeting of a clip no longer shown: retarget the current one.
                if source.is_some() {
                    self.regenerate();
                }
            }
            Ok(loaded) => {
                self.worker.show(request);
                let new_clip = self
                    .loaded
                    .as_ref()
                    .is_none_or(|l| !Arc::ptr_eq(&l.clip, &loaded.clip));
                if new_clip {
                    self.time = 0.0;
                    self.cameras = None;
                }
                self.loaded = Some(loaded);
                self.load_speech();
                self.message = None;
            }
            Err(message) => self.message = Some(message),
        }
    }

    /// Whether the clip a retargeting re-targets (if any) is still the one on screen.
    fn shows(&self, source: Option<&Arc<Clip>>) -> bool {
        match (source, &self.loaded) {
            (Some(s), Some(l)) => Arc::ptr_eq(s, &l.clip),
            (Some(_), None) => false,
            (None, _) => true,
        }
    }

    fn receive_generation(
        &mut self,
        request: RequestId,
        freshness: Freshness,
        asked: GenerationRequest,
        result: Result<(Loaded, jobs::Generated), String>,
    ) {
        match result {
            // A file opened after this generation began stays on screen.
            Ok(_) if freshness != Freshness::Current => {}
            Ok((loaded, generated)) => {
                self.worker.show(request);
                let duration = loaded.clip.duration();
                if self.loaded.is_none() {
                    self.cameras = None;
                }
                self.loaded = Some(loaded);
                self.time = self.time.min(duration);
                self.load_speech();
                if self.comparison.is_some() != generated.comparison.is_some() {
                    // The views change from skeleton and NAO to A and B (or back): frame anew.
                    self.cameras = None;
                }
                self.comparison = generated.comparison.clone();
                self.generated = Some(generated);
                self.shown_settings = Some(asked.settings);
                self.last_regeneration = Some(asked.requested.elapsed());
                self.message = None;
            }
            Err(message) => self.message = Some(message),
        }
    }

    /// A job ended without a result; a generation took the session with it, so a new one
    /// is made with the robot and settings the old one had.
    fn job_lost(&mut self, lane: Lane, freshness: Freshness) {
        if freshness == Freshness::Superseded {
            return;
        }
        if lane == Lane::File {
            self.message = Some("the background job stopped without a result".into());
            return;
        }
        let robot = self.robot_settings();
        let config = SessionConfig {
            retarget: robot.retarget,
            ..SessionConfig::default()
        };
        self.message = Some(match Session::embedded(config) {
            Ok(mut session) => {
                session.set_nao(robot.nao);
                self.session = SessionPlace::Home(Box::new(session));
                self.session_model = 0;
                "the generation stopped without a result".into()
            }
            Err(e) => format!("the generation stopped without a result, and {NO_SESSION}: {e}"),
        });
    }

    fn start_generation(&mut self, requested: Instant) {
        let robot = self.robot_settings();
        let lent = SessionPlace::Lent(Box::new(robot));
        let session = match std::mem::replace(&mut self.session, lent) {
            SessionPlace::Home(session) => session,
            lent => {
                self.session = lent;
                return;
            }
        };
        let settings = self.generation.clone();
        let entry = self.model_entry().clone();
        let model = (self.model != self.session_model).then(|| (self.model, entry.clone()));
        let compare = self.compare.as_ref().map(|c| {
            let b = &self.models[c.model.min(self.models.len() - 1)];
            let own = b.same_model(&entry);
            ((!own).then(|| b.clone()), b.name.clone(), c.sample.clone())
        });
        let request = GenerationRequest {
            settings,
            requested,
            model,
            model_name: entry.name,
            compare,
        };
        self.worker.submit(Lane::Generation, "generating", move || {
            jobs::generate(session, request)
        });
    }
}

const NO_SESSION: &str = "no pipeline session (restart the studio)";
