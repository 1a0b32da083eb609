//! CMU-MultimodalSDK computational sequences (`.csd`, HDF5) and CMU-MOSEI segments.
//!
//! A `.csd` file has one root group named after the stream, with
//! `<root>/data/<video_id>/features` (N x D float) and `<root>/data/<video_id>/intervals`
//! (N x 2 seconds). The label stream has 7 columns: sentiment in [-3, 3], then happy, sad,
//! anger, surprise, disgust and fear intensities in [0, 3]; its intervals are the segments.
//! Each stream is aligned to the label segments by mean and standard-deviation pooling over
//! the frames that overlap the segment (GloVe 300 -> 600, COVAREP 74 -> 148, OpenFace2
//! 713 -> 1426), and the reliability of a modality in a segment is the share of its frames
//! there whose features are finite and not all zero (0 when it has no frames there).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::gbdt::Matrix;
use super::{Dataset, MODALITIES};

/// Errors reading MOSEI-layout data.
#[derive(Debug, thiserror::Error)]
pub enum CsdError {
    /// The HDF5 library failed on a file.
    #[error("{file}: {message}")]
    Hdf5 {
        /// The file.
        file: String,
        /// What failed.
        message: String,
    },
    /// A file of the wrong layout.
    #[error("{file}: {message}")]
    Layout {
        /// The file.
        file: String,
        /// What is missing or wrong.
        message: String,
    },
    /// A file refused by its isolated trial read.
    #[error(transparent)]
    Trial(#[from] engine_core::sandbox::TrialError),
}

/// One video's frames of a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// N x D features, row after row.
    pub features: Vec<f32>,
    /// N intervals (start, end) in seconds.
    pub intervals: Vec<[f64; 2]>,
}

/// A computational sequence: its name, feature width and videos.
#[derive(Debug, Clone, PartialEq)]
pub struct Stream {
    /// The root group's name.
    pub name: String,
    /// Feature dimension D.
    pub dim: usize,
    /// Sequences by video id.
    pub videos: BTreeMap<String, Sequence>,
}

fn h5err(file: &Path) -> impl Fn(hdf5::Error) -> CsdError + '_ {
    move |e| CsdError::Hdf5 {
        file: file.display().to_string(),
        message: e.to_string(),
    }
}

/// Reads a `.csd` stream, first in an isolated child ([`engine_core::sandbox`]), so a damaged file
/// that crashes libhdf5 is an error, not a crash of this process.
pub fn read_stream(path: &Path) -> Result<Stream, CsdError> {
    engine_core::sandbox::trial_read(path, || read_stream_here(path).map(drop))?;
    read_stream_here(path)
}

/// [`read_stream`] in this process.
fn read_stream_here(path: &Path) -> Result<Stream, CsdError> {
    let err = h5err(path);
    let layout = |message: String| CsdError::Layout {
        file: path.display().to_string(),
        message,
    };
    let file = engine_core::io::open_hdf5(path).map_err(&err)?;
    let roots = file.member_names().map_err(&err)?;
    let [name] = roots.as_slice() else {
        return Err(layout(format!(
            "expected one root group (the stream), found {roots:?}"
        )));
    };
    let root = file.group(name).map_err(&err)?;
    if !root.link_exists("data") {
        return Err(layout(format!("group `{name}` has no `data` group")));
    }
    let data = root.group("data").map_err(&err)?;
    let mut videos = BTreeMap::new();
    let mut dim = None;
    for video in data.member_names().map_err(&err)? {
        let group = data.group(&video).map_err(&err)?;
        for needed in ["features", "intervals"] {
            if !group.link_exists(needed) {
                return Err(layout(format!(
                    "{name}/data/{video} has no `{needed}` dataset"
                )));
            }
        }
        let features = group.dataset("features").map_err(&err)?;
        let intervals = group.dataset("intervals").map_err(&err)?;
        let (fshape, ishape) = (features.shape(), intervals.shape());
        if fshape.len() != 2 || ishape.len() != 2 || ishape[1] != 2 || fshape[0] != ishape[0] {
            return Err(layout(format!(
                "{name}/data/{video}: features {fshape:?} and intervals {ishape:?} must be N x D and N x 2"
            )));
        }
        if *dim.get_or_insert(fshape[1]) != fshape[1] {
            return Err(layout(format!(
                "{name}/data/{video}: {} features, other videos have {}",
                fshape[1],
                dim.unwrap_or(0)
            )));
        }
        let values: Vec<f32> = features.read_raw().map_err(&err)?;
        let times: Vec<f64> = intervals.read_raw().map_err(&err)?;
        videos.insert(
            video,
            Sequence {
                features: values,
                intervals: times.chunks_exact(2).map(|c| [c[0], c[1]]).collect(),
            },
        );
    }
    Ok(Stream {
        name: name.clone(),
        dim: dim.unwrap_or(0),
        videos,
    })
}

