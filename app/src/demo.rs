//! `rgvlmd demo`: the whole chain on the embedded defaults, from a learner's sentence to every
//! file a user looks at: the plan, the speech, the gesture BVH, the NAO exports, a side-by-side
//! picture and a report of each stage's decision and timing.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use engine::pipeline::{Outcome, ReasonerChoice, Session, SessionConfig, Stage};
use engine::policy::{AffectSample, TeachingAct};
use engine::robot::ExportFormat;

use crate::motion_cli::SampleArgs;

/// The sentence the demo answers when none is given.
pub const DEFAULT_LEARNER_TEXT: &str =
    "I think I finally get it, but that last fraction question was really hard.";

/// What the chain answers and how: the learner's words, hand-set stages, the reasoner and
/// the sampling knobs. Shared by `rgvlmd demo` and `rgvlmd play`.
#[derive(Debug, clap::Args)]
pub struct LearnerArgs {
    /// What the learner said (default: a sentence about a hard fraction question).
    #[arg(long, conflicts_with = "text_file")]
    pub text: Option<String>,
    /// A UTF-8 text file holding what the learner said.
    #[arg(long)]
    pub text_file: Option<PathBuf>,
    /// Force the teaching act (praise, hint, explain, checkin, slow_down, challenge, neutral,
    /// unclear) instead of the policy's choice.
    #[arg(long)]
    pub act: Option<String>,
    /// Valence in [-1, 1] instead of the text estimate (needs --arousal).
    #[arg(long, requires = "arousal", allow_hyphen_values = true)]
    pub valence: Option<f64>,
    /// Arousal in [0, 1] instead of the text estimate (needs --valence).
    #[arg(long, requires = "valence")]
    pub arousal: Option<f64>,
    /// A teaching plan (JSON, as `rgvlmd reason plan` or the studio writes it) to speak
    /// instead of the reasoner's; `"source": {"kind": "authored"}` allows long scripts.
    #[arg(long)]
    pub plan: Option<PathBuf>,
    /// The lesson topic.
    #[arg(long, default_value = "fractions")]
    pub topic: String,
    /// Seed of the reasoner's wording.
    #[arg(long, default_value_t = 1)]
    pub reasoner_seed: u64,
    #[command(flatten)]
    pub knobs: SampleArgs,
    #[command(flatten)]
    pub server: crate::speech_cli::ServerArgs,
}

/// Arguments of `rgvlmd demo`.
#[derive(Debug, clap::Args)]
pub struct DemoArgs {
    #[command(flatten)]
    pub learner: LearnerArgs,
    /// Output folder.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Picture size `WIDTHxHEIGHT`.
    #[arg(long, default_value = "960x540")]
    pub size: String,
    /// Also write a rerun recording of every stage to this `.rrd` file.
    #[arg(long)]
    pub rerun: Option<PathBuf>,
    /// Stream the recording to a running rerun viewer (default address) instead.
    #[arg(long)]
    pub rerun_connect: bool,
}

/// Reads a learner's text file, refusing anything that is not UTF-8 with the byte offset.
pub fn read_learner_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    match String::from_utf8(bytes) {
        Ok(text) => Ok(text),
        Err(e) => bail!(
            "{}: not UTF-8 text (invalid byte at offset {}); save the file as UTF-8",
            path.display(),
            e.utf8_error().valid_up_to()
        ),
    }
}

/// The frame where NAO is farthest from its first pose: the gesture's peak, for the picture.
pub fn peak_frame(outcome: &Outcome) -> usize {
    let angles = outcome.retargeted.trajectory.angles();
    let Some(first) = angles.first() else {
        return 0;
    };
    angles
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let d: f64 = a.iter().zip(first).map(|(x, y)| (x - y).abs()).sum();
            (i, d)
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(i, _)| i)
}

