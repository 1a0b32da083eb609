//! `rgvlmd play`: delivers an utterance to NAO, speech and gesture together, through the `qi`
//! Python SDK (in a virtual environment this command creates on first use).
//!
//! The motion is generated window by window and each window is sent the moment it is final,
//! so the robot starts before the utterance is generated. This module decides every call and
//! its time; `assets/nao/play_runner.py` (driven by `crate::qi_runner`) only makes the calls
//! (see its docstring for the protocol), and `--dry-run` prints them instead.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use engine::delivery::{
    Begin, BezierCall, DeliveryError, Finish, Heard, Listener, LiveTurn, Message, MotionCall,
    MotionWindow, Sink as DeliverySink, Spoken, StreamTiming, Streamed, TurnEnd, Until,
    WindowIndex, WindowStart, keys_of, read_rules, safe_speeds, stream, wall_now, watch,
};
use engine::executive::Executive;
use engine::pipeline::Session;
use engine::pipeline::bundle::{BundleParts, write_bundle};
use engine::reasoning::Plan;
use engine::robot::{
    AngleInterpolation, ExportFormat, Nao, RetargetConfig, ensure_safe_for, parse_export,
};
use serde_json::Value;

use super::learner::learner_session;
use super::shared::LearnerArgs;
use crate::qi_runner::{
    Ending, QiSink, install_interrupt_handler, is_interrupted, wait_for_runner,
};

/// Which voice speaks the utterance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Voice {
    /// The robot's own TTS: `ALTextToSpeech.say` with the plan's text.
    Robot,
    /// The project's synthesised WAV through `ALAudioPlayer` (word timings match the gesture).
    Project,
    /// The recording given with `--speech`, as recorded, through `ALAudioPlayer`.
    Recorded,
}

