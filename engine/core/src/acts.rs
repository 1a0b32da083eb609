//! The teaching-act vocabulary shared by every stage: the eight acts the policy chooses
//! from, their snake_case names, and the one-hot act vectors the motion model is conditioned
//! on. One place, so that the act order of a policy decision, a plan, a packed corpus and a
//! model's act embedding cannot drift apart.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Number of teaching acts, the width of act vectors.
pub const ACTS: usize = 8;

/// The eight teaching acts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TeachingAct {
    /// Positive reinforcement.
    Praise,
    /// A small pointer towards the answer.
    Hint,
    /// Structured guidance.
    Explain,
    /// Asking whether the learner follows.
    Checkin,
    /// Calming, slowing the pace.
    SlowDown,
    /// Raising the difficulty.
    Challenge,
    /// No particular act.
    Neutral,
    /// The affect estimate cannot be trusted.
    Unclear,
}

impl TeachingAct {
    /// All acts, in the index order of act vectors.
    pub const ALL: [TeachingAct; ACTS] = [
        TeachingAct::Praise,
        TeachingAct::Hint,
        TeachingAct::Explain,
        TeachingAct::Checkin,
        TeachingAct::SlowDown,
        TeachingAct::Challenge,
        TeachingAct::Neutral,
        TeachingAct::Unclear,
    ];

    /// The snake_case name.
    pub fn name(self) -> &'static str {
        match self {
            TeachingAct::Praise => "praise",
            TeachingAct::Hint => "hint",
            TeachingAct::Explain => "explain",
            TeachingAct::Checkin => "checkin",
            TeachingAct::SlowDown => "slow_down",
            TeachingAct::Challenge => "challenge",
            TeachingAct::Neutral => "neutral",
            TeachingAct::Unclear => "unclear",
        }
    }

    /// Parses a snake_case name.
    pub fn parse(name: &str) -> Option<TeachingAct> {
        TeachingAct::ALL.into_iter().find(|a| a.name() == name)
    }

    /// Index in [`TeachingAct::ALL`] (the one-hot position).
    pub fn index(self) -> usize {
        TeachingAct::ALL
            .iter()
            .position(|&a| a == self)
            .unwrap_or(0)
    }
}

impl fmt::Display for TeachingAct {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One-hot act vector.
pub fn one_hot(act: TeachingAct) -> [f32; ACTS] {
    let mut u = [0.0; ACTS];
    u[act.index()] = 1.0;
    u
}

/// The act on most rows of one-hot act rows (`rows x ACTS`, a frame schedule); ties go to the
/// later act, none to the first.
pub fn main_act(rows: &[f32]) -> usize {
    let mut counts = [0.0f32; ACTS];
    for row in rows.chunks(ACTS) {
        for (c, v) in counts.iter_mut().zip(row) {
            *c += v;
        }
    }
    (0..ACTS)
        .max_by(|&a, &b| counts[a].total_cmp(&counts[b]))
        .unwrap_or(0)
}
