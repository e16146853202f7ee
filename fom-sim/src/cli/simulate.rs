//! `fom-sim simulate`: the dynamic run.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use fom_sim::{simulate_with, Options, Outputs};

/// Arguments of `fom-sim simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (TOML); the default model if omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Mudline loads: CSV with header time,fx,fy,mx,my (s, N, N, N·m, N·m), or OpenFAST text
    /// output (.out, channels ReactFXss…ReactMYss; see fom-sim/LOADS.md).
    #[arg(long)]
    loads: PathBuf,
    /// Response file: CSV (time,x1..xN,y1..yN), or .npy when the name ends in .npy.
    #[arg(long)]
    out: PathBuf,
    /// Also write rotations rx1..rxN, ry1..ryN (rad).
    #[arg(long)]
    rotations: bool,
    /// Also write nodal soil resistances px1..pxN, py1..pyN (N).
    #[arg(long)]
    spring_forces: bool,
    /// No progress bar even on a terminal.
    #[arg(long)]
    quiet: bool,
}

/// Runs the simulation and writes the response atomically.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut inputs = vec![args.loads.as_path()];
    inputs.extend(args.model.as_deref());
    super::refuse_overwriting_input(&args.out, &inputs)?;
    let model = super::load_model_for_loading(args.model.as_deref())?;
    let loads = fom_sim::read_any(&args.loads)?;
    let options = Options {
        outputs: Outputs {
            rotations: args.rotations,
            spring_forces: args.spring_forces,
        },
    };
    let bar = (!args.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(1000);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {percent:>3}% simulated, eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let start = Instant::now();
    let (response, stats) = simulate_with(&model, &loads, &options, &mut |f| {
        if let Some(b) = &bar {
            b.set_position((f * 1000.0) as u64);
        }
    })
    .with_context(|| format!("simulating {}", args.loads.display()))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let elapsed = start.elapsed();
    response.write(&args.out)?;
    if !args.quiet {
        eprintln!(
            "fom-sim: {} steps, {} Newton iterations, {} factorisations, {} cut-backs in {:.3} s; wrote {} rows to {}",
            stats.steps,
            stats.iterations,
            stats.factorizations,
            stats.cutbacks,
            elapsed.as_secs_f64(),
            response.rows(),
            args.out.display()
        );
    }
    Ok(())
}
