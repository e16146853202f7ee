//! The subcommands. To add one: a file with an `Args` struct and a `run(args, progress)`
//! function, a variant in [`Command`] and a line in [`run`].

mod bench;
mod config;
mod evaluate;
mod loo;
mod pipeline;
mod predict;
mod synth_dataset;
mod train;

use std::path::Path;

use clap::{Parser, Subcommand, ValueEnum};
use rom_infer::Precision;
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
    /// Leave-one-out over fom-sim's presets for the ROM: each preset in turn is left out, the
    /// whole ROM is retrained without it and scored on it, beside the baselines fitted on the
    /// same cases (loo.json, loo.md; resumable).
    Loo(loo::Args),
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
        Command::Loo(a) => loo::run(a, progress),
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

/// The precision of an exported rom-infer file, as `--precision` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// f32 weights and arithmetic (the reference for the others).
    F32,
    /// int8 weights, one scale per row, dequantised to f32 arithmetic.
    Int8,
    /// int16 weights, Q15 activations, i32 accumulators: integer arithmetic only.
    Fixed16,
    /// int8 weights, Q15 activations, i32 accumulators: the smallest file.
    Fixed8,
}

impl From<PrecisionArg> for Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::F32 => Precision::F32,
            PrecisionArg::Int8 => Precision::Int8,
            PrecisionArg::Fixed16 => Precision::Fixed16,
            PrecisionArg::Fixed8 => Precision::Fixed8,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rom_train::export::{precision_name, PRECISIONS};

    #[test]
    fn precision_names_parse_to_their_precision() {
        // Every name the report writes parses back to the same precision, so a file name
        // or a `metrics.json` row can be fed to `--precision`.
        for p in PRECISIONS {
            let arg = PrecisionArg::from_str(precision_name(p), false).unwrap();
            assert_eq!(Precision::from(arg), p);
        }
        assert_eq!(PrecisionArg::value_variants().len(), PRECISIONS.len());
        assert_eq!(
            Precision::from(PrecisionArg::from_str("FIXED16", true).unwrap()),
            Precision::Fixed16
        );
        for bad in ["int16", "f64", "", "fixed"] {
            assert!(PrecisionArg::from_str(bad, true).is_err(), "{bad}");
        }
    }

    #[test]
    fn predict_parses_the_precision_flag() {
        let predict = |precision: &str| {
            Cli::try_parse_from([
                "rom-train",
                "predict",
                "--model",
                "m.json",
                "--loads",
                "l.csv",
                "--out",
                "o.csv",
                "--precision",
                precision,
            ])
        };
        let cli = predict("fixed8").unwrap();
        assert!(matches!(cli.command, Command::Predict(_)));
        let err = predict("int4");
        assert!(err.is_err());
    }
}
