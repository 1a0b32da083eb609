//! Packing a corpus into one HDF5 file of frame-aligned training arrays, in the spirit of
//! DiffuseStyleGesture+: a group per clip (`"0"`, `"1"`, ...) with `gesture` (T x Dm),
//! `audio` (T x Da), `text` (T x Dt), `act_clip` (K), `act_frames` (T x K) and `speaker_id`;
//! root attributes carry the format version, the motion representation (joints, 6D rotations
//! plus root motion, fps, the skeleton as BVH), the feature layouts and the gesture
//! normalisation statistics, so a model knows exactly what it was trained on.
//!
//! The window sampler draws fixed-length training windows with their seed prefixes.

use super::CorpusError;
use super::beat::{BeatReport, visit_beat};
use super::labels::ActPatterns;
use super::split::{SPLIT_FILE, Split, read_split_table};
use engine_core::acts::{ACTS, TeachingAct, main_act, one_hot};
use engine_core::motion::gesture;
use engine_core::motion::{Clip, Skeleton, write_bvh};
use engine_core::rng::Rng;
use engine_core::speech::{FeatureParams, WordVectors, features, text_features};
use hdf5::types::VarLenUnicode;
use std::path::Path;

// The gesture representation lives in `engine_core::motion::gesture`; these paths stay for
// existing callers.
pub use engine_core::motion::gesture::{
    GESTURE_JOINTS, Representation, encode_gesture, gesture_joint_indices,
};

/// Format name stored in packed files.
pub const FORMAT: &str = "rgvlmd-corpus";
/// Format version stored in packed files.
pub const VERSION: u32 = 1;

/// One packed clip.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedClip {
    /// BEAT stem.
    pub stem: String,
    /// Speaker id.
    pub speaker_id: u32,
    /// Frames.
    pub frames: usize,
    /// `frames x gesture_dim`, row-major.
    pub gesture: Vec<f32>,
    /// `frames x audio_dim`.
    pub audio: Vec<f32>,
    /// `frames x text_dim`.
    pub text: Vec<f32>,
    /// One-hot clip act.
    pub act_clip: [f32; ACTS],
    /// `frames x ACTS`.
    pub act_frames: Vec<f32>,
    /// The split the clip is in (train when the corpus has no split table).
    pub split: Split,
}

/// A packed corpus in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedCorpus {
    /// What the arrays hold.
    pub representation: Representation,
    /// The skeleton decoded motion is written on (the first clip's), as BVH text with no frames.
    pub skeleton_bvh: String,
    /// Per-column gesture mean over every frame.
    pub gesture_mean: Vec<f32>,
    /// Per-column gesture standard deviation (at least 1e-4).
    pub gesture_std: Vec<f32>,
    /// The clips.
    pub clips: Vec<PackedClip>,
}

/// [`gesture::decode_gesture`] with the corpus's error type (kept for callers that convert
/// corpus errors).
pub fn decode_gesture(
    skeleton: &Skeleton,
    joints: &[usize],
    rows: &[f32],
    frame_time: f64,
) -> Result<Clip, CorpusError> {
    Ok(gesture::decode_gesture(skeleton, joints, rows, frame_time)?)
}

/// [`gesture::decode_gesture_after`] with the corpus's error type (kept for callers that
/// convert corpus errors).
pub fn decode_gesture_after(
    skeleton: &Skeleton,
    joints: &[usize],
    rows: &[f32],
    frame_time: f64,
    previous: Option<&[f64]>,
) -> Result<Clip, CorpusError> {
    Ok(gesture::decode_gesture_after(
        skeleton, joints, rows, frame_time, previous,
    )?)
}

/// The speech condition of an utterance, frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeechRows {
    /// `frames x 109`: MFCC, log-mel, prosody, onset.
    pub audio: Vec<f32>,
    /// `frames x (dim + 1)`: word vectors and a no-word flag.
    pub text: Vec<f32>,
    /// Words missing from the vocabulary (zero vectors).
    pub missing: Vec<String>,
}

