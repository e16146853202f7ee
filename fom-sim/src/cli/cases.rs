//! `fom-sim cases`: the load-case presets (or a `cases.toml`) with their parameters.

use std::path::PathBuf;

use fom_sim::loads::{self, CaseTable};

/// Arguments of `fom-sim cases`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// List this case table instead of the presets.
    #[arg(long)]
    cases: Option<PathBuf>,
    /// Print the table as `cases.toml` (a starting point for your own table).
    #[arg(long)]
    toml: bool,
}

/// Prints the table.
pub fn run(args: Args) -> anyhow::Result<()> {
    let table = match &args.cases {
        Some(p) => CaseTable::load(p)?,
        None => loads::presets(),
    };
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
