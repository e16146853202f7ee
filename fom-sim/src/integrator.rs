//! Implicit time integration: Newmark-β, HHT-α and generalised-α as one scheme family, with
//! Newton iterations in every step and step cut-back on failure.
//!
//! The generalised-α equation of motion at step n → n+1 is
//!
//! M a_{n+1−αm} + C v_{n+1−αf} + (1−αf) f(u_{n+1}) + αf f(u_n) = (1−αf) F_{n+1} + αf F_n,
//!
//! with x_{n+1−α} = (1−α) x_{n+1} + α x_n, f the internal force (beam + springs) and the
//! Newmark relations between u, v and a. Newmark is αm = αf = 0; HHT-α (α ∈ [−1/3, 0]) is
//! αm = 0, αf = −α, β = (1−α)²/4, γ = 1/2 − α; Chung-Hulbert generalised-α takes
//! αm = (2ρ∞−1)/(ρ∞+1), αf = ρ∞/(ρ∞+1), γ = 1/2 − αm + αf, β = (1 − αm + αf)²/4.
//! Divided by (1−αf) and written for the increment Δ = u_{n+1} − u_n, the step is
//! b − K̂ Δ − f_s(u_n + Δ) = 0 with the constant K̂ = K + c_m M + c_c C, which
//! [`crate::newton`] solves.

use crate::assembly::{add_spring_tangents, System, PSI, W};
use crate::band::{Band, Ldlt};
use crate::error::{Error, Result};
use crate::model::{Integrator, Model};
use crate::newton::{Convergence, Counters, Failure, Newton};

/// Coefficients of the generalised-α family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scheme {
    /// Weight of a_n in the inertia term.
    pub alpha_m: f64,
    /// Weight of step n in damping, internal and external forces.
    pub alpha_f: f64,
    /// Newmark β.
    pub beta: f64,
    /// Newmark γ.
    pub gamma: f64,
}

impl Scheme {
    /// The coefficients of a model's integrator.
    pub fn new(integrator: Integrator) -> Scheme {
        match integrator {
            Integrator::Newmark { beta, gamma } => Scheme {
                alpha_m: 0.0,
                alpha_f: 0.0,
                beta,
                gamma,
            },
            Integrator::Hht { alpha } => Scheme {
                alpha_m: 0.0,
                alpha_f: -alpha,
                beta: (1.0 - alpha).powi(2) / 4.0,
                gamma: 0.5 - alpha,
            },
            Integrator::GeneralizedAlpha { rho_inf } => {
                let am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
                let af = rho_inf / (rho_inf + 1.0);
                Scheme {
                    alpha_m: am,
                    alpha_f: af,
                    beta: (1.0 - am + af).powi(2) / 4.0,
                    gamma: 0.5 - am + af,
                }
            }
        }
    }
}

/// Deepest step cut-back: a step may be halved this many times (dt / 1024).
pub const MAX_CUTBACKS: u32 = 10;

/// A dynamic run in progress: the system, the state (u, v, a) at time `t`, and workspace.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// The discrete model; its springs carry the committed state.
    pub system: System,
    scheme: Scheme,
    conv: Convergence,
    newton: Newton,
    /// K̂ for `k_hat_dt`.
    k_hat: Band,
    k_hat_dt: f64,
    ks0: Vec<[f64; 3]>,
    /// Displacements at `t`.
    pub u: Vec<f64>,
    /// Velocities at `t`.
    pub v: Vec<f64>,
    /// Accelerations at `t`.
    pub a: Vec<f64>,
    /// Time (s).
    pub t: f64,
    loads: [f64; 4],
    a_hat: Vec<f64>,
    v_hat: Vec<f64>,
    c_hat: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    delta: Vec<f64>,
    /// Steps that had to be cut back.
    pub cutbacks: u64,
}

