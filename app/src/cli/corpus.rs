//! `rgvlmd corpus ...`: the procedural BEAT-layout corpus, packing BEAT-layout folders into
//! HDF5, the packed file's description, and the per-act motion statistics (the paper's Table 1).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use engine::corpus::{
    ActPatterns, GestureStyles, ListeningConfig, ListeningStyles, Split, SynthConfig, pack_corpus,
    read_packed, synthesize_corpus, synthesize_listening_corpus,
};
use engine::experiments::speaker_motion::{motion_by_speaker, speaker_table};
use engine::experiments::{ProbeOptions, probe};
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
        /// Speakers (1 to 8; v1 only: v2 has its ten speakers with their splits).
        #[arg(long)]
        speakers: Option<usize>,
        /// BVH frame rate (BEAT: 120).
        #[arg(long, default_value_t = 120.0)]
        fps: f64,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The corpus generator and its act styles: `v2` (speech-driven strokes, ten speakers,
        /// train/dev/test splits; assets/config/gesture_styles_v2.toml), `v1` (the first
        /// corpus, one posture per act; assets/config/gesture_styles.toml), or a styles TOML
        /// file (`version = 2` at its top makes it a v2 file).
        #[arg(long, default_value = "v2")]
        styles: String,
        /// Fewest words of a clip's speech (default: 20 for v1, 18 for v2's main act).
        #[arg(long)]
        min_words: Option<usize>,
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
    /// What a packed corpus gives away: act recognition from posture only, from posture and
    /// dynamics, and from dynamics only, and whether its motion beats follow its speech's
    /// prosodic prominences (against the prominences shifted in time).
    Probe {
        /// The packed file.
        file: PathBuf,
        /// The split probed (the recognisers learn from train).
        #[arg(long, default_value = "test")]
        split: String,
        /// Windows the recognisers learn from.
        #[arg(long, default_value_t = ProbeOptions::default().training_windows)]
        training_windows: usize,
        /// Windows recognised.
        #[arg(long, default_value_t = ProbeOptions::default().windows)]
        windows: usize,
    },
    /// How each speaker of a packed corpus moves: speed and RMS jerk on the windows the
    /// evaluation's jerk ratio reads, with each split against the training speakers (the
    /// splits are split by speaker).
    Speakers {
        /// The packed file.
        file: PathBuf,
        /// Seed-prefix frames skipped at the start of each clip.
        #[arg(long, default_value_t = 30)]
        seed_frames: usize,
        /// Window length in frames (the evaluation's generated 4 s at 30 fps).
        #[arg(long, default_value_t = 120)]
        length: usize,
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
        } => synth_command(&out, clips, speakers, fps, seed, &styles, min_words),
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
        CorpusCommand::Speakers {
            file,
            seed_frames,
            length,
        } => {
            let corpus = read_packed(&file)?;
            let rows = motion_by_speaker(&corpus, seed_frames, length)?;
            print!("{}", speaker_table(&rows));
            Ok(())
        }
        CorpusCommand::Probe {
            file,
            split,
            training_windows,
            windows,
        } => probe_command(&file, &split, training_windows, windows),
    }
}

/// `rgvlmd corpus probe`: what a packed corpus gives away.
fn probe_command(file: &Path, split: &str, training_windows: usize, windows: usize) -> Result<()> {
    let split = Split::parse(split)
        .with_context(|| format!("--split {split:?}: expected train, dev or test"))?;
    let corpus = read_packed(file)?;
    if !corpus.has_splits() {
        println!(
            "{} has no split table: probing every clip (the recognisers learn from the same clips)",
            file.display()
        );
    }
    let options = ProbeOptions {
        split,
        training_windows,
        windows,
        ..ProbeOptions::default()
    };
    print!("{}", probe(&corpus, &options)?.text());
    Ok(())
}

/// `rgvlmd corpus synth`: the generator `--styles` names, with its settings.
fn synth_command(
    out: &Path,
    clips: usize,
    speakers: Option<usize>,
    fps: f64,
    seed: u64,
    styles: &str,
    min_words: Option<usize>,
) -> Result<()> {
    if clips == 0 || !fps.is_finite() || fps <= 0.0 {
        bail!("--clips must be at least 1 and --fps positive");
    }
    let generator = Generator::of(styles)?;
    match generator {
        Generator::V1(styles) => {
            let defaults = SynthConfig::default();
            synth(out, clips, &mut |path, progress| {
                synthesize_corpus(
                    path,
                    &SynthConfig {
                        clips,
                        speakers: speakers.unwrap_or(defaults.speakers),
                        fps,
                        seed,
                        styles: (*styles).clone(),
                        min_words: min_words.unwrap_or(defaults.min_words),
                        ..SynthConfig::default()
                    },
                    progress,
                )
            })
        }
        Generator::V2(styles) => {
            if speakers.is_some() {
                bail!(
                    "--speakers applies to --styles v1 only: v2 has ten speakers, each in a fixed split"
                );
            }
            let defaults = ListeningConfig::default();
            synth(out, clips, &mut |path, progress| {
                synthesize_listening_corpus(
                    path,
                    &ListeningConfig {
                        clips,
                        fps,
                        seed,
                        styles: (*styles).clone(),
                        min_words: min_words.unwrap_or(defaults.min_words),
                        ..ListeningConfig::default()
                    },
                    progress,
                )
            })
        }
    }
}

/// The generator `--styles` names.
enum Generator {
    V1(Box<GestureStyles>),
    V2(Box<ListeningStyles>),
}

impl Generator {
    /// `v1`, `v2`, or a styles file (v2 when it declares `version = 2`).
    fn of(styles: &str) -> Result<Generator> {
        Ok(match styles {
            "v1" => Generator::V1(Box::default()),
            "v2" => Generator::V2(Box::default()),
            path => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("--styles {path}: not v1, v2 or a readable file"))?;
                let declares_v2 = text.lines().any(|l| {
                    l.split('#').next().unwrap_or("").trim().replace(' ', "") == "version=2"
                });
                if declares_v2 {
                    Generator::V2(Box::new(ListeningStyles::from_toml(&text, path)?))
                } else {
                    Generator::V1(Box::new(GestureStyles::from_toml(&text, path)?))
                }
            }
        })
    }
}

/// A corpus generator run into a folder with a progress callback.
type Synthesis<'a> = dyn FnMut(
        &Path,
        &mut dyn FnMut(usize),
    ) -> Result<engine::corpus::SynthSummary, engine::corpus::CorpusError>
    + 'a;

/// `rgvlmd corpus synth`: writes a procedural corpus with a progress bar.
fn synth(out: &Path, clips: usize, run: &mut Synthesis) -> Result<()> {
    let progress = bar(clips, "synthesising");
    let started = std::time::Instant::now();
    let summary = run(out, &mut |done| progress.set_position(done as u64))?;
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