/// Writes a `.csd` stream (through a temporary file and a rename).
pub fn write_stream(path: &Path, stream: &Stream) -> Result<(), CsdError> {
    let err = h5err(path);
    let tmp = path.with_extension("csd.partial");
    {
        let file = engine_core::io::create_hdf5(&tmp).map_err(&err)?;
        let root = file.create_group(&stream.name).map_err(&err)?;
        let metadata = root.create_group("metadata").map_err(&err)?;
        let note: hdf5::types::VarLenUnicode =
            "written by RG-VLMD Studio"
                .parse()
                .map_err(|_| CsdError::Layout {
                    file: path.display().to_string(),
                    message: "metadata".into(),
                })?;
        metadata
            .new_dataset::<hdf5::types::VarLenUnicode>()
            .create("source")
            .and_then(|d| d.write_scalar(&note))
            .map_err(&err)?;
        let data = root.create_group("data").map_err(&err)?;
        for (video, seq) in &stream.videos {
            let g = data.create_group(video).map_err(&err)?;
            let n = seq.intervals.len();
            let f = g
                .new_dataset::<f32>()
                .shape((n, stream.dim))
                .create("features")
                .map_err(&err)?;
            f.write_raw(seq.features.as_slice()).map_err(&err)?;
            let flat: Vec<f64> = seq.intervals.iter().flatten().copied().collect();
            let i = g
                .new_dataset::<f64>()
                .shape((n, 2))
                .create("intervals")
                .map_err(&err)?;
            i.write_raw(flat.as_slice()).map_err(&err)?;
        }
    }
    std::fs::rename(&tmp, path).map_err(|e| CsdError::Hdf5 {
        file: path.display().to_string(),
        message: e.to_string(),
    })
}

/// How arousal is derived from MOSEI's six emotion intensities (MOSEI has no arousal label):
/// arousal = base + sum over emotions of (intensity / 3) * (level - base), clamped to [0, 1],
/// with each emotion's level on the circumplex's activation axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ArousalMapping {
    /// Arousal of a segment expressing no emotion.
    pub base: f64,
    /// Activation levels of happy, sad, anger, surprise, disgust and fear.
    pub levels: [f64; 6],
}

impl Default for ArousalMapping {
    fn default() -> Self {
        ArousalMapping {
            base: 0.3,
            levels: [0.65, 0.2, 0.85, 0.8, 0.55, 0.75],
        }
    }
}

/// The mapping as shipped in `assets/config/arousal.toml`.
pub const DEFAULT_AROUSAL_TOML: &str = include_str!("../../../../assets/config/arousal.toml");

impl ArousalMapping {
    /// Parses a mapping file's text; `source` names it in errors.
    pub fn from_toml(text: &str, source: &str) -> Result<ArousalMapping, CsdError> {
        toml::from_str(text).map_err(|e| CsdError::Layout {
            file: source.into(),
            message: e.to_string(),
        })
    }

    /// Arousal of six emotion intensities in [0, 3].
    pub fn arousal(&self, emotions: &[f32]) -> f64 {
        let a = self.base
            + emotions
                .iter()
                .zip(&self.levels)
                .map(|(&e, &level)| (e as f64 / 3.0) * (level - self.base))
                .sum::<f64>();
        a.clamp(0.0, 1.0)
    }
}

/// File names of the CMU-MOSEI streams (as the CMU-MultimodalSDK downloads them).
pub const TEXT_FILE: &str = "CMU_MOSEI_TimestampedWordVectors.csd";
/// Acoustic stream.
pub const AUDIO_FILE: &str = "CMU_MOSEI_COVAREP.csd";
/// Visual stream.
pub const VISUAL_FILE: &str = "CMU_MOSEI_VisualOpenFace2.csd";
/// Labels.
pub const LABELS_FILE: &str = "CMU_MOSEI_Labels.csd";

/// Segments of a MOSEI-layout folder aligned into a dataset, with their ids
/// (`video[start,end]`) and videos.
#[derive(Debug, Clone)]
pub struct Mosei {
    /// Features, reliabilities and targets per segment.
    pub data: Dataset,
    /// Video id of each segment.
    pub videos: Vec<String>,
    /// Segment intervals.
    pub intervals: Vec<[f64; 2]>,
}

