//! `rom-train evaluate`: score a trained model on the cases of a dataset directory.

use std::path::PathBuf;

use anyhow::Context;
use rom_train::evaluate::score::evaluate_cases;
use rom_train::io::write_atomic;
use rom_train::report::table::table;
use rom_train::{Case, Dataset, Rom};

/// Arguments of `rom-train evaluate`.
#[derive(clap::Args)]
pub struct Args {
    /// Host model (`model-host.json`).
    #[arg(long)]
    model: PathBuf,
    /// Dataset directory (fom-sim layout with manifest.json).
    #[arg(long)]
    data: PathBuf,
    /// Score every case, training cases included (default: the held-out cases).
    #[arg(long, conflicts_with = "case")]
    all: bool,
    /// Score only this case (repeatable).
    #[arg(long)]
    case: Vec<String>,
    /// TOML configuration whose `[eval]` windows are used (defaults when omitted).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also write the full results (per-DOF NMSE included) to this JSON file.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Prints the table (and writes the JSON).
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = super::load_config(args.config.as_deref())?;
    let rom = Rom::load(&args.model)?;
    let ds = Dataset::read_dir(&args.data)
        .with_context(|| format!("reading dataset {}", args.data.display()))?;
    let every: Vec<&Case> = ds.train.iter().chain(&ds.test).collect();
    let cases: Vec<&Case> = if args.all {
        every
    } else if args.case.is_empty() {
        ds.test.iter().collect()
    } else {
        args.case
            .iter()
            .map(|name| {
                every
                    .iter()
                    .copied()
                    .find(|c| &c.name == name)
                    .with_context(|| {
                        let names: Vec<&str> = every.iter().map(|c| c.name.as_str()).collect();
                        format!(
                            "{}: no case `{name}` (cases: {})",
                            args.data.display(),
                            names.join(", ")
                        )
                    })
            })
            .collect::<anyhow::Result<_>>()?
    };
    let evals = evaluate_cases(&rom, &cases, &cfg.eval)
        .with_context(|| format!("evaluating {}", args.model.display()))?;
    print!("{}", table(&evals, &cfg.eval));
    if let Some(path) = args.json {
        let text = serde_json::to_string_pretty(&evals)?;
        write_atomic(&path, text.as_bytes())?;
        println!("results: {}", path.display());
    }
    Ok(())
}
