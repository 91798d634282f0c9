//! `voxray`: render volumes headless from the command line.
#![forbid(unsafe_code)]

use std::process::ExitCode;

use voxray::cli;

use clap::{CommandFactory, FromArgMatches};

/// A command-line error in one line: clap's message and hints, without the
/// blank lines and the `--help` tip (help and version print as they are).
fn usage_error(e: clap::Error) -> ExitCode {
    if !e.use_stderr() {
        let _ = e.print();
        return ExitCode::SUCCESS;
    }
    let message = cli::host::one_line(&e);
    eprintln!("voxray: error: {message}");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    cli::timeline::start();
    let parsed = cli::Cli::command()
        .try_get_matches()
        .and_then(|m| cli::Cli::from_arg_matches(&m).map(|args| (args, cli::Given::of(&m))));
    let (args, given) = match parsed {
        Ok(parsed) => parsed,
        Err(e) => return usage_error(e),
    };
    match cli::run(args, &given) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if cli::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the error and its causes, no backtrace.
            eprintln!("voxray: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
