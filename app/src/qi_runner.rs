//! The qi runner: a Python process (`assets/nao/play_runner.py`, embedded) that makes the
//! NAOqi calls `rgvlmd play` decides, or, for `--dry-run`, standard output printing them.
//! Also the Python environment with `qi`, and the interrupt (Ctrl-C, SIGTERM) that stops a
//! delivery.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, channel};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use engine::delivery::{
    Begin, Cut, DeliveryError, Finish, Message, Robot, Sink as _, Spoken, WindowIndex, WindowStart,
    wall_now,
};
use engine::robot::UPPER_BODY;
use serde_json::Value;

/// The runner script, embedded so the binary needs no files beside it.
const RUNNER: &str = include_str!("../../assets/nao/play_runner.py");

/// The `qi` release whose cp311 wheel is known to work.
const QI_REQUIREMENT: &str = "qi==3.1.5";

/// Set by Ctrl-C (SIGINT) or SIGTERM: stop generating, stop the robot, report.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Whether an error is a delivery stopped by Ctrl-C or SIGTERM (the robot brought to a safe
/// stop first); the binary exits with status 130 for it.
pub fn is_interrupted(error: &anyhow::Error) -> bool {
    matches!(
        error.downcast_ref::<DeliveryError>(),
        Some(DeliveryError::Interrupted(_))
    )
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

/// Refuses an interpreter that `qi` publishes no wheel for (CPython 3.8 to 3.12), naming its
/// version and the way out, before anything is installed.
fn require_qi_python_version(python: &Path) -> Result<()> {
    let out = Command::new(python)
        .args(["-c", "import sys; print('%d.%d' % sys.version_info[:2])"])
        .output()
        .with_context(|| {
            format!(
                "cannot run {} (install python3 and python3-venv)",
                python.display()
            )
        })?;
    let version = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let supported = version
        .split_once('.')
        .and_then(|(major, minor)| Some((major.parse::<u32>().ok()?, minor.parse::<u32>().ok()?)))
        .is_some_and(|v| ((3, 8)..=(3, 12)).contains(&v));
    if !supported {
        bail!(
            "the qi package (NAO's Python SDK, which play uses) has wheels for CPython 3.8 to \
             3.12 only, and {} is Python {version}; install python3.12 and point \
             RGVLMD_QI_PYTHON at an interpreter that can import qi, or remove {} after \
             installing it",
            python.display(),
            cache_dir().join("venv").display()
        );
    }
    Ok(())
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
        require_qi_python_version(Path::new("python3"))?;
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
    require_qi_python_version(&python)?;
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

/// One event line of the runner.
#[derive(Debug, Clone)]
pub struct RunnerEvent {
    /// The event's name (`call`, `done`, `lost`, `error`).
    pub kind: String,
    /// The whole event object.
    pub fields: Value,
}

/// Where the calls go: the qi runner, or standard output for `--dry-run`.
pub enum QiSink {
    /// The runner process, its pipes and the script file it runs.
    Runner {
        /// The Python process.
        child: Child,
        /// Where the protocol messages go.
        stdin: ChildStdin,
        /// The runner's event lines, read on a thread.
        events: Receiver<RunnerEvent>,
        /// Whether the runner has reported and ended.
        finished: bool,
        /// Events taken off the channel before `wait_for_runner` reads them.
        backlog: Vec<RunnerEvent>,
        /// The wall time (s) of the synchronised start, once the runner reported it.
        clock: Option<f64>,
        /// The runner script, kept on disk while the runner runs.
        _script: tempfile::NamedTempFile,
    },
    /// `--dry-run`: the calls printed to standard output.
    DryRun {
        /// The finish the begin message asked for.
        begun: Option<Finish>,
        /// The speech call and when it is made, until it is printed.
        speech: Option<(f64, Spoken)>,
        /// The wall time (s) of the synchronised start: the first window printed.
        clock: Option<f64>,
    },
}

impl QiSink {
    /// Standard output: the calls printed with their times, nothing connected.
    pub fn dry_run() -> QiSink {
        QiSink::DryRun {
            begun: None,
            speech: None,
            clock: None,
        }
    }

    /// The wall time (s) of the synchronised start, once known: the runner's report of it,
    /// or the first window of a dry run; unknown again after a rebasing cut until the next
    /// turn's first window.
    pub fn clock(&mut self) -> Option<f64> {
        match self {
            QiSink::Runner {
                events,
                backlog,
                clock,
                ..
            } => {
                while let Ok(e) = events.try_recv() {
                    if e.kind == "cut" && e.fields["rebase"] == true {
                        // The next turn's clock starts with its first window.
                        *clock = None;
                    }
                    if e.kind == "synchronised" {
                        *clock = e.fields["clock"].as_f64();
                    }
                    backlog.push(e);
                }
                *clock
            }
            QiSink::DryRun { clock, .. } => *clock,
        }
    }

    /// Starts the runner, which connects to `robot` at once.
    pub fn runner(robot: &str) -> Result<QiSink> {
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
                    if send.send(RunnerEvent { kind, fields }).is_err() {
                        break;
                    }
                }
            }
        });
        Ok(QiSink::Runner {
            child,
            stdin,
            events,
            finished: false,
            backlog: Vec::new(),
            clock: None,
            _script: script,
        })
    }

    /// Sends one protocol message: as the JSON line the runner reads, or, for a dry run, as
    /// the calls it stands for, printed.
    fn send_message(&mut self, message: &Message) -> Result<(), DeliveryError> {
        if !matches!(message, Message::Stop) && INTERRUPTED.load(Ordering::SeqCst) {
            return Err(DeliveryError::Interrupted("interrupted".into()));
        }
        match self {
            QiSink::Runner { finished: true, .. } => Err(DeliveryError::Sink(
                "the qi runner has already ended".into(),
            )),
            QiSink::Runner { stdin, .. } => writeln!(stdin, "{}", message.to_json())
                .and_then(|_| stdin.flush())
                .map_err(|e| {
                    DeliveryError::Sink(format!("the qi runner stopped taking calls: {e}"))
                }),
            QiSink::DryRun {
                begun,
                speech,
                clock,
            } => {
                print_calls(message, begun, speech, clock);
                Ok(())
            }
        }
    }
}

