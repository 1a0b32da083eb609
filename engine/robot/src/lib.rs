//! RG-VLMD engine tier `engine_robot`: NAO: the robot model, retargeting within its limits, the exports, and the executive's rules and reactive gestures. The `engine` crate re-exports it.

#![warn(missing_docs)]

pub mod executive;
pub mod robot;
