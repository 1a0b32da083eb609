//! Text to speech with espeak-ng (Debian package `espeak-ng`), giving the utterance's audio and
//! its word timings.
//!
//! espeak-ng is GPL-3.0. We drive its command-line program as a separate process and never
//! link its library, so no GPL code is part of our binary. The command line reports no word
//! events, so timings are found by alignment: each word is also synthesised alone (its length
//! there is its relative weight), the utterance's speech is cut into islands at its pauses,
//! clauses (words up to , . ; : ? !) are matched to islands when their numbers agree, words
//! share their island by weight, and each boundary inside an island moves to the quietest
//! 10 ms within 40 ms. The error is a few tens of milliseconds, about one motion frame.

use super::{Audio, SpeechError, Word};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// espeak-ng settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Tts {
    /// The espeak-ng program (default `espeak-ng`, or `RGVLMD_ESPEAK`).
    pub program: PathBuf,
    /// Voice (`espeak-ng --voices` lists them).
    pub voice: String,
    /// Words per minute.
    pub speed: u32,
    /// Pitch, 0 to 99.
    pub pitch: u32,
}

impl Default for Tts {
    fn default() -> Self {
        Tts {
            program: std::env::var_os("RGVLMD_ESPEAK")
                .map(PathBuf::from)
                .unwrap_or_else(|| PathBuf::from("espeak-ng")),
            voice: "en-us".into(),
            speed: 160,
            pitch: 50,
        }
    }
}

/// Synthesised speech: the audio and when each word is spoken.
#[derive(Debug, Clone, PartialEq)]
pub struct Utterance {
    /// Mono audio.
    pub audio: Audio,
    /// Words of the text (those with a letter or digit), as written, with their times.
    pub words: Vec<Word>,
}

fn tts_error(message: impl Into<String>) -> SpeechError {
    SpeechError::Audio {
        file: "espeak-ng".into(),
        message: message.into(),
    }
}

/// Parses the WAV espeak-ng writes to stdout (16-bit mono PCM whose header sizes are left
/// unset because it streams).
fn parse_stream_wav(bytes: &[u8]) -> Result<Audio, SpeechError> {
    let bad = |m: &str| tts_error(format!("unexpected output: {m}"));
    if bytes.len() < 44 || &bytes[0..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Err(bad("not a WAV stream"));
    }
    let u16_at = |i: usize| u16::from_le_bytes([bytes[i], bytes[i + 1]]);
    let u32_at =
        |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    // Walk the chunks to "data": fmt first, as espeak-ng writes it.
    let mut at = 12;
    let mut format = None;
    while at + 8 <= bytes.len() {
        let id = &bytes[at..at + 4];
        let size = u32_at(at + 4) as usize;
        if id == b"fmt " {
            if at + 24 > bytes.len() {
                return Err(bad("short fmt chunk"));
            }
            format = Some((
                u16_at(at + 8),
                u16_at(at + 10),
                u32_at(at + 12),
                u16_at(at + 22),
            ));
            at += 8 + size;
        } else if id == b"data" {
            let Some((1, 1, rate, 16)) = format else {
                return Err(bad(&format!("format {format:?}, expected 16-bit mono PCM")));
            };
            let samples: Vec<f32> = bytes[at + 8..]
                .chunks_exact(2)
                .map(|c| i16::from_le_bytes([c[0], c[1]]) as f32 / 32768.0)
                .collect();
            return Ok(Audio {
                sample_rate: rate,
                samples,
            });
        } else {
            at += 8 + size;
        }
    }
    Err(bad("no data chunk"))
}

/// Writes mono audio as a 16-bit PCM WAV file, atomically.
pub fn write_wav(path: &Path, audio: &Audio) -> Result<(), SpeechError> {
    let err = |m: String| SpeechError::Audio {
        file: path.display().to_string(),
        message: m,
    };
    let bytes = wav_bytes(audio).map_err(|e| err(e.to_string()))?;
    crate::io::write_atomic(path, &bytes).map_err(|e| err(e.to_string()))
}

