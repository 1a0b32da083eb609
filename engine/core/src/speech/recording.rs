//! A teacher's own recorded voice: a WAV at any common rate and layout, with an optional word
//! alignment, read and checked so that it can stand where the TTS utterance stands (the
//! gesture is generated for it and NAO plays it).
//!
//! The recording keeps its own rate (the robot plays it as recorded); [`resample`] brings it
//! to the rate a model's speech features were computed at, when the features are made.

use std::path::{Path, PathBuf};

use rubato::audioadapter_buffers::direct::SequentialSliceOfVecs;
use rubato::{Fft, FixedSync, Resampler};

use super::align::{check_within, read_gentle_json, read_textgrid, read_tsv, validate};
use super::audio::read_wav_channels;
use super::{Audio, SpeechError, Utterance, Word};

/// The rate the project's speech features are computed at: espeak-ng's output rate, which
/// every shipped model was trained on. A model file records its own (`speech_rate`).
pub const FEATURE_RATE: u32 = 22_050;

/// The text a plan carries for a recording without an alignment: its words are unknown, so
/// the gesture follows the audio alone.
pub const UNTRANSCRIBED: &str = "(untranscribed recorded speech)";

/// A recording and what is known of its words.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The WAV file (what the robot plays; messages name it).
    pub path: PathBuf,
    /// The speech, mono, at the file's own rate.
    pub audio: Audio,
    /// The channels of the file (averaged into `audio`).
    pub channels: u16,
    /// The aligned words, when an alignment was given.
    pub words: Option<Vec<Word>>,
}

impl Recording {
    /// The utterance the rest of the chain sees: the audio with its words (none without an
    /// alignment).
    pub fn utterance(&self) -> Utterance {
        Utterance {
            audio: self.audio.clone(),
            words: self.words.clone().unwrap_or_default(),
        }
    }

    /// The transcript of the alignment: its words joined by spaces.
    pub fn transcript(&self) -> Option<String> {
        self.words.as_ref().map(|w| {
            w.iter()
                .map(|w| w.text.as_str())
                .collect::<Vec<_>>()
                .join(" ")
        })
    }
}

/// Reads a recording and, when given, its word alignment (Praat TextGrid, Gentle JSON or the
/// `start end word` tsv, told apart by content), and checks that the words belong to it:
/// none runs past its end and none lies on silence.
pub fn read_recording(wav: &Path, alignment: Option<&Path>) -> Result<Recording, SpeechError> {
    let source = wav.display().to_string();
    let (audio, channels) = read_wav_channels(wav)?;
    let words = match alignment {
        Some(path) => {
            let words = read_alignment(path)?;
            let name = path.display().to_string();
            if words.is_empty() {
                return Err(SpeechError::Alignment {
                    file: name,
                    line: 0,
                    message: "the alignment holds no words".into(),
                });
            }
            check_within(&words, audio.duration(), &name)?;
            check_voiced(&words, &audio, &name, &source)?;
            Some(words)
        }
        None => None,
    };
    Ok(Recording {
        path: wav.to_path_buf(),
        audio,
        channels,
        words,
    })
}

/// Reads a word alignment of any supported format: a TextGrid (`File type = "ooTextFile"`),
/// Gentle's JSON (`{`), else the tsv.
pub fn read_alignment(path: &Path) -> Result<Vec<Word>, SpeechError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| SpeechError::Alignment {
        file: name.clone(),
        line: 0,
        message: e.to_string(),
    })?;
    // Praat writes UTF-16 TextGrids too; those are decoded by their byte-order mark.
    let text = match bytes.as_slice() {
        [0xFF, 0xFE, rest @ ..] => utf16(rest, u16::from_le_bytes),
        [0xFE, 0xFF, rest @ ..] => utf16(rest, u16::from_be_bytes),
        _ => String::from_utf8(bytes).map_err(|e| SpeechError::Alignment {
            file: name.clone(),
            line: 0,
            message: format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        }),
    }?;
    let head = text.trim_start_matches('\u{feff}').trim_start();
    let words = if head.starts_with("File type") {
        read_textgrid(&text, &name)?
    } else if head.starts_with('{') {
        read_gentle_json(&text, &name)?
    } else {
        read_tsv(&text, &name)?
    };
    validate(&words, &name)?;
    Ok(words)
}

fn utf16(bytes: &[u8], unit: fn([u8; 2]) -> u16) -> Result<String, SpeechError> {
    let units: Vec<u16> = bytes.chunks_exact(2).map(|c| unit([c[0], c[1]])).collect();
    String::from_utf16(&units).map_err(|e| SpeechError::Alignment {
        file: "UTF-16 text".into(),
        line: 0,
        message: e.to_string(),
    })
}

/// Level below the recording's loudest 10 ms frame, in dB, under which a frame is silence.
const SILENCE_DB: f64 = 45.0;

