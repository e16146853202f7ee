//! `rom-train`: the command-line front end of the rom-train library.
//!
//! One subcommand per file in `cli/`; each parses its arguments (clap derive, doc comments as
//! help) and calls the library. Errors are printed once, with their context, and give exit
//! code 1 (2 for usage errors, from clap).

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
