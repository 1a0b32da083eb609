//! Experiments on RAPID-Motion models, outside the model library itself: the evaluation of one
//! model on its corpus (act recognition, jerk, seam continuity), tuning its sampling settings on dev and the conditioning ablation
//! of the paper's section 4.3 with its list of variants, figures pooled over the training
//! seeds of a variant, the probe of what a corpus gives away before any model is trained
//! on it, and how the corpus's speakers move (`speaker_motion`).

pub mod ablation;
pub mod eval;
pub mod interval;
pub mod learner_lines;
mod nao_judge;
pub mod pooled;
pub mod probe;
pub mod seeded_ablation;
pub mod speaker_motion;
pub mod tuning;
pub mod voice;

pub use eval::{EvalOptions, EvalReport, Protocol, evaluate};
pub use probe::{ProbeOptions, ProbeReport, probe};
