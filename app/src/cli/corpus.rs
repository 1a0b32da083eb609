//! `rgvlmd corpus ...`: the procedural BEAT-layout corpus, packing BEAT-layout folders into
//! HDF5, the packed file's description, and the per-act motion statistics (the paper's Table 1).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use engine::corpus::{ActPatterns, SynthConfig, pack_corpus, read_packed, synthesize_corpus};
use engine::metrics::ActStatistics;
use engine::speech::WordVectors;

use crate::progress::bar;

/// `rgvlmd corpus ...` commands.
#[derive(Debug, Subcommand)]
pub enum CorpusCommand {
    /// Write the procedural teaching-gesture corpus in the BEAT v0.2.1 layout.
    Synth {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Clips.
        #[arg(long, default_value_t = 64)]
        clips: usize,
        /// Speakers (1 to 8).
        #[arg(long, default_value_t = 4)]
        speakers: usize,
        /// BVH frame rate (BEAT: 120).
        #[arg(long, default_value_t = 120.0)]
        fps: f64,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Gesture styles per act (TOML; default assets/config/gesture_styles.toml).
        #[arg(long)]
        styles: Option<PathBuf>,
        /// Fewest words of a clip's speech (a short turn gets more utterances of its first act).
        #[arg(long, default_value_t = SynthConfig::default().min_words)]
        min_words: usize,
    },
    /// Pack a BEAT-layout folder into one HDF5 file of training arrays.
    Pack {
        /// The BEAT-layout folder.
        dir: PathBuf,
        /// The HDF5 file to write.
        #[arg(long)]
        out: PathBuf,
        /// Frame rate of the packed arrays.
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// Only these speakers (comma-separated ids).
        #[arg(long)]
        speakers: Option<String>,
        /// Word vectors (.vec; default: the embedded GloVe 6B 50-d subset).
        #[arg(long)]
        vectors: Option<PathBuf>,
        /// Act patterns for clips without act labels (TOML; default
        /// assets/config/act_patterns.toml).
        #[arg(long)]
        patterns: Option<PathBuf>,
    },
    /// Describe a packed HDF5 file: representation, sizes, act shares.
    Info {
        /// The packed file.
        file: PathBuf,
    },
    /// Motion statistics per teaching act of a BEAT-layout folder, normalised as in the paper's
    /// Table 1.
    Stats {
        /// The BEAT-layout folder.
        dir: PathBuf,
        /// Only these speakers (comma-separated ids).
        #[arg(long)]
        speakers: Option<String>,
    },
}

/// The speaker ids of a comma-separated list.
fn parse_speakers(list: Option<&str>) -> Result<Option<Vec<u32>>> {
    list.map(|l| {
        l.split(',')
            .map(|s| {
                s.trim()
                    .parse::<u32>()
                    .with_context(|| format!("speaker id {s:?} is not a number"))
            })
            .collect()
    })
    .transpose()
}

/// A TOML configuration from `path`, or the embedded default without one.
fn config<T: Default, E: std::error::Error + Send + Sync + 'static>(
    path: Option<&Path>,
    parse: impl Fn(&str, &str) -> Result<T, E>,
) -> Result<T> {
    Ok(match path {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            parse(&text, &p.display().to_string())?
        }
        None => T::default(),
    })
}

/// Runs a `corpus` command.
pub fn run(command: CorpusCommand) -> Result<()> {
    match command {
        CorpusCommand::Synth {
            out,
            clips,
            speakers,
            fps,
            seed,
            styles,
            min_words,
        } => {
            if clips == 0 || !fps.is_finite() || fps <= 0.0 {
                bail!("--clips must be at least 1 and --fps positive");
            }
            let styles = config(styles.as_deref(), engine::corpus::GestureStyles::from_toml)?;
            let config = SynthConfig {
                clips,
                speakers,
                fps,
                seed,
                styles,
                min_words,
                ..SynthConfig::default()
            };
            synth(&out, &config)
        }
        CorpusCommand::Pack {
            dir,
            out,
            fps,
            speakers,
            vectors,
            patterns,
        } => pack(
            &dir,
            &out,
            fps,
            speakers.as_deref(),
            vectors.as_deref(),
            patterns.as_deref(),
        ),
        CorpusCommand::Info { file } => {
            let corpus = read_packed(&file)?;
            print!("{}", corpus.summary());
            Ok(())
        }
        CorpusCommand::Stats { dir, speakers } => stats(&dir, speakers.as_deref()),
    }
}

/// `rgvlmd corpus synth`: writes the procedural corpus with a progress bar.
fn synth(out: &Path, config: &SynthConfig) -> Result<()> {
    let progress = bar(config.clips, "synthesising");
    let started = std::time::Instant::now();
    let summary = synthesize_corpus(out, config, &mut |done| progress.set_position(done as u64))?;
    progress.finish_and_clear();
    println!(
        "{} clips, {:.1} min of speech and motion, in {:.1} s -> {}",
        summary.clips,
        summary.seconds / 60.0,
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// `rgvlmd corpus pack`: packs a BEAT-layout folder and prints what was read and packed.
fn pack(
    dir: &Path,
    out: &Path,
    fps: f64,
    speakers: Option<&str>,
    vectors: Option<&Path>,
    pattern_file: Option<&Path>,
) -> Result<()> {
    let speakers = parse_speakers(speakers)?;
    let vectors = match vectors {
        Some(p) => WordVectors::read_vec(p)?,
        None => WordVectors::embedded(),
    };
    let patterns = config(pattern_file, ActPatterns::from_toml)?;
    let progress = bar(0, "packing");
    let started = std::time::Instant::now();
    let (report, corpus) = pack_corpus(
        dir,
        out,
        fps,
        &vectors,
        &patterns,
        speakers.as_deref(),
        &mut |done, total| {
            progress.set_length(total as u64);
            progress.set_position(done as u64);
        },
    )?;
    progress.finish_and_clear();
    print!("{report}");
    print!("{}", corpus.summary());
    println!(
        "packed in {:.1} s -> {}",
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// `rgvlmd corpus stats`: the per-act motion statistics table of a BEAT-layout folder.
fn stats(dir: &Path, speakers: Option<&str>) -> Result<()> {
    let speakers = parse_speakers(speakers)?;
    let patterns = ActPatterns::default();
    let mut stats = ActStatistics::default();
    let progress = bar(0, "measuring");
    let mut family_error = None;
    let (_, report) = engine::corpus::beat::visit_beat(
        dir,
        speakers.as_deref(),
        30.0,
        &patterns,
        &mut |done, total| {
            progress.set_length(total as u64);
            progress.set_position(done as u64);
        },
        |clip, _| {
            match engine::motion::detect_family(clip.motion.skeleton()) {
                Ok(roles) => stats.add(&clip.motion, &roles, &clip.schedule, 15),
                Err(e) => {
                    family_error.get_or_insert(e);
                }
            }
            Ok(())
        },
    )?;
    progress.finish_and_clear();
    if let Some(e) = family_error {
        return Err(e.into());
    }
    println!(
        "{} clips measured ({} skipped); statistics at 30 fps over stretches of one act, normalised by the maximum over acts",
        report.read,
        report.skipped.len()
    );
    print!("{}", stats.table());
    Ok(())
}
