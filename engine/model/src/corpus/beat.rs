//! Reader of the BEAT v0.2.1 layout: `<root>/<speaker>/<id>_<name>_<type>_<a>_<b>.<ext>` with
//! `.bvh` (120 fps), `.wav`, `.TextGrid`, semantic `.txt` and emotion `.csv`, plus our
//! `.acts.csv` act labels when a clip has them (the procedural corpus writes them; for real
//! BEAT the acts come from the transcript patterns).
//!
//! BEAT's known defects are reported and handled, never fatal: a clip without BVH, WAV or
//! TextGrid is skipped; a BVH and WAV of different lengths are trimmed to the shorter; Euler
//! angles far past 180 degrees are wrapped (the same rotation); unreadable optional files are
//! ignored with a note.

use super::CorpusError;
use super::labels::ActPatterns;
use engine_core::acts::TeachingAct;
use engine_core::motion::{Clip, read_bvh_file, resample};
use engine_core::speech::{Audio, Word, read_textgrid, read_wav};
use engine_perception::reasoning::schedule_from_words;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The parts of a BEAT file stem.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct ClipName {
    /// Speaker id (also the folder name).
    pub speaker: u32,
    /// Speaker name.
    pub name: String,
    /// Recording type (0 conversation, 1 self-talk in BEAT).
    pub kind: u32,
    /// First and last sequence numbers.
    pub range: (u32, u32),
    /// The whole stem.
    pub stem: String,
}

impl ClipName {
    /// Parses `<id>_<name>_<type>_<a>_<b>`.
    pub fn parse(stem: &str) -> Option<ClipName> {
        let parts: Vec<&str> = stem.split('_').collect();
        let [id, name, kind, a, b] = parts[..] else {
            return None;
        };
        Some(ClipName {
            speaker: id.parse().ok()?,
            name: name.to_string(),
            kind: kind.parse().ok()?,
            range: (a.parse().ok()?, b.parse().ok()?),
            stem: stem.to_string(),
        })
    }
}

/// A semantic-gesture annotation (BEAT `.txt`).
#[derive(Debug, Clone, PartialEq)]
pub struct SemanticEvent {
    /// Gesture type.
    pub name: String,
    /// Start and end, seconds.
    pub start: f64,
    /// End, seconds.
    pub end: f64,
    /// Annotator score.
    pub score: f64,
    /// Keywords.
    pub keywords: String,
}

/// One clip read from a BEAT-layout folder, at the requested frame rate.
#[derive(Debug, Clone)]
pub struct BeatClip {
    /// The stem's parts.
    pub name: ClipName,
    /// The motion, resampled and trimmed to the audio.
    pub motion: Clip,
    /// The speech.
    pub audio: Audio,
    /// The words.
    pub words: Vec<Word>,
    /// Semantic annotations (empty without a `.txt`).
    pub semantic: Vec<SemanticEvent>,
    /// Emotion class (BEAT's 0-7) of the clip, if its `.csv` was read.
    pub emotion: Option<u8>,
    /// One act per word.
    pub word_acts: Vec<TeachingAct>,
    /// Whether the acts came from an `.acts.csv` file (true) or the transcript patterns.
    pub acts_from_file: bool,
    /// One act per motion frame.
    pub schedule: Vec<TeachingAct>,
    /// The clip's act (majority over frames).
    pub clip_act: TeachingAct,
}

/// What reading a folder found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BeatReport {
    /// Clips read.
    pub read: usize,
    /// Clips skipped, with the reason.
    pub skipped: Vec<(String, String)>,
    /// Defects handled in clips that were read.
    pub notes: Vec<(String, String)>,
}

impl std::fmt::Display for BeatReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} clips read, {} skipped, {} defects handled",
            self.read,
            self.skipped.len(),
            self.notes.len()
        )?;
        for (stem, why) in &self.skipped {
            writeln!(f, "  skipped {stem}: {why}")?;
        }
        for (stem, what) in &self.notes {
            writeln!(f, "  {stem}: {what}")?;
        }
        Ok(())
    }
}

/// The files of one clip.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipFiles {
    /// The stem's parts.
    pub name: ClipName,
    /// Files by extension (`bvh`, `wav`, `TextGrid`, `txt`, `csv`, `acts.csv`, ...).
    pub files: BTreeMap<String, PathBuf>,
}

