//! `fom-sim pushover`: static, load-controlled pushover of the pile head.

use std::path::PathBuf;

use fom_sim::pushover::{pushover, write_curve};

/// Arguments of `fom-sim pushover`. The peak loads are applied in equal increments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model file (TOML); the default model if omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Output CSV: factor,fx,fy,mx,my,x1,y1,rx1,ry1.
    #[arg(long)]
    out: PathBuf,
    /// Peak force along +x (N).
    #[arg(long, default_value_t = 10e6, allow_negative_numbers = true)]
    fx: f64,
    /// Peak force along +y (N).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    fy: f64,
    /// Peak moment about +x (N·m).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    mx: f64,
    /// Peak moment about +y (N·m).
    #[arg(long, default_value_t = 300e6, allow_negative_numbers = true)]
    my: f64,
    /// Number of load increments.
    #[arg(long, default_value_t = 50)]
    steps: usize,
}

/// Runs the pushover and writes the curve atomically.
pub fn run(args: Args) -> anyhow::Result<()> {
    let inputs: Vec<&std::path::Path> = args.model.as_deref().into_iter().collect();
    super::refuse_overwriting_input(&args.out, &inputs)?;
    let model = super::load_model_for_loading(args.model.as_deref())?;
    let curve = pushover(&model, [args.fx, args.fy, args.mx, args.my], args.steps)?;
    write_curve(&args.out, &curve)?;
    Ok(())
}
