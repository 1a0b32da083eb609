//! Audio: WAV reading and frame-aligned acoustic features at the motion frame rate (paper
//! 3.4.2): MFCC 40, log-mel 64, prosody 4 (pitch, energy and their changes) and an onset flag.
//!
//! Framing follows python_speech_features (pre-emphasis 0.97, frames of `window` seconds every
//! `1 / fps` seconds from t = 0, a rectangular window, power spectrum |FFT|^2 / nfft, triangular
//! mel filters on FFT bins, natural log, orthonormal DCT-II, cepstral lifter 22), so the
//! features can be checked against it.

use std::path::Path;

use realfft::RealFftPlanner;

use super::SpeechError;

/// Mono audio samples in [-1, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Audio {
    /// Samples per second.
    pub sample_rate: u32,
    /// Mono samples.
    pub samples: Vec<f32>,
}

impl Audio {
    /// Duration in seconds.
    pub fn duration(&self) -> f64 {
        self.samples.len() as f64 / self.sample_rate as f64
    }
}

/// Reads a PCM WAV file (8, 16, 24 or 32-bit integer, or 32-bit float; channels averaged).
pub fn read_wav(path: &Path) -> Result<Audio, SpeechError> {
    read_wav_channels(path).map(|(audio, _)| audio)
}

/// [`read_wav`] with the file's channel count (before they were averaged).
pub(crate) fn read_wav_channels(path: &Path) -> Result<(Audio, u16), SpeechError> {
    let file = std::fs::File::open(path).map_err(|e| SpeechError::Audio {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    decode_wav(std::io::BufReader::new(file), &path.display().to_string())
}

/// [`read_wav`] on the bytes of a WAV file called `source` in errors.
pub fn parse_wav(bytes: &[u8], source: &str) -> Result<Audio, SpeechError> {
    decode_wav(std::io::Cursor::new(bytes), source).map(|(audio, _)| audio)
}

fn decode_wav<R: std::io::Read>(input: R, source: &str) -> Result<(Audio, u16), SpeechError> {
    let err = |message: String| SpeechError::Audio {
        file: source.to_string(),
        message,
    };
    let mut reader = hound::WavReader::new(input).map_err(|e| err(e.to_string()))?;
    let spec = reader.spec();
    if spec.sample_rate == 0 {
        return Err(err("the WAV header gives a sample rate of 0".into()));
    }
    let channels = spec.channels.max(1) as usize;
    let interleaved: Vec<f32> = match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, 32) => reader
            .samples::<f32>()
            .collect::<Result<_, _>>()
            .map_err(|e| err(e.to_string()))?,
        (hound::SampleFormat::Int, bits @ (8 | 16 | 24 | 32)) => {
            let scale = 1.0 / (1u64 << (bits - 1)) as f32;
            reader
                .samples::<i32>()
                .map(|s| s.map(|v| v as f32 * scale))
                .collect::<Result<_, _>>()
                .map_err(|e| err(e.to_string()))?
        }
        (format, bits) => {
            return Err(err(format!(
                "unsupported WAV format: {bits}-bit {format:?} (supported: 8/16/24/32-bit PCM, 32-bit float)"
            )));
        }
    };
    if interleaved.is_empty() {
        return Err(err("the WAV file holds no samples".into()));
    }
    let samples = interleaved
        .chunks(channels)
        .map(|c| c.iter().sum::<f32>() / c.len() as f32)
        .collect();
    Ok((
        Audio {
            sample_rate: spec.sample_rate,
            samples,
        },
        spec.channels,
    ))
}

/// Feature settings.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureParams {
    /// Frames per second (the motion frame rate).
    pub fps: f64,
    /// Analysis window, seconds.
    pub window: f64,
    /// FFT size (a window longer than this is truncated, as python_speech_features does).
    pub nfft: usize,
    /// Mel filters for log-mel.
    pub mels: usize,
    /// MFCC coefficients (from a bank of `mels` filters).
    pub mfcc: usize,
    /// Pre-emphasis factor.
    pub preemphasis: f32,
    /// Cepstral lifter.
    pub lifter: f64,
}

impl Default for FeatureParams {
    fn default() -> Self {
        FeatureParams {
            fps: 30.0,
            window: 0.05,
            nfft: 2048,
            mels: 64,
            mfcc: 40,
            preemphasis: 0.97,
            lifter: 22.0,
        }
    }
}

