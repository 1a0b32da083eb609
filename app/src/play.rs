//! `rgvlmd play`: delivers an utterance to NAO, speech and gesture together, through the `qi`
//! Python SDK (in a virtual environment this command creates on first use).
//!
//! The motion is generated window by window and each window is sent the moment it is final,
//! so the robot starts before the utterance is generated. This module decides every call and
//! its time; `assets/nao/play_runner.py` only makes the calls (see its docstring for the
//! protocol), and `--dry-run` prints them instead.

use std::io::{BufRead, BufReader, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, bail};
use engine::pipeline::{Session, StreamedWindow};
use engine::robot::{ExportFormat, Nao, RetargetConfig, UPPER_BODY, ensure_safe_for, parse_export};
use serde_json::{Value, json};

use crate::demo::LearnerArgs;

/// The runner script, embedded so the binary needs no files beside it.
const RUNNER: &str = include_str!("../../assets/nao/play_runner.py");

/// The `qi` release whose cp311 wheel is known to work.
const QI_REQUIREMENT: &str = "qi==3.1.5";

/// NAOqi's angleInterpolation eases in and out of a two-key move: its peak speed is taken as
/// this many times the mean, as for the Bezier export, when the start and finish moves are
/// timed. (The streamed windows have a key every frame and are checked at the mean speed
/// between keys, as every NAOqi export is.)
const EASED_PEAK: f64 = 1.5;

/// Set by Ctrl-C (SIGINT) or SIGTERM: stop generating, stop the robot, report.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// A delivery stopped by Ctrl-C or SIGTERM after the robot was brought to a safe stop; the
/// binary exits with status 130 for it.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Interrupted(pub String);

/// Which voice speaks the utterance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Voice {
    /// The robot's own TTS: `ALTextToSpeech.say` with the plan's text.
    Robot,
    /// The project's synthesised WAV through `ALAudioPlayer` (word timings match the gesture).
    Project,
}

/// What the robot does once the utterance is over or interrupted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Finish {
    /// Back to the posture it had before, then its previous stiffness.
    Previous,
    /// `ALMotion.rest()`: the rest posture, stiffness off.
    Rest,
    /// Stay in the last posture with stiffness on.
    Hold,
}

impl Finish {
    fn name(self) -> &'static str {
        match self {
            Finish::Previous => "previous",
            Finish::Rest => "rest",
            Finish::Hold => "hold",
        }
    }
}

/// Arguments of `rgvlmd play`.
#[derive(Debug, clap::Args)]
pub struct PlayArgs {
    /// A NAO export (angleInterpolation or Bezier JSON) to play as it is, instead of
    /// generating an utterance.
    pub file: Option<PathBuf>,
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// The robot's address.
    #[arg(long, default_value = "tcp://127.0.0.1:9559")]
    pub robot: String,
    /// Who speaks: the robot's TTS, or the project's WAV through ALAudioPlayer.
    #[arg(long, value_enum, default_value = "robot")]
    pub voice: Voice,
    /// Where the robot finds the WAV for `--voice project` (copy it there first, e.g. with
    /// scp); default: the local path, right for a robot on this machine or a shared folder.
    #[arg(long)]
    pub robot_wav: Option<String>,
    /// Seconds from the speech call to the first motion call: the robot's speech start-up
    /// (negative: the motion starts first).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub speech_offset: f64,
    /// What the robot does afterwards (default: previous for an utterance, hold for a file).
    #[arg(long, value_enum)]
    pub finish: Option<Finish>,
    /// Print the calls and their times instead of connecting to a robot.
    #[arg(long)]
    pub dry_run: bool,
    /// Write plan.json, speech.wav, nao.json (the whole delivered trajectory) and
    /// windows.json (each call as sent) into this folder.
    #[arg(long)]
    pub save: Option<PathBuf>,
}

/// The cache folder shared with `scripts/setup.sh`.
fn cache_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("RGVLMD_CACHE") {
        return PathBuf::from(dir);
    }
    let home = std::env::var_os("HOME")
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    home.join(".cache/rgvlmd")
}

