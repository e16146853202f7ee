//! The dynamic run as the rest of the toolchain sees it: a model and a mudline load history
//! in, the nodal response at `solver.output_dt` out.

use crate::assembly::System;
use crate::error::{Error, Result};
use crate::failure::{self, Instant};
use crate::integrator::Dynamics;
use crate::io::{displacement_columns, LoadHistory, Response};
use crate::model::Model;
use crate::newton::Convergence;

/// Most time steps one run takes: 10⁹ steps of 0.01 s are 116 days of simulated time
/// (hours of computing); a history longer than that is a units mistake or must be split.
pub const MAX_STEPS: usize = 1_000_000_000;

/// Most response values one run keeps in memory (8 bytes each, 2 GB): the response is
/// allocated up front, so a bigger one is refused instead of aborting on allocation.
pub const MAX_OUTPUT_VALUES: usize = 1 << 28;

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
/// Every step is checked against the failure criterion of [`crate::failure`]; the first step
/// whose mudline displacement exceeds 0.1 D ends the run with [`Error::Failure`] naming its
/// time.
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
    model.validate_lateral_resistance()?;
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
    let steps_f = (duration / dt + 1e-6).floor();
    if steps_f > MAX_STEPS as f64 {
        return Err(Error::invalid(
            "time",
            format!(
                "the load history lasts {duration} s, {steps_f} steps of solver.dt = {dt} s; \
                 at most {MAX_STEPS} steps are run (split the history)"
            ),
        ));
    }
    let steps = steps_f as usize;
    let rows = steps / every + 1;
    let columns_per_row = model.pile.nodes()
        * 2
        * (1 + usize::from(options.outputs.rotations) + usize::from(options.outputs.spring_forces));
    if rows.saturating_mul(columns_per_row) > MAX_OUTPUT_VALUES {
        return Err(Error::invalid(
            "time",
            format!(
                "the response would hold {rows} rows of {columns_per_row} columns, more than \
                 the {MAX_OUTPUT_VALUES} values kept in memory (split the history, or raise \
                 solver.output_dt)"
            ),
        ));
    }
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
    let diameter = model.pile.outer_diameter;
    let clock = Clock::new(dt);
    for k in 1..=steps {
        dynamics.advance(dt, &load_at)?;
        // Re-anchor the clock to avoid drift from repeated addition.
        dynamics.t = k as f64 * dt;
        failure::check(
            &dynamics.system,
            &dynamics.u,
            diameter,
            Instant::Time(dynamics.t),
        )?;
        if k % every == 0 {
            record(&mut response, &dynamics, clock.at(k), options.outputs);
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

/// The time of step k as written to the response. When the step is a whole fraction of a
/// second (dt = 0.01 s: 100 steps per second), k / 100 is the double nearest the decimal
/// time, so the file shows `0.03`, not the `0.030000000000000002` of k · dt.
struct Clock {
    dt: f64,
    per_second: Option<f64>,
}

impl Clock {
    fn new(dt: f64) -> Self {
        let n = (1.0 / dt).round();
        let per_second = (n >= 1.0 && (n * dt - 1.0).abs() < 1e-12).then_some(n);
        Clock { dt, per_second }
    }

    fn at(&self, k: usize) -> f64 {
        match self.per_second {
            Some(n) => k as f64 / n,
            None => k as f64 * self.dt,
        }
    }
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

    #[test]
    fn output_times_are_the_decimal_times() {
        let c = Clock::new(0.01);
        // k · dt would give 0.030000000000000002 and 0.07 = 0.07000000000000001.
        assert_eq!(c.at(3), 0.03);
        assert_eq!(c.at(7), 0.07);
        assert_eq!(c.at(100_000), 1000.0);
        // A step that is no whole fraction of a second keeps k · dt.
        assert_eq!(Clock::new(0.003).at(3), 3.0 * 0.003);
    }
}