/// The bytes of [`write_wav`]'s file: mono audio as 16-bit PCM WAV, samples clipped to
/// [-1, 1]. Apart so that a bundle can encode every file before it writes any.
pub fn wav_bytes(audio: &Audio) -> Result<Vec<u8>, hound::Error> {
    encoded_wav_bytes(audio, 1, 16)
}

/// The audio as a PCM WAV of `channels` identical channels of `bits`-bit integers (8 to
/// 32), samples clipped to [-1, 1]: the layouts other recorders write.
pub fn encoded_wav_bytes(audio: &Audio, channels: u16, bits: u16) -> Result<Vec<u8>, hound::Error> {
    if !(8..=32).contains(&bits) || channels == 0 {
        return Err(hound::Error::Unsupported);
    }
    let spec = hound::WavSpec {
        channels,
        sample_rate: audio.sample_rate,
        bits_per_sample: bits,
        sample_format: hound::SampleFormat::Int,
    };
    let full = ((1i64 << (bits - 1)) - 1) as f64;
    let mut bytes = std::io::Cursor::new(Vec::new());
    {
        let mut writer = hound::WavWriter::new(&mut bytes, spec)?;
        for &s in &audio.samples {
            let v = ((s as f64).clamp(-1.0, 1.0) * full).round() as i32;
            for _ in 0..channels {
                match bits {
                    8 => writer.write_sample(v as i8)?,
                    16 => writer.write_sample(v as i16)?,
                    _ => writer.write_sample(v)?,
                }
            }
        }
        writer.finalize()?;
    }
    Ok(bytes.into_inner())
}

/// Root-mean-square energy of 10 ms frames.
fn frame_energy(audio: &Audio) -> (Vec<f32>, f64) {
    let hop = (audio.sample_rate as usize / 100).max(1);
    let energy = audio
        .samples
        .chunks(hop)
        .map(|c| (c.iter().map(|s| s * s).sum::<f32>() / c.len() as f32).sqrt())
        .collect();
    (energy, hop as f64 / audio.sample_rate as f64)
}

/// The shortest pause (10 ms frames) taken for the end of a sentence when words are said as
/// sentences in one run: espeak-ng pauses about 0.5 s between SSML sentences and under 0.05 s
/// inside a word.
const SENTENCE_PAUSE_FRAMES: usize = 15;

/// Seconds of speech in a word's energy frames (`step` seconds each): the frames above the
/// quiet threshold, at least one.
fn spoken_seconds(energy: &[f32], step: f64) -> f64 {
    let spoken: usize = islands(energy, 1).iter().map(|(a, b)| b - a).sum();
    spoken.max(1) as f64 * step
}

/// Stretches of speech (in 10 ms frames, end exclusive) separated by pauses of at least
/// `min_gap` frames.
fn islands(energy: &[f32], min_gap: usize) -> Vec<(usize, usize)> {
    let peak = energy.iter().copied().fold(0.0f32, f32::max);
    let threshold = peak * 0.02;
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut start = None;
    for (i, &e) in energy.iter().enumerate() {
        match (e > threshold, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, energy.len()));
    }
    let mut merged: Vec<(usize, usize)> = Vec::new();
    for (a, b) in out {
        match merged.last_mut() {
            Some(last) if a - last.1 < min_gap => last.1 = b,
            _ => merged.push((a, b)),
        }
    }
    merged
}

/// The words of a text that a TTS speaks: tokens with a letter or digit.
pub fn spoken_words(text: &str) -> Vec<&str> {
    text.split_whitespace()
        .filter(|w| w.chars().any(char::is_alphanumeric))
        .collect()
}

impl Tts {
    fn command(&self) -> Command {
        let mut c = Command::new(&self.program);
        c.arg("-v")
            .arg(&self.voice)
            .arg("-s")
            .arg(self.speed.to_string())
            .arg("-p")
            .arg(self.pitch.to_string())
            .arg("-z")
            .arg("--stdout")
            .arg("--stdin")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    }

