//! The `rgvlmd` command line: one subcommand per user task, each a thin layer over the engine.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use engine::motion::{self, Clip, RoleMap};
use engine::robot::{ExportFormat, Nao, RetargetConfig, Retargeter, RobotModel};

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
    Bvh(BvhCommand),
    /// Affect estimation: synthetic MOSEI-layout data, training, evaluation.
    #[command(subcommand)]
    Affect(AffectCommand),
    /// The affect-driven teaching-act policy.
    #[command(subcommand)]
    Policy(PolicyCommand),
    /// Retarget a BVH clip to NAO's upper body within its limits and export it.
    Retarget {
        /// The input BVH file.
        input: PathBuf,
        /// Where to write the export.
        #[arg(long)]
        out: PathBuf,
        /// Export format.
        #[arg(long, value_enum, default_value = "naoqi")]
        format: Format,
        /// A role mapping (TOML) for a skeleton of no known family.
        #[arg(long)]
        mapping: Option<PathBuf>,
        /// Retargeting settings (TOML; defaults in assets/config/retarget.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// A robot URDF to retarget to instead of the embedded NAO.
        #[arg(long)]
        urdf: Option<PathBuf>,
    },
    /// Render a BVH clip and its NAO retargeting side by side, offscreen, to PNG.
    Render {
        /// The input BVH file.
        input: PathBuf,
        /// The frame to draw (0-based).
        #[arg(long, conflicts_with = "frames")]
        frame: Option<usize>,
        /// A frame range `A..B` (end excluded) to write as a PNG sequence into the `--out` folder.
        #[arg(long)]
        frames: Option<String>,
        /// The PNG file (or folder, with --frames).
        #[arg(long)]
        out: PathBuf,
        /// Image size `WIDTHxHEIGHT`.
        #[arg(long, default_value = "1280x720")]
        size: String,
        /// A role mapping (TOML) for a skeleton of no known family.
        #[arg(long)]
        mapping: Option<PathBuf>,
    },
    /// Open the studio window, optionally with a BVH file.
    Studio {
        /// A BVH file to open.
        file: Option<PathBuf>,
        /// A robot URDF to use instead of the embedded NAO.
        #[arg(long)]
        urdf: Option<PathBuf>,
        /// Measure the frame rate for this many seconds (half idle, half while retargeting
        /// runs in the background), print it and close.
        #[arg(long)]
        measure: Option<f64>,
    },
    /// The whole chain on the embedded defaults: a learner's sentence to plan, speech,
    /// gesture BVH, NAO exports, a side-by-side picture and a report.
    Demo(Box<crate::demo::DemoArgs>),
    /// Motion statistics of BVH sets and the conditioning ablation report.
    #[command(subcommand)]
    Eval(crate::eval_cli::EvalCommand),
    /// Gesture corpora: the procedural BEAT-layout corpus, HDF5 packing, statistics.
    #[command(subcommand)]
    Corpus(crate::corpus_cli::CorpusCommand),
    /// Teaching plans: the template reasoner or an OpenAI-compatible LLM server.
    #[command(subcommand)]
    Reason(crate::speech_cli::ReasonCommand),
    /// RAPID-Motion: train the gesture diffusion model, sample a BVH gesture, measure a model.
    #[command(subcommand)]
    Motion(crate::motion_cli::MotionCommand),
    /// Speak a text with espeak-ng: a WAV file and its word timings (tsv).
    Speak {
        /// The text.
        text: String,
        /// The WAV file to write.
        #[arg(long)]
        out: PathBuf,
        /// Where to write `start end word` timings (default: the WAV's name with .tsv).
        #[arg(long)]
        timings: Option<PathBuf>,
        /// espeak-ng voice.
        #[arg(long, default_value = "en-us")]
        voice: String,
    },
    /// Deliver an utterance to NAO through qi: the speech and the gesture together, the motion
    /// streamed window by window as it is generated (or play a NAO export file as it is).
    Play(Box<crate::play::PlayArgs>),
}

