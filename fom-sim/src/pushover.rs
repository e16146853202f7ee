//! The static, load-controlled solver: K u + f_s(u) = λ F for λ rising from 0 to 1, with a
//! full Newton solve per increment, increment cut-back on failure, and the pile-head
//! load–displacement curve as the result (`fom-sim pushover`).

use std::io::Write as _;
use std::path::Path;

use crate::assembly::{Dofs, System};
use crate::band::Band;
use crate::error::{Error, Result};
use crate::failure::{self, Instant};
use crate::integrator::{failure_reason, MAX_CUTBACKS};
use crate::io::atomic_write;
use crate::model::Model;
use crate::newton::{Convergence, Newton};

/// A static equilibrium state.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Load factor λ (-).
    pub factor: f64,
    /// Applied mudline loads `[fx, fy, mx, my]` (N, N, N·m, N·m).
    pub loads: [f64; 4],
    /// Nodal `[ux, uy, θx, θy]` (m, m, rad, rad), node 1 first.
    pub nodes: Vec<[f64; 4]>,
    /// Nodal soil resistance `[px, py]` (N).
    pub springs: Vec<[f64; 2]>,
    /// Largest scaled residual (residual / load scale) at convergence.
    pub residual: f64,
}

/// The incremental static solver.
#[derive(Debug, Clone)]
pub struct Static {
    /// The discrete model; its springs carry the committed state.
    pub system: System,
    newton: Newton,
    k: Band,
    conv: Convergence,
    u: Vec<f64>,
    f: Vec<f64>,
    b: Vec<f64>,
    delta: Vec<f64>,
    factor: f64,
    diameter_m: f64,
}

impl Static {
    /// A solver for `model` whose Newton scales come from the peak loads `peak`.
    pub fn new(model: &Model, peak: [f64; 4]) -> Result<Static> {
        model.validate_lateral_resistance()?;
        let system = System::new(model)?;
        let d = model.pile.outer_diameter;
        let f = peak[0].hypot(peak[1]);
        let m = peak[2].hypot(peak[3]);
        let conv = Convergence {
            tolerance: model.solver.tolerance,
            force_n: f.max(m / d).max(1.0),
            moment_nm: m.max(f * d).max(1.0),
            max_iterations: model.solver.max_iterations,
        };
        let n = system.dofs.len();
        Ok(Static {
            newton: Newton::new(&system),
            k: system.stiffness.clone(),
            system,
            conv,
            u: vec![0.0; n],
            f: vec![0.0; n],
            b: vec![0.0; n],
            delta: vec![0.0; n],
            factor: 0.0,
            diameter_m: d,
        })
    }

    /// Current unknowns.
    pub fn unknowns(&self) -> &[f64] {
        &self.u
    }

    /// Numbering of the unknowns.
    pub fn dofs(&self) -> Dofs {
        self.system.dofs
    }

    fn try_solve(&mut self, loads: [f64; 4]) -> Result<usize, crate::newton::Failure> {
        self.system.load_vector(&mut self.f, loads);
        self.system.stiffness.mul(&mut self.b, &self.u);
        for (b, f) in self.b.iter_mut().zip(&self.f) {
            *b = f - *b;
        }
        self.delta.fill(0.0);
        self.newton.solve(
            &mut self.system,
            &self.k,
            &self.b,
            &self.u,
            &mut self.delta,
            &self.conv,
        )
    }

    /// Solves for equilibrium under `λ·peak`, from the current state, cutting the increment
    /// back (halving, up to [`MAX_CUTBACKS`] times) where Newton fails. Every converged state
    /// is checked against the failure criterion of [`crate::failure`] (the one the dynamic
    /// run uses): beyond it the solve stops with [`Error::Failure`] naming the load factor.
    pub fn advance_to(&mut self, factor: f64, peak: [f64; 4]) -> Result<Equilibrium> {
        self.advance_depth(factor, peak, 0)?;
        Ok(self.equilibrium(peak))
    }

    fn advance_depth(&mut self, factor: f64, peak: [f64; 4], depth: u32) -> Result<()> {
        let loads = peak.map(|p| p * factor);
        match self.try_solve(loads) {
            Ok(_) => {
                for (u, d) in self.u.iter_mut().zip(&self.delta) {
                    *u += d;
                }
                self.system.springs.commit();
                self.factor = factor;
                failure::check(
                    &self.system,
                    &self.u,
                    self.diameter_m,
                    Instant::Factor(factor),
                )
            }
            Err(_) if depth < MAX_CUTBACKS => {
                let mid = 0.5 * (self.factor + factor);
                self.advance_depth(mid, peak, depth + 1)?;
                self.advance_depth(factor, peak, depth + 1)
            }
            Err(fail) => Err(Error::NoConvergence(format!(
                "static solve: Newton did not converge in the increment from load factor {} to {factor} \
                 even after {MAX_CUTBACKS} cut-backs: {}",
                self.factor,
                failure_reason(&self.system, &fail, self.conv.tolerance)
            ))),
        }
    }

    fn equilibrium(&self, peak: [f64; 4]) -> Equilibrium {
        let n = self.system.dofs.nodes;
        let residual = self
            .newton
            .residual()
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.abs()
                    / if self.system.dofs.is_rotation(i) {
                        self.conv.moment_nm
                    } else {
                        self.conv.force_n
                    }
            })
            .fold(0.0, f64::max);
        Equilibrium {
            factor: self.factor,
            loads: peak.map(|p| p * self.factor),
            nodes: (0..n)
                .map(|i| self.system.node_result(&self.u, i))
                .collect(),
            springs: self.system.springs.committed_force.clone(),
            residual,
        }
    }
}

/// Static equilibrium under `loads` `[fx, fy, mx, my]`, applied in `increments` equal steps.
pub fn solve_static(model: &Model, loads: [f64; 4], increments: usize) -> Result<Equilibrium> {
    let mut s = Static::new(model, loads)?;
    let n = increments.max(1);
    let mut last = None;
    for k in 1..=n {
        last = Some(s.advance_to(k as f64 / n as f64, loads)?);
    }
    last.ok_or_else(|| Error::invalid("increments", "at least one increment"))
}

/// The pushover curve: equilibrium at λ = 0, 1/n, …, 1 of `peak`, the first point at rest.
pub fn pushover(model: &Model, peak: [f64; 4], increments: usize) -> Result<Vec<Equilibrium>> {
    if increments == 0 {
        return Err(Error::invalid("steps", "at least one increment is needed"));
    }
    let mut s = Static::new(model, peak)?;
    let mut curve = vec![s.equilibrium(peak)];
    for k in 1..=increments {
        curve.push(s.advance_to(k as f64 / increments as f64, peak)?);
    }
    Ok(curve)
}

/// Writes a pushover curve as CSV: `factor,fx,fy,mx,my,x1,y1,rx1,ry1` (pile head).
pub fn write_curve(path: &Path, curve: &[Equilibrium]) -> Result<()> {
    atomic_write(path, |w| {
        writeln!(w, "factor,fx,fy,mx,my,x1,y1,rx1,ry1")?;
        let mut f = crate::io::FloatWriter::new();
        for e in curve {
            let [fx, fy, mx, my] = e.loads;
            let [ux, uy, tx, ty] = e.nodes[0];
            f.row(w, [e.factor, fx, fy, mx, my, ux, uy, tx, ty].into_iter())?;
        }
        Ok(())
    })
}