    /// Speaks `text` into audio (no markup is interpreted).
    pub fn speak(&self, text: &str) -> Result<Audio, SpeechError> {
        self.run(self.command(), text)
    }

    /// Speaks SSML (`-m`): for text this module writes, never for a plan's words.
    fn speak_ssml(&self, ssml: &str) -> Result<Audio, SpeechError> {
        let mut command = self.command();
        command.arg("-m");
        self.run(command, ssml)
    }

    fn run(&self, mut command: Command, text: &str) -> Result<Audio, SpeechError> {
        let mut child = command.spawn().map_err(|e| {
            tts_error(format!(
                "cannot run {}: {e} (install the Debian package espeak-ng, or set RGVLMD_ESPEAK)",
                self.program.display()
            ))
        })?;
        if let Some(mut stdin) = child.stdin.take() {
            stdin
                .write_all(text.as_bytes())
                .map_err(|e| tts_error(format!("writing the text: {e}")))?;
        }
        let out = child
            .wait_with_output()
            .map_err(|e| tts_error(e.to_string()))?;
        if !out.status.success() {
            return Err(tts_error(format!(
                "exited with {}: {}",
                out.status,
                String::from_utf8_lossy(&out.stderr).trim()
            )));
        }
        parse_stream_wav(&out.stdout)
    }

    /// Speaks `text` and times its words.
    pub fn synthesize(&self, text: &str) -> Result<Utterance, SpeechError> {
        let words = spoken_words(text);
        if words.is_empty() {
            return Err(tts_error(format!("nothing to say in {text:?}")));
        }
        if let Some(c) = text.chars().find(|c| c.is_control() && !c.is_whitespace()) {
            return Err(tts_error(format!(
                "the text contains the control character {c:?}"
            )));
        }
        let (audio, weights) = self.speak_with_lone_lengths(text, &words)?;
        let (energy, step) = frame_energy(&audio);
        let speech = islands(&energy, 8);
        if speech.is_empty() {
            return Err(tts_error(format!(
                "espeak-ng produced silence for {text:?}"
            )));
        }
        let clauses = clause_ranges(&words);
        // With one stretch of speech per clause each clause is cut on its own; otherwise the
        // words are laid along all the stretches together, pauses left out.
        let spans: Vec<(Range<usize>, Stretches)> = if clauses.len() == speech.len()
            && clauses_fit_stretches(&clauses, &speech, &weights)
        {
            clauses
                .into_iter()
                .zip(speech.iter().map(|&s| vec![s]))
                .collect()
        } else {
            vec![(0..words.len(), speech.clone())]
        };
        let mut timed = Vec::with_capacity(words.len());
        for (range, islands) in spans {
            let bounds = word_bounds(&weights[range.clone()], &islands, &energy);
            for (k, i) in range.enumerate() {
                let (s, e) = (bounds[k] * step, bounds[k + 1] * step);
                timed.push(Word {
                    text: words[i].to_string(),
                    start: s,
                    end: e.max(s + step),
                });
            }
        }
        keep_ordered(&mut timed, step);
        // The last 10 ms frame may be partial: no word ends after the audio does.
        let duration = audio.samples.len() as f64 / audio.sample_rate.max(1) as f64;
        for w in &mut timed {
            w.end = w.end.min(duration);
            w.start = w.start.min(w.end);
        }
        Ok(Utterance {
            audio,
            words: timed,
        })
    }

