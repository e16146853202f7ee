//! `rom-train config`: print every hyperparameter with its default, as TOML.

/// Prints the default configuration.
pub fn run() -> anyhow::Result<()> {
    print!("{}", rom_train::Config::default().to_toml());
    Ok(())
}
