//! `rom-train pipeline`: dataset → training → report → model files.

use std::path::PathBuf;

use anyhow::Context;
use fom_sim::loads::excite::MIN_DURATION_S;
use rom_train::data::source::{self, Source};
use rom_train::data::suite::{Suite, SuiteSpec, DEFAULT_GENERATED_DURATION_S};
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
    /// Default: build the suite's FOM dataset (fom-sim's 12 presets, `prod-13` held out, plus
    /// the generated training histories and the held-out `ood-*` presets) into OUT/dataset;
    /// cases already complete there are reused, an interrupted build resumes.
    #[arg(long, conflicts_with = "synthetic")]
    data: Option<PathBuf>,
    /// FOM suite: `study` (the default model) or `hysteretic` (Masing unloading, presets
    /// ramped in over 20 s).
    #[arg(long, value_enum, default_value = "study", conflicts_with_all = ["data", "synthetic"])]
    suite: Suite,
    /// Generated training histories (fom-sim's `excite` kind, gen-001 …) added to the 11
    /// training presets; 0 trains on the study's cases alone. Default: 36 for each suite.
    #[arg(long, conflicts_with_all = ["data", "synthetic"])]
    generated: Option<usize>,
    /// Duration of each generated history (s).
    #[arg(long, default_value_t = DEFAULT_GENERATED_DURATION_S, conflicts_with_all = ["data", "synthetic"])]
    generated_duration: f64,
    /// Leave out the five out-of-distribution test presets (`ood-*`).
    #[arg(long, conflicts_with_all = ["data", "synthetic"])]
    no_ood: bool,
    /// Threads for building the FOM dataset (default: one per core).
    #[arg(long, conflicts_with_all = ["data", "synthetic"])]
    jobs: Option<usize>,
    /// Use the synthetic modal system instead of FOM data (development, CI).
    #[arg(long)]
    synthetic: bool,
    /// Synthetic case duration (s).
    #[arg(long, default_value_t = 500.0)]
    synthetic_duration: f64,
    /// TOML configuration (when omitted: the defaults, see `rom-train config`, or with
    /// `--suite hysteretic` the shipped rom-train/configs/hysteretic.toml).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Also train and report the ablation: the study's setup and each step towards the
    /// default (teacher forcing, before, play, stream, play+stream, the latent skip), each an
    /// extra LSTM training on the same autoencoder (five or six; the suite then takes about
    /// twice as long).
    #[arg(long)]
    ablation: bool,
    /// No ablation (the default; kept so older commands still run).
    #[arg(long, hide = true, conflicts_with = "ablation")]
    no_ablation: bool,
}

/// Runs the pipeline and prints its headline.
pub fn run(args: Args, progress: Progress) -> anyhow::Result<()> {
    let cfg = match (&args.config, args.suite) {
        (None, Suite::Hysteretic) if args.data.is_none() && !args.synthetic => {
            rom_train::Config::hysteretic()
        }
        (path, _) => super::load_config(path.as_deref())?,
    };
    let mut suite = None;
    let source = match (args.data, args.synthetic) {
        (Some(dir), _) => Source::Dir(dir),
        (None, true) => Source::Synthetic(SyntheticSpec {
            duration_s: args.synthetic_duration,
            ..SyntheticSpec::default()
        }),
        (None, false) => {
            if !(args.generated_duration.is_finite() && args.generated_duration >= MIN_DURATION_S) {
                anyhow::bail!(
                    "--generated-duration {} s: must be at least {MIN_DURATION_S} s",
                    args.generated_duration
                );
            }
            let default = SuiteSpec::of(args.suite);
            let spec = SuiteSpec {
                generated: args.generated.unwrap_or(default.generated),
                generated_duration_s: args.generated_duration,
                ood: !args.no_ood,
                ..default
            };
            suite = Some(spec.describe());
            Source::Fom(Box::new(fom_sim::DatasetOptions {
                jobs: args.jobs,
                progress: match progress {
                    Progress::Hide => fom_sim::dataset::Progress::Hidden,
                    Progress::Show => fom_sim::dataset::Progress::Bar,
                },
                ..spec.dataset_options(args.out.join("dataset"))
            }))
        }
    };
    let mut loaded = source::load(&source, cfg.seed).context("building or loading the dataset")?;
    if let Some(s) = suite {
        loaded.description = format!("{s}; {}", loaded.description);
    }
    let opts = pipeline::Options {
        ablation: args.ablation && !args.no_ablation,
        progress,
        data_source: loaded.description,
        fom_seconds: loaded.fom_seconds,
    };
    let m = pipeline::run(&cfg, &loaded.dataset, &args.out, &opts).context("pipeline")?;
    println!("{}", headline(&m));
    println!("report: {}", args.out.join(files::REPORT).display());
    Ok(())
}