/// Frame-aligned acoustic features, one row per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct AudioFeatures {
    /// Frames.
    pub frames: usize,
    /// MFCC (frames x mfcc).
    pub mfcc: Vec<Vec<f64>>,
    /// Log-mel energies (frames x mels).
    pub log_mel: Vec<Vec<f64>>,
    /// Pitch (Hz, 0 when unvoiced), log energy, and their frame-to-frame changes.
    pub prosody: Vec<[f64; 4]>,
    /// 1 on frames where an onset (a rise of spectral flux) starts.
    pub onset: Vec<f64>,
}

fn hz_to_mel(hz: f64) -> f64 {
    2595.0 * (1.0 + hz / 700.0).log10()
}

fn mel_to_hz(mel: f64) -> f64 {
    700.0 * (10f64.powf(mel / 2595.0) - 1.0)
}

/// Triangular mel filters on FFT bins, as python_speech_features builds them, kept sparse:
/// the first bin each filter covers and its weights from there.
fn mel_filters(mels: usize, nfft: usize, sample_rate: u32) -> Vec<(usize, Vec<f64>)> {
    dense_mel_filters(mels, nfft, sample_rate)
        .into_iter()
        .map(|f| {
            let first = f.iter().position(|w| *w > 0.0).unwrap_or(0);
            let last = f.iter().rposition(|w| *w > 0.0).map_or(first, |l| l + 1);
            (first, f[first..last].to_vec())
        })
        .collect()
}

fn dense_mel_filters(mels: usize, nfft: usize, sample_rate: u32) -> Vec<Vec<f64>> {
    let high = hz_to_mel(sample_rate as f64 / 2.0);
    let points: Vec<usize> = (0..mels + 2)
        .map(|k| {
            ((nfft + 1) as f64 * mel_to_hz(high * k as f64 / (mels + 1) as f64)
                / sample_rate as f64)
                .floor() as usize
        })
        .collect();
    (0..mels)
        .map(|j| {
            let mut f = vec![0.0; nfft / 2 + 1];
            let (a, b, c) = (points[j], points[j + 1], points[j + 2]);
            for (i, v) in f.iter_mut().enumerate() {
                if i >= a && i < b && b > a {
                    *v = (i - a) as f64 / (b - a) as f64;
                } else if i >= b && i < c && c > b {
                    *v = (c - i) as f64 / (c - b) as f64;
                }
            }
            f
        })
        .collect()
}

/// Number of frames python_speech_features makes of `n` samples.
fn frame_count(n: usize, len: usize, step: usize) -> usize {
    if n <= len {
        1
    } else {
        1 + (n - len).div_ceil(step)
    }
}

/// Computes the features of `audio`; `frames` fixes the row count (padding with the last
/// frame's silence-like values or truncating), so the features line up with a motion clip.
pub fn features(
    audio: &Audio,
    params: &FeatureParams,
    frames: Option<usize>,
) -> Result<AudioFeatures, SpeechError> {
    let sr = audio.sample_rate;
    let bad = |message: String| SpeechError::Audio {
        file: "audio".into(),
        message,
    };
    check_feature_input(audio, params)?;
    let len = ((params.window * sr as f64) + 0.5).floor() as usize;
    let step = ((sr as f64 / params.fps) + 0.5).floor() as usize;
    let emphasised = preemphasise(&audio.samples, params.preemphasis);
    let natural = frame_count(emphasised.len(), len, step);
    let total = frames.unwrap_or(natural);
    let filters = mel_filters(params.mels, params.nfft, sr);
    let dct = dct_matrix(params);
    let decimation = (sr / 8000).max(1) as usize;
    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(params.nfft);
    let mut input = fft.make_input_vec();
    let mut spectrum = fft.make_output_vec();
    let (mut mfcc, mut log_mel, mut prosody, mut flux) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut previous_power: Option<Vec<f64>> = None;
    let mut previous: Option<(f64, f64)> = None;
    for k in 0..total {
        let start = k * step;
        for (i, slot) in input.iter_mut().enumerate() {
            *slot = if i < len {
                emphasised.get(start + i).copied().unwrap_or(0.0) as f64
            } else {
                0.0
            };
        }
        fft.process(&mut input, &mut spectrum)
            .map_err(|e| bad(e.to_string()))?;
        let power: Vec<f64> = spectrum
            .iter()
            .map(|c| c.norm_sqr() / params.nfft as f64)
            .collect();
        let energies = log_mel_energies(&filters, &power);
        let cepstrum: Vec<f64> = dct
            .iter()
            .map(|row| row.iter().zip(&energies).map(|(a, b)| a * b).sum())
            .collect();
        let (pitch, energy) = frame_pitch_and_energy(audio, start, len, decimation);
        let (dp, de) = previous.map_or((0.0, 0.0), |(p, e)| (pitch - p, energy - e));
        previous = Some((pitch, energy));
        prosody.push([pitch, energy, dp, de]);
        flux.push(spectral_flux(&power, previous_power.as_deref()));
        previous_power = Some(power);
        mfcc.push(cepstrum);
        log_mel.push(energies);
    }
    Ok(AudioFeatures {
        frames: total,
        mfcc,
        log_mel,
        prosody,
        onset: onsets(&flux),
    })
}