/// Lists the clips of a BEAT-layout folder, optionally only some speakers, sorted by speaker
/// and stem. A folder with no speaker folder of BEAT-named files is an error.
pub fn scan_beat(dir: &Path, speakers: Option<&[u32]>) -> Result<Vec<ClipFiles>, CorpusError> {
    let entries = std::fs::read_dir(dir).map_err(|e| CorpusError::layout(dir, e.to_string()))?;
    let mut clips: BTreeMap<ClipName, BTreeMap<String, PathBuf>> = BTreeMap::new();
    let mut speaker_dirs = 0;
    for entry in entries.flatten() {
        let path = entry.path();
        let Some(id) = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        if !path.is_dir() {
            continue;
        }
        speaker_dirs += 1;
        if speakers.is_some_and(|s| !s.contains(&id)) {
            continue;
        }
        let files =
            std::fs::read_dir(&path).map_err(|e| CorpusError::layout(&path, e.to_string()))?;
        for file in files.flatten() {
            let p = file.path();
            let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
                continue;
            };
            let Some((stem, ext)) = name.split_once('.') else {
                continue;
            };
            let Some(clip) = ClipName::parse(stem) else {
                continue;
            };
            if clip.speaker != id {
                continue;
            }
            clips.entry(clip).or_default().insert(ext.to_string(), p);
        }
    }
    if clips.is_empty() {
        return Err(CorpusError::layout(
            dir,
            if speaker_dirs == 0 {
                "not a BEAT folder: no numbered speaker folders (expected <root>/<speaker>/<id>_<name>_<type>_<a>_<b>.bvh)".to_string()
            } else {
                "no BEAT-named clip files (<id>_<name>_<type>_<a>_<b>.bvh) in the speaker folders (or in the selected speakers)".to_string()
            },
        ));
    }
    Ok(clips
        .into_iter()
        .map(|(name, files)| ClipFiles { name, files })
        .collect())
}

/// A bad row `line` (0-based) of the annotation file `file`.
fn row_error(file: &str, line: usize, message: String) -> CorpusError {
    CorpusError::Row {
        file: file.to_string(),
        line: line + 1,
        message,
    }
}

fn parse_semantic(text: &str, file: &str) -> Result<Vec<SemanticEvent>, CorpusError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() < 5 {
            return Err(row_error(
                file,
                i,
                "expected name, start, end, duration, score[, keywords]".into(),
            ));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| row_error(file, i, format!("{s:?} is not a number")))
        };
        out.push(SemanticEvent {
            name: f[0].trim().to_string(),
            start: num(f[1])?,
            end: num(f[2])?,
            score: num(f[4])?,
            keywords: f.get(5).map_or(String::new(), |k| k.trim().to_string()),
        });
    }
    Ok(out)
}

/// The emotion class of the longest row of a BEAT emotion `.csv` (name, start, end, duration,
/// score with the class id in the last column).
fn parse_emotion(text: &str, file: &str) -> Result<Option<u8>, CorpusError> {
    let mut best: Option<(f64, u8)> = None;
    for (i, line) in text.lines().enumerate() {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() < 5 || f[1].parse::<f64>().is_err() {
            continue;
        }
        let duration: f64 = f[3]
            .parse()
            .map_err(|_| row_error(file, i, format!("duration {:?} is not a number", f[3])))?;
        let class = f[4]
            .parse::<f64>()
            .ok()
            .filter(|c| (0.0..=7.0).contains(c))
            .ok_or_else(|| row_error(file, i, format!("class {:?} is not 0..7", f[4])))?
            as u8;
        if best.is_none_or(|(d, _)| duration > d) {
            best = Some((duration, class));
        }
    }
    Ok(best.map(|(_, c)| c))
}

fn parse_acts(text: &str, words: &[Word], file: &str) -> Result<Vec<TeachingAct>, CorpusError> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let [act, start, end] = f[..] else {
            return Err(row_error(file, i, "expected act,start,end".into()));
        };
        let act = TeachingAct::parse(act)
            .ok_or_else(|| row_error(file, i, format!("unknown act {act:?}")))?;
        let t = |s: &str| {
            s.parse::<f64>()
                .map_err(|_| row_error(file, i, format!("{s:?} is not a time")))
        };
        rows.push((act, t(start)?, t(end)?));
    }
    Ok(words
        .iter()
        .map(|w| {
            let mid = (w.start + w.end) / 2.0;
            rows.iter()
                .find(|(_, a, b)| mid >= *a && mid <= *b)
                .map_or(TeachingAct::Neutral, |r| r.0)
        })
        .collect())
}

