//! RG-VLMD engine tier `engine_pipeline`: the pipeline session and the delivery to the robot. The `engine` crate re-exports it.

#![warn(missing_docs)]

pub mod delivery;
pub mod pipeline;
