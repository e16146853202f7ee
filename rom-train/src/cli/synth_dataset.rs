//! `rom-train synth-dataset`: a synthetic dataset directory for tests and demos.

use std::path::PathBuf;

use anyhow::bail;
use rom_train::data::synthetic::{self, SyntheticSpec};

/// Arguments of `rom-train synth-dataset`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Case duration (s).
    #[arg(long, default_value_t = 500.0)]
    duration: f64,
    /// Number of cases (the last is held out).
    #[arg(long, default_value_t = 12)]
    cases: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// Writes the dataset in fom-sim's directory format.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.cases < 2 {
        bail!("--cases must be at least 2 (one is held out)");
    }
    let spec = SyntheticSpec {
        duration_s: args.duration,
        cases: args.cases,
        ..SyntheticSpec::default()
    };
    synthetic::dataset(&spec, args.seed).write_dir(&args.out)?;
    println!(
        "wrote {}",
        args.out.join(fom_sim::dataset::MANIFEST).display()
    );
    Ok(())
}