/// Wraps rotation channels more than 180 degrees past the range into (-180, 180]; returns how
/// many values were changed.
fn wrap_euler(clip: &Clip) -> Result<(Clip, usize), CorpusError> {
    let skeleton = clip.skeleton().clone();
    let mut rotation = vec![false; skeleton.channel_count()];
    for (j, joint) in skeleton.joints().iter().enumerate() {
        let start = skeleton.channel_start(j);
        for (k, c) in joint.channels.iter().enumerate() {
            rotation[start + k] = c.is_rotation();
        }
    }
    let n = rotation.len().max(1);
    let mut changed = 0;
    let values: Vec<f64> = clip
        .values()
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            if rotation[i % n] && v.abs() > 360.0 {
                changed += 1;
                let w = v.rem_euclid(360.0);
                if w > 180.0 { w - 360.0 } else { w }
            } else {
                v
            }
        })
        .collect();
    Ok((Clip::new(skeleton, clip.frame_time(), values)?, changed))
}

/// Reads one clip at `fps`; `Err` is the reason to skip it. Defects handled go to `notes`.
pub fn read_clip(
    files: &ClipFiles,
    fps: f64,
    patterns: &ActPatterns,
    notes: &mut Vec<String>,
) -> Result<BeatClip, CorpusError> {
    let need = |ext: &str| {
        files
            .files
            .get(ext)
            .ok_or_else(|| CorpusError::MissingFile { ext: ext.into() })
    };
    let (bvh, wav, grid) = (need("bvh")?, need("wav")?, need("TextGrid")?);
    let raw = read_bvh_file(bvh)?;
    let (raw, wrapped) = wrap_euler(&raw)?;
    if wrapped > 0 {
        notes.push(format!(
            "{wrapped} Euler angles beyond +-360 degrees wrapped into (-180, 180]"
        ));
    }
    let mut motion = if (raw.fps() - fps).abs() > 1e-6 {
        resample(&raw, fps)?
    } else {
        raw
    };
    let audio = read_wav(wav)?;
    let text =
        std::fs::read_to_string(grid).map_err(|e| CorpusError::layout(grid, e.to_string()))?;
    let words = read_textgrid(&text, &grid.display().to_string())?;
    let audio_frames = (audio.duration() * fps).floor() as usize;
    if audio_frames == 0 {
        return Err(CorpusError::layout(wav, "the audio is empty"));
    }
    let motion_frames = motion.frame_count();
    let frames = motion_frames.min(audio_frames);
    if motion_frames.abs_diff(audio_frames) > 1 {
        notes.push(format!(
            "motion has {motion_frames} frames and audio {audio_frames} at {fps} fps: trimmed to {frames}"
        ));
    }
    if frames < motion_frames {
        let n = motion.skeleton().channel_count();
        motion = Clip::new(
            motion.skeleton().clone(),
            motion.frame_time(),
            motion.values()[..frames * n].to_vec(),
        )?;
    }
    let optional = |ext: &str, notes: &mut Vec<String>| -> Option<(String, String)> {
        let p = files.files.get(ext)?;
        match std::fs::read_to_string(p) {
            Ok(t) => Some((t, p.display().to_string())),
            Err(e) => {
                notes.push(format!(".{ext} unreadable ({e}), ignored"));
                None
            }
        }
    };
    let semantic = match optional("txt", notes).map(|(t, f)| parse_semantic(&t, &f)) {
        Some(Ok(s)) => s,
        Some(Err(e)) => {
            notes.push(format!(".txt ignored: {e}"));
            Vec::new()
        }
        None => Vec::new(),
    };
    let emotion = match optional("csv", notes).map(|(t, f)| parse_emotion(&t, &f)) {
        Some(Ok(e)) => e,
        Some(Err(e)) => {
            notes.push(format!(".csv ignored: {e}"));
            None
        }
        None => None,
    };
    let (word_acts, acts_from_file) =
        match optional("acts.csv", notes).map(|(t, f)| parse_acts(&t, &words, &f)) {
            Some(Ok(a)) => (a, true),
            Some(Err(e)) => {
                notes.push(format!(".acts.csv ignored ({e}); acts from the transcript"));
                (patterns.label(&words).words, false)
            }
            None => (patterns.label(&words).words, false),
        };
    let schedule = schedule_from_words(&words, &word_acts, TeachingAct::Neutral, frames, fps);
    let clip_act = patterns.majority(&schedule);
    Ok(BeatClip {
        name: files.name.clone(),
        motion,
        audio,
        words,
        semantic,
        emotion,
        word_acts,
        acts_from_file,
        schedule,
        clip_act,
    })
}

