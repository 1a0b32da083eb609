//! The RG-VLMD engine: every computation of the product, with no window, GPU or UI dependency.
//!
//! Data flows one way (see DESIGN.md): affect, policy, reasoning, speech, diffusion, motion,
//! robot. Present: `motion`, `robot`, `affect`, `policy`, `reasoning` and `speech`; the corpus
//! and diffusion come as their own modules.

#![warn(missing_docs)]

pub mod affect;
pub mod io;
pub mod motion;
pub mod policy;
pub mod reasoning;
pub mod rng;
pub mod robot;
pub mod speech;
