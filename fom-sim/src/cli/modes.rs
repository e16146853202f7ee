//! `fom-sim modes`: natural frequencies of the pile on its initial soil tangent.

use std::io::Write as _;
use std::path::PathBuf;

use fom_sim::assembly::System;
use fom_sim::atomic_write;
use fom_sim::modes::natural_modes;

/// Arguments of `fom-sim modes`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (TOML); the default model if omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Number of modes per bending plane.
    #[arg(long, default_value_t = 3)]
    count: usize,
    /// Also write the modes as CSV: mode,plane,frequency_hz,w1..wN (lateral mode shape at
    /// each node, node 1 at the mudline, largest magnitude 1).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Prints the frequencies (and writes the CSV atomically when asked).
pub fn run(args: Args) -> anyhow::Result<()> {
    let model = super::load_model(args.model.as_deref())?;
    let system = System::new(&model)?;
    let modes = natural_modes(&system, args.count)?;
    println!("mode  plane  frequency (Hz)  period (s)");
    for (i, m) in modes.iter().enumerate() {
        let plane = if m.plane == 0 { "x-z" } else { "y-z" };
        println!(
            "{:>4}  {plane:>5}  {:>14.4}  {:>10.5}",
            i + 1,
            m.frequency_hz,
            1.0 / m.frequency_hz
        );
    }
    if let Some(out) = &args.out {
        let nodes = system.dofs.nodes;
        atomic_write(out, |w| {
            write!(w, "mode,plane,frequency_hz")?;
            for i in 1..=nodes {
                write!(w, ",w{i}")?;
            }
            writeln!(w)?;
            for (i, m) in modes.iter().enumerate() {
                write!(w, "{},{},{:?}", i + 1, m.plane, m.frequency_hz)?;
                for v in &m.shape {
                    write!(w, ",{v:?}")?;
                }
                writeln!(w)?;
            }
            Ok(())
        })?;
    }
    Ok(())
}
