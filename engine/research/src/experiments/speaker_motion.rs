//! How a packed corpus's speakers move: the mean speed and RMS jerk of each speaker's motion,
//! measured on the windows the evaluation's jerk ratio reads (the seconds after a seed prefix,
//! in body sizes), so that a ratio that moves between splits can be told apart from a model
//! that changed: the splits are split by speaker, and speakers differ in how sharply they
//! move.

use engine_model::corpus::{CorpusError, PackedCorpus, Split};
use engine_model::metrics::motion_stats;

use super::interval::normal_mean_interval;
use super::probe::CorpusMotion;

/// One speaker's motion.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeakerMotion {
    /// The speaker id the corpus stores.
    pub speaker: u32,
    /// The split the speaker's clips belong to (the first clip's, for an unsplit corpus train).
    pub split: Split,
    /// Clips of the speaker.
    pub clips: usize,
    /// Windows measured.
    pub windows: usize,
    /// Mean speed over the windows (body sizes per second).
    pub speed: f64,
    /// Mean RMS jerk over the windows (body sizes per second cubed), as the jerk ratio's
    /// denominator averages it.
    pub jerk: f64,
    /// 95% interval of that mean (normal approximation over windows).
    pub jerk_interval: (f64, f64),
}

/// Every speaker's motion, measured on consecutive windows of `length` frames after the first
/// `seed_frames` of each clip (a clip too short for one window adds none), in speaker order.
pub fn motion_by_speaker(
    corpus: &PackedCorpus,
    seed_frames: usize,
    length: usize,
) -> Result<Vec<SpeakerMotion>, CorpusError> {
    if length < 4 {
        return Err(CorpusError::Layout {
            path: "packed corpus".into(),
            message: format!("a window of {length} frames has no jerk: at least 4 are needed"),
        });
    }
    let decoder = CorpusMotion::of(corpus)?;
    let fps = corpus.representation.fps;
    let mut speakers: Vec<u32> = corpus.clips.iter().map(|c| c.speaker_id).collect();
    speakers.sort_unstable();
    speakers.dedup();
    let mut out = Vec::with_capacity(speakers.len());
    for speaker in speakers {
        let clips: Vec<_> = corpus
            .clips
            .iter()
            .filter(|c| c.speaker_id == speaker)
            .collect();
        let (mut speeds, mut jerks) = (Vec::new(), Vec::new());
        for clip in &clips {
            let trajectories = decoder.trajectories(clip)?;
            for window in trajectories
                .get(seed_frames..)
                .unwrap_or(&[])
                .chunks(length)
            {
                if window.len() == length {
                    let stats = motion_stats(window, fps);
                    speeds.push(stats.velocity);
                    jerks.push(stats.jerk);
                }
            }
        }
        out.push(SpeakerMotion {
            speaker,
            split: clips[0].split,
            clips: clips.len(),
            windows: jerks.len(),
            speed: mean(&speeds),
            jerk: mean(&jerks),
            jerk_interval: normal_mean_interval(&jerks),
        });
    }
    Ok(out)
}

/// The table of [`motion_by_speaker`], one speaker a row, then each split's mean over its
/// windows and its jerk against the training speakers'.
pub fn speaker_table(rows: &[SpeakerMotion]) -> String {
    let mut out = String::from(
        "speaker  split  clips  windows  speed (body/s)  RMS jerk (body/s^3)  95% interval\n",
    );
    for r in rows {
        out.push_str(&format!(
            "{:>7}  {:<5}  {:>5}  {:>7}  {:>14.3}  {:>19.1}  [{:.1}, {:.1}]\n",
            r.speaker,
            r.split,
            r.clips,
            r.windows,
            r.speed,
            r.jerk,
            r.jerk_interval.0,
            r.jerk_interval.1
        ));
    }
    let of_split = |split: Split| {
        let (windows, jerk, speed) =
            rows.iter()
                .filter(|r| r.split == split)
                .fold((0usize, 0.0, 0.0), |(n, j, s), r| {
                    let w = r.windows as f64;
                    (n + r.windows, j + r.jerk * w, s + r.speed * w)
                });
        (windows > 0).then(|| (jerk / windows as f64, speed / windows as f64))
    };
    let train = of_split(Split::Train);
    for split in Split::ALL {
        if let Some((jerk, speed)) = of_split(split) {
            let against = match (split, train) {
                (Split::Train, _) | (_, None) => String::new(),
                (_, Some((train_jerk, _))) => {
                    format!(", {:.2} times the training speakers'", jerk / train_jerk)
                }
            };
            out.push_str(&format!(
                "{split}: speed {speed:.3}, RMS jerk {jerk:.1}{against}\n"
            ));
        }
    }
    out
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(speaker: u32, split: Split, windows: usize, jerk: f64) -> SpeakerMotion {
        SpeakerMotion {
            speaker,
            split,
            clips: 1,
            windows,
            speed: 1.0,
            jerk,
            jerk_interval: (jerk, jerk),
        }
    }

    #[test]
    fn the_table_weighs_each_split_by_its_windows_and_compares_it_with_train() {
        let rows = [
            row(1, Split::Train, 3, 100.0),
            row(2, Split::Train, 1, 200.0),
            row(8, Split::Dev, 2, 100.0),
            row(9, Split::Test, 2, 250.0),
        ];
        let table = speaker_table(&rows);
        // Train: (3 x 100 + 200) / 4 = 125; dev 100 / 125 = 0.80; test 250 / 125 = 2.00.
        assert!(
            table.contains("train: speed 1.000, RMS jerk 125.0\n"),
            "{table}"
        );
        assert!(
            table.contains("dev: speed 1.000, RMS jerk 100.0, 0.80 times"),
            "{table}"
        );
        assert!(
            table.contains("test: speed 1.000, RMS jerk 250.0, 2.00 times"),
            "{table}"
        );
    }
}
