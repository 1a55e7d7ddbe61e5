//! The `fenestra` command line: parses arguments, sets up logging, runs a
//! subcommand and maps its outcome to an exit code (0 success, 1 runtime
//! failure, 2 bad input or usage).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("fenestra: {:#}", failure.error);
            ExitCode::from(failure.code)
        }
    }
}
