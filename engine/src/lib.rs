//! The RG-VLMD engine: every computation of the product, with no window, GPU or UI dependency.
//!
//! Data flows one way (see DESIGN.md): affect, policy, reasoning, speech, diffusion, motion,
//! robot. Present: `motion`, `robot`, `affect`, `policy` and part of `speech` (alignments and
//! audio features); reasoning, the corpus and diffusion come as their own modules.

#![warn(missing_docs)]

pub mod affect;
pub mod io;
pub mod motion;
pub mod policy;
pub mod rng;
pub mod robot;
pub mod speech;
