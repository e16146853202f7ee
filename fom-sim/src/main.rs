//! `fom-sim`: the command-line front end of the fom-sim library.
//!
//! One subcommand per file in `cli/`; each parses its arguments (clap derive, doc comments as
//! help) and calls the library. Errors are printed once, with their causes, and give exit
//! code 1 (2 for usage errors, from clap).

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fom-sim: error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}