impl engine::delivery::Sink for QiSink {
    fn send(&mut self, message: &Message) -> Result<(), DeliveryError> {
        self.send_message(message)
    }

    fn clock(&mut self) -> Option<f64> {
        QiSink::clock(self)
    }
}

/// `--dry-run`'s line for the speech call, once (the call is taken).
fn print_speech(speech: &mut Option<(f64, Spoken)>) {
    match speech.take() {
        Some((at, Spoken::Tts(text))) => println!("  {at:7.3} s ALTextToSpeech.say({text:?})"),
        Some((at, Spoken::Audio(_))) => println!("  {at:7.3} s ALAudioPlayer.play(the loaded WAV)"),
        None => {}
    }
}

/// `--dry-run`'s line for a cut: the motion killed now, when the speech stops, and (when it
/// rebases) the clock taken again at the next window.
fn print_cut(cut: &Cut, clock: &mut Option<f64>) {
    let now = clock.map_or(0.0, |c| wall_now() - c);
    let speech_stop = cut.speech_stop_at.map_or("now".to_string(), |t| {
        format!("at {t:.3} s (its word's end)")
    });
    println!(
        "  {now:7.3} s cut: ALMotion.killTasksUsingResources({} joints); the speech stops {speech_stop}{}",
        UPPER_BODY.len(),
        if cut.rebase {
            "; the times below count from the next window"
        } else {
            ""
        }
    );
    if cut.rebase {
        *clock = None;
    }
}

/// `--dry-run`'s lines for the begin message: the angles and stiffnesses read, stiffness on,
/// the move to the start posture.
fn print_begin(begin: &Begin) {
    let joints = UPPER_BODY.len();
    println!("dry run: calls to {}", begin.robot);
    println!("  before  ALMotion.getAngles({joints} joints, True), getStiffnesses");
    println!("  before  ALMotion.setStiffnesses({joints} joints, 1.0)");
    if begin.start.is_some() {
        println!(
            "  before  ALMotion.angleInterpolation({joints} joints -> the start posture, timed from the angles read)"
        );
    }
}

/// `--dry-run`: the calls a message makes, with their times from the synchronised start.
fn print_calls(
    message: &Message,
    begun: &mut Option<Finish>,
    speech: &mut Option<(f64, Spoken)>,
    clock: &mut Option<f64>,
) {
    match message {
        Message::Cut(cut) => print_cut(cut, clock),
        Message::Begin(begin) => {
            print_begin(begin);
            *begun = Some(begin.finish);
        }
        Message::Speech { at, spoken } => {
            if let Spoken::Audio(path) = spoken {
                println!("  before  ALAudioPlayer.loadFile({path:?})");
            }
            *speech = Some((*at, spoken.clone()));
        }
        Message::Window(window) => {
            let started = *clock.get_or_insert_with(wall_now);
            let at = match window.start {
                WindowStart::At(t) => t,
                WindowStart::Now => wall_now() - started,
            };
            if speech.as_ref().is_some_and(|(t, _)| *t <= at) {
                print_speech(speech);
            }
            let (keys, last) = window.call.extent();
            let index = match &window.index {
                WindowIndex::Streamed(n) => n.to_string(),
                WindowIndex::Reactive(name) => format!("{name:?}"),
            };
            println!(
                "  {at:7.3} s ALMotion.{}({} joints, {keys} keys over {last:.3} s) window {index}",
                window.call.kind(),
                UPPER_BODY.len()
            );
        }
        Message::End => {
            // A speech due after the last window's start (a replanned turn's) still sounds.
            print_speech(speech);
            match begun {
                Some(Finish::Previous) => println!(
                    "  after   ALMotion.angleInterpolation(back to the angles read before, eased), then setStiffnesses(the stiffnesses read before)"
                ),
                Some(Finish::Rest) => println!("  after   ALMotion.rest()"),
                _ => println!("  after   nothing: the last posture is held, stiffness on"),
            }
        }
        Message::Stop => {}
    }
}