/// The speech condition rows of an utterance: audio (`frames x 109`: MFCC, log-mel, prosody,
/// onset) and text (`frames x (dim + 1)`), plus the words missing from the vocabulary. The
/// audio is first resampled to `rate`, the rate the features are defined at.
pub fn speech_rows(
    audio: &engine_core::speech::Audio,
    words: &[engine_core::speech::Word],
    vectors: &WordVectors,
    fps: f64,
    rate: u32,
    frames: usize,
) -> Result<SpeechRows, engine_core::speech::SpeechError> {
    let params = FeatureParams {
        fps,
        ..FeatureParams::default()
    };
    let audio = engine_core::speech::resample(audio, rate)?;
    let a = features(&audio, &params, Some(frames))?;
    let t = text_features(words, vectors, fps, frames);
    let mut rows = Vec::with_capacity(frames * (params.mfcc + params.mels + 5));
    for f in 0..frames {
        rows.extend(a.mfcc[f].iter().map(|&v| v as f32));
        rows.extend(a.log_mel[f].iter().map(|&v| v as f32));
        rows.extend(a.prosody[f].iter().map(|&v| v as f32));
        rows.push(a.onset[f] as f32);
    }
    Ok(SpeechRows {
        audio: rows,
        text: t.rows.into_iter().flatten().collect(),
        missing: t.missing,
    })
}

/// Column of the pitch (Hz, 0 when unvoiced) in an audio row of [`speech_rows`]: the first
/// prosody column, after the MFCC and log-mel blocks.
pub const PITCH_COLUMN: usize = 104;
/// Column of the log energy in an audio row of [`speech_rows`], beside the pitch.
pub const ENERGY_COLUMN: usize = PITCH_COLUMN + 1;

/// The speech columns [`speech_rows`] makes with `vectors`, by block: the audio and the text
/// layout a packed corpus records and a model must have been trained on to be conditioned by
/// this pipeline.
pub fn speech_layout(vectors: &WordVectors) -> SpeechLayout {
    let params = FeatureParams::default();
    SpeechLayout {
        audio: vec![
            ("mfcc".into(), params.mfcc),
            ("log_mel".into(), params.mels),
            ("prosody".into(), 4),
            ("onset".into(), 1),
        ],
        text: vec![("word_vector".into(), vectors.dim), ("no_word".into(), 1)],
    }
}

/// Columns of the speech conditions, by block (name, width).
#[derive(Debug, Clone, PartialEq)]
pub struct SpeechLayout {
    /// Audio blocks.
    pub audio: Vec<(String, usize)>,
    /// Text blocks.
    pub text: Vec<(String, usize)>,
}