/// Builds the session of the learner arguments.
pub fn learner_session(args: &LearnerArgs) -> Result<Session> {
    let reasoner = match crate::speech_cli::llm_config(&args.server)? {
        Some(c) => ReasonerChoice::Llm(c),
        None => ReasonerChoice::Template,
    };
    let config = SessionConfig {
        topic: args.topic.clone(),
        reasoner,
        reasoner_seed: args.reasoner_seed,
        sample: args.knobs.options(),
        ..SessionConfig::default()
    };
    let mut session = Session::embedded(config)?;
    let text = match (&args.text, &args.text_file) {
        (_, Some(path)) => read_learner_file(path)?,
        (Some(t), None) => t.clone(),
        (None, None) => DEFAULT_LEARNER_TEXT.to_string(),
    };
    session.set_learner_text(&text);
    if let (Some(v), Some(a)) = (args.valence, args.arousal) {
        let sample = AffectSample::new(v, a);
        engine::policy::Policy::validate_sample(&sample, 0)
            .map_err(|e| anyhow::anyhow!("--valence/--arousal: {e}"))?;
        session.set_affect(Some(sample));
    }
    if let Some(name) = &args.act {
        let act = TeachingAct::parse(name).with_context(|| {
            format!(
                "--act {name:?}: not a teaching act; expected one of {}",
                TeachingAct::ALL.map(|a| a.name()).join(", ")
            )
        })?;
        session.set_act(Some(act));
    }
    if let Some(path) = &args.plan {
        session
            .set_plan(Some(crate::speech_cli::read_plan(path)?))
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    }
    Ok(session)
}

/// Runs `rgvlmd demo`.
pub fn run_demo(args: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let (width, height) = crate::render::cli::parse_size(&args.size)?;
    let mut session = learner_session(&args.learner)?;
    let setup = started.elapsed();
    let outcome = session.run()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let write_started = Instant::now();
    let out = &args.out;
    let plan_json = serde_json::to_string_pretty(&outcome.plan)?;
    engine::io::write_atomic(&out.join("plan.json"), plan_json.as_bytes())
        .with_context(|| format!("cannot write {}", out.join("plan.json").display()))?;
    engine::speech::write_wav(&out.join("speech.wav"), &outcome.utterance.audio)?;
    engine::motion::write_bvh_file(&outcome.clip, &out.join("gesture.bvh"))?;
    let nao = session.nao();
    let trajectory = &outcome.retargeted.trajectory;
    engine::robot::export_file(nao, trajectory, ExportFormat::Naoqi, &out.join("nao.json"))?;
    engine::robot::export_file(nao, trajectory, ExportFormat::Python, &out.join("nao.py"))?;
    let files = write_started.elapsed();
    let render_started = Instant::now();
    let frame = peak_frame(&outcome);
    let views = crate::render::cli::frame_views(&outcome.clip, nao, &outcome.retargeted, frame);
    let mut renderer = crate::render::Renderer::new()?;
    let image = renderer.render(&views, width, height)?;
    crate::render::cli::save_png(&image, &out.join("side_by_side.png"))?;
    let render = render_started.elapsed();
    let mut rerun_time = None;
    if args.rerun.is_some() || args.rerun_connect {
        let t = Instant::now();
        crate::rerun_log::log_outcome(
            &outcome,
            session.nao(),
            args.rerun.as_deref(),
            args.rerun_connect,
        )?;
        rerun_time = Some(t.elapsed());
    }
    let total = started.elapsed();
    let report = report_text(
        &session,
        &outcome,
        frame,
        &[
            ("set-up (models)", setup),
            ("files", files),
            ("side-by-side picture", render),
        ],
        rerun_time,
        total,
    );
    engine::io::write_atomic(&out.join("report.md"), report.as_bytes())
        .with_context(|| format!("cannot write {}", out.join("report.md").display()))?;
    print!("{report}");
    println!(
        "wrote plan.json speech.wav gesture.bvh nao.json nao.py side_by_side.png report.md{} in {} ({:.2} s)",
        if args.rerun.is_some() {
            " and the .rrd"
        } else {
            ""
        },
        out.display(),
        total.as_secs_f64()
    );
    Ok(())
}

