//! rerun recordings in a build without the `rerun` feature (the lean build `scripts/demo.sh`
//! makes): the same calls as the recording module, each an error that says how to get a build
//! that records.

use std::path::Path;

use anyhow::{Result, bail};
use engine::pipeline::Outcome;
use engine::robot::Nao;

/// Why there is no recording, and the build that makes one.
const ABSENT: &str = "this rgvlmd was built without rerun recordings (the lean build of \
                      scripts/demo.sh); build the full one with `cargo build -p rgvlmd-app` and run \
                      it again with --rerun";

/// Refuses: recordings need the `rerun` feature.
pub fn log_outcome(
    _outcome: &Outcome,
    _nao: &Nao,
    _path: Option<&Path>,
    _connect: bool,
) -> Result<()> {
    bail!(ABSENT)
}

/// Refuses: recordings need the `rerun` feature.
pub fn log_delivery(
    _outcome: Option<&Outcome>,
    _nao: &Nao,
    _executive: &[serde_json::Value],
    _path: &Path,
) -> Result<()> {
    bail!(ABSENT)
}
