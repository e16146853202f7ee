//! Full Newton-Raphson for the equations every fom-sim step reduces to:
//!
//! R(Δ) = b − K Δ − f_s(u₀ + Δ) = 0,
//!
//! with K a constant symmetric banded matrix (the beam, plus inertia and damping terms in a
//! dynamic step) and f_s the nodal spring forces. Each iteration factors K + K_s(u) with the
//! springs' consistent tangent K_s and solves for the correction, so convergence is
//! quadratic. The factorisation is reused while K_s is unchanged (linear springs, or springs
//! on a flat branch).
//!
//! After a solve (K + K_s) δ = R, the new residual follows without another product with K:
//! R' = R − K δ − Δf_s = K_s δ − Δf_s, which is non-zero only at the spring unknowns. This
//! identity is exact up to the rounding of the solve (relative 1e-14 or so).
//!
//! Before the Newton iterations, one predictor solve with the factorisation kept from the
//! previous call (the previous tangent; no new factorisation) brings the start close to the
//! solution, so that one full Newton iteration usually meets the tolerance. A state is
//! accepted only when its true residual meets the tolerance, whichever iterate reached it.
//! Callers must [`Newton::invalidate`] when K changes.

use crate::assembly::{add_spring_tangents, Dofs, Springs, System};
use crate::band::{Band, Ldlt};

/// Residual scales: a step has converged when every translational residual is at most
/// `tolerance × force_n` and every rotational one at most `tolerance × moment_nm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convergence {
    /// Relative tolerance (-).
    pub tolerance: f64,
    /// Force scale (N).
    pub force_n: f64,
    /// Moment scale (N·m).
    pub moment_nm: f64,
    /// Iterations before giving up.
    pub max_iterations: usize,
}

/// Why Newton stopped without converging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Failure {
    /// Iterations done.
    pub iterations: usize,
    /// Largest scaled residual at the end (residual / scale), NaN if the iteration diverged.
    pub residual: f64,
    /// Unknown with the largest scaled residual.
    pub worst: usize,
    /// True when the tangent matrix was not positive definite.
    pub not_positive_definite: bool,
}

/// Counters over a whole run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Newton iterations (linear solves).
    pub iterations: u64,
    /// Matrix factorisations.
    pub factorizations: u64,
    /// Predictor solves with the previous step's factorisation.
    pub predictor_solves: u64,
}

/// Workspace for [`Newton::solve`].
#[derive(Debug, Clone)]
pub struct Newton {
    k_eff: Band,
    ldlt: Ldlt,
    /// Spring tangents of the current factorisation; `None` when it is stale.
    factored: Option<Vec<[f64; 3]>>,
    r: Vec<f64>,
    u: Vec<f64>,
    old_force: Vec<[f64; 2]>,
    k_delta: Vec<[f64; 2]>,
    /// Counters.
    pub counters: Counters,
}

impl Newton {
    /// Workspace for `system`.
    pub fn new(system: &System) -> Self {
        let (n, b) = (system.dofs.len(), system.dofs.bandwidth());
        Newton {
            k_eff: Band::zeros(n, b),
            ldlt: Ldlt::new(n, b),
            factored: None,
            r: vec![0.0; n],
            u: vec![0.0; n],
            old_force: vec![[0.0; 2]; system.springs.len()],
            k_delta: vec![[0.0; 2]; system.springs.len()],
            counters: Counters::default(),
        }
    }

    /// Forgets the factorisation (call when `k` changes, e.g. a new time step).
    pub fn invalidate(&mut self) {
        self.factored = None;
    }

    /// The residual of the last call (valid after `solve` returns).
    pub fn residual(&self) -> &[f64] {
        &self.r
    }

    /// Solves R(Δ) = b − k·Δ − f_s(u0 + Δ) = 0 for `delta` (its input is the starting
    /// guess), `u0` being the springs' committed state. On success the springs (`system.springs`) hold the trial state at the
    /// solution (not committed) and the number of iterations is returned.
    ///
    /// # Panics
    /// If the vector lengths do not match the system.
    pub fn solve(
        &mut self,
        system: &mut System,
        k: &Band,
        b: &[f64],
        u0: &[f64],
        delta: &mut [f64],
        conv: &Convergence,
    ) -> Result<usize, Failure> {
        self.solve_with(system, k, u0, delta, conv, |r, d| {
            k.mul(r, d);
            for (r, bi) in r.iter_mut().zip(b) {
                *r = bi - *r;
            }
        })
    }

