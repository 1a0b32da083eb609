//! The RG-VLMD engine: every computation of the product, with no window, GPU or UI dependency.
//!
//! Data flows one way (see DESIGN.md): affect, policy, reasoning, speech, diffusion, motion,
//! robot. Present: `motion`, `robot`, `affect`, `policy`, `reasoning`, `speech`, `corpus` and
//! the motion statistics of `metrics`; `diffusion` holds RAPID-Motion: the denoiser on burn,
//! its CPU sampling and training kernels, the noise schedule and the DDIM sampler.
//! `experiments` measures models; `pipeline` runs the stages as one session. `acts` is the
//! teaching-act vocabulary every stage shares.

#![warn(missing_docs)]

pub mod acts;
pub mod affect;
pub mod corpus;
pub mod delivery;
pub mod diffusion;
pub mod executive;
pub mod experiments;
pub mod io;
pub mod metrics;
pub mod motion;
pub mod pipeline;
pub mod policy;
pub mod reasoning;
pub mod rng;
pub mod robot;
pub mod sandbox;
pub mod speech;
