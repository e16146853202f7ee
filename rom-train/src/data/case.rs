//! One simulated case as tensors: the loads history and the displacement response on a
//! common uniform time grid, converted from and to fom-sim's file types, and the checks that
//! turn a bad case into a clear error before any work.

use std::path::Path;

use fom_sim::io::LOAD_CHANNELS as LOAD_CHANNEL_NAMES;
use fom_sim::{LoadHistory, Response};

use crate::error::Error;
use crate::tensor::Tensor;

/// Number of load channels (`fx, fy, mx, my`, fom-sim's [`fom_sim::io::LOAD_CHANNELS`]).
pub const LOAD_CHANNELS: usize = LOAD_CHANNEL_NAMES.len();

/// How far a sample time may lie from its uniform grid `t0 + k·dt`, relative to `dt`. Times
/// are printed in shortest round-trip form, so a grid written by fom-sim or rom-train comes
/// back to within rounding; anything larger is a different grid.
pub const GRID_TOLERANCE: f64 = 1e-6;

/// One simulated case: loads and response on a common uniform time grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Case name (from the manifest, or the file stem).
    pub name: String,
    /// Time step (s).
    pub dt: f64,
    /// Loads in SI (N, N·m): `LOAD_CHANNELS × steps`, one time step per column, rows
    /// `fx, fy, mx, my`.
    pub loads: Tensor,
    /// Displacements (m): `dofs × steps`, rows `x1..xN, y1..yN`.
    pub response: Tensor,
    /// Output DOF names, `x1..xN, y1..yN`.
    pub dof_names: Vec<String>,
}

/// The first sample of `time` farther than [`GRID_TOLERANCE`]` · dt` from the grid
/// `time[0] + k·dt`, as `(k, time[k])`; `None` when every sample lies on it.
pub fn off_grid(time: &[f64], dt: f64) -> Option<(usize, f64)> {
    let t0 = time.first().copied().unwrap_or(0.0);
    time.iter()
        .enumerate()
        .find(|(k, t)| (**t - (t0 + *k as f64 * dt)).abs() > GRID_TOLERANCE * dt)
        .map(|(k, t)| (k, *t))
}

/// A loads history as a `LOAD_CHANNELS × steps` tensor (SI), one sample per column.
pub fn loads_tensor(loads: &LoadHistory) -> Tensor {
    let ch = loads.channels();
    Tensor::from_fn(LOAD_CHANNELS, loads.len(), |i, j| ch[i][j])
}

/// Displacements `dofs × steps` as fom-sim's [`Response`] at the sample times `time`.
///
/// # Panics
/// If `time` does not have one entry per column of `x`.
pub fn to_response(x: &Tensor, dof_names: &[String], time: &[f64]) -> Response {
    assert_eq!(time.len(), x.cols(), "one time per step");
    Response {
        time: time.to_vec(),
        columns: dof_names.to_vec(),
        // Column-major `dofs × steps` is exactly row-major `steps × dofs`.
        values: x.data().to_vec(),
    }
}

impl Case {
    /// Number of time steps.
    pub fn steps(&self) -> usize {
        self.loads.cols()
    }

    /// The sample times `k·dt` from 0.
    pub fn times(&self) -> Vec<f64> {
        (0..self.steps()).map(|j| j as f64 * self.dt).collect()
    }

    /// Simulated duration `(steps − 1)·dt` (s).
    pub fn duration_s(&self) -> f64 {
        self.steps().saturating_sub(1) as f64 * self.dt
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
            if (a - b).abs() > GRID_TOLERANCE * dt {
                return Err(ctx(format!(
                    "time differs at row {i}: loads {a} s, response {b} s"
                )));
            }
        }
        if let Some((i, t)) = off_grid(&loads.time, dt) {
            return Err(ctx(format!("time step is not uniform at row {i} ({t} s)")));
        }
        let disp = response.displacements().map_err(|e| ctx(e.to_string()))?;
        let nodes = response.nodes();
        let dofs = 2 * nodes;
        let case = Case {
            name: name.to_string(),
            dt,
            loads: loads_tensor(loads),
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
        if self.loads.rows() != LOAD_CHANNELS {
            return Err(ctx(format!(
                "{} load channels, expected {LOAD_CHANNELS}",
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

    /// The loads as fom-sim's [`LoadHistory`] (times from 0).
    pub fn load_history(&self) -> LoadHistory {
        let row = |i: usize| (0..self.steps()).map(|j| self.loads.get(i, j)).collect();
        LoadHistory {
            time: self.times(),
            fx: row(0),
            fy: row(1),
            mx: row(2),
            my: row(3),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_grid_finds_the_first_stray_sample() {
        let t: Vec<f64> = (0..5).map(|k| 10.0 + k as f64 * 0.02).collect();
        assert_eq!(off_grid(&t, 0.02), None);
        // A sample 1e-4 s late (5e-3 of dt) is off the grid; rounding-sized noise is not.
        let mut late = t.clone();
        late[3] += 1e-4;
        late[1] += 1e-12;
        assert_eq!(off_grid(&late, 0.02), Some((3, late[3])));
        // The grid of another dt.
        assert_eq!(off_grid(&t, 0.01).map(|p| p.0), Some(1));
    }
}
