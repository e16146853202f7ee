//! `rom-train loo`: leave-one-out over fom-sim's presets for the ROM itself, each fold a full
//! retraining, beside the baselines fitted on the same cases.

use std::path::PathBuf;

use anyhow::Context;
use rom_train::loo::{self, files, Event, Options};
use rom_train::report::markdown::pct;
use rom_train::{Dataset, Progress};

/// Arguments of `rom-train loo`.
#[derive(clap::Args)]
pub struct Args {
    /// Dataset directory (fom-sim layout with manifest.json), e.g. `pipeline`'s OUT/dataset.
    #[arg(long)]
    data: PathBuf,
    /// Output directory: `loo.json`, `loo.md` and `folds/<preset>/` (checkpoints, model,
    /// `fold.json`); a rerun skips finished folds and resumes an interrupted one.
    #[arg(long)]
    out: PathBuf,
    /// TOML configuration of every fold's training, windows and baselines (defaults when
    /// omitted).
    #[arg(long)]
    config: Option<PathBuf>,
    /// The presets to leave out, comma-separated (default: every fom-sim preset in the
    /// dataset). The training pool is the same whichever are chosen: every training case and
    /// every held-out preset, minus the fold's case.
    #[arg(long, value_delimiter = ',')]
    folds: Option<Vec<String>>,
    /// Folds trained at the same time, one thread each (progress bars are hidden above 1).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    jobs: u64,
}

/// Runs the folds, printing one line per fold on stderr, and the table's path.
pub fn run(args: Args, progress: Progress) -> anyhow::Result<()> {
    let cfg = super::load_config(args.config.as_deref())?;
    let ds = Dataset::read_dir(&args.data)
        .with_context(|| format!("reading dataset {}", args.data.display()))?;
    let opts = Options {
        folds: args.folds,
        jobs: usize::try_from(args.jobs).unwrap_or(1),
        progress,
        data_source: args.data.display().to_string(),
    };
    let on_event = |ev: Event<'_>| match ev {
        Event::Skipped { case, path } => {
            eprintln!(
                "fold {case}: finished earlier, skipped ({})",
                path.display()
            )
        }
        Event::Started {
            case,
            train_cases,
            resuming,
        } => eprintln!(
            "fold {case}: training on {train_cases} cases{}",
            if resuming {
                ", resuming from its checkpoints"
            } else {
                ""
            }
        ),
        Event::Finished { fold, done, total } => {
            let e = &fold.eval;
            let baselines: Vec<String> = e
                .baselines
                .iter()
                .map(|b| format!("{} {}", b.model, pct(b.nmse.steady.mean_percent)))
                .collect();
            eprintln!(
                "fold {} done ({done}/{total}, {:.0} s): steady NMSE ROM {}, {}",
                fold.case,
                fold.cost.fold_seconds,
                pct(e.rom.steady.mean_percent),
                baselines.join(", ")
            );
        }
    };
    let report = loo::run(&cfg, &ds, &args.out, &opts, &on_event)
        .with_context(|| format!("leave-one-out on {}", args.data.display()))?;
    println!(
        "leave-one-out: {} folds; {}",
        report.folds.len(),
        args.out.join(files::MARKDOWN).display()
    );
    Ok(())
}