fn imports_qi(python: &Path) -> bool {
    Command::new(python)
        .args(["-c", "import qi"])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// A Python interpreter that can `import qi`: `RGVLMD_QI_PYTHON`, or the project's virtual
/// environment, created and provisioned here when missing.
pub fn qi_python() -> Result<PathBuf> {
    if let Some(python) = std::env::var_os("RGVLMD_QI_PYTHON") {
        let python = PathBuf::from(python);
        if !imports_qi(&python) {
            bail!("RGVLMD_QI_PYTHON={} cannot import qi", python.display());
        }
        return Ok(python);
    }
    let venv = cache_dir().join("venv");
    let python = venv.join("bin/python");
    if imports_qi(&python) {
        return Ok(python);
    }
    if !python.exists() {
        eprintln!("play: creating a Python environment in {}", venv.display());
        let status = Command::new("python3")
            .args(["-m", "venv"])
            .arg(&venv)
            .status()
            .context("cannot run python3 to create a virtual environment (install python3 and python3-venv)")?;
        if !status.success() {
            bail!("python3 -m venv {} failed", venv.display());
        }
    }
    eprintln!("play: installing {QI_REQUIREMENT} (wheels exist for CPython 3.8 to 3.12 on x86_64)");
    let status = Command::new(&python)
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--disable-pip-version-check",
            QI_REQUIREMENT,
        ])
        .status()
        .context("cannot run pip")?;
    if !status.success() || !imports_qi(&python) {
        bail!("could not install {QI_REQUIREMENT} into {}", venv.display());
    }
    Ok(python)
}

fn wall_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// One event line of the runner.
#[derive(Debug, Clone)]
struct Event {
    kind: String,
    fields: Value,
}

/// Where the calls go: the qi runner, or standard output for `--dry-run`.
enum Sink {
    Runner {
        child: Child,
        stdin: ChildStdin,
        events: Receiver<Event>,
        /// Whether the runner has reported and ended.
        finished: bool,
        _script: tempfile::NamedTempFile,
    },
    DryRun {
        /// The begin message (for the finish).
        begun: Option<Value>,
        /// The speech message, until its call is printed.
        speech: Option<Value>,
    },
}

impl Sink {
    /// Starts the runner, which connects to `robot` at once.
    fn runner(robot: &str) -> Result<Sink> {
        let python = qi_python()?;
        let script = tempfile::Builder::new()
            .prefix("rgvlmd-play")
            .suffix(".py")
            .tempfile()?;
        std::fs::write(script.path(), RUNNER)?;
        let mut child = Command::new(&python)
            .arg(script.path())
            .arg(robot)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("cannot run {}", python.display()))?;
        let stdin = child.stdin.take().context("no pipe to the runner")?;
        let stdout = child.stdout.take().context("no pipe from the runner")?;
        let (send, events) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let Some(body) = line.strip_prefix("RGVLMD ") else {
                    continue;
                };
                if let Ok(fields) = serde_json::from_str::<Value>(body) {
                    let kind = fields["event"].as_str().unwrap_or("").to_string();
                    if send.send(Event { kind, fields }).is_err() {
                        break;
                    }
                }
            }
        });
        Ok(Sink::Runner {
            child,
            stdin,
            events,
            finished: false,
            _script: script,
        })
    }

    /// Sends one protocol message (or prints the calls it stands for).
    fn send(&mut self, message: &Value) -> Result<()> {
        if message["op"] != "stop" && INTERRUPTED.load(Ordering::SeqCst) {
            bail!(Interrupted("interrupted".into()));
        }
        match self {
            Sink::Runner { finished: true, .. } => bail!("the qi runner has already ended"),
            Sink::Runner { stdin, .. } => {
                writeln!(stdin, "{message}")
                    .and_then(|_| stdin.flush())
                    .context("the qi runner stopped taking calls")?;
            }
            Sink::DryRun { begun, speech } => print_calls(message, begun, speech),
        }
        Ok(())
    }
}

