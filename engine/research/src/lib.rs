//! RG-VLMD engine tier `engine_research`: the experiments on models and corpora. The `engine` crate re-exports it.

#![warn(missing_docs)]

pub mod experiments;