/// Refuses empty audio and feature settings that cannot be computed (more MFCCs than mel
/// filters, no filters, a transform shorter than 2, a frame rate that is not positive).
fn check_feature_input(audio: &Audio, params: &FeatureParams) -> Result<(), SpeechError> {
    let bad = |message: String| SpeechError::Audio {
        file: "audio".into(),
        message,
    };
    if audio.sample_rate == 0 || audio.samples.is_empty() {
        return Err(bad("empty audio".into()));
    }
    if params.mfcc > params.mels
        || params.mels == 0
        || params.nfft < 2
        || params.fps.is_nan()
        || params.fps <= 0.0
    {
        return Err(bad(format!(
            "bad feature settings: {} MFCCs from {} mel filters, nfft {}, fps {}",
            params.mfcc, params.mels, params.nfft, params.fps
        )));
    }
    Ok(())
}

/// The pre-emphasised signal `x[n] - coefficient * x[n - 1]` (the first sample kept as it
/// is); `samples` must not be empty.
fn preemphasise(samples: &[f32], coefficient: f32) -> Vec<f32> {
    let mut emphasised = Vec::with_capacity(samples.len());
    emphasised.push(samples[0]);
    for w in samples.windows(2) {
        emphasised.push(w[1] - coefficient * w[0]);
    }
    emphasised
}

/// The orthonormal DCT-II from log-mel energies to MFCCs, with sinusoidal liftering:
/// `params.mfcc` rows of `params.mels` weights.
fn dct_matrix(params: &FeatureParams) -> Vec<Vec<f64>> {
    let m = params.mels as f64;
    (0..params.mfcc)
        .map(|n| {
            let scale = if n == 0 {
                (1.0 / m).sqrt()
            } else {
                (2.0 / m).sqrt()
            };
            let lifter =
                1.0 + params.lifter / 2.0 * (std::f64::consts::PI * n as f64 / params.lifter).sin();
            (0..params.mels)
                .map(|j| {
                    scale
                        * lifter
                        * (std::f64::consts::PI * n as f64 * (2 * j + 1) as f64 / (2.0 * m)).cos()
                })
                .collect()
        })
        .collect()
}