    /// The utterance and the spoken length (seconds) of every word alone: all the words said
    /// as sentences of their own in one run beside the utterance's run, or, when that run's
    /// pauses do not part it into one stretch per word, each word in a run of its own.
    fn speak_with_lone_lengths(
        &self,
        text: &str,
        words: &[&str],
    ) -> Result<(Audio, Vec<f64>), SpeechError> {
        let (whole, joined) = std::thread::scope(|scope| {
            let whole = scope.spawn(|| self.speak(text));
            let joined = self.joined_lone_lengths(words);
            let whole = whole
                .join()
                .unwrap_or_else(|_| Err(tts_error("the synthesis thread panicked")));
            (whole, joined)
        });
        let lengths = match joined? {
            Some(lengths) => lengths,
            None => self.separate_lone_lengths(words)?,
        };
        Ok((whole?, lengths))
    }

    /// Every word's spoken length alone, from one run that says each word as an SSML sentence
    /// (`<s>`: a plain full stop after "a" reads as an initial, with no pause): the run
    /// parted at its sentence pauses, each part measured against its own peak as a word said
    /// alone is. None when the parts are not one per word (a word read as silence, or a
    /// pause inside one).
    fn joined_lone_lengths(&self, words: &[&str]) -> Result<Option<Vec<f64>>, SpeechError> {
        let sentences: String = words
            .iter()
            .map(|w| format!("<s>{}</s>", quick_xml::escape::escape(*w)))
            .collect();
        let audio = self.speak_ssml(&format!("<speak>{sentences}</speak>"))?;
        let (energy, step) = frame_energy(&audio);
        let parts = islands(&energy, SENTENCE_PAUSE_FRAMES);
        if parts.len() != words.len() {
            return Ok(None);
        }
        let lengths = parts
            .iter()
            .map(|&(a, b)| spoken_seconds(&energy[a..b], step))
            .collect();
        Ok(Some(lengths))
    }

    /// Every word's lone length, each word in a run of its own, the runs spread over a few
    /// threads (each espeak-ng run is mostly process start-up, so more runs than cores
    /// overlap well).
    fn separate_lone_lengths(&self, words: &[&str]) -> Result<Vec<f64>, SpeechError> {
        let lone_length = |w: &str| -> Result<f64, SpeechError> {
            let (energy, step) = frame_energy(&self.speak(w)?);
            Ok(spoken_seconds(&energy, step))
        };
        let threads = std::thread::available_parallelism()
            .map_or(2, |n| n.get() * 2)
            .clamp(2, 8);
        let per_thread = words.len().div_ceil(threads).max(1);
        let lone = std::thread::scope(|scope| {
            let parts: Vec<_> = words
                .chunks(per_thread)
                .map(|chunk| {
                    scope.spawn(move || chunk.iter().map(|w| lone_length(w)).collect::<Vec<_>>())
                })
                .collect();
            let mut lone: Vec<Result<f64, SpeechError>> = Vec::with_capacity(words.len());
            for part in parts {
                match part.join() {
                    Ok(lengths) => lone.extend(lengths),
                    Err(_) => lone.push(Err(tts_error("a synthesis thread panicked"))),
                }
            }
            lone
        });
        lone.into_iter().collect()
    }
}

/// Stretches of speech, each `(first, end)` in 10 ms frames, end exclusive.
type Stretches = Vec<(usize, usize)>;

/// Whether one stretch of speech per clause is a plausible reading: every clause spoken at
/// a pace within a factor of [`PACE_SPREAD`] of every other's (stretch length over the words'
/// lone lengths). A count that matches by chance (a pause inside one clause where another has
/// none) gives one clause several times its words' length and another a fraction of it.
fn clauses_fit_stretches(
    clauses: &[Range<usize>],
    speech: &[(usize, usize)],
    weights: &[f64],
) -> bool {
    let paces: Vec<f64> = clauses
        .iter()
        .zip(speech)
        .map(|(c, (a, b))| (b - a) as f64 / weights[c.clone()].iter().sum::<f64>().max(1e-9))
        .collect();
    let slowest = paces.iter().copied().fold(0.0, f64::max);
    let fastest = paces.iter().copied().fold(f64::INFINITY, f64::min);
    slowest <= PACE_SPREAD * fastest
}

/// How much faster one clause may be spoken than another before one stretch per clause is
/// taken for a chance match.
const PACE_SPREAD: f64 = 2.5;

