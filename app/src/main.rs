//! The `rgvlmd` binary.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = app::cli::Cli::parse();
    match app::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => match error.downcast_ref::<app::qi_runner::Interrupted>() {
            // Stopped by Ctrl-C after a safe stop: the shell's convention for SIGINT.
            Some(stopped) => {
                eprintln!("rgvlmd: {stopped}");
                std::process::ExitCode::from(130)
            }
            None => {
                eprintln!("error: {error:#}");
                std::process::ExitCode::FAILURE
            }
        },
    }
}