/// The natural log of each mel filter's energy in a power spectrum (floored at machine
/// epsilon).
fn log_mel_energies(filters: &[(usize, Vec<f64>)], power: &[f64]) -> Vec<f64> {
    filters
        .iter()
        .map(|(first, w)| {
            w.iter()
                .zip(&power[*first..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                .max(f64::EPSILON)
                .ln()
        })
        .collect()
}

/// Pitch and log energy of the frame of `len` samples at `start`, from the raw (not
/// pre-emphasised) samples; pitch on the frame decimated by `decimation` (averaging, to about
/// 8 kHz), which keeps 70-400 Hz and costs a ninth.
fn frame_pitch_and_energy(
    audio: &Audio,
    start: usize,
    len: usize,
    decimation: usize,
) -> (f64, f64) {
    let raw: Vec<f64> = (0..len)
        .map(|i| audio.samples.get(start + i).copied().unwrap_or(0.0) as f64)
        .collect();
    let energy = (raw.iter().map(|v| v * v).sum::<f64>() / len.max(1) as f64)
        .max(1e-10)
        .ln();
    let decimated: Vec<f64> = raw
        .chunks(decimation)
        .map(|c| c.iter().sum::<f64>() / c.len() as f64)
        .collect();
    let pitch = pitch_autocorrelation(&decimated, audio.sample_rate / decimation as u32);
    (pitch, energy)
}

/// Spectral flux: the summed rise of the magnitude spectrum since the previous frame (0 for
/// the first frame).
fn spectral_flux(power: &[f64], previous: Option<&[f64]>) -> f64 {
    previous.map_or(0.0, |p| {
        power
            .iter()
            .zip(p)
            .map(|(a, b)| (a.sqrt() - b.sqrt()).max(0.0))
            .sum::<f64>()
    })
}

/// Onsets: 1 at the local maxima of spectral flux above its mean plus one standard
/// deviation, 0 elsewhere.
fn onsets(flux: &[f64]) -> Vec<f64> {
    let mean = flux.iter().sum::<f64>() / flux.len().max(1) as f64;
    let sd =
        (flux.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / flux.len().max(1) as f64).sqrt();
    (0..flux.len())
        .map(|k| {
            let peak = flux[k] > mean + sd
                && (k == 0 || flux[k] >= flux[k - 1])
                && (k + 1 == flux.len() || flux[k] >= flux[k + 1]);
            if peak { 1.0 } else { 0.0 }
        })
        .collect()
}

/// Fundamental frequency of a frame by normalised autocorrelation between 70 and 400 Hz;
/// 0 when the frame is unvoiced (peak correlation below 0.5 or silence).
fn pitch_autocorrelation(frame: &[f64], sample_rate: u32) -> f64 {
    let energy: f64 = frame.iter().map(|v| v * v).sum();
    if energy < 1e-6 {
        return 0.0;
    }
    let (lo, hi) = (
        (sample_rate as f64 / 400.0) as usize,
        (sample_rate as f64 / 70.0) as usize,
    );
    let mut best = (0.0, 0usize);
    for lag in lo.max(1)..hi.min(frame.len() / 2) {
        let r: f64 = frame[..frame.len() - lag]
            .iter()
            .zip(&frame[lag..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / energy;
        if r > best.0 {
            best = (r, lag);
        }
    }
    if best.0 < 0.5 || best.1 == 0 {
        0.0
    } else {
        sample_rate as f64 / best.1 as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(hz: f64, seconds: f64, sr: u32) -> Audio {
        let n = (seconds * sr as f64) as usize;
        Audio {
            sample_rate: sr,
            samples: (0..n)
                .map(|i| (0.5 * (std::f64::consts::TAU * hz * i as f64 / sr as f64).sin()) as f32)
                .collect(),
        }
    }

    #[test]
    fn pitch_of_a_tone_and_silence() {
        let f = features(&tone(200.0, 1.0, 16000), &FeatureParams::default(), None).unwrap();
        let voiced: Vec<f64> = f
            .prosody
            .iter()
            .map(|p| p[0])
            .filter(|p| *p > 0.0)
            .collect();
        assert!(voiced.len() > 20);
        assert!(voiced.iter().all(|p| (p - 200.0).abs() < 5.0), "{voiced:?}");
        let silent = Audio {
            sample_rate: 16000,
            samples: vec![0.0; 16000],
        };
        let f = features(&silent, &FeatureParams::default(), Some(30)).unwrap();
        assert!(f.prosody.iter().all(|p| p[0] == 0.0));
        assert_eq!(f.frames, 30);
        assert!(f.mfcc.iter().flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn frame_count_matches_the_motion_rate() {
        let f = features(&tone(300.0, 2.0, 24000), &FeatureParams::default(), None).unwrap();
        assert_eq!(f.frames, 1 + (48000 - 1200usize).div_ceil(800));
        assert_eq!(f.mfcc[0].len(), 40);
        assert_eq!(f.log_mel[0].len(), 64);
    }

    #[test]
    fn a_click_is_an_onset() {
        let mut a = Audio {
            sample_rate: 16000,
            samples: vec![0.0; 32000],
        };
        for i in 16000..16400 {
            a.samples[i] = if i % 2 == 0 { 0.8 } else { -0.8 };
        }
        let f = features(&a, &FeatureParams::default(), None).unwrap();
        let onsets: Vec<usize> = (0..f.frames).filter(|&k| f.onset[k] > 0.0).collect();
        // The click starts at 1.0 s; frame 29 (from 0.967 s, 50 ms long) is the first to hold it.
        assert_eq!(onsets, vec![29]);
    }
}
