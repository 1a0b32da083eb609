//! The RG-VLMD engine: every computation of the product, with no window, GPU or UI dependency.
//!
//! Data flows one way (see DESIGN.md): affect, policy, reasoning, speech, diffusion, motion,
//! robot. Present: `motion`, `robot`, `affect`, `policy`, `reasoning`, `speech`, `corpus` and
//! the motion statistics of `metrics`; `diffusion` holds RAPID-Motion: the denoiser on burn,
//! its CPU sampling and training kernels, the noise schedule and the DDIM sampler.
//! `experiments` measures models; `pipeline` runs the stages as one session. `acts` is the
//! teaching-act vocabulary every stage shares.
//!
//! The modules live in tier crates under `engine/` (`core`, `robot`, `perception`, `model`,
//! `pipeline`, `research`), each allowed to import only the tiers its Cargo.toml names, so the
//! compiler keeps the layering of ARCHITECTURE.md; this crate re-exports them as one API.

#![warn(missing_docs)]

pub use engine_core::{acts, io, motion, rng, sandbox, speech};
pub use engine_model::{corpus, diffusion, metrics};
pub use engine_perception::{affect, policy, reasoning};
pub use engine_pipeline::{delivery, pipeline};
pub use engine_research::experiments;
pub use engine_robot::{executive, robot};
