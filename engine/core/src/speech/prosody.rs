//! Prosodic events of an utterance measured from its pitch and energy contours: prominences
//! (energy peaks, raised where the pitch is high, as pitch accents are) and pauses. The
//! procedural corpus places its strokes on them, and the evaluation scores motion beats
//! against them, so both read the same events from the same contours.

/// A prominent moment of the speech.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prominence {
    /// Seconds from the start.
    pub time: f64,
    /// How prominent, 0 (barely above the utterance's mean) to 1 (the strongest peaks).
    pub strength: f64,
}

/// A silent stretch between speech.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pause {
    /// First silent second.
    pub start: f64,
    /// Where the speech resumes.
    pub end: f64,
}

/// The prosodic events of an utterance.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ProsodicEvents {
    /// Prominences in time order.
    pub prominences: Vec<Prominence>,
    /// Pauses inside the speech (not the silence before or after it), in time order.
    pub pauses: Vec<Pause>,
}

/// Frames quieter than the loud frames by more than this many decibels are silence.
const SILENCE_DB: f64 = 30.0;
/// Shortest silence counted as a pause (s).
const SHORTEST_PAUSE: f64 = 0.15;
/// A prominence is the salience maximum within this many seconds either side.
const PEAK_RADIUS: f64 = 0.2;
/// Salience (in standard deviations of the speech's energy) a prominence must exceed.
const PEAK_FLOOR: f64 = 0.4;
/// Weight of the pitch's rise above the speaker's median (per octave) in the salience.
const PITCH_WEIGHT: f64 = 1.5;

/// The events of contours sampled at `fps`: `pitch` in Hz (0 where unvoiced) and `energy` as
/// the natural log of the frame power, as [`crate::speech::features`] gives them.
pub fn prosodic_events(pitch: &[f64], energy: &[f64], fps: f64) -> ProsodicEvents {
    let n = pitch.len().min(energy.len());
    if n < 3 || fps.is_nan() || fps <= 0.0 {
        return ProsodicEvents::default();
    }
    let loud = percentile(&energy[..n], 0.95);
    let floor = loud - SILENCE_DB / 10.0 * std::f64::consts::LN_10;
    let speech: Vec<bool> = energy[..n].iter().map(|&e| e > floor).collect();
    let smoothed = moving_average(&energy[..n], ((0.03 * fps).round() as usize).max(1));
    let spoken: Vec<f64> = (0..n).filter(|&f| speech[f]).map(|f| smoothed[f]).collect();
    if spoken.len() < 2 {
        return ProsodicEvents::default();
    }
    let mean = spoken.iter().sum::<f64>() / spoken.len() as f64;
    let sd = (spoken.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / spoken.len() as f64)
        .sqrt()
        .max(1e-6);
    let mut voiced: Vec<f64> = pitch[..n].iter().copied().filter(|&p| p > 0.0).collect();
    voiced.sort_by(f64::total_cmp);
    let median = voiced.get(voiced.len() / 2).copied().unwrap_or(0.0);
    let salience: Vec<f64> = (0..n)
        .map(|f| {
            if !speech[f] {
                return f64::NEG_INFINITY;
            }
            let rise = if pitch[f] > 0.0 && median > 0.0 {
                (pitch[f] / median).log2().max(0.0)
            } else {
                0.0
            };
            (smoothed[f] - mean) / sd + PITCH_WEIGHT * rise
        })
        .collect();
    ProsodicEvents {
        prominences: peaks(&salience, fps),
        pauses: pauses(&speech, fps),
    }
}

/// The local maxima of `salience` above the floor, each the largest within the peak radius.
fn peaks(salience: &[f64], fps: f64) -> Vec<Prominence> {
    let radius = ((PEAK_RADIUS * fps).round() as usize).max(1);
    let n = salience.len();
    (0..n)
        .filter(|&f| {
            let v = salience[f];
            v > PEAK_FLOOR
                && (f.saturating_sub(radius)..(f + radius + 1).min(n))
                    .all(|g| salience[g] < v || (salience[g] == v && g >= f))
        })
        .map(|f| Prominence {
            time: f as f64 / fps,
            strength: ((salience[f] - PEAK_FLOOR) / 2.5).clamp(0.0, 1.0),
        })
        .collect()
}

