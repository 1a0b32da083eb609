//! `rgvlmd play`: delivers an utterance, a tutoring session or a lesson to NAO, speech and
//! gesture together, through the `qi` Python SDK (in a virtual environment made on first
//! use), or plays an export file as it is.
//!
//! The delivery itself (each window sent the moment it is final, listening while
//! delivering, the saved files) is `engine::delivery`'s; this command parses the flags, picks
//! the robot (`crate::qi_runner::QiRobot`: the runner, or `--dry-run`'s printed calls) and
//! prints each note of the delivery.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use engine::delivery::{
    Begin, BezierCall, DeliverySettings, Finish, Listener, Listening, Message, MotionCall,
    MotionWindow, Note, Robot, Sink as _, TurnDelivery, Voice, WindowIndex, WindowStart,
    deliver_lesson, deliver_session, deliver_utterance, read_rules, safe_speeds, wall_now,
};
use engine::executive::Executive;
use engine::pipeline::Session;
use engine::robot::{
    AngleInterpolation, ExportFormat, Nao, RetargetConfig, ensure_safe_for, parse_export,
};

use super::learner::learner_session;
use super::shared::LearnerArgs;
use crate::qi_runner::{QiRobot, install_interrupt_handler};

/// `--finish`'s value: one of the names of [`Finish`].
fn parse_finish(name: &str) -> Result<Finish, String> {
    Finish::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Finish::ALL.iter().map(|f| f.name()).collect();
        format!("expected one of {}", names.join(", "))
    })
}

/// `--voice`'s value: one of the names of [`Voice`].
fn parse_voice(name: &str) -> Result<Voice, String> {
    Voice::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Voice::ALL.iter().map(|v| v.name()).collect();
        format!("expected one of {}", names.join(", "))
    })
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
    /// Who speaks: the robot's TTS, the project's WAV or the --speech recording through
    /// ALAudioPlayer (default: recorded with --speech, else robot).
    #[arg(long, value_parser = parse_voice)]
    pub voice: Option<Voice>,
    /// Where the robot finds the WAV for `--voice project` or `recorded` (copy it there
    /// first, e.g. with scp); default: the local path, right for a robot on this machine or a
    /// shared folder.
    #[arg(long)]
    pub robot_wav: Option<String>,
    /// Seconds from the speech call to the first motion call: the robot's speech start-up
    /// (negative: the motion starts first).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub speech_offset: f64,
    /// What the robot does afterwards: previous (back to the posture it had, then its
    /// stiffness), rest (`ALMotion.rest()`) or hold (the last posture, stiffness on); default:
    /// previous for an utterance, hold for a file.
    #[arg(long, value_parser = parse_finish)]
    pub finish: Option<Finish>,
    /// Print the calls and their times instead of connecting to a robot.
    #[arg(long)]
    pub dry_run: bool,
    /// Write the export bundle of the delivery (plan.json, speech.wav, gesture.bvh, the whole
    /// delivered trajectory as nao.json, nao_bezier.json and nao.py, choregraphe/) and
    /// windows.json (each call as sent) into this folder (with --lesson: one folder per
    /// turn, turn_01, ...).
    #[arg(long)]
    pub save: Option<PathBuf>,
    /// Deliver every turn of a lesson file in order (`rgvlmd lesson check` describes it); a
    /// turn with a recording is spoken by it, the others by --voice.
    #[arg(long, conflicts_with_all = ["file", "text", "text_file", "plan", "speech"])]
    pub lesson: Option<PathBuf>,
    /// Take events while delivering (`stdin`, or a Unix socket path created here): JSON lines
    /// `{"kind": "learner", "text": ...}`, `{"kind": "affect", "valence": v, "arousal": a}`
    /// or `{"kind": "command", "command": "stop" | "continue" | "replan"}`; the executive's
    /// rules decide what each does (see assets/config/executive.toml).
    #[arg(long, conflicts_with = "file")]
    pub listen: Option<String>,
    /// Stay with the learner: the robot is readied once and the executive goes on listening
    /// between turns, answering each learner line that --listen brings (by its rules, as
    /// during a turn) from the posture the robot is in, until a stop or the end of the
    /// input. Without --text the robot waits, ready, for the learner's first line.
    #[arg(long, requires = "listen", conflicts_with_all = ["lesson", "plan", "speech"])]
    pub tutor: bool,
    /// The executive's rules (TOML; default: the shipped assets/config/executive.toml).
    #[arg(long, requires = "listen")]
    pub executive: Option<PathBuf>,
    /// Also write a rerun recording of the delivery: the (last) turn's run and, with
    /// --listen, every event with its decision, reason and timing.
    #[arg(long)]
    pub rerun: Option<PathBuf>,
}