/// `rgvlmd affect ...` commands.
#[derive(Debug, Subcommand)]
pub enum AffectCommand {
    /// Write MOSEI-layout .csd files (and folds) with a known hidden relation.
    SynthMosei {
        /// Output folder.
        out: PathBuf,
        /// Segments.
        #[arg(long, default_value_t = 4000)]
        segments: usize,
        /// Videos the segments are spread over.
        #[arg(long, default_value_t = 200)]
        videos: usize,
        /// Pooled feature dimensions visual,audio,text (MOSEI: 1426,148,600).
        #[arg(long, default_value = "1426,148,600")]
        dims: String,
        /// Seed.
        #[arg(long, default_value_t = 7)]
        seed: u64,
    },
    /// Train the estimator (experts, gate, calibration) on a MOSEI-layout folder.
    Train {
        /// The folder with the .csd files.
        #[arg(long)]
        mosei: PathBuf,
        /// Output model directory.
        #[arg(long)]
        out: PathBuf,
        /// Folds JSON (default: cmu_mosei_std_folds.json in the folder, else a split by video).
        #[arg(long)]
        folds: Option<PathBuf>,
        /// Emotion-to-arousal mapping (TOML; default assets/config/arousal.toml).
        #[arg(long)]
        arousal_mapping: Option<PathBuf>,
    },
    /// Evaluate a trained estimator on the test fold: a metrics table and a valence plot.
    Eval {
        /// The model directory.
        model: PathBuf,
        /// The folder with the .csd files.
        #[arg(long)]
        mosei: PathBuf,
        /// Folds JSON (as for train).
        #[arg(long)]
        folds: Option<PathBuf>,
        /// Emotion-to-arousal mapping (as for train).
        #[arg(long)]
        arousal_mapping: Option<PathBuf>,
        /// Where to write the plot of true vs predicted valence for one test video.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
}

/// `rgvlmd policy ...` commands.
#[derive(Debug, Subcommand)]
pub enum PolicyCommand {
    /// Decide a teaching act per sentence from a V/A sequence (CSV: valence,arousal[,confidence]).
    Run {
        /// The CSV file.
        file: PathBuf,
        /// Thresholds (TOML; defaults in assets/config/policy.toml).
        #[arg(long)]
        thresholds: Option<PathBuf>,
    },
}

/// Export formats of `rgvlmd retarget`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// NAOqi angleInterpolation JSON.
    Naoqi,
    /// NAOqi angleInterpolationBezier JSON (Choregraphe keys).
    Bezier,
    /// A Python script for the qi SDK.
    Python,
    /// CSV, one column per joint.
    Csv,
}

impl From<Format> for ExportFormat {
    fn from(f: Format) -> ExportFormat {
        match f {
            Format::Naoqi => ExportFormat::Naoqi,
            Format::Bezier => ExportFormat::Bezier,
            Format::Python => ExportFormat::Python,
            Format::Csv => ExportFormat::Csv,
        }
    }
}

/// `rgvlmd bvh ...` commands.
#[derive(Debug, Subcommand)]
pub enum BvhCommand {
    /// Joints, channels, frames, fps, duration and skeleton family of a BVH file.
    Info {
        /// The BVH file.
        file: PathBuf,
        /// A role mapping (TOML) for a skeleton of no known family.
        #[arg(long)]
        mapping: Option<PathBuf>,
    },
    /// Resample a BVH file to another frame rate (quaternion slerp).
    Resample {
        /// The input BVH file.
        input: PathBuf,
        /// Target frames per second.
        #[arg(long)]
        fps: f64,
        /// Where to write the resampled BVH.
        #[arg(long)]
        out: PathBuf,
    },
    /// Write world joint positions of every frame as CSV (file units).
    Positions {
        /// The input BVH file.
        input: PathBuf,
        /// Where to write the CSV.
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs a parsed command line, printing results to standard output.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Bvh(BvhCommand::Info { file, mapping }) => {
            let clip = motion::read_bvh_file(&file)?;
            let roles = match &mapping {
                Some(m) => Ok(motion::roles_from_mapping_file(clip.skeleton(), m)?),
                None => motion::detect_family(clip.skeleton()).map_err(|e| e.to_string()),
            };
            print!("{}", info_text(&file, &clip, &roles));
            Ok(())
        }
        Command::Bvh(BvhCommand::Resample { input, fps, out }) => {
            let clip = motion::read_bvh_file(&input)?;
            let resampled = motion::resample(&clip, fps)?;
            motion::write_bvh_file(&resampled, &out)?;
            println!(
                "{}: {} frames at {:.3} fps -> {}: {} frames at {:.3} fps",
                input.display(),
                clip.frame_count(),
                clip.fps(),
                out.display(),
                resampled.frame_count(),
                resampled.fps()
            );
            Ok(())
        }
        Command::Retarget {
            input,
            out,
            format,
            mapping,
            config,
            urdf,
        } => {
            let clip = motion::read_bvh_file(&input)?;
            let roles = match &mapping {
                Some(m) => motion::roles_from_mapping_file(clip.skeleton(), m)?,
                None => motion::detect_family(clip.skeleton())?,
            };
            let config = match &config {
                Some(path) => {
                    let text = std::fs::read_to_string(path)
                        .with_context(|| format!("cannot read {}", path.display()))?;
                    RetargetConfig::from_toml(&text, &path.display().to_string())?
                }
                None => RetargetConfig::default(),
            };
            let nao = match &urdf {
                Some(path) => Nao::from_model(RobotModel::from_urdf_file(path)?)?,
                None => Nao::embedded()?,
            };
            let retargeter = Retargeter::new(nao, clip.skeleton(), roles, config)?;
            let result = retargeter.retarget(&clip)?;
            engine::robot::export_file(retargeter.nao(), &result.trajectory, format.into(), &out)?;
            println!(
                "{}: {} frames ({}) -> {} ({format:?}), {} keys over {:.2} s",
                input.display(),
                clip.frame_count(),
                retargeter_family(&clip, &mapping),
                out.display(),
                result.trajectory.times().len(),
                result.trajectory.duration()
            );
            print!("{}", result.report);
            Ok(())
        }
        Command::Demo(args) => crate::demo::run_demo(*args),
        Command::Eval(command) => crate::eval_cli::run(command),
        Command::Play(args) => crate::play::run_play(*args),
        Command::Affect(command) => crate::affect_cli::run(command),
        Command::Reason(command) => crate::speech_cli::run_reason(command),
        Command::Corpus(command) => crate::corpus_cli::run(command),
        Command::Motion(command) => crate::motion_cli::run(command),
        Command::Speak {
            text,
            out,
            timings,
            voice,
        } => crate::speech_cli::run_speak(&text, &out, timings, &voice),
        Command::Policy(PolicyCommand::Run { file, thresholds }) => {
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("cannot read {}", file.display()))?;
            let samples = engine::policy::read_affect_csv(&text, &file.display().to_string())?;
            let thresholds = match &thresholds {
                Some(path) => {
                    let t = std::fs::read_to_string(path)
                        .with_context(|| format!("cannot read {}", path.display()))?;
                    engine::policy::Thresholds::from_toml(&t, &path.display().to_string())?
                }
                None => engine::policy::Thresholds::default(),
            };
            let mut policy = engine::policy::Policy::new(thresholds);
            println!(
                "{:>4} {:>7} {:>7} {:>7} {:>7}  {:<10} reason",
                "#", "valence", "arousal", "v_s", "a_s", "act"
            );
            for (i, sample) in samples.iter().enumerate() {
                let d = policy.step(*sample);
                println!(
                    "{i:>4} {:>7.3} {:>7.3} {:>7.3} {:>7.3}  {:<10} {}: {}",
                    sample.valence,
                    sample.arousal,
                    d.state.valence,
                    d.state.arousal,
                    d.act.name(),
                    d.rule,
                    d.reason
                );
            }
            Ok(())
        }
        Command::Studio {
            file,
            urdf,
            measure,
        } => crate::studio::run(file.as_deref(), urdf.as_deref(), measure),
        Command::Render {
            input,
            frame,
            frames,
            out,
            size,
            mapping,
        } => crate::render::cli::render_command(
            &input,
            frame,
            frames.as_deref(),
            &out,
            &size,
            mapping.as_deref(),
        ),
        Command::Bvh(BvhCommand::Positions { input, out }) => {
            let clip = motion::read_bvh_file(&input)?;
            engine::io::write_atomic(&out, positions_csv(&clip).as_bytes())
                .with_context(|| format!("cannot write {}", out.display()))?;
            println!(
                "{}: {} frames x {} joints -> {}",
                input.display(),
                clip.frame_count(),
                clip.skeleton().len(),
                out.display()
            );
            Ok(())
        }
    }
}