/// Why motion of representation `r` cannot be generated from this pipeline's speech (made with
/// `vectors`) and acts: the first difference in words, or None when it can.
pub fn pipeline_difference(r: &Representation, vectors: &WordVectors) -> Option<String> {
    let layout = speech_layout(vectors);
    let blocks = |b: &[(String, usize)]| {
        b.iter()
            .map(|(n, w)| format!("{n} {w}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let acts: Vec<String> = TeachingAct::ALL
        .iter()
        .map(|a| a.name().to_string())
        .collect();
    if r.audio != layout.audio {
        Some(format!(
            "it reads audio columns [{}], this pipeline makes [{}]",
            blocks(&r.audio),
            blocks(&layout.audio)
        ))
    } else if r.text != layout.text {
        Some(format!(
            "it reads text columns [{}], this pipeline makes [{}]",
            blocks(&r.text),
            blocks(&layout.text)
        ))
    } else if r.acts != acts {
        Some(format!(
            "its acts are [{}], this pipeline's are [{}]",
            r.acts.join(", "),
            acts.join(", ")
        ))
    } else if !(10.0..=240.0).contains(&r.fps) {
        Some(format!("its frame rate {} is outside 10 to 240 fps", r.fps))
    } else if !(8_000..=192_000).contains(&r.speech_rate) {
        Some(format!(
            "its speech features were computed at {} Hz, outside 8 to 192 kHz",
            r.speech_rate
        ))
    } else {
        None
    }
}

/// Skeleton header of a clip (BVH with zero frames).
fn skeleton_header(clip: &Clip) -> String {
    let one = Clip::rest(clip.skeleton().clone(), clip.frame_time(), 1)
        .map(|c| write_bvh(&c))
        .unwrap_or_default();
    match one.find("Frames:") {
        Some(i) => format!(
            "{}Frames: 0\nFrame Time: {}\n",
            &one[..i],
            clip.frame_time()
        ),
        None => one,
    }
}

/// Reads a BEAT-layout folder, turns every readable clip into training arrays at `fps`, and
/// writes them to `out` (atomically). Returns the report of the read.
pub fn pack_corpus(
    dir: &Path,
    out: &Path,
    fps: f64,
    vectors: &WordVectors,
    patterns: &ActPatterns,
    speakers: Option<&[u32]>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(BeatReport, PackedCorpus), CorpusError> {
    let mut skeleton_bvh = None;
    let split_table = read_split_table(dir)?;
    let (clips, report) = visit_beat(dir, speakers, fps, patterns, progress, |c, notes| {
        let split = match &split_table {
            Some(table) => table.get(&c.name.stem).copied().unwrap_or_else(|| {
                notes.push(format!("not in {SPLIT_FILE}: packed as train"));
                Split::Train
            }),
            None => Split::Train,
        };
        let joints = gesture_joint_indices(c.motion.skeleton())?;
        let frames = c.motion.frame_count();
        let SpeechRows {
            audio,
            text,
            missing,
        } = speech_rows(
            &c.audio,
            &c.words,
            vectors,
            fps,
            engine_core::speech::FEATURE_RATE,
            frames,
        )?;
        if !missing.is_empty() {
            notes.push(format!(
                "{} words not in the vocabulary (zero vectors): {}",
                missing.len(),
                missing.join(" ")
            ));
        }
        if skeleton_bvh.is_none() {
            skeleton_bvh = Some(skeleton_header(&c.motion));
        }
        Ok(PackedClip {
            stem: c.name.stem.clone(),
            speaker_id: c.name.speaker,
            frames,
            gesture: encode_gesture(&c.motion, &joints),
            audio,
            text,
            act_clip: one_hot(c.clip_act),
            act_frames: c.schedule.iter().flat_map(|&a| one_hot(a)).collect(),
            split,
        })
    })?;
    if clips.is_empty() {
        return Err(CorpusError::layout(
            dir,
            format!("no clip could be packed\n{report}"),
        ));
    }
    let layout = speech_layout(vectors);
    let representation = Representation {
        fps,
        joints: GESTURE_JOINTS.iter().map(|s| s.to_string()).collect(),
        rotation: "6d: the first two columns of each joint's local rotation matrix".into(),
        root: "root position minus its first-frame value, file units".into(),
        audio: layout.audio,
        text: layout.text,
        acts: TeachingAct::ALL
            .iter()
            .map(|a| a.name().to_string())
            .collect(),
        speech_rate: engine_core::speech::FEATURE_RATE,
    };
    let dm = representation.gesture_dim();
    let (gesture_mean, gesture_std) = normalisation(&clips, dm);
    let corpus = PackedCorpus {
        representation,
        skeleton_bvh: skeleton_bvh.unwrap_or_default(),
        gesture_mean,
        gesture_std,
        clips,
    };
    write_packed(out, &corpus)?;
    Ok((report, corpus))
}

/// Per-column gesture mean and standard deviation (at least 1e-4) of the training clips
/// (all clips when none is marked train), so that nothing about the held-out motion leaks
/// into them.
fn normalisation(clips: &[PackedClip], dm: usize) -> (Vec<f32>, Vec<f32>) {
    let has_train = clips.iter().any(|c| c.split == Split::Train);
    let statistics_clips = || {
        clips
            .iter()
            .filter(move |c| !has_train || c.split == Split::Train)
    };
    let total: usize = statistics_clips().map(|c| c.frames).sum();
    let mut mean = vec![0.0f64; dm];
    let mut sq = vec![0.0f64; dm];
    for c in statistics_clips() {
        for row in c.gesture.chunks(dm) {
            for k in 0..dm {
                mean[k] += row[k] as f64;
                sq[k] += (row[k] as f64).powi(2);
            }
        }
    }
    let gesture_mean: Vec<f32> = mean.iter().map(|m| (m / total as f64) as f32).collect();
    let gesture_std: Vec<f32> = (0..dm)
        .map(|k| {
            let m = mean[k] / total as f64;
            ((sq[k] / total as f64 - m * m).max(0.0).sqrt() as f32).max(1e-4)
        })
        .collect();
    (gesture_mean, gesture_std)
}

fn h5(file: &Path) -> impl Fn(hdf5::Error) -> CorpusError + '_ {
    move |e| CorpusError::Hdf5 {
        file: file.display().to_string(),
        message: e.to_string(),
    }
}

fn text_attr(
    loc: &hdf5::Location,
    name: &str,
    value: &str,
    file: &Path,
) -> Result<(), CorpusError> {
    let v: VarLenUnicode = value
        .parse()
        .map_err(|_| CorpusError::layout(file, format!("attribute {name} is not storable text")))?;
    loc.new_attr::<VarLenUnicode>()
        .create(name)
        .and_then(|a| a.write_scalar(&v))
        .map_err(h5(file))
}

/// Writes a packed corpus (through a temporary file and a rename).
pub fn write_packed(path: &Path, corpus: &PackedCorpus) -> Result<(), CorpusError> {
    let err = h5(path);
    let tmp = path.with_extension("h5.partial");
    let result = (|| {
        let file = engine_core::io::create_hdf5(&tmp).map_err(&err)?;
        text_attr(&file, "format", FORMAT, path)?;
        file.new_attr::<u32>()
            .create("version")
            .and_then(|a| a.write_scalar(&VERSION))
            .map_err(&err)?;
        let rep = serde_json::to_string(&corpus.representation)
            .map_err(|e| CorpusError::layout(path, e.to_string()))?;
        text_attr(&file, "representation", &rep, path)?;
        text_attr(&file, "skeleton_bvh", &corpus.skeleton_bvh, path)?;
        for (name, values) in [
            ("gesture_mean", &corpus.gesture_mean),
            ("gesture_std", &corpus.gesture_std),
        ] {
            file.new_attr::<f32>()
                .shape(values.len())
                .create(name)
                .and_then(|a| a.write_raw(values))
                .map_err(&err)?;
        }
        let r = &corpus.representation;
        let (dm, da, dt) = (r.gesture_dim(), r.audio_dim(), r.text_dim());
        for (i, c) in corpus.clips.iter().enumerate() {
            let g = file.create_group(&i.to_string()).map_err(&err)?;
            text_attr(&g, "stem", &c.stem, path)?;
            text_attr(&g, "split", c.split.name(), path)?;
            for (name, data, cols) in [
                ("gesture", &c.gesture, dm),
                ("audio", &c.audio, da),
                ("text", &c.text, dt),
                ("act_frames", &c.act_frames, ACTS),
            ] {
                g.new_dataset::<f32>()
                    .shape((c.frames, cols))
                    .create(name)
                    .and_then(|d| d.write_raw(data.as_slice()))
                    .map_err(&err)?;
            }
            g.new_dataset::<f32>()
                .shape(ACTS)
                .create("act_clip")
                .and_then(|d| d.write_raw(&c.act_clip))
                .map_err(&err)?;
            g.new_dataset::<u32>()
                .create("speaker_id")
                .and_then(|d| d.write_scalar(&c.speaker_id))
                .map_err(&err)?;
        }
        file.flush().map_err(&err)?;
        Ok(())
    })();
    match result {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| CorpusError::layout(path, e.to_string())),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Reads a packed corpus, refusing files of another format, version or layout with the
/// difference named. The file is first read in an isolated child ([`engine_core::sandbox`]), so a
/// damaged file that crashes libhdf5 is an error, not a crash of this process.
pub fn read_packed(path: &Path) -> Result<PackedCorpus, CorpusError> {
    engine_core::sandbox::trial_read(path, || read_packed_here(path).map(drop))?;
    read_packed_here(path)
}

/// [`read_packed`] in this process.
fn read_packed_here(path: &Path) -> Result<PackedCorpus, CorpusError> {
    let err = h5(path);
    let file = engine_core::io::open_hdf5(path).map_err(&err)?;
    let header = read_header(&file, path)?;
    let mut names: Vec<usize> = file
        .member_names()
        .map_err(&err)?
        .iter()
        .filter_map(|n| n.parse().ok())
        .collect();
    names.sort_unstable();
    let mut clips = Vec::with_capacity(names.len());
    for i in names {
        clips.push(read_packed_clip(&file, i, &header.representation, path)?);
    }
    Ok(PackedCorpus {
        representation: header.representation,
        skeleton_bvh: header.skeleton_bvh,
        gesture_mean: header.gesture_mean,
        gesture_std: header.gesture_std,
        clips,
    })
}

/// What a packed file's root attributes hold besides the format and version.
struct PackedHeader {
    representation: Representation,
    skeleton_bvh: String,
    gesture_mean: Vec<f32>,
    gesture_std: Vec<f32>,
}

/// The root attributes of a packed file, checked: its format and version, the
/// representation, and normalisation statistics of one value per gesture column.
fn read_header(file: &hdf5::File, path: &Path) -> Result<PackedHeader, CorpusError> {
    let err = h5(path);
    let bad = |m: String| CorpusError::layout(path, m);
    let text = |name: &str| -> Result<String, CorpusError> {
        if !file.attr_names().map_err(&err)?.iter().any(|n| n == name) {
            return Err(bad(format!(
                "no `{name}` attribute: not a packed RG-VLMD corpus"
            )));
        }
        let v: VarLenUnicode = file
            .attr(name)
            .and_then(|a| a.read_scalar())
            .map_err(&err)?;
        Ok(v.as_str().to_string())
    };
    let format = text("format")?;
    if format != FORMAT {
        return Err(bad(format!("format {format:?}, expected {FORMAT:?}")));
    }
    let version: u32 = file
        .attr("version")
        .and_then(|a| a.read_scalar())
        .map_err(&err)?;
    if version != VERSION {
        return Err(bad(format!(
            "format version {version}, this build reads {VERSION}"
        )));
    }
    let representation: Representation = serde_json::from_str(&text("representation")?)
        .map_err(|e| bad(format!("representation attribute: {e}")))?;
    let skeleton_bvh = text("skeleton_bvh")?;
    let vec_attr = |name: &str| -> Result<Vec<f32>, CorpusError> {
        file.attr(name).and_then(|a| a.read_raw()).map_err(&err)
    };
    let (gesture_mean, gesture_std) = (vec_attr("gesture_mean")?, vec_attr("gesture_std")?);
    let dm = representation.gesture_dim();
    if gesture_mean.len() != dm || gesture_std.len() != dm {
        return Err(bad(format!(
            "normalisation statistics of {} columns for {dm} gesture columns",
            gesture_mean.len()
        )));
    }
    Ok(PackedHeader {
        representation,
        skeleton_bvh,
        gesture_mean,
        gesture_std,
    })
}

/// Clip `i` of a packed file: its arrays, each of the width `representation` gives and all
/// of one frame count.
fn read_packed_clip(
    file: &hdf5::File,
    i: usize,
    representation: &Representation,
    path: &Path,
) -> Result<PackedClip, CorpusError> {
    let err = h5(path);
    let bad = |m: String| CorpusError::layout(path, m);
    let (dm, da, dt) = (
        representation.gesture_dim(),
        representation.audio_dim(),
        representation.text_dim(),
    );
    let g = file.group(&i.to_string()).map_err(&err)?;
    let read = |name: &str, cols: usize| -> Result<(usize, Vec<f32>), CorpusError> {
        if !g.link_exists(name) {
            return Err(bad(format!("clip {i} has no `{name}` dataset")));
        }
        let d = g.dataset(name).map_err(&err)?;
        let shape = d.shape();
        if shape.len() != 2 || shape[1] != cols {
            return Err(bad(format!(
                "clip {i}: `{name}` has shape {shape:?}, expected (frames, {cols})"
            )));
        }
        Ok((shape[0], d.read_raw().map_err(&err)?))
    };
    let (frames, gesture) = read("gesture", dm)?;
    let (fa, audio) = read("audio", da)?;
    let (ft, text) = read("text", dt)?;
    let (fs, act_frames) = read("act_frames", ACTS)?;
    if [fa, ft, fs].iter().any(|&f| f != frames) {
        return Err(bad(format!(
            "clip {i}: gesture, audio, text and act_frames have {frames}, {fa}, {ft} and {fs} frames"
        )));
    }
    let act: Vec<f32> = g
        .dataset("act_clip")
        .and_then(|d| d.read_raw())
        .map_err(&err)?;
    let act_clip: [f32; ACTS] = act
        .try_into()
        .map_err(|_| bad(format!("clip {i}: act_clip is not {ACTS} values")))?;
    let speaker_id: u32 = g
        .dataset("speaker_id")
        .and_then(|d| d.read_scalar())
        .map_err(&err)?;
    let stem: VarLenUnicode = g.attr("stem").and_then(|a| a.read_scalar()).map_err(&err)?;
    // Files packed before splits existed have no split attribute: all their clips are train.
    let split = if g.attr_names().map_err(&err)?.iter().any(|n| n == "split") {
        let name: VarLenUnicode = g
            .attr("split")
            .and_then(|a| a.read_scalar())
            .map_err(&err)?;
        Split::parse(name.as_str()).ok_or_else(|| {
            bad(format!(
                "clip {i}: split {:?} is not train, dev or test",
                name.as_str()
            ))
        })?
    } else {
        Split::Train
    };
    Ok(PackedClip {
        stem: stem.as_str().to_string(),
        speaker_id,
        frames,
        gesture,
        audio,
        text,
        act_clip,
        act_frames,
        split,
    })
}

impl PackedCorpus {
    /// Whether any clip is marked dev or test (else every clip is train).
    pub fn has_splits(&self) -> bool {
        self.clips.iter().any(|c| c.split != Split::Train)
    }

    /// The same corpus with only the clips of `split`.
    pub fn only(&self, split: Split) -> PackedCorpus {
        PackedCorpus {
            representation: self.representation.clone(),
            skeleton_bvh: self.skeleton_bvh.clone(),
            gesture_mean: self.gesture_mean.clone(),
            gesture_std: self.gesture_std.clone(),
            clips: self
                .clips
                .iter()
                .filter(|c| c.split == split)
                .cloned()
                .collect(),
        }
    }

    /// One line per split: clips, minutes and speaker ids (nothing for an unsplit corpus).
    fn split_summary(&self) -> String {
        if !self.has_splits() {
            return "splits: none (every clip is train)\n".into();
        }
        let mut out = String::from("splits:\n");
        for split in Split::ALL {
            let clips: Vec<&PackedClip> = self.clips.iter().filter(|c| c.split == split).collect();
            let frames: usize = clips.iter().map(|c| c.frames).sum();
            let mut speakers: Vec<u32> = clips.iter().map(|c| c.speaker_id).collect();
            speakers.sort_unstable();
            speakers.dedup();
            let ids: Vec<String> = speakers.iter().map(|s| s.to_string()).collect();
            out.push_str(&format!(
                "  {:<5} {} clips, {:.1} min, speakers {}\n",
                split.name(),
                clips.len(),
                frames as f64 / self.representation.fps / 60.0,
                ids.join(",")
            ));
        }
        out
    }

    /// A human-readable summary: representation, sizes, splits, act shares.
    pub fn summary(&self) -> String {
        let r = &self.representation;
        let frames: usize = self.clips.iter().map(|c| c.frames).sum();
        let mut act_frames = [0usize; ACTS];
        for c in &self.clips {
            for row in c.act_frames.chunks(ACTS) {
                if let Some(k) = row.iter().position(|&v| v > 0.5) {
                    act_frames[k] += 1;
                }
            }
        }
        let mut speakers: Vec<u32> = self.clips.iter().map(|c| c.speaker_id).collect();
        speakers.sort_unstable();
        speakers.dedup();
        let mut out = format!(
            "format {FORMAT} v{VERSION}\nclips {} from {} speakers, {frames} frames ({:.1} min at {} fps)\n",
            self.clips.len(),
            speakers.len(),
            frames as f64 / r.fps / 60.0,
            r.fps
        );
        out.push_str(&format!(
            "gesture {} columns: {} joints x 6D ({}) + 3 root ({})\n  joints: {}\n",
            r.gesture_dim(),
            r.joints.len(),
            r.rotation,
            r.root,
            r.joints.join(" ")
        ));
        let blocks = |b: &[(String, usize)]| {
            b.iter()
                .map(|(n, d)| format!("{n} {d}"))
                .collect::<Vec<_>>()
                .join(" + ")
        };
        out.push_str(&format!(
            "audio {} columns: {}\n",
            r.audio_dim(),
            blocks(&r.audio)
        ));
        out.push_str(&format!(
            "text {} columns: {}\n",
            r.text_dim(),
            blocks(&r.text)
        ));
        out.push_str(&self.split_summary());
        out.push_str("frames per act:");
        for (k, name) in r.acts.iter().enumerate() {
            out.push_str(&format!(
                " {name} {:.1}%",
                100.0 * act_frames[k] as f64 / frames.max(1) as f64
            ));
        }
        out.push('\n');
        out
    }
}

/// One training window: `seed + length` frames of every array, the first `seed` frames being
/// the prefix the model continues.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Clip index.
    pub clip: usize,
    /// First frame in the clip.
    pub start: usize,
    /// Seed frames at the front.
    pub seed: usize,
    /// `(seed + length) x gesture_dim`, normalised by the corpus statistics.
    pub gesture: Vec<f32>,
    /// `(seed + length) x audio_dim`.
    pub audio: Vec<f32>,
    /// `(seed + length) x text_dim`.
    pub text: Vec<f32>,
    /// `(seed + length) x ACTS`.
    pub act_frames: Vec<f32>,
    /// The clip act.
    pub act_clip: [f32; ACTS],
}

impl Window {
    /// The normalised gesture after the seed prefix (what a model generates in its place).
    pub fn generated_gesture(&self, gesture_dim: usize) -> &[f32] {
        &self.gesture[self.seed * gesture_dim..]
    }

    /// The act scheduled on most frames after the seed prefix.
    pub fn main_act(&self) -> usize {
        main_act(&self.act_frames[self.seed * ACTS..])
    }
}

/// Draws fixed-length windows from a packed corpus, each clip in proportion to its usable
/// frames, deterministically for a seed.
pub struct WindowSampler<'a> {
    corpus: &'a PackedCorpus,
    length: usize,
    seed: usize,
    eligible: Vec<(usize, usize)>,
    rng: Rng,
}

impl<'a> WindowSampler<'a> {
    /// A sampler of `length`-frame windows after a `seed`-frame prefix; an error when no clip
    /// is long enough.
    pub fn new(
        corpus: &'a PackedCorpus,
        length: usize,
        seed: usize,
        rng_seed: u64,
    ) -> Result<WindowSampler<'a>, CorpusError> {
        let need = length + seed;
        let eligible: Vec<(usize, usize)> = corpus
            .clips
            .iter()
            .enumerate()
            .filter(|(_, c)| c.frames >= need)
            .map(|(i, c)| (i, c.frames - need + 1))
            .collect();
        if eligible.is_empty() || length == 0 {
            return Err(CorpusError::Layout {
                path: "packed corpus".into(),
                message: format!(
                    "no clip has {need} frames for a window of {length} after a {seed}-frame seed"
                ),
            });
        }
        Ok(WindowSampler {
            corpus,
            length,
            seed,
            eligible,
            rng: Rng::new(rng_seed),
        })
    }

    /// The window of clip `clip` starting at `start`.
    pub fn window(&self, clip: usize, start: usize) -> Window {
        let c = &self.corpus.clips[clip];
        let r = &self.corpus.representation;
        let n = self.length + self.seed;
        let cut = |data: &[f32], cols: usize| data[start * cols..(start + n) * cols].to_vec();
        let dm = r.gesture_dim();
        let mut gesture = cut(&c.gesture, dm);
        for row in gesture.chunks_mut(dm) {
            for (k, v) in row.iter_mut().enumerate() {
                *v = (*v - self.corpus.gesture_mean[k]) / self.corpus.gesture_std[k];
            }
        }
        Window {
            clip,
            start,
            seed: self.seed,
            gesture,
            audio: cut(&c.audio, r.audio_dim()),
            text: cut(&c.text, r.text_dim()),
            act_frames: cut(&c.act_frames, ACTS),
            act_clip: c.act_clip,
        }
    }

    /// The next random window.
    pub fn sample(&mut self) -> Window {
        let mut rng = self.rng.clone();
        let window = self.draw(&mut rng);
        self.rng = rng;
        window
    }

    /// A random window drawn with the caller's generator (training reseeds it per step so that
    /// a resumed run draws what the uninterrupted one would have).
    pub fn draw(&self, rng: &mut Rng) -> Window {
        let (clip, start) = self.pick(rng);
        self.window(clip, start)
    }

    /// A random (clip, start), each clip in proportion to its usable frames.
    fn pick(&self, rng: &mut Rng) -> (usize, usize) {
        let total: usize = self.eligible.iter().map(|e| e.1).sum();
        let mut pick = rng.below(total);
        for &(clip, starts) in &self.eligible {
            if pick < starts {
                return (clip, pick);
            }
            pick -= starts;
        }
        let (clip, starts) = self.eligible[self.eligible.len() - 1];
        (clip, starts - 1)
    }

    /// The act scheduled on most frames after the seed of the window at (clip, start).
    fn window_act(&self, clip: usize, start: usize) -> usize {
        let frames = &self.corpus.clips[clip].act_frames;
        let first = start + self.seed;
        main_act(&frames[first * ACTS..(first + self.length) * ACTS])
    }

    /// A random window whose main act (the one on most frames after the seed) is `act`:
    /// drawn again up to `tries` times, then the last draw is taken. Training cycles through
    /// the acts with it so that rare acts are seen as often as common ones.
    pub fn draw_with_act(&self, rng: &mut Rng, act: usize, tries: usize) -> Window {
        let mut last = self.pick(rng);
        for _ in 1..tries.max(1) {
            if self.window_act(last.0, last.1) == act {
                break;
            }
            last = self.pick(rng);
        }
        self.window(last.0, last.1)
    }
}
