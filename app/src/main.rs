//! The `rgvlmd` binary.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = app::cli::Cli::parse();
    match app::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // Stopped by Ctrl-C after a safe stop: the shell's convention for SIGINT.
        Err(error) if app::qi_runner::is_interrupted(&error) => {
            eprintln!("rgvlmd: {error:#}");
            std::process::ExitCode::from(130)
        }
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
