//! `fom-sim model`: print a model as commented TOML.

use std::path::PathBuf;

/// Arguments of `fom-sim model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print this model file (validated, with defaults filled in) instead of the default.
    #[arg(long)]
    model: Option<PathBuf>,
}

/// Prints the model.
pub fn run(args: Args) -> anyhow::Result<()> {
    let model = super::load_model(args.model.as_deref())?;
    print!("{}", model.to_commented_toml());
    Ok(())
}
