//! `rgvlmd policy ...`: the affect-driven teaching-act policy over a V/A sequence.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Subcommand;
use engine::policy::Thresholds;

/// `rgvlmd policy ...` commands.
#[derive(Debug, Subcommand)]
pub enum PolicyCommand {
    /// Decide a teaching act per sentence from a V/A sequence (CSV: valence,arousal[,confidence]).
    Run {
        /// The CSV file.
        file: PathBuf,
        /// Thresholds (TOML; defaults in assets/config/policy.toml).
        #[arg(long)]
        thresholds: Option<PathBuf>,
    },
}

/// Runs a `policy` command.
pub fn run(command: PolicyCommand) -> Result<()> {
    match command {
        PolicyCommand::Run { file, thresholds } => run_policy(&file, thresholds.as_deref()),
    }
}

/// `rgvlmd policy run`: one line per sample, the act with the rule and reason behind it.
fn run_policy(file: &Path, thresholds: Option<&Path>) -> Result<()> {
    let text =
        std::fs::read_to_string(file).with_context(|| format!("cannot read {}", file.display()))?;
    let samples = engine::policy::read_affect_csv(&text, &file.display().to_string())?;
    let thresholds = match thresholds {
        Some(path) => {
            let t = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            Thresholds::from_toml(&t, &path.display().to_string())?
        }
        None => Thresholds::default(),
    };
    let decisions = engine::policy::decide_all(&thresholds, &samples);
    println!(
        "{:>4} {:>7} {:>7} {:>7} {:>7}  {:<10} reason",
        "#", "valence", "arousal", "v_s", "a_s", "act"
    );
    for (i, (sample, d)) in samples.iter().zip(&decisions).enumerate() {
        println!(
            "{i:>4} {:>7.3} {:>7.3} {:>7.3} {:>7.3}  {:<10} {}: {}",
            sample.valence,
            sample.arousal,
            d.state.valence,
            d.state.arousal,
            d.act.name(),
            d.rule,
            d.reason
        );
    }
    Ok(())
}
