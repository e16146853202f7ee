//! `rom-train`: trains, evaluates and exports the monopile's AE + LSTM reduced-order model.
use std::path::PathBuf;

use anyhow::Context;
use clap::{Parser, Subcommand};
use rom_train::train::{Checkpoints, Progress};
use rom_train::Config;

/// Autoencoder + LSTM reduced-order model of a monopile in nonlinear soil.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Development run on a synthetic modal dataset (no FOM needed).
    Synthetic {
        /// TOML configuration (defaults when omitted).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory (checkpoints).
        #[arg(long)]
        out: PathBuf,
        /// Case duration (s).
        #[arg(long, default_value_t = 500.0)]
        duration: f64,
    },
}

fn main() -> std::process::ExitCode {
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Synthetic {
            config,
            out,
            duration,
        } => {
            let cfg = match config {
                Some(p) => Config::read(&p)?,
                None => Config::default(),
            };
            let spec = rom_train::synthetic::SyntheticSpec {
                duration_s: duration,
                ..Default::default()
            };
            let ds = rom_train::synthetic::dataset(&spec, cfg.seed);
            let fitted =
                rom_train::train::fit(&cfg, &ds.train, &Checkpoints::In(out), Progress::Show)
                    .context("training")?;
            let (ev, _) = rom_train::metrics::evaluate(&fitted.rom, &ds.test[0], &cfg.eval);
            println!(
                "AE {:.1} s, LSTM {:.1} s; ROM steady {:.3} % transient {:.3} %; AE steady {:.3} % transient {:.3} %; predict {:.1} ms",
                fitted.summary.ae_seconds,
                fitted.summary.lstm_seconds,
                ev.rom.steady.mean_percent,
                ev.rom.transient.mean_percent,
                ev.autoencoder.steady.mean_percent,
                ev.autoencoder.transient.mean_percent,
                ev.predict_seconds * 1e3
            );
            for (i, e) in fitted.summary.lstm_history.iter().enumerate() {
                println!(
                    "lstm epoch {i}: train {:.3e} val {:.3e} p {:.2}",
                    e.train, e.val, e.rollout_probability
                );
            }
            for (i, e) in fitted.summary.ae_history.iter().enumerate() {
                println!("ae epoch {i}: train {:.3e} val {:.3e}", e.train, e.val);
            }
        }
    }
    Ok(())
}