/// Mean and std pooling over the rows of `features` (dimension `dim`) whose interval overlaps
/// `[start, end]`, and the share of those rows that are valid.
fn pool(seq: Option<&Sequence>, dim: usize, start: f64, end: f64) -> (Vec<f32>, f64) {
    let mut out = vec![0.0f32; 2 * dim];
    let Some(seq) = seq else { return (out, 0.0) };
    let rows: Vec<usize> = (0..seq.intervals.len())
        .filter(|&r| seq.intervals[r][1] > start && seq.intervals[r][0] < end)
        .collect();
    let valid: Vec<&[f32]> = rows
        .iter()
        .map(|&r| &seq.features[r * dim..(r + 1) * dim])
        .filter(|row| row.iter().all(|v| v.is_finite()) && row.iter().any(|v| *v != 0.0))
        .collect();
    if valid.is_empty() {
        return (out, 0.0);
    }
    let n = valid.len() as f64;
    for k in 0..dim {
        let mean = valid.iter().map(|r| r[k] as f64).sum::<f64>() / n;
        let var = valid
            .iter()
            .map(|r| (r[k] as f64 - mean).powi(2))
            .sum::<f64>()
            / n;
        out[k] = mean as f32;
        out[dim + k] = var.sqrt() as f32;
    }
    (out, valid.len() as f64 / rows.len() as f64)
}

/// Reads a MOSEI-layout folder (visual, audio, text and label `.csd` files) into segments.
/// Videos missing from a stream give that modality reliability 0 (it does not fail).
pub fn load_mosei(dir: &Path, mapping: &ArousalMapping) -> Result<Mosei, CsdError> {
    let path = |f: &str| -> Result<PathBuf, CsdError> {
        let p = dir.join(f);
        if p.is_file() {
            Ok(p)
        } else {
            Err(CsdError::Layout {
                file: dir.display().to_string(),
                message: format!(
                    "not a MOSEI folder: {f} is missing (expected {VISUAL_FILE}, {AUDIO_FILE}, {TEXT_FILE}, {LABELS_FILE})"
                ),
            })
        }
    };
    let streams = [
        read_stream(&path(VISUAL_FILE)?)?,
        read_stream(&path(AUDIO_FILE)?)?,
        read_stream(&path(TEXT_FILE)?)?,
    ];
    let labels_path = path(LABELS_FILE)?;
    let labels = read_stream(&labels_path)?;
    if labels.dim != 7 {
        return Err(CsdError::Layout {
            file: labels_path.display().to_string(),
            message: format!(
                "labels need 7 columns (sentiment and six emotions), found {}",
                labels.dim
            ),
        });
    }
    let mut features: [Vec<f32>; MODALITIES] = Default::default();
    let (mut reliability, mut valence, mut arousal, mut videos, mut intervals) =
        (vec![], vec![], vec![], vec![], vec![]);
    for (video, seq) in &labels.videos {
        for (r, interval) in seq.intervals.iter().enumerate() {
            let row = &seq.features[r * 7..(r + 1) * 7];
            if row.iter().any(|v| !v.is_finite())
                || !(-3.0..=3.0).contains(&row[0])
                || row[1..].iter().any(|e| !(0.0..=3.0).contains(e))
            {
                return Err(CsdError::Layout {
                    file: labels_path.display().to_string(),
                    message: format!(
                        "{video} segment {r}: labels {row:?} out of range (sentiment in [-3, 3], emotions in [0, 3])"
                    ),
                });
            }
            let mut g = [0.0; MODALITIES];
            for m in 0..MODALITIES {
                let (pooled, share) = pool(
                    streams[m].videos.get(video),
                    streams[m].dim,
                    interval[0],
                    interval[1],
                );
                features[m].extend_from_slice(&pooled);
                g[m] = share;
            }
            reliability.push(g);
            valence.push(row[0] as f64 / 3.0);
            arousal.push(mapping.arousal(&row[1..]));
            videos.push(video.clone());
            intervals.push(*interval);
        }
    }
    let n = valence.len();
    let data = Dataset {
        features: std::array::from_fn(|m| Matrix {
            rows: n,
            cols: 2 * streams[m].dim,
            data: std::mem::take(&mut features[m]),
        }),
        reliability,
        valence,
        arousal,
    };
    Ok(Mosei {
        data,
        videos,
        intervals,
    })
}

/// The official folds: video ids of train, valid and test. Reads the CMU-MultimodalSDK's
/// `standard_train_fold` / `standard_valid_fold` / `standard_test_fold` keys (other keys, such
/// as `_source`, are ignored) and writes the short names.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Folds {
    /// Training videos.
    #[serde(alias = "standard_train_fold")]
    pub train: Vec<String>,
    /// Validation videos.
    #[serde(alias = "standard_valid_fold")]
    pub valid: Vec<String>,
    /// Test videos.
    #[serde(alias = "standard_test_fold")]
    pub test: Vec<String>,
}

