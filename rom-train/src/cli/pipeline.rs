//! `rom-train pipeline`: dataset → training → report → model files.

use std::path::PathBuf;

use anyhow::Context;
use rom_train::data::source::{self, Source};
use rom_train::data::synthetic::SyntheticSpec;
use rom_train::pipeline::{self, files};
use rom_train::report::markdown::headline;
use rom_train::Progress;

/// Arguments of `rom-train pipeline`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory (report, model files, checkpoints; an interrupted run resumes).
    #[arg(long)]
    out: PathBuf,
    /// Existing dataset directory (fom-sim layout with manifest.json), read as it is.
    /// Default: build fom-sim's 12 preset cases (default model) into OUT/dataset; cases
    /// already complete there are reused, an interrupted build resumes.
    #[arg(long, conflicts_with = "synthetic")]
    data: Option<PathBuf>,
    /// Threads for building the FOM dataset (default: one per core).
    #[arg(long, conflicts_with_all = ["data", "synthetic"])]
    jobs: Option<usize>,
    /// Use the synthetic modal system instead of FOM data (development, CI).
    #[arg(long)]
    synthetic: bool,
    /// Synthetic case duration (s).
    #[arg(long, default_value_t = 500.0)]
    synthetic_duration: f64,
    /// TOML configuration (defaults when omitted; see `rom-train config`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Skip the ablation of the free-run measures (saves three LSTM trainings).
    #[arg(long)]
    no_ablation: bool,
}

/// Runs the pipeline and prints its headline.
pub fn run(args: Args, progress: Progress) -> anyhow::Result<()> {
    let cfg = super::load_config(args.config.as_deref())?;
    let source = match (args.data, args.synthetic) {
        (Some(dir), _) => Source::Dir(dir),
        (None, true) => Source::Synthetic(SyntheticSpec {
            duration_s: args.synthetic_duration,
            ..SyntheticSpec::default()
        }),
        (None, false) => Source::Fom(Box::new(fom_sim::DatasetOptions {
            jobs: args.jobs,
            progress: match progress {
                Progress::Hide => fom_sim::dataset::Progress::Hidden,
                Progress::Show => fom_sim::dataset::Progress::Bar,
            },
            ..fom_sim::DatasetOptions::new(args.out.join("dataset"))
        })),
    };
    let loaded = source::load(&source, cfg.seed).context("building or loading the dataset")?;
    let opts = pipeline::Options {
        ablation: !args.no_ablation,
        progress,
        data_source: loaded.description,
        fom_seconds: loaded.fom_seconds,
    };
    let m = pipeline::run(&cfg, &loaded.dataset, &args.out, &opts).context("pipeline")?;
    println!("{}", headline(&m));
    println!("report: {}", args.out.join(files::REPORT).display());
    Ok(())
}
