//! The `bounce` binary: the command line (`cli/`: arguments, the wiring of library stages
//! for each subcommand, progress, the benchmark) over the `bounce` library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(cli::Outcome::Done) => ExitCode::SUCCESS,
        Ok(cli::Outcome::Interrupted) => ExitCode::from(cli::EXIT_INTERRUPTED),
        Err(e) => {
            eprintln!("error: {}", cli::error_message(&e));
            ExitCode::from(cli::exit_code(&e))
        }
    }
}