impl Dynamics {
    /// Starts at rest (u = v = 0) at t = 0 under the loads `loads0`; the initial
    /// acceleration solves M a₀ = F(0) (zero on massless rotations of a lumped mass).
    pub fn new(model: &Model, loads0: [f64; 4], conv: Convergence) -> Result<Dynamics> {
        let system = System::new(model)?;
        let n = system.dofs.len();
        let b = system.dofs.bandwidth();
        let ks0: Vec<[f64; 3]> = (0..system.springs.len())
            .map(|i| system.springs.initial_tangent(i))
            .collect();
        let mut f0 = vec![0.0; n];
        system.load_vector(&mut f0, loads0);
        let mut a = f0;
        if system.lumped {
            for (i, ai) in a.iter_mut().enumerate() {
                let m = system.mass.get(i, i);
                *ai = if m > 0.0 { *ai / m } else { 0.0 };
            }
        } else {
            let mut f = Ldlt::new(n, b);
            f.factor(&system.mass).map_err(|e| {
                Error::invalid(
                    "pile",
                    format!("mass matrix not positive definite (row {})", e.row),
                )
            })?;
            f.solve_in_place(&mut a);
        }
        let newton = Newton::new(&system);
        Ok(Dynamics {
            scheme: Scheme::new(model.solver.integrator),
            conv,
            newton,
            k_hat: Band::zeros(n, b),
            k_hat_dt: f64::NAN,
            ks0,
            u: vec![0.0; n],
            v: vec![0.0; n],
            a,
            t: 0.0,
            loads: loads0,
            a_hat: vec![0.0; n],
            v_hat: vec![0.0; n],
            c_hat: vec![0.0; n],
            x: vec![0.0; n],
            y: vec![0.0; n],
            b: vec![0.0; n],
            delta: vec![0.0; n],
            cutbacks: 0,
            system,
        })
    }

    /// Newton counters so far.
    pub fn counters(&self) -> Counters {
        self.newton.counters
    }

    /// Builds K̂ = K + c_m M + c_c C for step `dt`, C = αR M + βR K0.
    fn prepare(&mut self, dt: f64) {
        if dt == self.k_hat_dt {
            return;
        }
        let Scheme {
            alpha_m,
            alpha_f,
            beta,
            gamma,
        } = self.scheme;
        let (ar, br) = self.system.rayleigh;
        let cm = (1.0 - alpha_m) / ((1.0 - alpha_f) * beta * dt * dt);
        let cc = gamma / (beta * dt);
        self.k_hat.set_combination(
            1.0 + cc * br,
            &self.system.stiffness,
            cm + cc * ar,
            &self.system.mass,
        );
        add_spring_tangents(
            &self.system.springs.index,
            &mut self.k_hat,
            &self.ks0,
            cc * br,
        );
        self.k_hat_dt = dt;
        self.newton.invalidate();
    }

    /// One step of `dt` to the loads `next`, without cut-back.
    fn try_step(&mut self, dt: f64, next: [f64; 4]) -> Result<usize, Failure> {
        self.prepare(dt);
        let Scheme {
            alpha_m: am,
            alpha_f: af,
            beta,
            gamma,
        } = self.scheme;
        let (ar, br) = self.system.rayleigh;
        let wf = af / (1.0 - af);
        let inv_bdt = 1.0 / (beta * dt);
        let ka = 1.0 / (2.0 * beta) - 1.0;
        let inv_1af = 1.0 / (1.0 - af);
        // Re-slicing everything to one length lets the compiler drop the bounds checks.
        let n = self.u.len();
        let (us, vs, acc) = (&self.u[..n], &self.v[..n], &self.a[..n]);
        let (a_hat, v_hat, c_hat) = (
            &mut self.a_hat[..n],
            &mut self.v_hat[..n],
            &mut self.c_hat[..n],
        );
        let (xs, ys) = (&mut self.x[..n], &mut self.y[..n]);
        for i in 0..n {
            let (u, v, a) = (us[i], vs[i], acc[i]);
            let ah = -v * inv_bdt - ka * a;
            let vh = v + dt * ((1.0 - gamma) * a + gamma * ah);
            let ch = vh + wf * v;
            a_hat[i] = ah;
            v_hat[i] = vh;
            c_hat[i] = ch;
            // The residual at Δ = 0 is b = F̃ − M x − K y − βR·K_s0·ĉ − wf·f_s,n with
            // x = m̂ + αR ĉ and y = u/(1−αf) + βR ĉ.
            xs[i] = ((1.0 - am) * ah + am * a) * inv_1af + ar * ch;
            ys[i] = u * inv_1af + br * ch;
        }
        // Newton starts at u_n (Δ = 0); its predictor solve with the previous factorisation
        // is the extrapolation, and the spring forces at u_n are the committed ones.
        self.delta.fill(0.0);
        Band::mul_sum(
            &mut self.b,
            &self.system.mass,
            &self.x,
            &self.system.stiffness,
            &self.y,
        );
        for v in self.b.iter_mut() {
            *v = -*v;
        }
        let f: [f64; 4] = std::array::from_fn(|c| next[c] + wf * self.loads[c]);
        let dofs = self.system.dofs;
        for (plane, local, v) in [(0, W, f[0]), (0, PSI, f[3]), (1, W, f[1]), (1, PSI, -f[2])] {
            self.b[dofs.index(plane, 0, local)] += v;
        }
        let springs = &self.system.springs;
        for ((&[ix, iy], k0), fs) in springs
            .index
            .iter()
            .zip(&self.ks0)
            .zip(&springs.committed_force)
        {
            let (cx, cy) = (self.c_hat[ix], self.c_hat[iy]);
            self.b[ix] -= br * (k0[0] * cx + k0[1] * cy) + wf * fs[0];
            self.b[iy] -= br * (k0[1] * cx + k0[2] * cy) + wf * fs[1];
        }
        let b = &self.b;
        let it = self.newton.solve_with(
            &mut self.system,
            &self.k_hat,
            &self.u,
            &mut self.delta,
            &self.conv,
            |r, _| r.copy_from_slice(b),
        )?;
        let ga = gamma * inv_bdt;
        let ca = inv_bdt / dt;
        let n = self.u.len();
        let (us, vs, acc) = (&mut self.u[..n], &mut self.v[..n], &mut self.a[..n]);
        let (delta, a_hat, v_hat) = (&self.delta[..n], &self.a_hat[..n], &self.v_hat[..n]);
        for i in 0..n {
            let d = delta[i];
            us[i] += d;
            vs[i] = v_hat[i] + ga * d;
            acc[i] = a_hat[i] + ca * d;
        }
        self.system.springs.commit();
        self.loads = next;
        self.t += dt;
        Ok(it)
    }

