//! The dynamic run as the rest of the toolchain sees it: a model and a mudline load history
//! in, the nodal response at `solver.output_dt` out.

use crate::assembly::System;
use crate::error::{Error, Result};
use crate::integrator::Dynamics;
use crate::io::{displacement_columns, LoadHistory, Response};
use crate::model::Model;
use crate::newton::Convergence;

/// Which column groups a response has besides the displacements `x1..xN, y1..yN`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Outputs {
    /// Add `rx1..rxN, ry1..ryN`: rotations θx, θy (rad).
    pub rotations: bool,
    /// Add `px1..pxN, py1..pyN`: nodal soil resistance (N), positive when it opposes a
    /// positive displacement (the force on the pile is −p).
    pub spring_forces: bool,
}

/// Options of [`simulate_with`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Options {
    /// Extra output columns.
    pub outputs: Outputs,
}

/// Work done by a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Time steps of `solver.dt`.
    pub steps: u64,
    /// Newton iterations (linear solves).
    pub iterations: u64,
    /// Matrix factorisations.
    pub factorizations: u64,
    /// Steps that needed cut-back.
    pub cutbacks: u64,
}

/// The names of the response columns for `nodes` nodes.
pub fn response_columns(nodes: usize, outputs: Outputs) -> Vec<String> {
    let mut c = displacement_columns(nodes);
    if outputs.rotations {
        c.extend((1..=nodes).map(|i| format!("rx{i}")));
        c.extend((1..=nodes).map(|i| format!("ry{i}")));
    }
    if outputs.spring_forces {
        c.extend((1..=nodes).map(|i| format!("px{i}")));
        c.extend((1..=nodes).map(|i| format!("py{i}")));
    }
    c
}

/// Residual scales from the loads: the largest force and moment magnitude, each at least
/// the other divided (multiplied) by the pile diameter, so that a load case without moments
/// (or forces) still has a physical scale; never below 1 N / 1 N·m.
pub fn load_scales(loads: &LoadHistory, diameter: f64) -> (f64, f64) {
    let mut f: f64 = 0.0;
    let mut m: f64 = 0.0;
    for i in 0..loads.len() {
        let [fx, fy, mx, my] = loads.sample(i);
        f = f.max(fx.hypot(fy));
        m = m.max(mx.hypot(my));
    }
    let force = f.max(m / diameter).max(1.0);
    let moment = m.max(f * diameter).max(1.0);
    (force, moment)
}

/// Runs the model under the load history from rest at t = 0 to the last load sample and
/// returns `x1..xN, y1..yN` (m) every `solver.output_dt`, the first row at t = 0.
///
/// ```
/// use fom_sim::{simulate, LoadHistory, Model};
/// let mut model = Model::default();
/// model.pile.elements = 10;
/// let mut loads = LoadHistory::zeros(3, 0.05);
/// loads.fx = vec![0.0, 1e6, 1e6];
/// let r = simulate(&model, &loads).unwrap();
/// assert_eq!(r.rows(), 6); // t = 0, 0.02, …, 0.1
/// assert_eq!(r.columns.len(), 22);
/// assert!(r.column("x1").unwrap()[5] > 0.0);
/// ```
pub fn simulate(model: &Model, loads: &LoadHistory) -> Result<Response> {
    Ok(simulate_with(model, loads, &Options::default(), &mut |_| {})?.0)
}

/// [`simulate`] with extra output columns and a progress callback, which receives the
/// fraction of simulated time done (0..=1) about a hundred times per run.
pub fn simulate_with(
    model: &Model,
    loads: &LoadHistory,
    options: &Options,
    progress: &mut dyn FnMut(f64),
) -> Result<(Response, Stats)> {
    model.validate()?;
    loads.validate()?;
    let dt = model.solver.dt;
    let every = (model.solver.output_dt / dt).round() as usize;
    let duration = loads.duration();
    if loads.time[0] > 0.0 {
        return Err(Error::invalid(
            "time",
            format!(
                "the load history starts at {} s; it must start at t = 0 (the run starts from rest)",
                loads.time[0]
            ),
        ));
    }
    let steps = (duration / dt + 1e-6).floor() as usize;
    let rows = steps / every + 1;
    let (force_n, moment_nm) = load_scales(loads, model.pile.outer_diameter);
    let conv = Convergence {
        tolerance: model.solver.tolerance,
        force_n,
        moment_nm,
        max_iterations: model.solver.max_iterations,
    };
    let mut dynamics = Dynamics::new(model, loads.at(0.0), conv)?;
    let nodes = dynamics.system.dofs.nodes;
    let columns = response_columns(nodes, options.outputs);
    let mut response = Response {
        time: Vec::with_capacity(rows),
        values: Vec::with_capacity(rows * columns.len()),
        columns,
    };
    record(&mut response, &dynamics, 0.0, options.outputs);
    let load_at = |t: f64| loads.at(t);
    let report_every = (steps / 100).max(1);
    for k in 1..=steps {
        dynamics.advance(dt, &load_at)?;
        // Re-anchor the clock to avoid drift from repeated addition.
        dynamics.t = k as f64 * dt;
        if k % every == 0 {
            record(&mut response, &dynamics, k as f64 * dt, options.outputs);
        }
        if k % report_every == 0 {
            progress(k as f64 / steps as f64);
        }
    }
    let c = dynamics.counters();
    Ok((
        response,
        Stats {
            steps: steps as u64,
            iterations: c.iterations,
            factorizations: c.factorizations,
            cutbacks: dynamics.cutbacks,
        },
    ))
}

fn record(r: &mut Response, d: &Dynamics, t: f64, outputs: Outputs) {
    r.time.push(t);
    let s: &System = &d.system;
    let n = s.dofs.nodes;
    for k in [0, 1] {
        for i in 0..n {
            r.values.push(s.node_result(&d.u, i)[k]);
        }
    }
    if outputs.rotations {
        for k in [2, 3] {
            for i in 0..n {
                r.values.push(s.node_result(&d.u, i)[k]);
            }
        }
    }
    if outputs.spring_forces {
        for k in [0, 1] {
            for f in s.springs.committed_force.iter().take(n) {
                r.values.push(f[k]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_rises_to_one_and_stats_count_the_steps() {
        let mut model = Model::default();
        model.pile.elements = 6;
        let mut loads = LoadHistory::zeros(2, 1.0);
        loads.fx = vec![0.0, 1e6];
        let mut seen = Vec::new();
        let (r, stats) =
            simulate_with(&model, &loads, &Options::default(), &mut |f| seen.push(f)).unwrap();
        assert_eq!(stats.steps, 100);
        assert_eq!(r.rows(), 51);
        assert_eq!(seen.len(), 100);
        assert!(seen.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(seen.last(), Some(&1.0));
    }

    #[test]
    fn load_history_must_start_at_zero() {
        let mut loads = LoadHistory::zeros(3, 0.1);
        loads.time = vec![0.5, 0.6, 0.7];
        let e = simulate(&Model::default(), &loads).unwrap_err().to_string();
        assert!(e.contains("`time`") && e.contains("t = 0"), "{e}");
    }

    #[test]
    fn load_scales_respect_the_floors() {
        let mut loads = LoadHistory::zeros(2, 1.0);
        assert_eq!(load_scales(&loads, 9.5), (1.0, 1.0));
        loads.my = vec![0.0, 95e6];
        // No force: the force scale is the moment over the diameter.
        assert_eq!(load_scales(&loads, 9.5), (10e6, 95e6));
    }
}