fn ms(d: Duration) -> String {
    format!("{:.0} ms", d.as_secs_f64() * 1000.0)
}

/// The Markdown report: each stage's decision and time.
pub fn report_text(
    session: &Session,
    outcome: &Outcome,
    frame: usize,
    extra: &[(&str, Duration)],
    rerun: Option<Duration>,
    total: Duration,
) -> String {
    let log = session.log();
    let time = |s: Stage| log.time(s).map_or("-".into(), ms);
    let mut r = String::new();
    let _ = writeln!(r, "# RG-VLMD demo\n");
    let text = session.learner_text();
    let shown: String = text.chars().take(300).collect();
    let _ = writeln!(
        r,
        "Learner: \"{}{}\" ({} words)\n",
        shown.replace('\n', " "),
        if shown.len() < text.len() { "..." } else { "" },
        text.split_whitespace().count()
    );
    let _ = writeln!(r, "| stage | decision | time |\n|---|---|---|");
    let a = &outcome.affect;
    let t = &outcome.text_affect;
    let drivers: Vec<String> = {
        let mut w = t.words.clone();
        w.sort_by(|x, y| y.valence.abs().total_cmp(&x.valence.abs()));
        w.iter()
            .take(3)
            .map(|w| format!("{} {:+.1}", w.word, w.valence))
            .collect()
    };
    let _ = writeln!(
        r,
        "| affect | valence {:+.3}, arousal {:.3}, confidence {:.2} ({}) | {} |",
        a.valence,
        a.arousal,
        a.confidence,
        if outcome.affect_overridden {
            "set by hand".to_string()
        } else {
            format!(
                "from the words: {}; {}",
                if drivers.is_empty() {
                    "none known".into()
                } else {
                    drivers.join(", ")
                },
                t.confidence_reason
            )
        },
        time(Stage::Affect)
    );
    let d = &outcome.decision;
    let _ = writeln!(
        r,
        "| policy | **{}**: {}; {} | {} |",
        d.act.name(),
        d.rule,
        d.reason,
        time(Stage::Policy)
    );
    let _ = writeln!(
        r,
        "| reasoning | {} ({:?}) | {} |",
        outcome.plan.tagged_text(),
        outcome.plan.source,
        time(Stage::Reasoning)
    );
    let _ = writeln!(
        r,
        "| speech | {:.2} s, {} words timed | {} |",
        outcome.utterance.audio.duration(),
        outcome.utterance.words.len(),
        time(Stage::Speech)
    );
    let _ = writeln!(
        r,
        "| features | {} frames of audio and text features, act schedule | {} |",
        outcome.conditions.frames,
        time(Stage::Features)
    );
    let o = &session.config().sample;
    let _ = writeln!(
        r,
        "| motion | {} frames ({:.2} s) at {} fps; {} DDIM steps, guidance {} | {} |",
        outcome.clip.frame_count(),
        outcome.clip.duration(),
        outcome.clip.fps(),
        o.steps,
        o.guidance,
        time(Stage::Motion)
    );
    let report = &outcome.retargeted.report;
    let _ = writeln!(
        r,
        "| retarget | {} keys over {:.2} s; safety layer: {} | {} |",
        outcome.retargeted.trajectory.times().len(),
        outcome.retargeted.trajectory.duration(),
        if report.is_clean() {
            "nothing changed".to_string()
        } else {
            format!("{} adjustment(s)", report.events.len())
        },
        time(Stage::Retarget)
    );
    for (name, took) in extra {
        let detail = if name.starts_with("side") {
            format!("frame {frame} (the gesture's peak)")
        } else {
            String::new()
        };
        let _ = writeln!(r, "| {name} | {detail} | {} |", ms(*took));
    }
    if let Some(t) = rerun {
        let _ = writeln!(r, "| rerun recording | | {} |", ms(t));
    }
    let _ = writeln!(r, "| **total** | | **{}** |", ms(total));
    r
}
