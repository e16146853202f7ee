//! A dataset: training and held-out cases that agree on DOFs and time step, read from and
//! written to a dataset directory in fom-sim's format ([`fom_sim::dataset`] owns it; this
//! module converts its files to [`Case`]s and back).

use std::path::Path;

use fom_sim::dataset::{write_case, write_manifest, Manifest, MANIFEST};

use crate::data::case::{to_response, Case};
use crate::error::Error;

/// A training/test split of cases, all with the same channels, DOFs and time step.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Cases used for training.
    pub train: Vec<Case>,
    /// Held-out test cases.
    pub test: Vec<Case>,
    /// The FOM model the cases were simulated with, when the source records it (a fom-sim
    /// dataset's manifest); what the inertia correction is taken from.
    pub model: Option<fom_sim::Model>,
}

impl Dataset {
    /// Checks that there is training and test data and that all cases agree on DOFs and dt.
    pub fn validate(&self) -> Result<(), Error> {
        if self.train.is_empty() {
            return Err(Error::Data("dataset has no training cases".into()));
        }
        if self.test.is_empty() {
            return Err(Error::Data("dataset has no held-out case".into()));
        }
        check_agree(self.train.iter().chain(&self.test))
    }

    /// Reads a dataset directory in fom-sim's format ([`fom_sim::dataset`]: `manifest.json`
    /// and one folder per case), verifying each file's SHA-256, row count and sample interval
    /// against the manifest.
    pub fn read_dir(dir: &Path) -> Result<Self, Error> {
        let path = dir.join(MANIFEST);
        let manifest = Manifest::read(&path)?;
        if manifest.cases.is_empty() {
            return Err(Error::Data(format!("{}: no cases", path.display())));
        }
        let (mut train, mut test) = (Vec::new(), Vec::new());
        for c in &manifest.cases {
            let (loads, response) = c.read_verified(dir)?;
            let case = Case::from_fom(&c.name, &loads, &response)?;
            if c.held_out {
                test.push(case);
            } else {
                train.push(case);
            }
        }
        let model = manifest
            .model
            .map(|v| {
                serde_json::from_value::<fom_sim::Model>(v)
                    .map_err(|e| Error::Data(format!("{}: field `model`: {e}", path.display())))
            })
            .transpose()?;
        let ds = Dataset { train, test, model };
        ds.validate()?;
        Ok(ds)
    }
}

impl Dataset {
    /// Writes the dataset in fom-sim's format ([`fom_sim::dataset::write_case`] per case, then
    /// the manifest, with [`Dataset::model`] and without load-case parameters), which
    /// [`Dataset::read_dir`] reads back.
    pub fn write_dir(&self, dir: &Path) -> Result<(), Error> {
        let mut cases = Vec::new();
        for (c, held_out) in self
            .train
            .iter()
            .map(|c| (c, false))
            .chain(self.test.iter().map(|c| (c, true)))
        {
            cases.push(write_case(
                dir,
                &c.name,
                held_out,
                None,
                &c.load_history(),
                &to_response(&c.response, &c.dof_names, &c.times()),
            )?);
        }
        let model = self
            .model
            .as_ref()
            .map(serde_json::to_value)
            .transpose()
            .map_err(|e| Error::Data(format!("{}: model: {e}", dir.display())))?;
        write_manifest(dir, model, cases)?;
        Ok(())
    }
}

/// Checks each case ([`Case::validate`]) and that all agree with the first on DOFs and time
/// step.
pub fn check_agree<'a>(cases: impl IntoIterator<Item = &'a Case>) -> Result<(), Error> {
    let mut first: Option<&Case> = None;
    for c in cases {
        c.validate()?;
        let Some(f) = first else {
            first = Some(c);
            continue;
        };
        if c.dof_names != f.dof_names {
            return Err(Error::Data(format!(
                "case `{}` has {} DOFs, case `{}` has {}",
                c.name,
                c.dof_names.len(),
                f.name,
                f.dof_names.len()
            )));
        }
        if (c.dt - f.dt).abs() > 1e-9 * f.dt {
            return Err(Error::Data(format!(
                "case `{}` has dt {} s, case `{}` has {} s",
                c.name, c.dt, f.name, f.dt
            )));
        }
    }
    Ok(())
}