/// `--dry-run`: the calls a message makes, with their times from the synchronised start.
fn print_calls(message: &Value, begun: &mut Option<Value>, speech: &mut Option<Value>) {
    let joints = |v: &Value| v["names"].as_array().map_or(0, Vec::len);
    match message["op"].as_str().unwrap_or("") {
        "begin" => {
            println!(
                "dry run: calls to {}",
                message["robot"].as_str().unwrap_or("?")
            );
            println!(
                "  before  ALMotion.getAngles({} joints, True), getStiffnesses",
                joints(message)
            );
            println!(
                "  before  ALMotion.setStiffnesses({} joints, 1.0)",
                joints(message)
            );
            if message["start"].is_array() {
                println!(
                    "  before  ALMotion.angleInterpolation({} joints -> the start posture, timed from the angles read)",
                    joints(message)
                );
            }
            *begun = Some(message.clone());
        }
        "speech" => {
            if message["service"] == "ALAudioPlayer" {
                println!("  before  ALAudioPlayer.loadFile({})", message["path"]);
            }
            *speech = Some(message.clone());
        }
        "window" => {
            let at = message["at"].as_f64().unwrap_or(0.0);
            let speech_at = speech.as_ref().and_then(|s| s["at"].as_f64());
            if let Some(speech_at) = speech_at.filter(|t| *t <= at)
                && let Some(s) = speech.take()
            {
                match s["service"].as_str() {
                    Some("ALTextToSpeech") => {
                        println!("  {speech_at:7.3} s ALTextToSpeech.say({})", s["text"])
                    }
                    _ => println!("  {speech_at:7.3} s ALAudioPlayer.play(the loaded WAV)"),
                }
            }
            let times_key = match message["kind"].as_str() {
                Some("angleInterpolationBezier") => "times",
                _ => "timeLists",
            };
            let times = message[times_key].as_array().cloned().unwrap_or_default();
            let keys = times.first().and_then(Value::as_array).map_or(0, Vec::len);
            let last = times
                .iter()
                .filter_map(|t| t.as_array()?.last()?.as_f64())
                .fold(0.0, f64::max);
            println!(
                "  {:7.3} s ALMotion.{}(14 joints, {keys} keys over {last:.3} s) window {}",
                at,
                message["kind"].as_str().unwrap_or("?"),
                message["index"]
            );
        }
        "end" => {
            let finish = begun
                .as_ref()
                .and_then(|b| b["finish"].as_str().map(str::to_string))
                .unwrap_or_default();
            match finish.as_str() {
                "previous" => println!(
                    "  after   ALMotion.angleInterpolation(back to the angles read before, eased), then setStiffnesses(the stiffnesses read before)"
                ),
                "rest" => println!("  after   ALMotion.rest()"),
                _ => println!("  after   nothing: the last posture is held, stiffness on"),
            }
        }
        _ => {}
    }
}

/// The per-joint mean speeds (rad/s) the runner may use for its start and finish moves.
fn safe_speeds(nao: &Nao, speed_fraction: f64) -> Vec<f64> {
    nao.limits
        .iter()
        .map(|l| l.velocity * speed_fraction / EASED_PEAK)
        .collect()
}

/// The `angleInterpolation` message of one streamed window, timed from the synchronised start.
fn window_message(window: &StreamedWindow, motion_at: f64, speed_fraction: f64) -> Result<Value> {
    let call = engine::robot::angle_interpolation(&window.trajectory(speed_fraction)?);
    Ok(json!({
        "op": "window",
        "index": window.index,
        "at": motion_at + window.first_frame as f64 * window.frame_time,
        "kind": "angleInterpolation",
        "first_frame": window.first_frame,
        "angleLists": call.angle_lists,
        "timeLists": call.time_lists,
    }))
}

/// What the delivery ended with.
struct Ending {
    interrupted: Option<String>,
    delivered: Value,
}

/// Waits for the runner's report, forwarding an interrupt, printing progress.
fn wait_for_runner(sink: &mut Sink, request_wall: f64) -> Result<Ending> {
    let Sink::Runner {
        child,
        stdin,
        events,
        finished,
        ..
    } = sink
    else {
        return Ok(Ending {
            interrupted: None,
            delivered: Value::Null,
        });
    };
    if *finished {
        return Ok(Ending {
            interrupted: None,
            delivered: Value::Null,
        });
    }
    *finished = true;
    let mut stop_sent = false;
    loop {
        if INTERRUPTED.load(Ordering::SeqCst) && !stop_sent {
            stop_sent = true;
            let _ = writeln!(stdin, "{}", json!({"op": "stop"})).and_then(|_| stdin.flush());
        }
        match events.recv_timeout(Duration::from_millis(20)) {
            Ok(e) => match e.kind.as_str() {
                "call" if e.fields["window"] == 0 => {
                    let wall = e.fields["wall"].as_f64().unwrap_or(0.0);
                    println!(
                        "play: first motion window sent {:.0} ms after the request",
                        (wall - request_wall) * 1000.0
                    );
                }
                "done" => {
                    let _ = child.wait();
                    return Ok(Ending {
                        interrupted: e.fields["interrupted"].as_str().map(str::to_string),
                        delivered: e.fields["delivered"].clone(),
                    });
                }
                "lost" | "error" => {
                    let _ = child.wait();
                    bail!(
                        "delivery failed: {}{}; delivered so far: {}",
                        e.fields["message"].as_str().unwrap_or("?"),
                        if e.kind == "error" {
                            " (the robot was stopped and brought back first)"
                        } else {
                            ""
                        },
                        e.fields["delivered"]
                    );
                }
                _ => {}
            },
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => {
                let status = child.wait()?;
                bail!("the qi runner ended ({status}) without reporting the delivery");
            }
        }
    }
}

