//! `rgvlmd demo`: the whole chain on the embedded defaults, from a learner's sentence to every
//! file a user looks at: the plan, the speech, the gesture BVH, the NAO exports, a side-by-side
//! picture and a report of each stage's decision and timing.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use engine::pipeline::{Outcome, Session, Stage};

use super::learner::learner_session;
use super::shared::LearnerArgs;
use crate::render::frames::parse_size;
use crate::render::media::write_media;
use crate::render::video;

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

/// Runs `rgvlmd demo`.
pub fn run(args: DemoArgs) -> Result<()> {
    let started = Instant::now();
    let (width, height) = parse_size(&args.size)?;
    let mut session = learner_session(&args.learner)?;
    let setup = started.elapsed();
    let outcome = session.run()?;
    let write_started = Instant::now();
    let out = &args.out;
    session.write_bundle(out)?;
    let nao = session.nao();
    let files = write_started.elapsed();
    let mut renderer = crate::render::Renderer::new()?;
    let media = write_media(
        &mut renderer,
        (&outcome.clip, &outcome.retargeted),
        nao,
        out,
        (width, height),
        true,
    )?;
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
        media.frame,
        &[
            ("set-up (models)", setup),
            ("files", files),
            ("side-by-side picture", media.picture),
            ("preview video", media.video),
        ],
        rerun_time,
        total,
    );
    engine::io::write_atomic(&out.join("report.md"), report.as_bytes())
        .with_context(|| format!("cannot write {}", out.join("report.md").display()))?;
    print!("{report}");
    if let Some(notice) = outcome.plan.source.fallback_notice() {
        println!("warning: {notice}");
    }
    if !media.preview {
        println!("{}", video::FFMPEG_MISSING);
    }
    println!(
        "wrote plan.json speech.wav gesture.bvh nao.json nao.py choregraphe/ side_by_side.png{} report.md{} in {} ({:.2} s)",
        if media.preview { " preview.mp4" } else { "" },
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
    let _ = writeln!(r, "{}\n", learner_line(session.learner_text()));
    let _ = writeln!(r, "| stage | decision | time |\n|---|---|---|");
    let a = &outcome.affect;
    let _ = writeln!(
        r,
        "| affect | valence {:+.3}, arousal {:.3}, confidence {:.2} ({}) | {} |",
        a.valence,
        a.arousal,
        a.confidence,
        affect_source(outcome),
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
    let voice = match &session.overrides().recording {
        Some(rec) => format!(
            " (recorded: {}, {} Hz, {} channel(s){})",
            rec.path.display(),
            rec.audio.sample_rate,
            rec.channels,
            if rec.words.is_some() {
                ""
            } else {
                "; no alignment, so the gesture follows the audio alone"
            }
        ),
        None => String::new(),
    };
    let _ = writeln!(
        r,
        "| speech | {:.2} s, {} words timed{voice} | {} |",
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
    motion_rows(&mut r, session, outcome, &time);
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

/// The report's line quoting the learner (the first 300 characters) with a word count.
fn learner_line(text: &str) -> String {
    let shown: String = text.chars().take(300).collect();
    format!(
        "Learner: \"{}{}\" ({} words)",
        shown.replace('\n', " "),
        if shown.len() < text.len() { "..." } else { "" },
        text.split_whitespace().count()
    )
}

/// Where the affect came from: set by hand, or the words that drove the text estimate most.
fn affect_source(outcome: &Outcome) -> String {
    if outcome.affect_overridden {
        return "set by hand".to_string();
    }
    let t = &outcome.text_affect;
    let drivers: Vec<String> = {
        let mut w = t.words.clone();
        w.sort_by(|x, y| y.valence.abs().total_cmp(&x.valence.abs()));
        w.iter()
            .take(3)
            .map(|w| format!("{} {:+.1}", w.word, w.valence))
            .collect()
    };
    format!(
        "from the words: {}; {}",
        if drivers.is_empty() {
            "none known".into()
        } else {
            drivers.join(", ")
        },
        t.confidence_reason
    )
}

/// The motion and retarget rows: the clip with its sampling settings, NAO's keys and what
/// the safety layer changed.
fn motion_rows(
    r: &mut String,
    session: &Session,
    outcome: &Outcome,
    time: &dyn Fn(Stage) -> String,
) {
    let o = &session.config().sample;
    let _ = writeln!(
        r,
        "| motion | {} frames ({:.2} s) at {} fps by {}; {} DDIM steps, {} | {} |",
        outcome.clip.frame_count(),
        outcome.clip.duration(),
        outcome.clip.fps(),
        session.model_name(),
        o.steps,
        session.model().meta.guidance_text(o.guidance),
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
}