/// Reads `cmu_mosei_std_folds.json`.
pub fn read_folds(path: &Path) -> Result<Folds, CsdError> {
    let text = std::fs::read_to_string(path).map_err(|e| CsdError::Layout {
        file: path.display().to_string(),
        message: e.to_string(),
    })?;
    serde_json::from_str(&text).map_err(|e| CsdError::Layout {
        file: path.display().to_string(),
        message: format!(
            "expected the folds' train, valid and test video lists (standard_train_fold, ...): {e}"
        ),
    })
}

/// Writes MOSEI-layout `.csd` files with the synthetic generator's hidden relation: frame-level
/// streams whose mean over a segment carries the segment's signal, with invalid frames
/// (zeros) in the share a degraded modality lost, and the label stream.
pub fn write_synthetic_mosei(
    dir: &Path,
    params: &super::synth::SynthParams,
    videos: usize,
) -> Result<(), CsdError> {
    std::fs::create_dir_all(dir).map_err(|e| CsdError::Layout {
        file: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let segments = super::synth::generate(params);
    let frame_dims = params.dims.map(|d| d.div_ceil(2));
    let names = ["OpenFace_2", "COVAREP", "glove_vectors"];
    let mut streams: Vec<Stream> = (0..MODALITIES)
        .map(|m| Stream {
            name: names[m].into(),
            dim: frame_dims[m],
            videos: BTreeMap::new(),
        })
        .collect();
    let mut labels = Stream {
        name: "All Labels".into(),
        dim: 7,
        videos: BTreeMap::new(),
    };
    let per_video = segments.len().div_ceil(videos.max(1));
    let mut state = params.seed | 1;
    let mut unit = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for s in 0..segments.len() {
        let video = format!("synth{:04}", s / per_video);
        let start = (s % per_video) as f64 * 4.0;
        let frames = 8;
        for m in 0..MODALITIES {
            let seq = streams[m].videos.entry(video.clone()).or_insert(Sequence {
                features: vec![],
                intervals: vec![],
            });
            let row = segments.features[m].row(s);
            let d = frame_dims[m];
            for f in 0..frames {
                let valid = unit() < segments.reliability[s][m];
                for k in 0..d {
                    let mean = row.get(k).copied().unwrap_or(0.0);
                    seq.features.push(if valid {
                        mean + ((unit() - 0.5) * 0.2) as f32
                    } else {
                        0.0
                    });
                }
                let t = start + f as f64 * 0.5;
                seq.intervals.push([t, t + 0.5]);
            }
        }
        let seq = labels.videos.entry(video).or_insert(Sequence {
            features: vec![],
            intervals: vec![],
        });
        let a = segments.arousal[s];
        // Emotions whose mapped arousal is the target: anger for high, sadness for low.
        let (anger, sad) = if a >= 0.3 {
            ((a - 0.3) / 0.55 * 3.0, 0.0)
        } else {
            (0.0, (0.3 - a) / 0.1 * 3.0)
        };
        seq.features.extend_from_slice(&[
            (segments.valence[s] * 3.0) as f32,
            0.0,
            sad.min(3.0) as f32,
            anger.min(3.0) as f32,
            0.0,
            0.0,
            0.0,
        ]);
        seq.intervals.push([start, start + 4.0]);
    }
    let files = [VISUAL_FILE, AUDIO_FILE, TEXT_FILE];
    for (m, stream) in streams.iter().enumerate() {
        write_stream(&dir.join(files[m]), stream)?;
    }
    write_stream(&dir.join(LABELS_FILE), &labels)
}

/// Splits MOSEI segments into train, valid and test by the official folds (segments of
/// videos in no fold are dropped).
pub fn split_by_folds(mosei: &Mosei, folds: &Folds) -> [Dataset; 3] {
    let pick = |ids: &[String]| -> Dataset {
        let set: std::collections::HashSet<&str> = ids.iter().map(String::as_str).collect();
        let rows: Vec<usize> = (0..mosei.videos.len())
            .filter(|&i| set.contains(mosei.videos[i].as_str()))
            .collect();
        mosei.data.select(&rows)
    };
    [pick(&folds.train), pick(&folds.valid), pick(&folds.test)]
}

/// Folds for a set of video ids: every tenth video to valid, every fifth (of the rest) to
/// test, the others to train, in sorted order (deterministic).
pub fn default_folds(videos: &[String]) -> Folds {
    let mut unique: Vec<String> = videos.to_vec();
    unique.sort();
    unique.dedup();
    let mut folds = Folds {
        train: vec![],
        valid: vec![],
        test: vec![],
    };
    for (k, v) in unique.into_iter().enumerate() {
        match k % 10 {
            0 => folds.valid.push(v),
            3 | 7 => folds.test.push(v),
            _ => folds.train.push(v),
        }
    }
    folds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_round_trip_and_bad_layouts_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let mut videos = BTreeMap::new();
        videos.insert(
            "v1".to_string(),
            Sequence {
                features: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                intervals: vec![[0.0, 1.0], [1.0, 2.0]],
            },
        );
        let stream = Stream {
            name: "COVAREP".into(),
            dim: 3,
            videos,
        };
        let path = dir.path().join("a.csd");
        write_stream(&path, &stream).unwrap();
        assert_eq!(read_stream(&path).unwrap(), stream);
        let e = read_stream(&dir.path().join("none.csd"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("none.csd"), "{e}");
        std::fs::write(dir.path().join("junk.csd"), "not hdf5").unwrap();
        assert!(read_stream(&dir.path().join("junk.csd")).is_err());
        let e = load_mosei(dir.path(), &ArousalMapping::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a MOSEI folder"), "{e}");
    }

    #[test]
    fn mosei_folders_tolerate_missing_videos_and_refuse_bad_labels() {
        let dir = tempfile::tempdir().unwrap();
        let params = crate::affect::synth::SynthParams {
            segments: 40,
            dims: [6, 4, 4],
            ..Default::default()
        };
        write_synthetic_mosei(dir.path(), &params, 4).unwrap();
        let full = load_mosei(dir.path(), &ArousalMapping::default()).unwrap();
        assert_eq!(full.data.len(), 40);
        assert_eq!(full.data.features[0].cols, 6);
        // A video missing from the audio stream: its segments get audio reliability 0.
        let audio_path = dir.path().join(AUDIO_FILE);
        let mut audio = read_stream(&audio_path).unwrap();
        audio.videos.remove("synth0000");
        write_stream(&audio_path, &audio).unwrap();
        let partial = load_mosei(dir.path(), &ArousalMapping::default()).unwrap();
        let missing: Vec<usize> = (0..partial.videos.len())
            .filter(|&i| partial.videos[i] == "synth0000")
            .collect();
        assert!(
            !missing.is_empty()
                && missing
                    .iter()
                    .all(|&i| partial.data.reliability[i][1] == 0.0)
        );
        // A sentiment outside [-3, 3] is an error naming the video and segment.
        let labels_path = dir.path().join(LABELS_FILE);
        let mut labels = read_stream(&labels_path).unwrap();
        labels.videos.get_mut("synth0001").unwrap().features[0] = 7.5;
        write_stream(&labels_path, &labels).unwrap();
        let e = load_mosei(dir.path(), &ArousalMapping::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("synth0001 segment 0") && e.contains("out of range"),
            "{e}"
        );
    }

    #[test]
    fn pooling_and_reliability() {
        let seq = Sequence {
            features: vec![1.0, 3.0, 0.0, 0.0, f32::NAN, 1.0, 3.0, 5.0],
            intervals: vec![[0.0, 1.0], [1.0, 2.0], [2.0, 3.0], [3.0, 4.0]],
        };
        let (pooled, share) = pool(Some(&seq), 2, 0.0, 4.0);
        assert_eq!(share, 0.5);
        assert_eq!(&pooled[..2], &[2.0, 4.0]);
        assert_eq!(&pooled[2..], &[1.0, 1.0]);
        assert_eq!(pool(None, 2, 0.0, 1.0).1, 0.0);
        assert_eq!(pool(Some(&seq), 2, 10.0, 11.0).1, 0.0);
    }

    #[test]
    fn arousal_mapping_is_documented_and_bounded() {
        assert_eq!(
            ArousalMapping::from_toml(DEFAULT_AROUSAL_TOML, "arousal.toml").unwrap(),
            ArousalMapping::default()
        );
        assert!(
            ArousalMapping::from_toml("base = 0.3\nlevel = 1", "a.toml")
                .unwrap_err()
                .to_string()
                .contains("a.toml")
        );
        let m = ArousalMapping::default();
        assert_eq!(m.arousal(&[0.0; 6]), 0.3);
        assert!((m.arousal(&[0.0, 0.0, 3.0, 0.0, 0.0, 0.0]) - 0.85).abs() < 1e-12);
        assert!(m.arousal(&[3.0; 6]) <= 1.0);
    }
}
