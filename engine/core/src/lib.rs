//! RG-VLMD engine tier `engine_core`: the engine's floor: teaching acts, file and process helpers, the seeded random numbers, the sandboxed reads, speech (TTS, features, alignments) and motion (BVH, skeletons, families). The `engine` crate re-exports it.

#![warn(missing_docs)]

pub mod acts;
pub mod io;
pub mod motion;
pub mod rng;
pub mod sandbox;
pub mod speech;
