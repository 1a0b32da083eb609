//! `rgvlmd speak`: espeak-ng speech as a WAV file with its word timings.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use engine::speech::{Tts, format_tsv, write_wav};

/// Arguments of `rgvlmd speak`.
#[derive(Debug, clap::Args)]
pub struct SpeakArgs {
    /// The text.
    pub text: String,
    /// The WAV file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Where to write `start end word` timings (default: the WAV's name with .tsv).
    #[arg(long)]
    pub timings: Option<PathBuf>,
    /// espeak-ng voice.
    #[arg(long, default_value = "en-us")]
    pub voice: String,
}

/// Runs `rgvlmd speak`.
pub fn run(args: SpeakArgs) -> Result<()> {
    speak(&args.text, &args.out, args.timings, &args.voice)
}

/// Speaks `text` with espeak-ng into `out` (WAV) and writes word timings as `start end word`
/// tsv to `timings` (default: beside the WAV).
fn speak(text: &str, out: &Path, timings: Option<PathBuf>, voice: &str) -> Result<()> {
    let tts = Tts {
        voice: voice.to_string(),
        ..Tts::default()
    };
    let utterance = tts.synthesize(text)?;
    write_wav(out, &utterance.audio)?;
    let timings = timings.unwrap_or_else(|| out.with_extension("tsv"));
    engine::io::write_atomic(&timings, format_tsv(&utterance.words).as_bytes())
        .with_context(|| format!("cannot write {}", timings.display()))?;
    println!(
        "{:.2} s of speech, {} words -> {} and {}",
        utterance.audio.duration(),
        utterance.words.len(),
        out.display(),
        timings.display()
    );
    Ok(())
}
