//! Training data: load histories and responses as `channels × steps` tensors, the dataset
//! manifest written by `fom_sim`'s dataset builder, and the checks that turn a bad dataset
//! into a clear error before any training starts.

use std::path::{Path, PathBuf};

use fom_sim::dataset::{FileEntry, FORMAT, VERSION};
use fom_sim::{LoadHistory, Response};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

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

    /// Reads a dataset directory written by fom-sim's dataset builder (`manifest.json`, see
    /// [`Manifest`]), verifying each file's SHA-256, row count and time step.
    pub fn read_dir(dir: &Path) -> Result<Self, Error> {
        let path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let manifest: Manifest = serde_json::from_str(&text)
            .map_err(|e| Error::Data(format!("{}: {e}", path.display())))?;
        if manifest.format != FORMAT || manifest.version != VERSION {
            return Err(Error::Data(format!(
                "{}: format `{}` version {}, expected `{FORMAT}` version {VERSION}",
                path.display(),
                manifest.format,
                manifest.version
            )));
        }
        if manifest.cases.is_empty() {
            return Err(Error::Data(format!("{}: no cases", path.display())));
        }
        let (mut train, mut test) = (Vec::new(), Vec::new());
        for c in &manifest.cases {
            let loads = check_file(&c.loads, dir, &c.name)?;
            let response = check_file(&c.response, dir, &c.name)?;
            let case = Case::read(&c.name, &loads, &response)?;
            for (what, f) in [("loads", &c.loads), ("response", &c.response)] {
                if case.steps() != f.rows {
                    return Err(Error::Data(format!(
                        "case `{}`: manifest says {} {what} rows, files have {}",
                        c.name,
                        f.rows,
                        case.steps()
                    )));
                }
                // fom-sim records the response's dt as t[1] − t[0] of the printed times, so
                // it agrees with the grid to print precision, not bit for bit.
                if (f.dt - case.dt).abs() > 1e-6 * case.dt {
                    return Err(Error::Data(format!(
                        "case `{}`: manifest says {what} dt {} s, files have {} s",
                        c.name, f.dt, case.dt
                    )));
                }
            }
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

/// `manifest.json` of a dataset directory: fom-sim's [`fom_sim::Manifest`] schema, with the
/// two fields a dataset not made by fom-sim's FOM cannot fill (`model`, a case's `params`)
/// optional. Unknown fields are errors, as in fom-sim, so the two readers accept the same
/// files (tested against `fom_sim::dataset::build`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Always [`fom_sim::dataset::FORMAT`].
    pub format: String,
    /// Always [`fom_sim::dataset::VERSION`].
    pub version: u32,
    /// The FOM model the responses were computed with, as JSON (absent for synthetic data).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<serde_json::Value>,
    /// The cases, in table order.
    pub cases: Vec<ManifestCase>,
}

/// One case of a [`Manifest`] (fom-sim's [`fom_sim::dataset::CaseEntry`], `params` optional).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestCase {
    /// Case name (its folder).
    pub name: String,
    /// True for the test case(s).
    pub held_out: bool,
    /// The load-case parameters (absent for synthetic data).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<fom_sim::CaseParams>,
    /// Loads file.
    pub loads: FileEntry,
    /// Response file.
    pub response: FileEntry,
}

/// Verifies a file's SHA-256 against its entry; returns its path.
fn check_file(f: &FileEntry, dir: &Path, case: &str) -> Result<PathBuf, Error> {
    let path = dir.join(&f.path);
    let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
    let hex = sha256_hex(&bytes);
    if !hex.eq_ignore_ascii_case(&f.sha256) {
        return Err(Error::Data(format!(
            "case `{case}`: {} has SHA-256 {hex}, manifest says {}",
            path.display(),
            f.sha256
        )));
    }
    Ok(path)
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl Dataset {
    /// Writes the dataset in the `manifest.json` layout that [`Dataset::read_dir`] reads
    /// (one folder per case with `loads.csv` and `response.csv`).
    pub fn write_dir(&self, dir: &Path) -> Result<(), Error> {
        let mut cases = Vec::new();
        for (c, held_out) in self
            .train
            .iter()
            .map(|c| (c, false))
            .chain(self.test.iter().map(|c| (c, true)))
        {
            let sub = dir.join(&c.name);
            std::fs::create_dir_all(&sub).map_err(|e| Error::io(&sub, e))?;
            let lp = sub.join("loads.csv");
            c.load_history().write_csv(&lp)?;
            let rp = sub.join("response.csv");
            to_response(&c.response, &c.dof_names, c.dt).write_csv(&rp)?;
            let file = |p: &Path, rel: String| -> Result<FileEntry, Error> {
                let bytes = std::fs::read(p).map_err(|e| Error::io(p, e))?;
                Ok(FileEntry {
                    path: rel,
                    sha256: sha256_hex(&bytes),
                    rows: c.steps(),
                    dt: c.dt,
                })
            };
            cases.push(ManifestCase {
                name: c.name.clone(),
                held_out,
                params: None,
                loads: file(&lp, format!("{}/loads.csv", c.name))?,
                response: file(&rp, format!("{}/response.csv", c.name))?,
            });
        }
        let m = Manifest {
            format: FORMAT.into(),
            version: VERSION,
            model: None,
            cases,
        };
        let text = serde_json::to_string_pretty(&m).map_err(|e| Error::Data(e.to_string()))?;
        crate::checkpoint::write_atomic(&dir.join("manifest.json"), text.as_bytes())
    }
}