fn install_interrupt_handler() {
    // A second handler cannot be installed in one process (tests call `play` once); ignore.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
}

fn describe(delivered: &Value) -> String {
    format!(
        "{} window(s), {:.2} s of motion, speech {}",
        delivered["windows"],
        delivered["motion_seconds"].as_f64().unwrap_or(0.0),
        if delivered["speech_started"] == true {
            "started"
        } else {
            "not started"
        }
    )
}

/// Runs `rgvlmd play`.
pub fn run_play(args: PlayArgs) -> Result<()> {
    let request = Instant::now();
    let request_wall = wall_now();
    if !args.dry_run && !args.robot.starts_with("tcp://") && !args.robot.starts_with("tcps://") {
        bail!(
            "robot address must look like tcp://HOST:9559, found {:?}",
            args.robot
        );
    }
    if !args.speech_offset.is_finite() || args.speech_offset.abs() > 5.0 {
        bail!(
            "--speech-offset must be within [-5, 5] seconds, found {}",
            args.speech_offset
        );
    }
    install_interrupt_handler();
    match &args.file {
        Some(file) => play_file(&args, file, request_wall),
        None => play_utterance(&args, request, request_wall),
    }
}

fn open_sink(args: &PlayArgs) -> Result<Sink> {
    if args.dry_run {
        Ok(Sink::DryRun {
            begun: None,
            speech: None,
        })
    } else {
        Sink::runner(&args.robot)
    }
}

/// Plays an export file as it is: checked against NAO's limits first.
fn play_file(args: &PlayArgs, file: &Path, request_wall: f64) -> Result<()> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let (trajectory, format) = parse_export(&text, &file.display().to_string())?;
    let nao = Nao::embedded()?;
    ensure_safe_for(&nao, &trajectory, format)?;
    let mut sink = open_sink(args)?;
    println!(
        "play: {} keys over {:.2} s ({format:?}) -> {}",
        trajectory.times().len(),
        trajectory.duration(),
        args.robot
    );
    let call: Value = serde_json::from_str(&text)?;
    let finish = args.finish.unwrap_or(Finish::Hold);
    sink.send(&json!({
        "op": "begin",
        "robot": args.robot,
        "names": UPPER_BODY,
        "start": Value::Null,
        "velocity": safe_speeds(&nao, RetargetConfig::default().speed_fraction),
        "finish": finish.name(),
    }))?;
    let mut window = json!({"op": "window", "index": 0, "at": 0.0});
    if format == ExportFormat::Bezier {
        window["kind"] = json!("angleInterpolationBezier");
        window["names"] = call["names"].clone();
        window["times"] = call["times"].clone();
        window["keys"] = call["keys"].clone();
    } else {
        window["kind"] = json!("angleInterpolation");
        window["names"] = call["names"].clone();
        window["angleLists"] = call["angleLists"].clone();
        window["timeLists"] = call["timeLists"].clone();
    }
    sink.send(&window)?;
    sink.send(&json!({"op": "end"}))?;
    let ending = wait_for_runner(&mut sink, request_wall)?;
    report_ending(&ending)
}

fn report_ending(ending: &Ending) -> Result<()> {
    if ending.delivered.is_null() {
        return Ok(());
    }
    match &ending.interrupted {
        Some(why) => bail!(Interrupted(format!(
            "{why}; stopped the robot after {}",
            describe(&ending.delivered)
        ))),
        None => println!("play: delivered {}", describe(&ending.delivered)),
    }
    Ok(())
}

/// Generates an utterance and delivers it window by window.
fn play_utterance(args: &PlayArgs, request: Instant, request_wall: f64) -> Result<()> {
    // The runner starts (Python, qi, the connection) while the models load.
    let mut sink = open_sink(args)?;
    match deliver_utterance(args, &mut sink, request, request_wall) {
        Ok(ending) => report_ending(&ending),
        Err(e) => {
            let interrupted = e.is::<Interrupted>();
            let _ = sink.send(&json!({"op": "stop"}));
            match wait_for_runner(&mut sink, request_wall) {
                Ok(ending) if interrupted && !ending.delivered.is_null() => report_ending(&ending),
                Ok(ending) if !ending.delivered.is_null() => Err(e.context(format!(
                    "stopped the robot after {}",
                    describe(&ending.delivered)
                ))),
                Ok(_) => Err(e),
                Err(reason) => Err(e.context(format!("{reason:#}"))),
            }
        }
    }
}

