//! RG-VLMD engine tier `engine_model`: RAPID-Motion with its corpora and motion measures. The `engine` crate re-exports it.

#![warn(missing_docs)]

pub mod corpus;
pub mod diffusion;
pub mod metrics;
