//! `rgvlmd eval voice`: does a recorded voice drive the gesture as well as the project's TTS
//! saying the same words? The measures are `engine::experiments::voice`'s; this command
//! writes them as a Markdown report.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use engine::experiments::interval::mean_interval;
use engine::experiments::probe::{CONTROL_SHIFT, PROMINENCE_SIGMA};
use engine::experiments::voice::{VoiceComparison, compare_voices};
use engine::speech::{Recording, read_recording};

use super::motion::load_model;
use super::shared::{SampleArgs, parse_act};

/// Arguments of `rgvlmd eval voice`.
#[derive(Debug, clap::Args)]
pub struct VoiceArgs {
    /// The recording (WAV).
    #[arg(long)]
    pub speech: PathBuf,
    /// Its word alignment (TextGrid, Gentle JSON or tsv).
    #[arg(long)]
    pub words: PathBuf,
    /// The gesture model file (default: the embedded default model).
    #[arg(long = "gesture-model", visible_alias = "model")]
    pub model: Option<PathBuf>,
    /// The act the gestures are generated in.
    #[arg(long, default_value = "explain")]
    pub act: String,
    /// Noise seeds per version.
    #[arg(long, default_value_t = 16)]
    pub seeds: u64,
    /// The folder the report (report.md) goes to.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub knobs: SampleArgs,
}

/// Runs `rgvlmd eval voice`.
pub fn run(args: &VoiceArgs) -> Result<()> {
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let original = read_recording(&args.speech, Some(&args.words))?;
    let model = load_model(args.model.as_deref())?;
    let act = parse_act(&args.act)?;
    let seeds: Vec<u64> = (0..args.seeds).collect();
    let scratch = tempfile::tempdir()?;
    let comparison = compare_voices(
        &model,
        &original,
        act,
        &args.knobs.options(),
        &seeds,
        scratch.path(),
    )?;
    let report = report(
        args,
        &original,
        &comparison,
        model.meta.representation.speech_rate,
    );
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    engine::io::write_atomic(&args.out.join("report.md"), report.as_bytes())?;
    print!("{report}");
    Ok(())
}

/// `mean [low, high]` of per-seed values.
fn with_interval(values: &[f64]) -> String {
    let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
    let (lo, hi) = mean_interval(values, 7);
    format!("{mean:.3} [{lo:.3}, {hi:.3}]")
}

/// Aligned minus shifted, per seed.
fn margin(aligned: &[f64], shifted: &[f64]) -> Vec<f64> {
    aligned.iter().zip(shifted).map(|(a, s)| a - s).collect()
}

fn report(
    args: &VoiceArgs,
    original: &Recording,
    comparison: &VoiceComparison,
    feature_rate: u32,
) -> String {
    let (versions, agreement) = (&comparison.versions, &comparison.agreement);
    let mut r = String::new();
    let _ = writeln!(r, "# A recorded voice against the TTS\n");
    let _ = writeln!(
        r,
        "`rgvlmd eval voice --speech {} --words {} --act {} --seeds {}` (the model's \
         defaults otherwise: {} DDIM steps, guidance {}).\n",
        args.speech.display(),
        args.words.display(),
        args.act,
        args.seeds,
        args.knobs.steps,
        args.knobs.guidance
    );
    let _ = writeln!(
        r,
        "The recording: {:.2} s at {} Hz, {} channel(s), {} aligned words. It was re-encoded \
         as 44.1 kHz stereo 24-bit with its alignment as a Praat TextGrid ({} words read \
         back) and as 16 kHz mono 16-bit, both read back through the readers a teacher's \
         files take; every version is resampled to the model's feature rate ({} Hz). \
         espeak-ng said the same words for the TTS version.\n",
        original.audio.duration(),
        original.audio.sample_rate,
        original.channels,
        original.words.as_ref().map_or(0, Vec::len),
        comparison.textgrid_words,
        feature_rate
    );
    let _ = writeln!(
        r,
        "## Beat consistency\n\nMean over {} noise seeds with a 95% bootstrap interval over \
         the seeds; the score of AIST++ (kernel {PROMINENCE_SIGMA} s, as `corpus probe` and \
         `motion eval` use against prominences) of the motion beats against the word onsets \
         and against the prosodic prominences measured from each version's audio. The \
         control shifts the same events by {CONTROL_SHIFT} s (wrapped around the utterance): \
         what motion with no relation to the speech's timing would score. The margin is \
         aligned minus shifted, per seed.\n",
        args.seeds
    );
    let _ = writeln!(
        r,
        "| speech | words | words, shifted | margin | prominences | prominences, shifted | margin | motion beats per s |\n|---|---|---|---|---|---|---|---|"
    );
    for v in versions {
        let s = &v.scores;
        let _ = writeln!(
            r,
            "| {} ({:.2} s, {} words) | {} | {} | {} | {} | {} | {} | {} |",
            v.name,
            v.utterance.audio.duration(),
            v.utterance.words.len(),
            with_interval(&s.words),
            with_interval(&s.words_shifted),
            with_interval(&margin(&s.words, &s.words_shifted)),
            with_interval(&s.prominences),
            with_interval(&s.prominences_shifted),
            with_interval(&margin(&s.prominences, &s.prominences_shifted)),
            with_interval(&s.beat_rate),
        );
    }
    let _ = writeln!(
        r,
        "\n## The same recording at two rates\n\nThe speech features of the 44.1 kHz stereo \
         and the 16 kHz mono encodings over {} frames, |difference| in units of the model's \
         training spread of each column (1 = one standard deviation of the corpus):\n",
        agreement.frames
    );
    let _ = writeln!(
        r,
        "| block | columns | mean | 95th percentile |\n|---|---|---|---|"
    );
    for (name, columns, mean, p95) in &agreement.blocks {
        let _ = writeln!(r, "| {name} | {columns} | {mean:.3} | {p95:.3} |");
    }
    r
}
