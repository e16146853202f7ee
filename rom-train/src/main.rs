//! `rom-train` command-line interface (subcommands land with the pipeline; see lib docs).
fn main() {}
