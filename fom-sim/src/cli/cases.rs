//! `fom-sim cases`: the load-case presets (or a `cases.toml`) with their parameters, a table
//! with generated training cases and the out-of-distribution set added, or the coverage of
//! the load space by the generated cases.

use std::path::PathBuf;

use fom_sim::loads::{self, coverage, excite, CaseTable};

/// Arguments of `fom-sim cases`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// List this case table instead of the presets.
    #[arg(long)]
    cases: Option<PathBuf>,
    /// Print the table as `cases.toml` (a starting point for your own table).
    #[arg(long)]
    toml: bool,
    /// Append this many generated training cases (`gen-001`, …; kind `excite`).
    #[arg(long, value_name = "N", default_value_t = 0)]
    generated: usize,
    /// Length of each generated case (s).
    #[arg(long, default_value_t = 500.0)]
    duration: f64,
    /// Seed of `gen-001`; the next cases count up from it.
    #[arg(long, default_value_t = excite::GENERATED_FIRST_SEED)]
    first_seed: u64,
    /// Append the out-of-distribution test cases (`ood-sweep`, …; held out).
    #[arg(long)]
    ood: bool,
    /// Print the coverage of the load space instead (Markdown): the presets against
    /// `--generated` cases (default 40) and the out-of-distribution set.
    #[arg(long, conflicts_with_all = ["cases", "toml", "ood"])]
    coverage: bool,
}

/// Prints the table (or the coverage report).
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.coverage {
        let n = if args.generated == 0 {
            40
        } else {
            args.generated
        };
        print!("{}", coverage::report(n, args.duration, args.first_seed)?);
        return Ok(());
    }
    let mut table = match &args.cases {
        Some(p) => CaseTable::load(p)?,
        None => loads::presets(),
    };
    table.cases.extend(loads::generated_cases(
        args.generated,
        args.duration,
        args.first_seed,
    ));
    if args.ood {
        table.cases.extend(loads::ood_cases());
    }
    table.check_names()?;
    for c in &table.cases {
        c.params.validate()?;
    }
    if args.toml {
        let mut s =
            String::from("# Load cases for `fom-sim dataset --cases`; see fom-sim/LOADS.md.\n");
        for c in &table.cases {
            let mut t = toml::Table::new();
            t.insert("name".into(), c.name.clone().into());
            t.insert("held_out".into(), c.held_out.into());
            let params = toml::Table::try_from(c.params.resolved())?;
            for (k, v) in params {
                if k != "turbine" && k != "site" {
                    t.insert(k, v);
                }
            }
            s.push_str("\n[[case]]\n");
            s.push_str(&toml::to_string(&t)?);
        }
        print!("{s}");
    } else {
        print!("{}", table.describe());
    }
    Ok(())
}
