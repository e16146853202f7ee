//! `rom-train train`: train on a dataset directory and write the model files.

use std::path::PathBuf;

use anyhow::Context;
use rom_train::baseline::fit_all;
use rom_train::model::inertia::Inertia;
use rom_train::pipeline::files;
use rom_train::{export, fit, Checkpoints, Dataset, Progress};

/// Arguments of `rom-train train`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset directory (manifest.json); held-out cases are not used.
    #[arg(long)]
    data: PathBuf,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// TOML configuration.
    #[arg(long)]
    config: Option<PathBuf>,
}

/// Trains and writes `model-host.json` and one rom-infer file per precision (`model-f32.rom`,
/// `model-int8.rom`, `model-fixed16.rom`, `model-fixed8.rom`), and fits the
/// baselines on the same training cases (`baseline-static.json`, `baseline-arx.json`).
pub fn run(args: Args, progress: Progress) -> anyhow::Result<()> {
    let cfg = super::load_config(args.config.as_deref())?;
    let ds = Dataset::read_dir(&args.data)
        .with_context(|| format!("reading dataset {}", args.data.display()))?;
    let checkpoints = Checkpoints::In(args.out.join(files::CHECKPOINTS));
    let inertia = Inertia::for_data(cfg.inertia, ds.model.as_ref(), &ds.train[0].dof_names)
        .context("inertia correction")?;
    let fitted =
        fit(&cfg, &ds.train, inertia.as_ref(), &checkpoints, progress).context("training")?;
    fitted.rom.save(&args.out.join(files::HOST))?;
    for precision in export::PRECISIONS {
        let file = files::model(precision)
            .with_context(|| format!("no file name for precision {precision:?}"))?;
        if let Some(e) = export::left_out(&fitted.rom, precision) {
            eprintln!("no {file}: {e}");
            continue;
        }
        export::write(&fitted.rom, precision, &args.out.join(file))?;
    }
    for b in
        fit_all(&ds.train, &cfg.baselines, inertia.as_ref()).context("fitting the baselines")?
    {
        b.save(&args.out.join(b.file_name()))?;
    }
    println!(
        "trained: autoencoder {:.1} s, LSTM {:.1} s; models in {}",
        fitted.summary.ae_seconds,
        fitted.summary.lstm_seconds,
        args.out.display()
    );
    Ok(())
}
