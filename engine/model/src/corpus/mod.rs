//! Gesture corpora (paper 3.5): the BEAT v0.2.1 layout (reader, with its known defects reported
//! and handled), a procedural corpus written in exactly that layout, pseudo teaching-act labels
//! from transcripts, and packing into one HDF5 file of frame-aligned training arrays with a
//! window sampler.

mod animate;
pub mod beat;
pub mod labels;
pub mod lessons;
pub mod listening;
pub mod pack;
pub mod speakers;
pub mod split;
pub mod synth;

pub use beat::{BeatClip, BeatReport, ClipName, read_beat};
pub use labels::{ActLabels, ActPatterns};
pub use listening::{ListeningConfig, ListeningStyles, synthesize_listening_corpus};
pub use pack::{
    PackedClip, PackedCorpus, Representation, SpeechLayout, SpeechRows, Window, WindowSampler,
    decode_gesture, decode_gesture_after, gesture_joint_indices, pack_corpus, pipeline_difference,
    read_packed, speech_layout, speech_rows,
};
pub use split::Split;
pub use synth::{GestureStyles, SynthConfig, SynthSummary, synthesize_corpus};

/// Everything that can go wrong with a corpus.
#[derive(Debug, thiserror::Error)]
pub enum CorpusError {
    /// A directory or file that does not have the expected layout.
    #[error("{path}: {message}")]
    Layout {
        /// The directory or file.
        path: String,
        /// What is missing or wrong.
        message: String,
    },
    /// A clip without one of the files every clip needs (the report names the clip).
    #[error("no .{ext} file")]
    MissingFile {
        /// The extension looked for (`bvh`, `wav`, `TextGrid`).
        ext: String,
    },
    /// A bad row of an annotation file.
    #[error("{file}: line {line}: {message}")]
    Row {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What was expected and what was found.
        message: String,
    },
    /// A bad configuration file.
    #[error("{file}: {message}")]
    Config {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// Motion data.
    #[error(transparent)]
    Motion(#[from] engine_core::motion::MotionError),
    /// Speech data.
    #[error(transparent)]
    Speech(#[from] engine_core::speech::SpeechError),
    /// HDF5 errors, with the file.
    #[error("{file}: {message}")]
    Hdf5 {
        /// The file.
        file: String,
        /// The HDF5 library's message.
        message: String,
    },
    /// A file refused by its isolated trial read.
    #[error(transparent)]
    Trial(#[from] engine_core::sandbox::TrialError),
}

impl CorpusError {
    pub(crate) fn layout(path: &std::path::Path, message: impl Into<String>) -> CorpusError {
        CorpusError::Layout {
            path: path.display().to_string(),
            message: message.into(),
        }
    }
}
