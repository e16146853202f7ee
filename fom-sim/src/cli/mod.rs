//! The subcommands. To add one: a file with an `Args` struct and a `run(args)` function, a
//! variant in [`Command`] and a line in [`run`].

mod bench;
mod cases;
mod dataset;
mod loads;
mod model;
mod modes;
mod plot_loads;
mod pushover;
mod simulate;

use clap::{Parser, Subcommand};

/// Nonlinear soil–structure finite-element model of an offshore monopile on p-y springs.
#[derive(Debug, Parser)]
#[command(name = "fom-sim", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Print the default model (the study's monopile) as commented TOML.
    Model(model::Args),
    /// Run the dynamic model under a mudline load history.
    Simulate(simulate::Args),
    /// Static, load-controlled pushover: pile-head load–displacement curve as CSV.
    Pushover(pushover::Args),
    /// Natural frequencies (and mode shapes) of the pile on its initial soil tangent.
    Modes(modes::Args),
    /// Time the benchmark case: the model under the synthetic operational loads.
    Bench(bench::Args),
    /// Synthetic mudline loads for one case, or convert OpenFAST/CSV output to a loads CSV.
    Loads(Box<loads::Args>),
    /// List the load-case presets (or a cases.toml) with their parameters.
    Cases(cases::Args),
    /// Loads and FOM responses for a table of cases: case folders plus manifest.json.
    Dataset(dataset::Args),
    /// Plot load histories of presets or files into a PNG.
    PlotLoads(plot_loads::Args),
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Model(a) => model::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Pushover(a) => pushover::run(a),
        Command::Modes(a) => modes::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Loads(a) => loads::run(*a),
        Command::Cases(a) => cases::run(a),
        Command::Dataset(a) => dataset::run(a),
        Command::PlotLoads(a) => plot_loads::run(a),
    }
}

/// The model from `--model`, or the default model.
pub fn load_model(path: Option<&std::path::Path>) -> anyhow::Result<fom_sim::Model> {
    Ok(match path {
        Some(p) => fom_sim::Model::load(p)?,
        None => fom_sim::Model::default(),
    })
}

/// Refuses an output path that is one of the inputs (same file after resolving links and
/// `..`): the atomic rename would replace the input with the output.
pub fn refuse_overwriting_input(
    output: &std::path::Path,
    inputs: &[&std::path::Path],
) -> anyhow::Result<()> {
    let Ok(out) = std::fs::canonicalize(output) else {
        // The output does not exist yet, so it is no existing input.
        return Ok(());
    };
    for input in inputs {
        if std::fs::canonicalize(input).is_ok_and(|i| i == out) {
            anyhow::bail!(
                "--out {} is the input file {}: writing it would destroy the input; choose another output path",
                output.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// [`load_model`] for the runs under load: also refuses a pile without lateral soil
/// resistance, naming the file.
pub fn load_model_for_loading(path: Option<&std::path::Path>) -> anyhow::Result<fom_sim::Model> {
    let model = load_model(path)?;
    model
        .validate_lateral_resistance()
        .map_err(|e| match path {
            Some(p) => e.in_file(p),
            None => e,
        })?;
    Ok(model)
}
