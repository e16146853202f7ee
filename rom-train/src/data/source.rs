//! Where a run's cases come from: a dataset built (or resumed) with fom-sim's FOM, an
//! existing dataset directory, or the synthetic test system. New sources of training cases
//! (generated load cases, other solvers) join here as [`Source`] variants.

use std::path::PathBuf;

use crate::data::case::Case;
use crate::data::dataset::Dataset;
use crate::data::synthetic::{self, SyntheticSpec};
use crate::error::Error;
use crate::timing::Stopwatch;

/// Where the pipeline's data come from.
#[derive(Clone, Debug)]
pub enum Source {
    /// Build (or resume, or reuse: fom-sim skips every case whose files are complete) a
    /// dataset with [`fom_sim::dataset::build`]; the pipeline's default is
    /// [`fom_sim::DatasetOptions::new`]`(OUT/dataset)`: the twelve presets, 500 s each, the
    /// default model, `prod-13` held out.
    Fom(Box<fom_sim::DatasetOptions>),
    /// An existing dataset directory (fom-sim's `manifest.json` layout), read as it is.
    Dir(PathBuf),
    /// The crate's synthetic modal system (development and CI; not the monopile).
    Synthetic(SyntheticSpec),
}

/// A dataset ready for training, with what the report says about it.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The cases.
    pub dataset: Dataset,
    /// Where the data came from, in words.
    pub description: String,
    /// For a FOM dataset, the FOM's wall time on the held-out case alone (s), for the
    /// ROM-versus-FOM comparison.
    pub fom_seconds: Option<f64>,
}

/// Builds the dataset of `opts` with fom-sim, reads it back with [`Dataset::read_dir`] and
/// times the FOM once more on the held-out case alone (wall s, for the ROM-vs-FOM headline;
/// the build itself runs cases in parallel and, when resuming, not at all).
fn build_fom(opts: &fom_sim::DatasetOptions) -> Result<(Dataset, f64), Error> {
    let report = fom_sim::dataset::build(opts)?;
    if report.manifest.is_none() {
        return Err(Error::Data(format!(
            "{}: the dataset is incomplete (a sharded build with other shards missing)",
            opts.out.display()
        )));
    }
    let ds = Dataset::read_dir(&opts.out)?;
    let loads = ds.test[0].load_history();
    let t = Stopwatch::start();
    fom_sim::simulate(&opts.model, &loads)?;
    Ok((ds, t.elapsed().wall_s))
}

/// Loads the dataset for `source` (`seed` drives the synthetic system only).
pub fn load(source: &Source, seed: u64) -> Result<Loaded, Error> {
    match source {
        Source::Fom(opts) => {
            let (ds, fom_wall) = build_fom(opts)?;
            let names = |cases: &[Case]| {
                cases
                    .iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let desc = format!(
                "fom-sim dataset in {}: {} load cases of {:.0} s at dt {} s, {} model; \
                 training {}; held out {}",
                opts.out.display(),
                ds.train.len() + ds.test.len(),
                ds.test[0].duration_s(),
                ds.test[0].dt,
                if opts.model == fom_sim::Model::default() {
                    "default"
                } else {
                    "custom"
                },
                names(&ds.train),
                names(&ds.test)
            );
            Ok(Loaded {
                dataset: ds,
                description: desc,
                fom_seconds: Some(fom_wall),
            })
        }
        Source::Dir(dir) => Ok(Loaded {
            dataset: Dataset::read_dir(dir)?,
            description: format!("dataset directory {}", dir.display()),
            fom_seconds: None,
        }),
        Source::Synthetic(spec) => Ok(Loaded {
            dataset: synthetic::dataset(spec, seed),
            description: format!(
                "synthetic modal system ({} cases of {} s, {} nodes; not the monopile FOM)",
                spec.cases, spec.duration_s, spec.nodes
            ),
            fom_seconds: None,
        }),
    }
}
