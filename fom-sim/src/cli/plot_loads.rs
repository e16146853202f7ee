//! `fom-sim plot-loads`: a PNG of the load histories of a few cases side by side.

use std::path::PathBuf;

use fom_sim::loads;

/// Arguments of `fom-sim plot-loads`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Presets to plot (repeatable); default prod-11 and storm-50y.
    #[arg(long = "case")]
    cases: Vec<String>,
    /// Load files to plot (repeatable): loads CSV or OpenFAST .out.
    #[arg(long = "loads")]
    files: Vec<PathBuf>,
    /// Plot only the first this many seconds of the presets (default: all 500 s).
    #[arg(long)]
    duration: Option<f64>,
    /// Image width (px).
    #[arg(long, default_value_t = 1400)]
    width: u32,
    /// Image height (px).
    #[arg(long, default_value_t = 900)]
    height: u32,
}

/// Generates (or reads) the histories and draws them.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut names = args.cases.clone();
    if names.is_empty() && args.files.is_empty() {
        names = vec!["prod-11".into(), "storm-50y".into()];
    }
    let mut histories = Vec::new();
    for n in &names {
        let mut p = loads::find_preset(n)?.params;
        if let Some(d) = args.duration {
            p.duration = d;
        }
        histories.push((n.clone(), loads::generate(&p)?));
    }
    for f in &args.files {
        histories.push((f.display().to_string(), fom_sim::read_any(f)?));
    }
    let refs: Vec<(&str, &fom_sim::LoadHistory)> =
        histories.iter().map(|(n, h)| (n.as_str(), h)).collect();
    fom_sim::plot::plot_loads(&args.out, &refs, args.width, args.height)?;
    eprintln!("fom-sim: wrote {}", args.out.display());
    Ok(())
}
