//! The `rgvlmd` binary.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = app::cli::Cli::parse();
    match app::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