    /// Advances by `dt` to time `t + dt` with loads from `loads(t)`, halving the step (up
    /// to [`MAX_CUTBACKS`] times) where Newton fails.
    pub fn advance(&mut self, dt: f64, loads: &dyn Fn(f64) -> [f64; 4]) -> Result<()> {
        self.advance_depth(dt, loads, 0)
    }

    fn advance_depth(
        &mut self,
        dt: f64,
        loads: &dyn Fn(f64) -> [f64; 4],
        depth: u32,
    ) -> Result<()> {
        let target = self.t + dt;
        match self.try_step(dt, loads(target)) {
            Ok(_) => {
                self.t = target;
                Ok(())
            }
            Err(_) if depth < MAX_CUTBACKS => {
                if depth == 0 {
                    self.cutbacks += 1;
                }
                self.advance_depth(0.5 * dt, loads, depth + 1)?;
                self.advance_depth(target - self.t, loads, depth + 1)
            }
            Err(fail) => Err(no_convergence(
                &self.system,
                self.t,
                dt,
                &fail,
                self.conv.tolerance,
            )),
        }
    }

    /// The loads `[fx, fy, mx, my]` at the current time.
    pub fn loads(&self) -> [f64; 4] {
        self.loads
    }
}

/// Describes unknown `i` as e.g. "ux of node 3".
pub fn describe_dof(system: &System, i: usize) -> String {
    let d = &system.dofs;
    for node in 0..d.nodes {
        for (plane, name_w, name_psi) in [(0, "ux", "θy"), (1, "uy", "−θx")] {
            if d.index(plane, node, W) == i {
                return format!("{name_w} of node {}", node + 1);
            }
            if d.index(plane, node, PSI) == i {
                return format!("{name_psi} of node {}", node + 1);
            }
        }
    }
    format!("unknown {i}")
}

/// The error for a step that failed even after the deepest cut-back.
pub fn no_convergence(system: &System, t: f64, dt: f64, fail: &Failure, tol: f64) -> Error {
    let why = failure_reason(system, fail, tol);
    Error::NoConvergence(format!(
        "Newton did not converge in the step from t = {t:.6} s even with the step cut back to \
         dt = {dt:.3e} s: {why}. Loads beyond the soil capacity, or try a smaller solver.dt or a \
         larger solver.max_iterations"
    ))
}

/// Why Newton failed, in words.
pub fn failure_reason(system: &System, fail: &Failure, tol: f64) -> String {
    if fail.not_positive_definite {
        "the tangent stiffness is not positive definite (softening springs beyond their capacity?)"
            .to_string()
    } else if fail.residual.is_nan() {
        "the iteration diverged (NaN)".to_string()
    } else {
        format!(
            "scaled residual {:.3e} > tolerance {tol:e} at {} after {} iterations",
            fail.residual,
            describe_dof(system, fail.worst),
            fail.iterations
        )
    }
}