/// The silent runs of at least [`SHORTEST_PAUSE`] between the first and last speech frames.
fn pauses(speech: &[bool], fps: f64) -> Vec<Pause> {
    let (Some(first), Some(last)) = (
        speech.iter().position(|&s| s),
        speech.iter().rposition(|&s| s),
    ) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let mut f = first;
    while f < last {
        if speech[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < last && !speech[f] {
            f += 1;
        }
        if (f - start) as f64 / fps >= SHORTEST_PAUSE {
            out.push(Pause {
                start: start as f64 / fps,
                end: f as f64 / fps,
            });
        }
    }
    out
}

fn percentile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn moving_average(values: &[f64], half: usize) -> Vec<f64> {
    (0..values.len())
        .map(|f| {
            let window = &values[f.saturating_sub(half)..(f + half + 1).min(values.len())];
            window.iter().sum::<f64>() / window.len() as f64
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Contours at 100 fps: speech from 0.2 s to 2.8 s with a pause from 1.2 to 1.6 s,
    /// energy bumps at the given times, pitch 120 Hz where voiced.
    fn contours(bumps: &[(f64, f64)]) -> (Vec<f64>, Vec<f64>) {
        let fps = 100.0;
        let (mut pitch, mut energy) = (Vec::new(), Vec::new());
        for f in 0..300 {
            let t = f as f64 / fps;
            let voiced = (0.2..2.8).contains(&t) && !(1.2..1.6).contains(&t);
            let bump: f64 = bumps
                .iter()
                .map(|&(at, h)| h * (-((t - at) / 0.05).powi(2)).exp())
                .sum();
            energy.push(if voiced { -6.0 + bump } else { -23.0 });
            pitch.push(if voiced { 120.0 } else { 0.0 });
        }
        (pitch, energy)
    }

    #[test]
    fn energy_peaks_are_prominences_and_silences_pauses() {
        let (pitch, energy) = contours(&[(0.5, 2.0), (0.9, 1.0), (2.0, 3.0)]);
        let events = prosodic_events(&pitch, &energy, 100.0);
        let times: Vec<f64> = events.prominences.iter().map(|p| p.time).collect();
        assert_eq!(times.len(), 3, "{times:?}");
        for (t, want) in times.iter().zip([0.5, 0.9, 2.0]) {
            assert!((t - want).abs() < 0.02, "{times:?}");
        }
        let s: Vec<f64> = events.prominences.iter().map(|p| p.strength).collect();
        assert!(
            s[2] > s[0] && s[0] > s[1],
            "stronger bumps are stronger: {s:?}"
        );
        assert_eq!(events.pauses.len(), 1, "{:?}", events.pauses);
        let p = events.pauses[0];
        assert!(
            (p.start - 1.2).abs() < 0.02 && (p.end - 1.6).abs() < 0.02,
            "{p:?}"
        );
    }

    #[test]
    fn a_pitch_rise_makes_an_equal_energy_peak_more_prominent() {
        let (mut pitch, energy) = contours(&[(0.5, 1.0), (2.0, 1.0)]);
        for (f, p) in pitch.iter_mut().enumerate() {
            if (190..=210).contains(&f) {
                *p = 180.0;
            }
        }
        let events = prosodic_events(&pitch, &energy, 100.0);
        let s: Vec<f64> = events.prominences.iter().map(|p| p.strength).collect();
        assert_eq!(s.len(), 2, "{:?}", events.prominences);
        assert!(s[1] > s[0] + 0.2, "{s:?}");
    }

    #[test]
    fn flat_or_silent_contours_have_no_events() {
        let flat = prosodic_events(&[100.0; 50], &[-5.0; 50], 100.0);
        assert!(
            flat.prominences.is_empty() && flat.pauses.is_empty(),
            "{flat:?}"
        );
        let silent = prosodic_events(&[0.0; 50], &[-23.0; 50], 100.0);
        assert!(silent.prominences.is_empty());
        assert_eq!(prosodic_events(&[], &[], 100.0), ProsodicEvents::default());
    }
}
