//! Speech (paper 3.4.2): text to speech with word timings, word alignments, and frame-aligned
//! audio and text features.

pub mod align;
pub mod audio;
pub mod external;
pub mod prosody;
pub mod recording;
pub mod text;
pub mod tts;

pub use align::{
    Word, format_textgrid, format_tsv, read_gentle_json, read_textgrid, read_tsv, word_per_frame,
};
pub use audio::{Audio, AudioFeatures, FeatureParams, features, parse_wav, read_wav};
pub use external::{ExternalFeatures, read_external_features};
pub use prosody::{Pause, Prominence, ProsodicEvents, prosodic_events};
pub use recording::{
    FEATURE_RATE, Recording, UNTRANSCRIBED, read_alignment, read_recording, resample,
};
pub use text::{TextFeatures, WordVectors, text_features, typed_words, vocabulary_key};
pub use tts::{Tts, Utterance, encoded_wav_bytes, wav_bytes, write_wav};

/// Everything that can go wrong reading speech data.
#[derive(Debug, thiserror::Error)]
pub enum SpeechError {
    /// A malformed alignment file.
    #[error("{file}: line {line}: {message}")]
    Alignment {
        /// The file.
        file: String,
        /// 1-based line (0 when the problem is not on one line).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A malformed data file (word vectors, external features).
    #[error("{file}: line {line}: {message}")]
    Data {
        /// The file.
        file: String,
        /// 1-based line (0 when the problem is not on one line).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Audio that cannot be read or analysed.
    #[error("{file}: {message}")]
    Audio {
        /// The file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// A file refused by its isolated trial read.
    #[error(transparent)]
    Trial(#[from] crate::sandbox::TrialError),
}