/// Clauses: runs of words ending at punctuation (the last run ends with the last word).
fn clause_ranges(words: &[&str]) -> Vec<Range<usize>> {
    let mut clauses: Vec<Range<usize>> = Vec::new();
    let mut start = 0;
    for (i, w) in words.iter().enumerate() {
        if w.ends_with([',', '.', ';', ':', '?', '!']) || i + 1 == words.len() {
            clauses.push(start..i + 1);
            start = i + 1;
        }
    }
    clauses
}

/// The word boundaries (in energy frames) of stretches of speech `islands` (in order, end
/// exclusive): the words' lone lengths `weights` laid end to end along the stretches' spoken
/// frames only, so that no word falls into a pause between them (a bound that lands where one
/// stretch ends goes to the start of the next: the pause stays with the word before it), each
/// internal bound then moved to the quietest frame within 4 frames of its own stretch. One
/// more bound than there are words.
fn word_bounds(weights: &[f64], islands: &[(usize, usize)], energy: &[f32]) -> Vec<f64> {
    let total: f64 = weights.iter().sum();
    let spoken: usize = islands.iter().map(|(a, b)| b - a).sum();
    let (first, last_end) = (islands[0].0, islands[islands.len() - 1].1);
    // The stretch holding the spoken-frame offset `u`, and the frame it maps to.
    let locate = |u: f64| -> ((usize, usize), f64) {
        let mut before = 0.0;
        for &(a, b) in islands {
            let len = (b - a) as f64;
            if u < before + len {
                return ((a, b), a as f64 + (u - before));
            }
            before += len;
        }
        let end = islands[islands.len() - 1];
        (end, end.1 as f64)
    };
    let mut bounds = vec![first as f64];
    let mut acc = 0.0;
    for (k, &w) in weights.iter().enumerate() {
        acc += w;
        if k + 1 == weights.len() {
            bounds.push(last_end as f64);
            break;
        }
        let ((a, b), frame) = locate(spoken as f64 * acc / total);
        let centre = frame.round() as usize;
        let lo = centre.saturating_sub(4).max(a + 1);
        let hi = (centre + 4).min(b.saturating_sub(1));
        let quietest = (lo <= hi)
            .then(|| (lo..=hi).min_by(|&x, &y| energy[x].total_cmp(&energy[y])))
            .flatten();
        bounds.push(quietest.map_or(frame, |q| q as f64));
    }
    bounds
}