/// Runs `rgvlmd play`.
pub fn run(args: PlayArgs) -> Result<()> {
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
    let recorded = args.learner.recording.speech.is_some();
    match (voice(&args), recorded) {
        (Voice::Recorded, false) => {
            bail!("--voice recorded needs the recording (--speech FILE.wav)")
        }
        (Voice::Robot | Voice::Project, true) => bail!(
            "--speech gives a recording, which only --voice recorded plays (the gesture is made for it)"
        ),
        _ => {}
    }
    install_interrupt_handler();
    let mut listening = match &args.listen {
        Some(source) => Some(Listening {
            listener: Listener::open(source)?,
            executive: Executive::new(read_rules(args.executive.as_deref())?),
            log: Vec::new(),
        }),
        None => None,
    };
    let mut robot = QiRobot::new(&args.robot, args.dry_run, Box::new(|l| println!("{l}")));
    robot.request_wall = Some(request_wall);
    let settings = DeliverySettings {
        robot: args.robot.clone(),
        speech_offset: args.speech_offset,
        robot_wav: args.robot_wav.clone(),
        finish: args.finish,
    };
    let turn = TurnDelivery {
        voice: voice(&args),
        recorded: args.learner.recording.speech.clone(),
        save: args.save.clone(),
    };
    let mut last = None;
    let note = &mut print_note;
    let result = match (&args.file, &args.lesson, listening.as_mut()) {
        (Some(file), _, _) => play_file(&args, &mut robot, file),
        (None, Some(path), listening) => {
            let lesson = engine::pipeline::lesson::read_lesson(path)?;
            let session = last.insert(super::lesson::lesson_session(&lesson, &args.learner.knobs)?);
            robot.request_wall = None;
            let voices = (args.voice, args.save.as_deref());
            let lesson = (&lesson, path.as_path(), session);
            deliver_lesson(&mut robot, &settings, lesson, voices, listening, note)
        }
        (None, None, Some(listening)) if args.tutor => {
            let session = last.insert(learner_session(&args.learner)?);
            let first_line = args.learner.text.is_some() || args.learner.text_file.is_some();
            let turn = TurnDelivery {
                recorded: None,
                ..turn
            };
            deliver_session(
                &mut robot,
                &settings,
                (session, &turn),
                listening,
                (first_line, note),
            )
        }
        (None, None, listening) => {
            let session = last.insert(learner_session(&args.learner)?);
            deliver_utterance(
                &mut robot,
                &settings,
                (session, &turn),
                listening,
                (request, note),
            )
        }
    };
    if let Some(l) = listening.as_mut() {
        keep_the_log(l, args.save.as_deref())?;
    }
    if let Some(path) = &args.rerun {
        let outcome = last.as_ref().and_then(Session::outcome);
        let nao = Nao::embedded()?;
        let log = listening.as_ref().map_or(&[][..], |l| &l.log[..]);
        crate::rerun_log::log_delivery(outcome.as_ref(), &nao, log, path)?;
    }
    result
}

/// Reports the lines that came after the delivery, writes the executive's log into the save
/// folder (`executive.jsonl`) and says how many events it holds.
fn keep_the_log(l: &mut Listening, save: Option<&Path>) -> Result<()> {
    l.listener
        .after_the_turn(&mut l.log, &mut |h| print_note(Note::Heard(h)));
    if let Some(dir) = save {
        let lines: String = l.log.iter().map(|e| format!("{e}\n")).collect();
        let path = dir.join("executive.jsonl");
        std::fs::create_dir_all(dir)?;
        engine::io::write_atomic(&path, lines.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    println!("play: the executive logged {} event(s)", l.log.len());
    Ok(())
}

/// The voice of the arguments: `--voice`, else recorded with `--speech` and robot without.
fn voice(args: &PlayArgs) -> Voice {
    args.voice
        .unwrap_or(if args.learner.recording.speech.is_some() {
            Voice::Recorded
        } else {
            Voice::Robot
        })
}

/// A delivery's note as `play` prints it: the executive's refusals on standard error, every
/// other line on standard output.
fn print_note(note: Note) {
    match (note.describe(), note.is_refusal()) {
        (Some(line), false) => println!("{line}"),
        (Some(line), true) => eprintln!("{line}"),
        (None, _) => {}
    }
}

/// Plays an export file as it is: checked against NAO's limits first.
fn play_file(args: &PlayArgs, robot: &mut QiRobot, file: &Path) -> Result<()> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let (trajectory, format) = parse_export(&text, &file.display().to_string())?;
    let nao = Nao::embedded()?;
    ensure_safe_for(&nao, &trajectory, format)?;
    let mut sink = robot.open()?;
    println!(
        "play: {} keys over {:.2} s ({format:?}) -> {}",
        trajectory.times().len(),
        trajectory.duration(),
        args.robot
    );
    // The call goes out as the file has it (its own joint order, its Bezier handles), once
    // its trajectory has passed the check above.
    let call = if format == ExportFormat::Bezier {
        MotionCall::Bezier(serde_json::from_str::<BezierCall>(&text)?)
    } else {
        MotionCall::Angles(serde_json::from_str::<AngleInterpolation>(&text)?)
    };
    sink.send(&Message::Begin(Begin {
        robot: args.robot.clone(),
        start: None,
        velocity: safe_speeds(&nao, RetargetConfig::default().speed_fraction),
        finish: args.finish.unwrap_or(Finish::Hold),
    }))?;
    sink.send(&Message::Window(MotionWindow {
        index: WindowIndex::Streamed(0),
        start: WindowStart::At(0.0),
        first_frame: None,
        named: true,
        call,
    }))?;
    sink.send(&Message::End)?;
    // Closing waits for the runner's report; its latency counts from the request.
    robot.close(sink, Ok(()))
}