/// `--finish`'s value: one of the names of [`Finish`].
fn parse_finish(name: &str) -> Result<Finish, String> {
    Finish::from_name(name).ok_or_else(|| {
        let names: Vec<&str> = Finish::ALL.iter().map(|f| f.name()).collect();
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
    #[arg(long, value_enum)]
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

/// The executive's part of a delivery: the events, the rules, the log.
struct Listening {
    listener: Listener,
    executive: Executive,
    log: Vec<Value>,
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
    let mut last = None;
    let result = match (&args.file, &args.lesson, listening.as_mut()) {
        (Some(file), _, _) => play_file(&args, file, request_wall),
        (None, Some(lesson), listening) => play_lesson(&args, lesson, listening),
        (None, None, Some(listening)) if args.tutor => {
            let session = last.insert(learner_session(&args.learner)?);
            play_session(&args, session, listening, request_wall)
        }
        (None, None, listening) => {
            let session = last.insert(learner_session(&args.learner)?);
            let turn = Delivery {
                voice: voice(&args),
                recorded: args.learner.recording.speech.clone(),
                save: args.save.clone(),
            };
            play_utterance(&args, session, &turn, listening, (request, request_wall))
        }
    };
    if let Some(l) = listening.as_mut() {
        l.listener.after_the_turn(&mut l.log, &mut print_heard);
        if let Some(dir) = &args.save {
            let lines: String = l.log.iter().map(|e| format!("{e}\n")).collect();
            std::fs::create_dir_all(dir)?;
            engine::io::write_atomic(&dir.join("executive.jsonl"), lines.as_bytes()).with_context(
                || format!("cannot write {}", dir.join("executive.jsonl").display()),
            )?;
        }
        println!("play: the executive logged {} event(s)", l.log.len());
    }
    if let Some(path) = &args.rerun {
        let outcome = last.as_ref().and_then(Session::outcome);
        let nao = Nao::embedded()?;
        let log = listening.as_ref().map_or(&[][..], |l| &l.log[..]);
        crate::rerun_log::log_delivery(outcome.as_ref(), &nao, log, path)?;
    }

    result
}

/// How one utterance is spoken and kept.
struct Delivery {
    /// Who speaks.
    voice: Voice,
    /// The recording the recorded voice plays.
    recorded: Option<PathBuf>,
    /// The folder the delivery is saved in.
    save: Option<PathBuf>,
}

/// Delivers every turn of a lesson, one after the other, each from a fresh start of the
/// runner; an interrupted or failed turn ends the lesson.
fn play_lesson(args: &PlayArgs, path: &Path, mut listening: Option<&mut Listening>) -> Result<()> {
    let lesson = engine::pipeline::lesson::read_lesson(path)?;
    let mut session = super::lesson::lesson_session(&lesson, &args.learner.knobs)?;
    let count = lesson.turns.len();
    for (i, turn) in lesson.turns.iter().enumerate() {
        println!("play: turn {} of {count}: {}", i + 1, turn.summary());
        let context = || format!("{}: turn {} (line {})", path.display(), i + 1, turn.line);
        turn.apply(&mut session).with_context(context)?;
        let delivery = Delivery {
            voice: match (&turn.recording, args.voice) {
                (Some(_), _) => Voice::Recorded,
                (None, Some(Voice::Recorded)) => bail!(
                    "{}: --voice recorded, but turn {} has no recording (speech = ...)",
                    path.display(),
                    i + 1
                ),
                (None, v) => v.unwrap_or(Voice::Robot),
            },
            recorded: turn.recording.as_ref().map(|r| r.path.clone()),
            save: args.save.as_deref().map(|d| super::lesson::turn_dir(d, i)),
        };
        play_utterance(
            args,
            &mut session,
            &delivery,
            listening.as_deref_mut(),
            (Instant::now(), wall_now()),
        )
        .with_context(context)?;
        session.commit_turn();
    }
    println!("play: delivered all {count} turns of {}", path.display());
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

/// Where this run's calls go: printed for `--dry-run`, else to the runner.
fn open_sink(args: &PlayArgs) -> Result<QiSink> {
    if args.dry_run {
        Ok(QiSink::dry_run())
    } else {
        QiSink::runner(&args.robot)
    }
}

/// The first message of a delivery: the robot, the start posture (none for a file), the
/// speeds for the start and finish moves, and what to do afterwards.
fn begin_message(
    robot: &str,
    start: Option<[f64; 14]>,
    velocity: Vec<f64>,
    finish: Finish,
) -> Message {
    Message::Begin(Begin {
        robot: robot.to_string(),
        start,
        velocity,
        finish,
    })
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
    // The call goes out as the file has it (its own joint order, its Bezier handles), once
    // its trajectory has passed the check above.
    let call = if format == ExportFormat::Bezier {
        MotionCall::Bezier(serde_json::from_str::<BezierCall>(&text)?)
    } else {
        MotionCall::Angles(serde_json::from_str::<AngleInterpolation>(&text)?)
    };
    let finish = args.finish.unwrap_or(Finish::Hold);
    sink.send(&begin_message(
        &args.robot,
        None,
        safe_speeds(&nao, RetargetConfig::default().speed_fraction),
        finish,
    ))?;
    sink.send(&Message::Window(MotionWindow {
        index: WindowIndex::Streamed(0),
        start: WindowStart::At(0.0),
        first_frame: None,
        named: true,
        call,
    }))?;
    sink.send(&Message::End)?;
    let ending = wait_for_runner(&mut sink, request_wall)?;
    report_ending(&ending)
}

/// Prints what was delivered, or fails with [`DeliveryError::Interrupted`] when the runner
/// was stopped.
fn report_ending(ending: &Ending) -> Result<()> {
    if ending.delivered.is_null() {
        return Ok(());
    }
    match &ending.interrupted {
        Some(why) => bail!(DeliveryError::Interrupted(format!(
            "{why}; stopped the robot after {}",
            describe(&ending.delivered)
        ))),
        None => println!("play: delivered {}", describe(&ending.delivered)),
    }
    Ok(())
}

/// Generates the session's utterance and delivers it window by window.
fn play_utterance(
    args: &PlayArgs,
    session: &mut Session,
    delivery: &Delivery,
    listening: Option<&mut Listening>,
    (request, request_wall): (Instant, f64),
) -> Result<()> {
    with_runner(args, request_wall, |sink| {
        deliver_utterance(
            args,
            session,
            delivery,
            listening,
            sink,
            (request, request_wall),
        )
    })
}

/// `--tutor`: the robot readied once, every learner line answered turn after turn.
fn play_session(
    args: &PlayArgs,
    session: &mut Session,
    listening: &mut Listening,
    request_wall: f64,
) -> Result<()> {
    let delivery = Delivery {
        voice: voice(args),
        recorded: None,
        save: args.save.clone(),
    };
    with_runner(args, request_wall, |sink| {
        deliver_session(args, session, &delivery, listening, sink, request_wall)
    })
}

/// Runs `deliver` against this run's sink; on a failure or an interrupt the robot is stopped
/// safely and what was delivered is reported with the error.
fn with_runner(
    args: &PlayArgs,
    request_wall: f64,
    deliver: impl FnOnce(&mut QiSink) -> Result<Ending>,
) -> Result<()> {
    let mut sink = open_sink(args)?;
    match deliver(&mut sink) {
        Ok(ending) => report_ending(&ending),
        Err(e) => {
            let interrupted = is_interrupted(&e);
            let _ = sink.send(&Message::Stop);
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

/// The whole delivery of a generated utterance: the robot readied while the speech is
/// synthesised, the speech call, each motion window as it is generated, the saved files.
fn deliver_utterance(
    args: &PlayArgs,
    session: &mut Session,
    delivery: &Delivery,
    listening: Option<&mut Listening>,
    sink: &mut QiSink,
    (request, request_wall): (Instant, f64),
) -> Result<Ending> {
    let speed_fraction = session.config().retarget.speed_fraction;
    // The robot gets ready (stiffness, start posture) while the speech is synthesised.
    let start = ready_the_robot(args, session, sink)?;
    let (plan, utterance) = session.prepare()?;
    let prepared = request.elapsed();
    let save = delivery.save.clone();
    if let Some(dir) = &save {
        save_prepared(dir, &plan, &utterance.audio)?;
    }
    let (speech_at, motion_at) = if args.speech_offset >= 0.0 {
        (0.0, args.speech_offset)
    } else {
        (-args.speech_offset, 0.0)
    };
    // The synthesised speech: kept in the save folder, or, when the robot plays it, in a
    // temporary file kept to the end.
    let (wav, temporary_wav) = speech_wav_path(save.as_deref(), delivery.voice)?;
    if let Some(file) = &temporary_wav {
        engine::speech::write_wav(file.path(), &utterance.audio)?;
    }
    sink.send(&speech_message(
        args,
        delivery,
        &plan,
        wav.as_deref(),
        speech_at,
    )?)?;
    println!(
        "play: {} ({:.2} s of speech, {}); plan ready after {:.0} ms",
        plan.act.name(),
        utterance.audio.duration(),
        match delivery.voice {
            Voice::Robot => "robot voice",
            Voice::Project => "project voice",
            Voice::Recorded => "recorded voice",
        },
        prepared.as_secs_f64() * 1000.0
    );
    let timing = StreamTiming {
        motion_at,
        speed_fraction,
    };
    let streamed = stream_turn(session, start, timing, prepared, sink)?;
    let mut sent = streamed.windows;
    let generated = request.elapsed();
    if streamed.outcome.is_none() {
        bail!(DeliveryError::Interrupted("interrupted".into()));
    }
    println!(
        "play: all {} windows generated {:.0} ms after the request",
        sent.len(),
        generated.as_secs_f64() * 1000.0
    );
    if let Some(listening) = listening {
        let turn = LiveTurn {
            session: &mut *session,
            start,
            keys: Vec::new(),
            speech_at,
            words: utterance.words.clone(),
            speech_seconds: utterance.audio.duration(),
            speed_fraction,
        };
        listen_while_delivering(
            args,
            delivery,
            turn,
            sink,
            listening,
            &mut sent,
            Until::TurnEnds,
        )?;
    }
    sink.send(&Message::End)?;
    if let Some(dir) = &save {
        // After a replan the bundle is the replanned turn's; windows.json keeps every call.
        save_delivery(dir, &sent, session)?;
    }
    wait_for_runner(sink, request_wall)
}

/// Sends the delivery's first message: stiffness on, the move to the posture the motion is
/// generated from (returned), the finish; the robot moves while the first turn is prepared.
fn ready_the_robot(args: &PlayArgs, session: &mut Session, sink: &mut QiSink) -> Result<[f64; 14]> {
    let start = session.start_posture()?;
    sink.send(&begin_message(
        &args.robot,
        Some(start),
        safe_speeds(session.nao(), session.config().retarget.speed_fraction),
        args.finish.unwrap_or(Finish::Previous),
    ))?;
    Ok(start)
}

/// A tutoring session: the robot readied, the first turn spoken when the learner's line was
/// given, then the executive listening turn after turn until the session is over.
fn deliver_session(
    args: &PlayArgs,
    session: &mut Session,
    delivery: &Delivery,
    listening: &mut Listening,
    sink: &mut QiSink,
    request_wall: f64,
) -> Result<Ending> {
    let speed_fraction = session.config().retarget.speed_fraction;
    let start = ready_the_robot(args, session, sink)?;
    let mut sent = Vec::new();
    // The first turn's WAV stays until the session is over: the robot may load it late.
    let mut temporary = Vec::new();
    let mut turn = LiveTurn {
        session: &mut *session,
        start,
        keys: Vec::new(),
        speech_at: 0.0,
        words: Vec::new(),
        speech_seconds: 0.0,
        speed_fraction,
    };
    if args.learner.text.is_some() || args.learner.text_file.is_some() {
        let (_, first, words, seconds) =
            replan_turn(args, delivery, turn.session, sink, start, &mut temporary)?;
        sent = first;
        turn.words = words;
        turn.speech_seconds = seconds;
    } else {
        println!("play: the robot is ready; waiting for the learner's first line");
    }
    listen_while_delivering(
        args,
        delivery,
        turn,
        sink,
        listening,
        &mut sent,
        Until::SessionEnds,
    )?;
    sink.send(&Message::End)?;
    if let Some(dir) = &delivery.save
        && !sent.is_empty()
    {
        save_delivery(dir, &sent, session)?;
    }
    wait_for_runner(sink, request_wall)
}

/// Hands the turn on the robot to the executive until it is over: every event decided and
/// acted on; `sent` gains the calls of a replanned turn.
fn listen_while_delivering(
    args: &PlayArgs,
    delivery: &Delivery,
    mut turn: LiveTurn<'_>,
    sink: &mut QiSink,
    listening: &mut Listening,
    sent: &mut Vec<MotionWindow>,
    until: Until,
) -> Result<()> {
    turn.keys = keys_of(sent);
    let mut temporary = Vec::new();
    let mut replan = |session: &mut Session, sink: &mut dyn DeliverySink, from| {
        replan_turn(args, delivery, session, sink, from, &mut temporary)
            .map(|(keys, more, words, seconds)| {
                sent.extend(more);
                (keys, words, seconds)
            })
            .map_err(|e| DeliveryError::Replan(e.into()))
    };
    let listened = (
        &mut listening.listener,
        &mut listening.executive,
        &mut listening.log,
    );
    let watched = watch(
        &mut turn,
        sink,
        listened,
        (&mut replan, &mut print_heard),
        until,
    )?;
    match (watched, until) {
        (TurnEnd::Ended, Until::TurnEnds) => println!("play: the executive ended the turn"),
        (TurnEnd::Ended, Until::SessionEnds) => println!("play: the executive ended the session"),
        (TurnEnd::Finished, Until::SessionEnds) => {
            println!("play: the input ended; the session is over")
        }
        (TurnEnd::Finished, Until::TurnEnds) => {}
    }
    Ok(())
}

/// What the executive heard, for a person: switches on standard output, refused lines on
/// standard error.
fn print_heard(heard: Heard) {
    match heard {
        Heard::Switch(line) => println!("{line}"),
        Heard::Refused(line) => eprintln!("{line}"),
    }
}

/// A new turn after a rebasing cut (a replan, or a session's next answer): the policy's new
/// decision, its plan and speech (the robot's voice when the recording cannot say the new
/// words), the speech sent to start with the motion, and the motion streamed from `from`;
/// the keys sent (from the rebased start), the messages, the words and the speech's length.
#[allow(clippy::type_complexity)]
fn replan_turn(
    args: &PlayArgs,
    delivery: &Delivery,
    session: &mut Session,
    sink: &mut dyn DeliverySink,
    from: [f64; 14],
    temporary: &mut Vec<tempfile::NamedTempFile>,
) -> Result<(
    Vec<(f64, [f64; 14])>,
    Vec<MotionWindow>,
    Vec<engine::speech::Word>,
    f64,
)> {
    let started = Instant::now();
    let (plan, utterance) = session.prepare()?;
    let voice = match delivery.voice {
        Voice::Recorded => Voice::Robot,
        v => v,
    };
    let wav = match voice {
        Voice::Project => {
            let file = tempfile::Builder::new()
                .prefix("rgvlmd-replan")
                .suffix(".wav")
                .tempfile()?;
            engine::speech::write_wav(file.path(), &utterance.audio)?;
            let path = file.path().to_path_buf();
            temporary.push(file);
            Some(path)
        }
        _ => None,
    };
    let spoken = Delivery {
        voice,
        recorded: None,
        save: None,
    };
    sink.send(&speech_message(args, &spoken, &plan, wav.as_deref(), 0.0)?)?;
    println!(
        "play: replanned to {} ({:.2} s of speech), plan ready {:.0} ms after the cut",
        plan.act.name(),
        utterance.audio.duration(),
        started.elapsed().as_secs_f64() * 1000.0
    );
    let timing = StreamTiming {
        motion_at: 0.0,
        speed_fraction: session.config().retarget.speed_fraction,
    };
    let streamed = stream_turn(session, from, timing, started.elapsed(), sink)?;
    Ok((
        streamed.keys(),
        streamed.windows,
        utterance.words,
        utterance.audio.duration(),
    ))
}

/// Writes the plan and its speech into the save folder (created here) through the export
/// bundle, before any motion exists.
fn save_prepared(dir: &Path, plan: &Plan, audio: &engine::speech::Audio) -> Result<()> {
    let parts = BundleParts {
        plan: Some(plan),
        audio: Some(audio),
        ..BundleParts::default()
    };
    write_bundle(dir, &parts)?;
    Ok(())
}

/// Where the synthesised speech is written: the save folder's `speech.wav`, a temporary file
/// (returned too, so that it lives to the end) when the project voice plays it, or nowhere.
fn speech_wav_path(
    save: Option<&Path>,
    voice: Voice,
) -> Result<(Option<PathBuf>, Option<tempfile::NamedTempFile>)> {
    Ok(match (save, voice) {
        (Some(dir), _) => (Some(dir.join("speech.wav")), None),
        (None, Voice::Project) => {
            let file = tempfile::Builder::new()
                .prefix("rgvlmd-speech")
                .suffix(".wav")
                .tempfile()?;
            (Some(file.path().to_path_buf()), Some(file))
        }
        (None, Voice::Robot | Voice::Recorded) => (None, None),
    })
}

/// The speech message: the robot's TTS saying the plan's text, or ALAudioPlayer playing the
/// WAV at the path the robot sees.
fn speech_message(
    args: &PlayArgs,
    delivery: &Delivery,
    plan: &Plan,
    wav: Option<&Path>,
    speech_at: f64,
) -> Result<Message> {
    let spoken = match delivery.voice {
        Voice::Robot => Spoken::Tts(plan.speech.clone()),
        Voice::Project => {
            let local = wav.context("the project voice has no synthesised WAV")?;
            let path = match &args.robot_wav {
                Some(p) => p.clone(),
                None => std::fs::canonicalize(local)?.display().to_string(),
            };
            Spoken::Audio(path)
        }
        Voice::Recorded => {
            let local = delivery
                .recorded
                .as_deref()
                .context("the recorded voice has no recording")?;
            let path = match &args.robot_wav {
                Some(p) => p.clone(),
                None => std::fs::canonicalize(local)
                    .with_context(|| format!("cannot find {}", local.display()))?
                    .display()
                    .to_string(),
            };
            Spoken::Audio(path)
        }
    };
    Ok(Message::Speech {
        at: speech_at,
        spoken,
    })
}

/// Streams the session's motion from `start` into the sink, reporting when the first window
/// went out (`prepared`: when the plan and speech were ready, from the request).
fn stream_turn(
    session: &mut Session,
    start: [f64; 14],
    timing: StreamTiming,
    prepared: std::time::Duration,
    sink: &mut dyn DeliverySink,
) -> Result<Streamed> {
    Ok(stream(session, start, timing, sink, &mut |piece| {
        if piece.index == 0 {
            println!(
                "play: first window ({} frames) generated {:.0} ms after the request",
                piece.angles.len(),
                (prepared + piece.ready_after).as_secs_f64() * 1000.0
            );
        }
    })?)
}

/// Writes each call as sent (`windows.json`, the runner's messages) and the export bundle of
/// the delivered turn (the plan, speech, gesture, the whole delivered trajectory as every NAO
/// export, the Choregraphe project), as the demo and `lesson render` write it.
fn save_delivery(dir: &Path, sent: &[MotionWindow], session: &Session) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let messages: Vec<Value> = sent
        .iter()
        .map(|w| Message::Window(w.clone()).to_json())
        .collect();
    let windows = serde_json::to_string(&messages)?;
    engine::io::write_atomic(&dir.join("windows.json"), windows.as_bytes())
        .with_context(|| format!("cannot write {}", dir.join("windows.json").display()))?;
    session.write_bundle(dir)?;
    Ok(())
}