/// Snapping may cross two boundaries; moves starts and ends so that the times stay ordered
/// and every word lasts at least `step`.
fn keep_ordered(timed: &mut [Word], step: f64) {
    for i in 1..timed.len() {
        if timed[i].start < timed[i - 1].end {
            timed[i].start = timed[i - 1].end;
        }
        if timed[i].end <= timed[i].start {
            timed[i].end = timed[i].start + step;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_headers_parse_and_bad_streams_are_named() {
        let mut bytes = b"RIFF\xff\xff\xff\x7fWAVEfmt \x10\0\0\0\x01\0\x01\0\x22\x56\0\0\x44\xac\0\0\x02\0\x10\0data\xff\xff\xff\x7f".to_vec();
        bytes.extend_from_slice(&[0x00, 0x40, 0x00, 0xc0]);
        let a = parse_stream_wav(&bytes).unwrap();
        assert_eq!(a.sample_rate, 22050);
        assert_eq!(a.samples, vec![0.5, -0.5]);
        let e = parse_stream_wav(b"hello").unwrap_err().to_string();
        assert!(e.contains("not a WAV stream"), "{e}");
        let mut stereo = bytes.clone();
        stereo[22] = 2;
        let e = parse_stream_wav(&stereo).unwrap_err().to_string();
        assert!(e.contains("expected 16-bit mono PCM"), "{e}");
    }

    #[test]
    fn words_laid_along_several_stretches_never_fall_into_a_pause() {
        // Two stretches of speech with a 30-frame pause between them, and a clause count that
        // does not match (the fallback that put words on pauses before).
        let mut energy = vec![0.0f32; 130];
        for (i, e) in energy.iter_mut().enumerate() {
            if !(50..80).contains(&i) {
                *e = 1.0 + 0.1 * ((i * 7) % 5) as f32;
            }
        }
        let islands = [(0, 50), (80, 130)];
        for weights in [
            vec![1.0, 1.0, 1.0, 1.0],
            vec![3.0, 1.0, 0.5, 2.0, 1.0],
            vec![1.0, 2.0],
        ] {
            let bounds = word_bounds(&weights, &islands, &energy);
            assert_eq!(bounds.len(), weights.len() + 1);
            assert_eq!((bounds[0], bounds[weights.len()]), (0.0, 130.0));
            for pair in bounds.windows(2) {
                let (a, b) = (pair[0] as usize, pair[1] as usize);
                assert!(a < b, "{bounds:?}");
                assert!(
                    energy[a..b].iter().any(|&e| e > 0.0),
                    "a word on the pause: {bounds:?}"
                );
            }
        }
        // Half the words' length falls on each stretch: the middle bound is at the second
        // stretch's start (within the snap), not in the pause.
        let bounds = word_bounds(&[1.0, 1.0], &islands, &energy);
        assert!((80.0..=84.0).contains(&bounds[1]), "{bounds:?}");
    }

    #[test]
    fn one_stretch_per_clause_is_taken_only_at_similar_paces() {
        let clauses = [0..1, 1..3, 3..6];
        let weights = [0.3, 0.3, 0.4, 0.2, 0.2, 0.3];
        // Stretches in proportion to the clauses' words: a plausible match.
        assert!(clauses_fit_stretches(
            &clauses,
            &[(0, 30), (40, 110), (130, 200)],
            &weights
        ));
        // The second clause given five times its words' length, the third a fifth.
        assert!(!clauses_fit_stretches(
            &clauses,
            &[(0, 30), (40, 390), (400, 414)],
            &weights
        ));
    }

    #[test]
    fn islands_split_at_long_pauses_only() {
        let mut e = vec![0.0f32; 5];
        e.extend([1.0; 10]);
        e.extend([0.0; 3]);
        e.extend([1.0; 10]);
        e.extend([0.0; 12]);
        e.extend([1.0; 5]);
        assert_eq!(islands(&e, 8), vec![(5, 28), (40, 45)]);
        assert_eq!(islands(&e, 1).len(), 3);
    }

    #[test]
    fn one_run_of_lone_words_measures_them_as_separate_runs_do() {
        if Command::new("espeak-ng").arg("--version").output().is_err() {
            assert!(std::env::var_os("CI").is_none(), "CI installs espeak-ng");
            return;
        }
        let tts = Tts::default();
        let words = spoken_words(
            "Think about what the denominator asks you to keep, then add 3 of the tops: \
             strength, a, photosynthesis.",
        );
        let joined = tts
            .joined_lone_lengths(&words)
            .unwrap()
            .expect("one part per word");
        let separate = tts.separate_lone_lengths(&words).unwrap();
        for ((w, j), s) in words.iter().zip(&joined).zip(&separate) {
            assert!(
                (j - s).abs() <= 0.02 + 0.1 * s,
                "{w}: {j:.3} s in one run, {s:.3} s alone"
            );
        }
        // A word espeak-ng reads as silence leaves fewer parts than words: no lengths.
        assert!(
            tts.joined_lone_lengths(&["well", "--", "done"])
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn a_missing_program_is_a_clear_error() {
        let tts = Tts {
            program: "/nonexistent/espeak-ng".into(),
            ..Tts::default()
        };
        let e = tts.synthesize("Hello there").unwrap_err().to_string();
        assert!(e.contains("install the Debian package espeak-ng"), "{e}");
        assert!(Tts::default().synthesize(" ... ").is_err());
    }
}
