//! The `bounce` binary: parses arguments and hands them to the library (see cli.rs).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = bounce::cli::Cli::parse();
    match bounce::cli::run(cli) {
        Ok(bounce::cli::Outcome::Done) => ExitCode::SUCCESS,
        Ok(bounce::cli::Outcome::Interrupted) => ExitCode::from(bounce::cli::EXIT_INTERRUPTED),
        Err(e) => {
            eprintln!("error: {}", bounce::cli::error_message(&e));
            ExitCode::from(bounce::cli::exit_code(&e))
        }
    }
}
