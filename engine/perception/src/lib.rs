//! RG-VLMD engine tier `engine_perception`: the learner read and answered: valence and arousal, the affect policy, the teaching plans. The `engine` crate re-exports it.

#![warn(missing_docs)]

pub mod affect;
pub mod policy;
pub mod reasoning;
