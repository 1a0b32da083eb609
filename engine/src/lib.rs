//! The RG-VLMD engine: every computation of the product, with no window, GPU or UI dependency.
//!
//! Data flows one way (see DESIGN.md): affect, policy, reasoning, speech, diffusion, motion,
//! robot. This release holds the motion core; each later stage is its own module.

#![warn(missing_docs)]

pub mod affect;
pub mod io;
pub mod motion;
pub mod policy;
pub mod rng;
pub mod robot;
pub mod speech;
