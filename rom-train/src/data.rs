//! Training data: load histories and responses as `channels × steps` tensors, dataset
//! directories read and written through `fom_sim::dataset` (the format's owner), and the checks that turn a bad dataset
//! into a clear error before any training starts.

use std::path::Path;

use fom_sim::dataset::{write_case, write_manifest, Manifest, MANIFEST};
use fom_sim::{LoadHistory, Response};

use crate::tensor::Tensor;
use crate::Error;

/// Number of forcing channels (`fx, fy, mx, my`).
pub const FORCING: usize = 4;

/// One simulated case: forcing and response on a common uniform time grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Case name (from the manifest, or the file stem).
    pub name: String,
    /// Time step (s).
    pub dt: f64,
    /// Forcing in SI (N, N·m): `4 × steps`, one time step per column, rows `fx, fy, mx, my`.
    pub loads: Tensor,
    /// Displacements (m): `dofs × steps`, rows `x1..xN, y1..yN`.
    pub response: Tensor,
    /// Output DOF names, `x1..xN, y1..yN`.
    pub dof_names: Vec<String>,
}

impl Case {
    /// Number of time steps.
    pub fn steps(&self) -> usize {
        self.loads.cols()
    }

    /// Builds a case from fom-sim's types and checks it (see [`Case::validate`]).
    pub fn from_fom(name: &str, loads: &LoadHistory, response: &Response) -> Result<Self, Error> {
        let ctx = |m: String| Error::Data(format!("case `{name}`: {m}"));
        let n = loads.len();
        if n < 2 {
            return Err(ctx(format!(
                "load history has {n} samples, need at least 2"
            )));
        }
        if response.rows() != n {
            return Err(ctx(format!(
                "load history has {n} samples but the response has {} rows",
                response.rows()
            )));
        }
        let dt = (loads.time[n - 1] - loads.time[0]) / (n - 1) as f64;
        for (i, (a, b)) in loads.time.iter().zip(&response.time).enumerate() {
            if (a - b).abs() > 1e-6 * dt {
                return Err(ctx(format!(
                    "time differs at row {i}: loads {a} s, response {b} s"
                )));
            }
            let expect = loads.time[0] + i as f64 * dt;
            if (a - expect).abs() > 1e-3 * dt {
                return Err(ctx(format!("time step is not uniform at row {i} ({a} s)")));
            }
        }
        let disp = response.displacements().map_err(|e| ctx(e.to_string()))?;
        let nodes = response.nodes();
        let dofs = 2 * nodes;
        let ch = loads.channels();
        let case = Case {
            name: name.to_string(),
            dt,
            loads: Tensor::from_fn(FORCING, n, |i, j| ch[i][j]),
            response: Tensor::from_fn(dofs, n, |i, j| disp[j * dofs + i]),
            dof_names: fom_sim::displacement_columns(nodes),
        };
        case.validate()?;
        Ok(case)
    }

    /// Reads a case from a loads CSV and a response file (fom-sim formats).
    pub fn read(name: &str, loads: &Path, response: &Path) -> Result<Self, Error> {
        let l = LoadHistory::read_csv(loads)?;
        let r = Response::read(response)?;
        Self::from_fom(name, &l, &r)
    }

    /// Checks shapes, finiteness and the time step.
    pub fn validate(&self) -> Result<(), Error> {
        let ctx = |m: String| Error::Data(format!("case `{}`: {m}", self.name));
        if self.loads.rows() != FORCING {
            return Err(ctx(format!(
                "{} forcing channels, expected {FORCING}",
                self.loads.rows()
            )));
        }
        if self.steps() < 2 {
            return Err(ctx("empty case (fewer than 2 time steps)".into()));
        }
        if self.response.cols() != self.steps() {
            return Err(ctx(format!(
                "{} load steps but {} response steps",
                self.steps(),
                self.response.cols()
            )));
        }
        if self.response.rows() == 0 || self.response.rows() != self.dof_names.len() {
            return Err(ctx("response has no displacement DOFs".into()));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(ctx(format!("time step {} s is not positive", self.dt)));
        }
        for (what, t) in [("loads", &self.loads), ("response", &self.response)] {
            if let Some(k) = t.data().iter().position(|x| !x.is_finite()) {
                return Err(ctx(format!(
                    "non-finite value in {what} at step {} channel {}",
                    k / t.rows(),
                    k % t.rows()
                )));
            }
        }
        Ok(())
    }

    /// The forcing as fom-sim's [`LoadHistory`] (times from 0).
    pub fn load_history(&self) -> LoadHistory {
        let row = |i: usize| (0..self.steps()).map(|j| self.loads.get(i, j)).collect();
        LoadHistory {
            time: (0..self.steps()).map(|j| j as f64 * self.dt).collect(),
            fx: row(0),
            fy: row(1),
            mx: row(2),
            my: row(3),
        }
    }
}

/// Displacements `dofs × steps` as fom-sim's [`Response`] with times `k·dt`.
pub fn to_response(x: &Tensor, dof_names: &[String], dt: f64) -> Response {
    Response {
        time: (0..x.cols()).map(|j| j as f64 * dt).collect(),
        columns: dof_names.to_vec(),
        // Column-major `dofs × steps` is exactly row-major `steps × dofs`.
        values: x.data().to_vec(),
    }
}

/// A training/test split of cases, all with the same channels, DOFs and time step.
#[derive(Clone, Debug)]
pub struct Dataset {
    /// Cases used for training.
    pub train: Vec<Case>,
    /// Held-out test cases.
    pub test: Vec<Case>,
}

impl Dataset {
    /// Checks that there is training and test data and that all cases agree on DOFs and dt.
    pub fn validate(&self) -> Result<(), Error> {
        let first = self
            .train
            .first()
            .ok_or_else(|| Error::Data("dataset has no training cases".into()))?;
        if self.test.is_empty() {
            return Err(Error::Data("dataset has no held-out case".into()));
        }
        for c in self.train.iter().chain(&self.test) {
            c.validate()?;
            if c.dof_names != first.dof_names {
                return Err(Error::Data(format!(
                    "case `{}` has {} DOFs, case `{}` has {}",
                    c.name,
                    c.dof_names.len(),
                    first.name,
                    first.dof_names.len()
                )));
            }
            if (c.dt - first.dt).abs() > 1e-9 * first.dt {
                return Err(Error::Data(format!(
                    "case `{}` has dt {} s, case `{}` has {} s",
                    c.name, c.dt, first.name, first.dt
                )));
            }
        }
        Ok(())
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
        let ds = Dataset { train, test };
        ds.validate()?;
        Ok(ds)
    }
}

impl Dataset {
    /// Writes the dataset in fom-sim's format ([`fom_sim::dataset::write_case`] per case, then
    /// the manifest, without a FOM model or load-case parameters), which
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
                &to_response(&c.response, &c.dof_names, c.dt),
            )?);
        }
        write_manifest(dir, None, cases)?;
        Ok(())
    }
}