fn deliver_utterance(
    args: &PlayArgs,
    sink: &mut Sink,
    request: Instant,
    request_wall: f64,
) -> Result<Ending> {
    let mut session: Session = crate::demo::learner_session(&args.learner)?;
    let nao = session.nao().clone();
    let speed_fraction = session.config().retarget.speed_fraction;
    let start = session.start_posture()?;
    let finish = args.finish.unwrap_or(Finish::Previous);
    // The robot gets ready (stiffness, start posture) while the speech is synthesised.
    sink.send(&json!({
        "op": "begin",
        "robot": args.robot,
        "names": UPPER_BODY,
        "start": start,
        "velocity": safe_speeds(&nao, speed_fraction),
        "finish": finish.name(),
    }))?;
    let (plan, utterance) = session.prepare()?;
    let prepared = request.elapsed();
    let save = args.save.clone();
    if let Some(dir) = &save {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let plan_json = serde_json::to_string_pretty(&plan)?;
        engine::io::write_atomic(&dir.join("plan.json"), plan_json.as_bytes())
            .with_context(|| format!("cannot write {}", dir.join("plan.json").display()))?;
    }
    let (speech_at, motion_at) = if args.speech_offset >= 0.0 {
        (0.0, args.speech_offset)
    } else {
        (-args.speech_offset, 0.0)
    };
    // The synthesised speech: kept in the save folder, or, when the robot plays it, in a
    // temporary file kept to the end.
    let mut _temporary_wav = None;
    let wav = match (&save, args.voice) {
        (Some(dir), _) => Some(dir.join("speech.wav")),
        (None, Voice::Project) => {
            let file = tempfile::Builder::new()
                .prefix("rgvlmd-speech")
                .suffix(".wav")
                .tempfile()?;
            let path = file.path().to_path_buf();
            _temporary_wav = Some(file);
            Some(path)
        }
        (None, Voice::Robot) => None,
    };
    if let Some(local) = &wav {
        engine::speech::write_wav(local, &utterance.audio)?;
    }
    let speech = match args.voice {
        Voice::Robot => {
            json!({"op": "speech", "at": speech_at, "service": "ALTextToSpeech", "text": plan.speech})
        }
        Voice::Project => {
            let local = wav
                .as_ref()
                .context("the project voice has no synthesised WAV")?;
            let path = match &args.robot_wav {
                Some(p) => p.clone(),
                None => std::fs::canonicalize(local)?.display().to_string(),
            };
            json!({"op": "speech", "at": speech_at, "service": "ALAudioPlayer", "path": path})
        }
    };
    sink.send(&speech)?;
    println!(
        "play: {} ({:.2} s of speech, {}); plan ready after {:.0} ms",
        plan.act.name(),
        utterance.audio.duration(),
        match args.voice {
            Voice::Robot => "robot voice",
            Voice::Project => "project voice",
        },
        prepared.as_secs_f64() * 1000.0
    );
    let mut sent: Vec<Value> = Vec::new();
    let mut send_error = None;
    let outcome = session.run_streaming(start, &mut |window| {
        let message = match window_message(window, motion_at, speed_fraction) {
            Ok(m) => m,
            Err(e) => {
                send_error = Some(e);
                return ControlFlow::Break(());
            }
        };
        if let Err(e) = sink.send(&message) {
            send_error = Some(e);
            return ControlFlow::Break(());
        }
        if window.index == 0 {
            println!(
                "play: first window ({} frames) generated {:.0} ms after the request",
                window.angles.len(),
                (prepared + window.ready_after).as_secs_f64() * 1000.0
            );
        }
        sent.push(message);
        ControlFlow::Continue(())
    })?;
    if let Some(e) = send_error {
        return Err(e);
    }
    let generated = request.elapsed();
    match &outcome {
        Some(_) => {
            println!(
                "play: all {} windows generated {:.0} ms after the request",
                sent.len(),
                generated.as_secs_f64() * 1000.0
            );
            sink.send(&json!({"op": "end"}))?;
        }
        None => bail!(Interrupted("interrupted".into())),
    }
    if let (Some(dir), Some(outcome)) = (&save, &outcome) {
        let windows = serde_json::to_string(&sent)?;
        engine::io::write_atomic(&dir.join("windows.json"), windows.as_bytes())
            .with_context(|| format!("cannot write {}", dir.join("windows.json").display()))?;
        engine::robot::export_file(
            &nao,
            &outcome.retargeted.trajectory,
            ExportFormat::Naoqi,
            &dir.join("nao.json"),
        )?;
    }
    wait_for_runner(sink, request_wall)
}
