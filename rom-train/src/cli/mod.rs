//! The subcommands. To add one: a file with an `Args` struct and a `run(args, progress)`
//! function, a variant in [`Command`] and a line in [`run`].

mod bench;
mod config;
mod evaluate;
mod pipeline;
mod predict;
mod synth_dataset;
mod train;

use std::path::Path;

use clap::{Parser, Subcommand};
use rom_train::{Config, Progress};

/// Autoencoder + LSTM reduced-order model of a monopile in nonlinear soil.
#[derive(Parser)]
#[command(name = "rom-train", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// No progress bars.
    #[arg(long, global = true)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// The main job: dataset → train → test on the held-out case → report + model files.
    Pipeline(pipeline::Args),
    /// Train on a dataset directory and write the model files (no report).
    Train(train::Args),
    /// Predict displacements for a load history (fom-sim loads CSV → response CSV).
    Predict(predict::Args),
    /// Score a trained model on the cases of a dataset directory: NMSE of the free-running
    /// ROM, the autoencoder alone and the decoder bound, steady state, transient and after
    /// the onset.
    Evaluate(evaluate::Args),
    /// Write a synthetic dataset directory (manifest layout) for tests and demos.
    SynthDataset(synth_dataset::Args),
    /// Time ROM predictions of a 500 s operational load history (host f64 and rom-infer).
    Bench(bench::Args),
    /// Print the default configuration as TOML.
    Config,
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    let progress = if cli.quiet {
        Progress::Hide
    } else {
        Progress::Show
    };
    match cli.command {
        Command::Pipeline(a) => pipeline::run(a, progress),
        Command::Train(a) => train::run(a, progress),
        Command::Predict(a) => predict::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::SynthDataset(a) => synth_dataset::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Config => config::run(),
    }
}

/// The configuration from `--config`, or the defaults.
fn load_config(path: Option<&Path>) -> anyhow::Result<Config> {
    Ok(match path {
        Some(p) => Config::read(p)?,
        None => Config::default(),
    })
}