/// Refuses an alignment one of whose words lies entirely on silence: the words of another
/// recording, or times in the wrong unit.
fn check_voiced(
    words: &[Word],
    audio: &Audio,
    alignment: &str,
    wav: &str,
) -> Result<(), SpeechError> {
    let hop = (audio.sample_rate as usize / 100).max(1);
    let rms: Vec<f64> = audio
        .samples
        .chunks(hop)
        .map(|c| (c.iter().map(|&s| (s as f64).powi(2)).sum::<f64>() / c.len() as f64).sqrt())
        .collect();
    let peak = rms.iter().copied().fold(0.0, f64::max);
    let floor = peak * 10f64.powf(-SILENCE_DB / 20.0);
    for (i, w) in words.iter().enumerate() {
        let first = (w.start * 100.0).floor() as usize;
        let last = ((w.end * 100.0).ceil() as usize).min(rms.len());
        if first < last && rms[first..last].iter().all(|&r| r <= floor) {
            return Err(SpeechError::Alignment {
                file: alignment.to_string(),
                line: 0,
                message: format!(
                    "word {} {:?} at {:.2}..{:.2} s lies on silence in {wav} (every 10 ms \
                     frame more than {SILENCE_DB} dB below its loudest): is this the \
                     alignment of another recording?",
                    i + 1,
                    w.text,
                    w.start,
                    w.end
                ),
            });
        }
    }
    Ok(())
}

/// The audio at `rate` (itself when it is already there), through rubato's FFT resampler;
/// the length is the original duration at the new rate.
pub fn resample(audio: &Audio, rate: u32) -> Result<Audio, SpeechError> {
    if audio.sample_rate == rate {
        return Ok(audio.clone());
    }
    let err = |message: String| SpeechError::Audio {
        file: "audio".into(),
        message: format!(
            "cannot resample from {} Hz to {rate} Hz: {message}",
            audio.sample_rate
        ),
    };
    if rate == 0 || audio.sample_rate == 0 {
        return Err(err("a rate of 0".into()));
    }
    let len = audio.samples.len();
    let mut resampler = Fft::<f32>::new(
        audio.sample_rate as usize,
        rate as usize,
        1024,
        1,
        FixedSync::Input,
    )
    .map_err(|e| err(e.to_string()))?;
    let input = [audio.samples.clone()];
    let input = SequentialSliceOfVecs::new(&input, 1, len).map_err(|e| err(e.to_string()))?;
    let needed = resampler.process_all_needed_output_len(len);
    let mut output = [vec![0.0f32; needed]];
    let mut adapter =
        SequentialSliceOfVecs::new_mut(&mut output, 1, needed).map_err(|e| err(e.to_string()))?;
    let (_, produced) = resampler
        .process_all_into_buffer(&input, &mut adapter, len, None)
        .map_err(|e| err(e.to_string()))?;
    let [mut samples] = output;
    let target = ((len as u64 * rate as u64) as f64 / audio.sample_rate as f64).round() as usize;
    samples.truncate(produced.min(target));
    samples.resize(target, 0.0);
    Ok(Audio {
        sample_rate: rate,
        samples,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(freq: f32, rate: u32, seconds: f32) -> Audio {
        let n = (rate as f32 * seconds) as usize;
        Audio {
            sample_rate: rate,
            samples: (0..n)
                .map(|i| 0.5 * (std::f32::consts::TAU * freq * i as f32 / rate as f32).sin())
                .collect(),
        }
    }

    #[test]
    fn resampling_keeps_the_duration_and_the_tone() {
        let a = tone(440.0, 44_100, 1.0);
        let b = resample(&a, 16_000).unwrap();
        assert_eq!(b.sample_rate, 16_000);
        assert_eq!(b.samples.len(), 16_000);
        // The tone at the new rate matches the original's within 5% of its amplitude (a
        // sub-sample delay of the filter), away from the edges.
        let worst = (2000..14000)
            .map(|i| {
                let expected = 0.5 * (std::f32::consts::TAU * 440.0 * i as f32 / 16_000.0).sin();
                (b.samples[i] - expected).abs()
            })
            .fold(0.0f32, f32::max);
        assert!(worst < 0.025, "largest error {worst}");
        // Same rate: untouched.
        assert_eq!(resample(&a, 44_100).unwrap(), a);
    }

    #[test]
    fn a_word_on_silence_is_refused() {
        let mut audio = tone(200.0, 16_000, 2.0);
        for s in &mut audio.samples[16_000..] {
            *s = 0.0;
        }
        let words = vec![
            Word {
                text: "hello".into(),
                start: 0.1,
                end: 0.5,
            },
            Word {
                text: "there".into(),
                start: 1.2,
                end: 1.6,
            },
        ];
        let e = check_voiced(&words, &audio, "a.TextGrid", "a.wav")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.TextGrid") && e.contains("word 2 \"there\"") && e.contains("silence"),
            "{e}"
        );
        assert!(check_voiced(&words[..1], &audio, "a.TextGrid", "a.wav").is_ok());
    }
}
