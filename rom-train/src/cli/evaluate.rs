//! `rom-train evaluate`: score a trained model and its baselines on the cases of a dataset
//! directory, optionally with leave-one-out over the presets for the baselines.

use std::path::{Path, PathBuf};

use anyhow::Context;
use rom_train::baseline::loo::leave_one_out;
use rom_train::baseline::Baseline;
use rom_train::evaluate::score::evaluate_cases;
use rom_train::export::{self, Embedded};
use rom_train::io::write_atomic;
use rom_train::pipeline::files;
use rom_train::report::table::{loo_table, table};
use rom_train::{Case, Dataset, Predictor, Rom};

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
    /// Directory of the baselines fitted with the model (`baseline-static.json`,
    /// `baseline-arx.json`, written by `pipeline` and `train`). Default: the model's directory.
    #[arg(long, conflicts_with = "no_baselines")]
    baselines: Option<PathBuf>,
    /// Score the ROM alone (for a model trained without baselines).
    #[arg(long)]
    no_baselines: bool,
    /// Also run leave-one-out over the twelve fom-sim presets found in the dataset, for the
    /// baselines only: each preset in turn is left out, the static map and the ARX model are
    /// refitted (with `[baselines]` of `--config`) on every other training case and scored on
    /// it. The ROM is not retrained per fold; `rom-train loo` retrains it.
    #[arg(long)]
    leave_one_out: bool,
    /// Also score rom-infer's engine on the host model exported at this precision
    /// (repeatable; a column beside the baselines, named `ROM, rom-infer <precision>`).
    #[arg(long, value_enum)]
    precision: Vec<super::PrecisionArg>,
}

/// Prints the table (and writes the JSON).
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = super::load_config(args.config.as_deref())?;
    let rom = Rom::load(&args.model)?;
    let ds = Dataset::read_dir(&args.data)
        .with_context(|| format!("reading dataset {}", args.data.display()))?;
    let every: Vec<&Case> = ds.train.iter().chain(&ds.test).collect();
    let cases: Vec<&Case> = if args.all {
        every.clone()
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
    let baselines = if args.no_baselines {
        Vec::new()
    } else {
        let dir = match &args.baselines {
            Some(d) => d.clone(),
            None => args
                .model
                .parent()
                .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
        };
        load_baselines(&dir, &rom)?
    };
    // The files first: each engine borrows its bytes.
    let exported = args
        .precision
        .iter()
        .map(|p| export::encode(&rom, (*p).into()))
        .collect::<Result<Vec<_>, _>>()
        .with_context(|| format!("exporting {}", args.model.display()))?;
    let engines = exported
        .iter()
        .map(|bytes| Embedded::parse(bytes))
        .collect::<Result<Vec<_>, _>>()
        .with_context(|| {
            format!(
                "loading the export of {} in rom-infer",
                args.model.display()
            )
        })?;
    let refs: Vec<&dyn Predictor> = baselines
        .iter()
        .map(|b| b as &dyn Predictor)
        .chain(engines.iter().map(|e| e as &dyn Predictor))
        .collect();
    let evals = evaluate_cases(&rom, &refs, &cases, &cfg.eval)
        .with_context(|| format!("evaluating {}", args.model.display()))?;
    let folds = if args.leave_one_out {
        let presets = fom_sim::loads::presets();
        let names: Vec<&str> = presets
            .cases
            .iter()
            .map(|c| c.name.as_str())
            .filter(|n| every.iter().any(|c| c.name == *n))
            .collect();
        if names.is_empty() {
            anyhow::bail!(
                "{}: --leave-one-out needs fom-sim's presets (prod-05 … storm-50y); the dataset has none",
                args.data.display()
            );
        }
        leave_one_out(&ds, &names, &cfg.baselines, &cfg.eval)
            .with_context(|| format!("leave-one-out on {}", args.data.display()))?
    } else {
        Vec::new()
    };
    print!("{}", table(&evals, &cfg.eval));
    if !folds.is_empty() {
        print!("{}", loo_table(&folds));
    }
    if let Some(path) = args.json {
        let text = if args.leave_one_out {
            serde_json::to_string_pretty(&serde_json::json!({
                "cases": evals,
                "leave_one_out_baselines": folds,
            }))?
        } else {
            serde_json::to_string_pretty(&evals)?
        };
        write_atomic(&path, text.as_bytes())?;
        println!("results: {}", path.display());
    }
    Ok(())
}

/// The baselines saved in `dir`, each checked against the model's DOFs and time step: the
/// static map and the ARX model, and the static map with the inertia correction when the
/// model has one.
fn load_baselines(dir: &Path, rom: &Rom) -> anyhow::Result<Vec<Baseline>> {
    let inertia = rom.inertia.is_some().then_some(files::BASELINE_INERTIA);
    files::BASELINES
        .iter()
        .copied()
        .chain(inertia)
        .map(|name| {
            let path = dir.join(name);
            if !path.exists() {
                anyhow::bail!(
                    "{}: no such baseline (written by `rom-train pipeline` and `train` next to the \
                     model; pass --baselines DIR, or --no-baselines to score the ROM alone)",
                    path.display()
                );
            }
            let b = Baseline::load(&path)?;
            if b.dof_names() != rom.dof_names.as_slice()
                || (b.dt_s() - rom.dt_s).abs() > 1e-6 * rom.dt_s
            {
                anyhow::bail!(
                    "{}: {} DOFs at dt = {} s, the model has {} DOFs at dt = {} s",
                    path.display(),
                    b.dof_names().len(),
                    b.dt_s(),
                    rom.dof_names.len(),
                    rom.dt_s
                );
            }
            Ok(b)
        })
        .collect()
}
