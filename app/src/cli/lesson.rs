//! `rgvlmd lesson ...`: a teacher's lesson file (see `engine::pipeline::lesson` for the
//! format): checked, and rendered turn by turn into one export bundle per turn.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Subcommand;
use engine::pipeline::lesson::{Lesson, read_lesson, turn_dir};
use engine::pipeline::{Session, SessionConfig, Stage};

use super::shared::SampleArgs;
use crate::render::frames::parse_size;
use crate::render::media::write_media;

/// `rgvlmd lesson ...` commands.
#[derive(Debug, Subcommand)]
pub enum LessonCommand {
    /// Check a lesson file (every turn's acts, script and recording) without generating.
    Check {
        /// The lesson (TOML).
        lesson: PathBuf,
    },
    /// Generate every turn of a lesson into its own export bundle (DIR/turn_01, ...), with a
    /// side-by-side picture per turn and a summary (DIR/lesson.md).
    Render {
        /// The lesson (TOML).
        lesson: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Also write each turn's preview video (needs ffmpeg; about a second per second of
        /// speech on two cores).
        #[arg(long)]
        video: bool,
        /// Picture size `WIDTHxHEIGHT`.
        #[arg(long, default_value = "960x540")]
        size: String,
        #[command(flatten)]
        knobs: SampleArgs,
    },
}

/// Runs a `rgvlmd lesson` command.
pub fn run(command: LessonCommand) -> Result<()> {
    match command {
        LessonCommand::Check { lesson } => {
            let lesson = read_lesson(&lesson)?;
            println!("{}", turn_list(&lesson));
            Ok(())
        }
        LessonCommand::Render {
            lesson,
            out,
            video,
            size,
            knobs,
        } => {
            let size = parse_size(&size)?;
            render(&lesson, &out, video, size, &knobs)
        }
    }
}

/// The turns, one line each.
fn turn_list(lesson: &Lesson) -> String {
    let mut s = format!("{}: {} turns\n", lesson.title, lesson.turns.len());
    for (i, t) in lesson.turns.iter().enumerate() {
        let voice = match &t.recording {
            Some(r) if r.words.is_some() => format!(" [recorded: {}]", r.path.display()),
            Some(r) => format!(" [recorded, no alignment: {}]", r.path.display()),
            None => String::new(),
        };
        let _ = writeln!(s, "  {:>2}. {}{voice}", i + 1, t.summary());
    }
    s.trim_end().to_string()
}

/// The session a lesson is delivered with: the embedded models, its topic, the knobs.
pub fn lesson_session(lesson: &Lesson, knobs: &SampleArgs) -> Result<Session> {
    let mut config = SessionConfig {
        sample: knobs.options(),
        ..SessionConfig::default()
    };
    if let Some(topic) = &lesson.topic {
        config.topic = topic.clone();
    }
    Ok(Session::embedded(config)?)
}

/// `rgvlmd lesson render`.
fn render(
    path: &Path,
    out: &Path,
    video: bool,
    size: (u32, u32),
    knobs: &SampleArgs,
) -> Result<()> {
    let started = Instant::now();
    let lesson = read_lesson(path)?;
    let mut session = lesson_session(&lesson, knobs)?;
    let mut renderer = crate::render::Renderer::new()?;
    let setup = started.elapsed();
    let mut summary = format!(
        "# {}\n\n{} turns from `{}`.\n\n| turn | learner | act | speech | seconds | generated | files and pictures |\n|---|---|---|---|---|---|---|\n",
        lesson.title,
        lesson.turns.len(),
        path.display()
    );
    let progress = crate::progress::bar(lesson.turns.len(), "turns");
    for (i, turn) in lesson.turns.iter().enumerate() {
        let turn_started = Instant::now();
        let context = || format!("{}: turn {} (line {})", path.display(), i + 1, turn.line);
        turn.apply(&mut session).with_context(context)?;
        let outcome = session.run().with_context(context)?;
        let generated: Duration = Stage::ALL
            .iter()
            .filter_map(|s| session.log().time(*s))
            .sum();
        let dir = turn_dir(out, i);
        let files_started = Instant::now();
        session.write_bundle(&dir).with_context(context)?;
        write_media(
            &mut renderer,
            (&outcome.clip, &outcome.retargeted),
            session.nao(),
            &dir,
            size,
            video,
        )
        .with_context(context)?;
        let files = files_started.elapsed();
        session.commit_turn();
        let _ = writeln!(
            summary,
            "| {} | {} | {} | {} | {:.2} | {:.0} ms | {:.0} ms |",
            i + 1,
            cell(&turn.learner),
            outcome.plan.act.name(),
            cell(&outcome.plan.tagged_text()),
            outcome.utterance.audio.duration(),
            generated.as_secs_f64() * 1000.0,
            files.as_secs_f64() * 1000.0,
        );
        progress.set_position(i as u64 + 1);
        progress.set_message(format!(
            "turn {} in {:.0} ms",
            i + 1,
            turn_started.elapsed().as_secs_f64() * 1000.0
        ));
    }
    progress.finish_and_clear();
    let total = started.elapsed();
    let _ = writeln!(
        summary,
        "\nSet-up (models, renderer) {:.0} ms; the whole lesson {:.2} s.",
        setup.as_secs_f64() * 1000.0,
        total.as_secs_f64()
    );
    engine::io::write_atomic(&out.join("lesson.md"), summary.as_bytes())
        .with_context(|| format!("cannot write {}", out.join("lesson.md").display()))?;
    print!("{summary}");
    println!(
        "wrote {} turn folders and lesson.md in {} ({:.2} s)",
        lesson.turns.len(),
        out.display(),
        total.as_secs_f64()
    );
    Ok(())
}

/// Text for a Markdown table cell.
fn cell(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}
