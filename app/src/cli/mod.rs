//! The `rgvlmd` command line: one subcommand per user task, each a thin layer over the engine.
//! Each top-level command has its own file here; this one holds the command tree and the
//! dispatch, `shared` the flags several commands take.

pub mod affect;
pub mod affect_text;
pub mod bvh;
pub mod corpus;
pub mod demo;
pub mod eval;
pub mod eval_voice;
pub mod learner;
pub mod lesson;
pub mod motion;
pub mod motion_seeds;
pub mod play;
pub mod policy;
pub mod reason;
pub mod render;
pub mod retarget;
pub mod shared;
pub mod speak;
pub mod studio;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// RG-VLMD Studio: teaching-act-conditioned co-speech gestures for NAO.
#[derive(Debug, Parser)]
#[command(name = "rgvlmd", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Inspect and convert BVH motion files.
    #[command(subcommand)]
    Bvh(bvh::BvhCommand),
    /// Affect estimation: synthetic MOSEI-layout data, training, evaluation.
    #[command(subcommand)]
    Affect(affect::AffectCommand),
    /// The affect-driven teaching-act policy.
    #[command(subcommand)]
    Policy(policy::PolicyCommand),
    /// Retarget a BVH clip to NAO's upper body within its limits and export it.
    Retarget(retarget::RetargetArgs),
    /// Render a BVH clip and its NAO retargeting side by side, offscreen, to PNG.
    Render(render::RenderArgs),
    /// Open the studio window, optionally with a BVH file.
    Studio(studio::StudioArgs),
    /// The whole chain on the embedded defaults: a learner's sentence to plan, speech,
    /// gesture BVH, NAO exports, a side-by-side picture and a report.
    Demo(Box<demo::DemoArgs>),
    /// Motion statistics of BVH sets and the conditioning ablation report.
    #[command(subcommand)]
    Eval(eval::EvalCommand),
    /// Gesture corpora: the procedural BEAT-layout corpus, HDF5 packing, statistics.
    #[command(subcommand)]
    Corpus(corpus::CorpusCommand),
    /// Teaching plans: the template reasoner or an OpenAI-compatible LLM server.
    #[command(subcommand)]
    Reason(reason::ReasonCommand),
    /// RAPID-Motion: train the gesture diffusion model, sample a BVH gesture, measure a model.
    #[command(subcommand)]
    Motion(motion::MotionCommand),
    /// Speak a text with espeak-ng: a WAV file and its word timings (tsv).
    Speak(speak::SpeakArgs),
    /// Lessons: a teacher's sequence of turns, checked and rendered turn by turn.
    #[command(subcommand)]
    Lesson(lesson::LessonCommand),
    /// Deliver an utterance to NAO through qi: the speech and the gesture together, the motion
    /// streamed window by window as it is generated (or play a NAO export file as it is).
    Play(Box<play::PlayArgs>),
}

/// Runs a parsed command line, printing results to standard output.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Bvh(command) => bvh::run(command),
        Command::Affect(command) => affect::run(command),
        Command::Policy(command) => policy::run(command),
        Command::Retarget(args) => retarget::run(args),
        Command::Render(args) => render::run(args),
        Command::Studio(args) => studio::run(args),
        Command::Demo(args) => demo::run(*args),
        Command::Eval(command) => eval::run(command),
        Command::Corpus(command) => corpus::run(command),
        Command::Reason(command) => reason::run(command),
        Command::Motion(command) => motion::run(command),
        Command::Speak(args) => speak::run(args),
        Command::Lesson(command) => lesson::run(command),
        Command::Play(args) => play::run(*args),
    }
}