fn retargeter_family(clip: &Clip, mapping: &Option<PathBuf>) -> String {
    match mapping {
        Some(m) => format!("roles from {}", m.display()),
        None => motion::detect_family(clip.skeleton())
            .map(|m| m.family.to_string())
            .unwrap_or_default(),
    }
}

/// The report printed by `rgvlmd bvh info`: the family line reads "unknown" with the reason
/// when detection fails, so the information is still shown.
fn info_text(file: &Path, clip: &Clip, roles: &Result<RoleMap, String>) -> String {
    let skeleton = clip.skeleton();
    let mut out = String::new();
    let _ = writeln!(out, "file:      {}", file.display());
    let _ = writeln!(out, "joints:    {}", skeleton.len());
    let _ = writeln!(out, "channels:  {}", skeleton.channel_count());
    let _ = writeln!(out, "frames:    {}", clip.frame_count());
    let _ = writeln!(out, "fps:       {:.3}", clip.fps());
    let _ = writeln!(out, "duration:  {:.3} s", clip.duration());
    match roles {
        Ok(map) => {
            let _ = writeln!(out, "family:    {}", map.family);
            for role in motion::Role::ALL {
                let _ = writeln!(
                    out,
                    "  {:<16} {}",
                    role.key(),
                    skeleton.joints()[map.joint(role)].name
                );
            }
        }
        Err(reason) => {
            let _ = writeln!(out, "family:    unknown ({reason})");
        }
    }
    let _ = writeln!(out, "hierarchy:");
    let depths = skeleton.depths();
    for (joint, depth) in skeleton.joints().iter().zip(depths) {
        let channels: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
        let _ = writeln!(
            out,
            "  {}{} [{}]",
            "  ".repeat(depth),
            joint.name,
            channels.join(" ")
        );
    }
    out
}

/// CSV of world joint positions: `frame,time,<joint>_x,<joint>_y,<joint>_z,...`.
fn positions_csv(clip: &Clip) -> String {
    let skeleton = clip.skeleton();
    let n = skeleton.len();
    let mut out = String::from("frame,time");
    for joint in skeleton.joints() {
        let _ = write!(out, ",{0}_x,{0}_y,{0}_z", joint.name);
    }
    out.push('\n');
    let positions = motion::clip_positions(clip);
    for (f, frame) in positions.chunks_exact(n).enumerate() {
        let _ = write!(out, "{f},{}", f as f64 * clip.frame_time());
        for p in frame {
            let _ = write!(out, ",{},{},{}", p.x, p.y, p.z);
        }
        out.push('\n');
    }
    out
}
