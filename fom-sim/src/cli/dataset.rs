//! `fom-sim dataset`: loads and FOM responses for a table of cases, in parallel, resumable
//! and shardable (see the library's `dataset` module for the layout).

use std::io::IsTerminal;
use std::path::PathBuf;

use fom_sim::dataset::{self, DatasetOptions, Progress, Shard};
use fom_sim::loads::{self, CaseTable};

/// Arguments of `fom-sim dataset`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Case table (TOML, `[[case]]` entries); the twelve presets if omitted.
    #[arg(long)]
    cases: Option<PathBuf>,
    /// Model file (TOML); the default model if omitted.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Dataset folder.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: one per core).
    #[arg(long)]
    jobs: Option<usize>,
    /// Compute only shard I of N (0-based): the cases k with k mod N = I.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Compute nothing: verify that every case is complete and write manifest.json (after
    /// sharded runs on separate machines).
    #[arg(long, conflicts_with_all = ["shard", "jobs"])]
    merge: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Runs (or merges) the dataset and reports what was done.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cases = match &args.cases {
        Some(p) => CaseTable::load(p)?,
        None => loads::presets(),
    };
    let opts = DatasetOptions {
        cases,
        model: super::load_model(args.model.as_deref())?,
        out: args.out.clone(),
        jobs: args.jobs,
        shard: args.shard.unwrap_or_default(),
        progress: if args.quiet || !std::io::stderr().is_terminal() {
            Progress::Hidden
        } else {
            Progress::Bar
        },
    };
    let manifest_path = args.out.join("manifest.json");
    if args.merge {
        let m = dataset::merge(&opts)?;
        eprintln!(
            "fom-sim: {} cases verified; wrote {}",
            m.cases.len(),
            manifest_path.display()
        );
        return Ok(());
    }
    let r = dataset::build(&opts)?;
    eprintln!(
        "fom-sim: shard {}/{}: {} cases computed, {} already complete, in {:.2} s",
        opts.shard.index,
        opts.shard.count,
        r.computed.len(),
        r.skipped.len(),
        r.seconds
    );
    match r.manifest {
        Some(m) => eprintln!(
            "fom-sim: all {} cases complete; wrote {}",
            m.cases.len(),
            manifest_path.display()
        ),
        None => eprintln!(
            "fom-sim: other shards' cases are still missing; the last shard to finish (or \
             `fom-sim dataset --merge`) writes manifest.json"
        ),
    }
    Ok(())
}