    /// [`Newton::solve`] where `linear(r, delta)` writes the linear part of the initial
    /// residual, b − k·Δ, into `r` (a time step computes it more cheaply than b and k·Δ
    /// separately).
    ///
    /// # Panics
    /// If the vector lengths do not match the system.
    pub fn solve_with(
        &mut self,
        system: &mut System,
        k: &Band,
        u0: &[f64],
        delta: &mut [f64],
        conv: &Convergence,
        linear: impl FnOnce(&mut [f64], &[f64]),
    ) -> Result<usize, Failure> {
        let dofs = system.dofs;
        let springs = &mut system.springs;
        for ((u, a), d) in self.u.iter_mut().zip(u0).zip(delta.iter()) {
            *u = a + d;
        }
        // Starting at the committed state with a factorisation at hand, the spring forces
        // are known (the committed ones) and the first evaluation can be skipped.
        if self.factored.is_some() && delta.iter().all(|d| *d == 0.0) {
            springs.force.copy_from_slice(&springs.committed_force);
        } else {
            springs.evaluate(&self.u);
        }
        linear(&mut self.r, delta);
        for (&[ix, iy], f) in springs.index.iter().zip(&springs.force) {
            self.r[ix] -= f[0];
            self.r[iy] -= f[1];
        }
        let mut it = 0;
        // After the first solve the residual lives on the spring unknowns only.
        let mut springs_only = false;
        // Predictor: one solve with the factorisation kept from the previous call (same k,
        // the springs' previous tangent). It costs no factorisation and removes the linear
        // part of the error, so the full Newton iterations that follow start close to the
        // solution. Convergence is always judged on the true residual.
        if self.factored.is_some() {
            self.counters.predictor_solves += 1;
            self.correct(springs, delta);
            springs_only = true;
        }
        loop {
            let (res, worst) = if springs_only {
                self.scaled_spring_residual(&springs.index, conv)
            } else {
                self.scaled_residual(&dofs, conv)
            };
            if res <= conv.tolerance {
                return Ok(it);
            }
            if it == conv.max_iterations || !res.is_finite() {
                return Err(Failure {
                    iterations: it,
                    residual: res,
                    worst,
                    not_positive_definite: false,
                });
            }
            it += 1;
            self.counters.iterations += 1;
            let fresh = match &self.factored {
                Some(t) => t.as_slice() != springs.tangent.as_slice(),
                None => true,
            };
            if fresh {
                self.k_eff.copy_from(k);
                add_spring_tangents(&springs.index, &mut self.k_eff, &springs.tangent, 1.0);
                self.counters.factorizations += 1;
                if self.ldlt.factor(&self.k_eff).is_err() {
                    self.factored = None;
                    return Err(Failure {
                        iterations: it,
                        residual: res,
                        worst,
                        not_positive_definite: true,
                    });
                }
                match &mut self.factored {
                    Some(t) => t.copy_from_slice(&springs.tangent),
                    None => self.factored = Some(springs.tangent.clone()),
                }
            }
            self.correct(springs, delta);
            springs_only = true;
        }
    }

    /// One Newton correction with the factorisation at hand: `r` (the residual) becomes the
    /// correction δ, which is added to `delta` and `u`; the springs are evaluated at the new
    /// `u`, and `r` becomes the new residual R' = K_s δ − Δf_s (see the module docs), with
    /// K_s the tangent that was factored; it is zero off the springs.
    fn correct(&mut self, springs: &mut Springs, delta: &mut [f64]) {
        let Some(tangent) = self.factored.as_deref() else {
            return;
        };
        self.ldlt.solve_in_place(&mut self.r);
        for ((d, u), r) in delta.iter_mut().zip(self.u.iter_mut()).zip(&self.r) {
            *d += r;
            *u += r;
        }
        self.old_force.copy_from_slice(&springs.force);
        for ((kd, t), &[ix, iy]) in self.k_delta.iter_mut().zip(tangent).zip(&springs.index) {
            let (dx, dy) = (self.r[ix], self.r[iy]);
            *kd = [t[0] * dx + t[1] * dy, t[1] * dx + t[2] * dy];
        }
        springs.evaluate(&self.u);
        self.r.fill(0.0);
        for ((&[ix, iy], f), (o, kd)) in springs
            .index
            .iter()
            .zip(&springs.force)
            .zip(self.old_force.iter().zip(&self.k_delta))
        {
            self.r[ix] = kd[0] - (f[0] - o[0]);
            self.r[iy] = kd[1] - (f[1] - o[1]);
        }
    }

    fn scaled_spring_residual(&self, index: &[[usize; 2]], conv: &Convergence) -> (f64, usize) {
        let mut worst = (0.0f64, 0usize);
        for &[ix, iy] in index {
            for i in [ix, iy] {
                let v = self.r[i].abs();
                if v > worst.0 {
                    worst = (v, i);
                } else if v.is_nan() {
                    return (f64::NAN, i);
                }
            }
        }
        (worst.0 / conv.force_n, worst.1)
    }

    fn scaled_residual(&self, dofs: &Dofs, conv: &Convergence) -> (f64, usize) {
        let mut worst = (0.0f64, 0usize);
        let (inv_f, inv_m) = (1.0 / conv.force_n, 1.0 / conv.moment_nm);
        for (i, r) in self.r.iter().enumerate() {
            let s = if dofs.is_rotation(i) { inv_m } else { inv_f };
            let v = r.abs() * s;
            if v > worst.0 || v.is_nan() {
                worst = (v, i);
                if v.is_nan() {
                    return (f64::NAN, i);
                }
            }
        }
        worst
    }
}