/// What the delivery ended with.
pub struct Ending {
    /// Why the runner stopped early, if it did.
    pub interrupted: Option<String>,
    /// The runner's account of what it delivered (null for a dry run).
    pub delivered: Value,
}

/// Waits for the runner's report, forwarding an interrupt, printing progress.
pub fn wait_for_runner(sink: &mut QiSink, request_wall: f64) -> Result<Ending> {
    let QiSink::Runner {
        child,
        stdin,
        events,
        finished,
        backlog,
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
    let mut first_reported = false;
    let mut earlier = std::mem::take(backlog).into_iter();
    loop {
        if INTERRUPTED.load(Ordering::SeqCst) && !stop_sent {
            stop_sent = true;
            let _ = writeln!(stdin, "{}", Message::Stop.to_json()).and_then(|_| stdin.flush());
        }
        let next = match earlier.next() {
            Some(e) => Ok(e),
            None => events.recv_timeout(Duration::from_millis(20)),
        };
        match next {
            Ok(e) => match e.kind.as_str() {
                "call" if e.fields["window"] == 0 && !first_reported => {
                    first_reported = true;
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

/// The robot a front end delivers to: the qi runner at an address (a fresh runner for each
/// delivery), or the dry run; each delivery's ending is said through `report`, one line.
pub struct QiRobot {
    /// The robot's address.
    pub address: String,
    /// Print the calls instead of connecting.
    pub dry_run: bool,
    /// The wall time of the request the next delivery answers (none: when it opens); the
    /// runner's latency report counts from it.
    pub request_wall: Option<f64>,
    /// Where each delivery's ending is said.
    pub report: Box<dyn FnMut(String) + Send>,
    /// The request of the delivery open now.
    opened_at: f64,
}

impl QiRobot {
    /// The robot at `address` (or the dry run), its endings said through `report`.
    pub fn new(address: &str, dry_run: bool, report: Box<dyn FnMut(String) + Send>) -> QiRobot {
        QiRobot {
            address: address.to_string(),
            dry_run,
            request_wall: None,
            report,
            opened_at: 0.0,
        }
    }

    /// Says what was delivered, or fails with [`DeliveryError::Interrupted`] when the runner
    /// was stopped.
    fn report_ending(&mut self, ending: &Ending) -> Result<()> {
        if ending.delivered.is_null() {
            return Ok(());
        }
        match &ending.interrupted {
            Some(why) => bail!(DeliveryError::Interrupted(format!(
                "{why}; stopped the robot after {}",
                describe(&ending.delivered)
            ))),
            None => (self.report)(format!("play: delivered {}", describe(&ending.delivered))),
        }
        Ok(())
    }
}

impl Robot for QiRobot {
    type Sink = QiSink;
    type Error = anyhow::Error;

    fn open(&mut self) -> Result<QiSink> {
        self.opened_at = self.request_wall.take().unwrap_or_else(wall_now);
        if self.dry_run {
            Ok(QiSink::dry_run())
        } else {
            QiSink::runner(&self.address)
        }
    }

    /// On a failure or an interrupt the robot is stopped safely and what was delivered is
    /// reported with the error.
    fn close(&mut self, mut sink: QiSink, delivered: Result<()>) -> Result<()> {
        let e = match delivered {
            Ok(()) => {
                let ending = wait_for_runner(&mut sink, self.opened_at)?;
                return self.report_ending(&ending);
            }
            Err(e) => e,
        };
        let interrupted = is_interrupted(&e);
        let _ = sink.send(&Message::Stop);
        match wait_for_runner(&mut sink, self.opened_at) {
            Ok(ending) if interrupted && !ending.delivered.is_null() => self.report_ending(&ending),
            Ok(ending) if !ending.delivered.is_null() => Err(e.context(format!(
                "stopped the robot after {}",
                describe(&ending.delivered)
            ))),
            Ok(_) => Err(e),
            Err(reason) => Err(e.context(format!("{reason:#}"))),
        }
    }

    fn context(&self, error: anyhow::Error, place: String) -> anyhow::Error {
        error.context(place)
    }
}

/// What the runner delivered, in words.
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

/// Makes Ctrl-C (SIGINT) and SIGTERM stop a delivery safely instead of killing the process.
pub fn install_interrupt_handler() {
    // A second handler cannot be installed in one process (tests call `play` once); ignore.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
}