/// Reads the clips of a BEAT-layout folder at `fps` one at a time and hands each to
/// `use_clip`, which keeps what it needs or refuses the clip (`Err` is the reason, and it may
/// add notes). Returns what was kept and the report; `progress` is told after each clip.
pub fn visit_beat<T>(
    dir: &Path,
    speakers: Option<&[u32]>,
    fps: f64,
    patterns: &ActPatterns,
    progress: &mut dyn FnMut(usize, usize),
    mut use_clip: impl FnMut(BeatClip, &mut Vec<String>) -> Result<T, CorpusError>,
) -> Result<(Vec<T>, BeatReport), CorpusError> {
    let list = scan_beat(dir, speakers)?;
    let mut report = BeatReport::default();
    let mut kept = Vec::new();
    for (i, files) in list.iter().enumerate() {
        let mut notes = Vec::new();
        let stem = &files.name.stem;
        match read_clip(files, fps, patterns, &mut notes).and_then(|c| use_clip(c, &mut notes)) {
            Ok(t) => {
                report.read += 1;
                kept.push(t);
            }
            Err(why) => report.skipped.push((stem.clone(), why.to_string())),
        }
        report
            .notes
            .extend(notes.into_iter().map(|n| (stem.clone(), n)));
        progress(i + 1, list.len());
    }
    Ok((kept, report))
}

/// Reads every clip of a BEAT-layout folder at `fps` (BEAT's 120 fps motion is resampled),
/// with the report of what was skipped and handled.
pub fn read_beat(
    dir: &Path,
    speakers: Option<&[u32]>,
    fps: f64,
    patterns: &ActPatterns,
) -> Result<(Vec<BeatClip>, BeatReport), CorpusError> {
    visit_beat(dir, speakers, fps, patterns, &mut |_, _| {}, |c, _| Ok(c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stems_parse_as_beat_names() {
        let c = ClipName::parse("2_scott_0_3_3").unwrap();
        assert_eq!(
            (c.speaker, c.name.as_str(), c.kind, c.range),
            (2, "scott", 0, (3, 3))
        );
        assert!(ClipName::parse("2_scott_0_3").is_none());
        assert!(ClipName::parse("x_scott_0_3_3").is_none());
    }

    #[test]
    fn annotation_files_parse_and_bad_rows_are_named() {
        let s = parse_semantic(
            "deictic\t0.5\t1.0\t0.5\t1.0\tthere\nbeat\t1.2\t1.4\t0.2\t0.5\n",
            "a.txt",
        )
        .unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].keywords, "there");
        assert!(
            parse_semantic("deictic\tx\t1.0\t0.5\t1.0\n", "a.txt")
                .unwrap_err()
                .to_string()
                .contains("a.txt: line 1")
        );
        assert_eq!(
            parse_emotion(
                "name,start,end,duration,score\na,0,1,1,3\nb,1,4,3,5\n",
                "e.csv"
            )
            .unwrap(),
            Some(5)
        );
        assert!(
            parse_emotion("a,0,1,1,9\n", "e.csv")
                .unwrap_err()
                .to_string()
                .contains("not 0..7")
        );
        let w = |s: f64| Word {
            text: "w".into(),
            start: s,
            end: s + 0.2,
        };
        let acts = parse_acts(
            "act,start,end\npraise,0.0,0.5\nhint,1.0,1.5\n",
            &[w(0.1), w(1.1), w(2.0)],
            "a.acts.csv",
        )
        .unwrap();
        assert_eq!(
            acts,
            [TeachingAct::Praise, TeachingAct::Hint, TeachingAct::Neutral]
        );
        assert!(
            parse_acts("act,start,end\ncheer,0,1\n", &[], "a.acts.csv")
                .unwrap_err()
                .to_string()
                .contains("unknown act")
        );
    }
}
