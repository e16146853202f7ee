//! The quasi-static inertia correction (docs/rom-math.md, "Inertia correction"): the pile's
//! response to loads far below its first mode, to second order in their frequency.
//!
//! For `M ü + C u̇ + K0 u = B F(t)` driven well below the first mode, expanding `u` in the
//! load's derivatives gives `u ≈ K0⁻¹ B F − K0⁻¹ C K0⁻¹ B Ḟ − K0⁻¹ (M − C K0⁻¹ C) K0⁻¹ B F̈`.
//! The ROM learns the first term (and the soil's nonlinearity) from data; this module supplies
//! the third from the full model, `G = S K0⁻¹ M K0⁻¹ B` (`S` picks the lateral displacements
//! of the outputs), so that it is not identified from training histories whose spectra do not
//! pin it down. The damping terms are left out: on the study's suite the `Ḟ` term moves the
//! static map's NMSE on the sine sweep by 0.003 points and `C K0⁻¹ C` is 0.2 % of `M`
//! (rom-train/README.md). `K0` is the soil's initial tangent, as for the FOM's Rayleigh
//! damping.
//!
//! The load acceleration is the causal second difference `(F_k − 2 F_{k−1} + F_{k−2}) / dt²`
//! with `F_{−1} = F_{−2} = F_0` (a run starts from rest), exactly what rom-infer's step does
//! on the scaled loads.

use fom_sim::assembly::{System, W};
use fom_sim::band::Ldlt;
use serde::{Deserialize, Serialize};

use crate::config::InertiaMode;
use crate::data::scaling::Scaling;
use crate::error::Error;
use crate::tensor::Tensor;

/// The correction `x_k ← x_k − G · F̈_k`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inertia {
    /// `G`, `dofs × load channels`: metres per N/s² (forces) or per N·m/s² (moments).
    pub g: Tensor,
}

impl Inertia {
    /// `G = S K0⁻¹ M K0⁻¹ B` of the full model, for outputs named `x1..xN, y1..yN` (node 1 at
    /// the mudline) and loads `fx, fy, mx, my` at the mudline.
    ///
    /// # Errors
    /// [`Error::Model`] when the model does not assemble, its initial tangent is not positive
    /// definite, or `dof_names` does not name its nodes' lateral displacements.
    pub fn from_fom(model: &fom_sim::Model, dof_names: &[String]) -> Result<Self, Error> {
        let system = System::new(model).map_err(|e| Error::Model(format!("inertia: {e}")))?;
        let nodes = system.dofs.nodes;
        if dof_names != fom_sim::displacement_columns(nodes) {
            return Err(Error::Model(format!(
                "inertia: the model has {nodes} nodes, the outputs are {} DOFs named {}…; the \
                 correction needs x1..x{nodes}, y1..y{nodes}",
                dof_names.len(),
                dof_names.first().map_or("", String::as_str),
            )));
        }
        let k0 = system.initial_stiffness();
        let n = system.dofs.len();
        let mut ldlt = Ldlt::new(n, k0.bandwidth());
        ldlt.factor(&k0).map_err(|e| {
            Error::Model(format!(
                "inertia: the initial tangent is not positive definite (pivot {} at row {})",
                e.pivot, e.row
            ))
        })?;
        let rows: Vec<usize> = (0..2)
            .flat_map(|plane| (0..nodes).map(move |i| (plane, i)))
            .map(|(plane, i)| system.dofs.index(plane, i, W))
            .collect();
        let mut g = Tensor::zeros(rows.len(), LOAD_CHANNELS);
        let mut f = vec![0.0; n];
        let mut mx = vec![0.0; n];
        for c in 0..LOAD_CHANNELS {
            let mut unit = [0.0; LOAD_CHANNELS];
            unit[c] = 1.0;
            system.load_vector(&mut f, unit);
            ldlt.solve_in_place(&mut f);
            system.mass.mul(&mut mx, &f);
            ldlt.solve_in_place(&mut mx);
            for (r, &i) in rows.iter().enumerate() {
                g.set(r, c, mx[i]);
            }
        }
        if !g.is_finite() {
            return Err(Error::Model("inertia: G is not finite".into()));
        }
        Ok(Inertia { g })
    }

    /// The correction a configuration asks for: `mode` applied to the FOM `model` the data
    /// came from (`None`: data without one, e.g. CSV files or synthetic data).
    ///
    /// # Errors
    /// [`Error::Config`] for `inertia = "fom"` without a model; [`Inertia::from_fom`]'s.
    pub fn for_data(
        mode: InertiaMode,
        model: Option<&fom_sim::Model>,
        dof_names: &[String],
    ) -> Result<Option<Self>, Error> {
        match (mode, model) {
            (InertiaMode::None, _) | (InertiaMode::Auto, None) => Ok(None),
            (InertiaMode::Fom, None) => Err(Error::Config(
                "inertia = \"fom\": the data records no FOM model (a fom-sim dataset's \
                 manifest.json has one); use inertia = \"auto\" or \"none\""
                    .into(),
            )),
            (_, Some(m)) => Self::from_fom(m, dof_names).map(Some),
        }
    }

    /// The correction `−G · F̈_k` (`dofs × steps`, m) of physical `loads` (`load channels ×
    /// steps`) sampled every `dt` seconds.
    pub fn correction(&self, loads: &Tensor, dt: f64) -> Tensor {
        let steps = loads.cols();
        let mut out = Tensor::zeros(self.g.rows(), steps);
        let inv_dt2 = 1.0 / (dt * dt);
        for k in 0..steps {
            let (a, b) = (k.saturating_sub(1), k.saturating_sub(2));
            let acc: Vec<f64> = (0..loads.rows())
                .map(|c| (loads.get(c, k) - 2.0 * loads.get(c, a) + loads.get(c, b)) * inv_dt2)
                .collect();
            for (r, x) in out.col_mut(k).iter_mut().enumerate() {
                *x = -(0..acc.len())
                    .map(|c| self.g.get(r, c) * acc[c])
                    .sum::<f64>();
            }
        }
        out
    }

    /// `x − correction`: what the ROM learns to predict (`x` `dofs × steps`, m).
    pub fn remove(&self, x: &Tensor, loads: &Tensor, dt: f64) -> Tensor {
        let c = self.correction(loads, dt);
        Tensor::from_fn(x.rows(), x.cols(), |r, k| x.get(r, k) - c.get(r, k))
    }

    /// rom-infer's weights `[dofs][load channels]`, row-major: metres per unit of the
    /// *scaled* loads' second difference, `−G[r][c] · scale[c] / dt²`.
    pub fn scaled_weights(&self, loads: &Scaling, dt: f64) -> Vec<f64> {
        let inv_dt2 = 1.0 / (dt * dt);
        (0..self.g.rows())
            .flat_map(|r| {
                (0..self.g.cols()).map(move |c| -self.g.get(r, c) * loads.scale[c] * inv_dt2)
            })
            .collect()
    }
}

/// Mudline load channels: `fx, fy, mx, my`.
const LOAD_CHANNELS: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;
    use fom_sim::io::LoadHistory;

    /// The FOM's own time integration, independent of the matrices' algebra here: a small
    /// harmonic load (the soil stays on its initial tangent), steady state after the free
    /// vibration has decayed. The dynamic response minus the static one `K0⁻¹ B F` has an
    /// in-phase part `ω² G A` (inertia; the damping part is in quadrature), which the
    /// expansion must match to its own order, `(f / f1)²` with f1 = 13.7 Hz, plus the time
    /// step's. The FOM steps at its output interval here: with its default half-interval step
    /// it interpolates the loads linearly between samples, which lowers the in-phase part to
    /// 0.80–0.85 of `ω² G A` at every frequency (rom-train/README.md, "Inertia correction").
    #[test]
    fn matches_the_full_models_steady_harmonic_response_in_phase() {
        let mut model = fom_sim::Model::default();
        model.solver.dt = model.solver.output_dt;
        let names = fom_sim::displacement_columns(model.pile.nodes());
        let inertia = Inertia::from_fom(&model, &names).unwrap();
        let system = System::new(&model).unwrap();
        let k0 = system.initial_stiffness();
        let mut ldlt = Ldlt::new(system.dofs.len(), k0.bandwidth());
        ldlt.factor(&k0).unwrap();
        let amp = [2.0e4, 1.0e4, 3.0e4, -5.0e4];
        let mut u0 = vec![0.0; system.dofs.len()];
        system.load_vector(&mut u0, amp);
        ldlt.solve_in_place(&mut u0);
        let dt = model.solver.output_dt;
        // (frequency, bound on |ratio − 1|): 2 (f/f1)² + 0.3 %.
        for (f_hz, bound) in [(0.5, 0.006), (1.0, 0.014), (2.0, 0.046)] {
            let w = 2.0 * std::f64::consts::PI * f_hz;
            let steps = (12.0 / dt).round() as usize + 1;
            let time: Vec<f64> = (0..steps).map(|k| k as f64 * dt).collect();
            let wave = |a: f64| time.iter().map(|t| a * (w * t).sin()).collect::<Vec<_>>();
            let history = LoadHistory {
                time: time.clone(),
                fx: wave(amp[0]),
                fy: wave(amp[1]),
                mx: wave(amp[2]),
                my: wave(amp[3]),
            };
            let response = fom_sim::simulate(&model, &history).unwrap();
            // Project the residual on sin and cos over the last 6 s (whole periods).
            let from = steps - 1 - (6.0 / dt).round() as usize;
            for (r, node) in [(0usize, 0usize), (17, 17), (31, 0), (31 + 9, 9)] {
                let plane = usize::from(r >= 31);
                let stat = u0[system.dofs.index(plane, node, W)];
                let (mut s, mut c) = (0.0, 0.0);
                for (k, t) in time.iter().enumerate().take(steps - 1).skip(from) {
                    let phase = w * t;
                    let e = response.row(k)[r] - stat * phase.sin();
                    s += e * phase.sin();
                    c += e * phase.cos();
                }
                let n = (steps - 1 - from) as f64 / 2.0;
                let (in_phase, quad) = (s / n, c / n);
                let want: f64 = w * w * (0..4).map(|c| inertia.g.get(r, c) * amp[c]).sum::<f64>();
                let ratio = in_phase / want;
                assert!(
                    (ratio - 1.0).abs() < bound,
                    "{f_hz} Hz, DOF {r}: in phase {in_phase:e} m, ω²GA {want:e} m, quadrature {quad:e}"
                );
            }
        }
    }

    #[test]
    fn the_second_difference_starts_from_rest_and_is_exact_on_a_parabola() {
        let g = Tensor::from_fn(3, 4, |r, c| (1 + r + 2 * c) as f64 * 1e-9);
        let inertia = Inertia { g };
        let dt = 0.02;
        // F_k = a + b k + c k²: F̈ = 2c/dt² from step 2 on; step 0 nothing, step 1 (F_1 − F_0)/dt².
        let loads = Tensor::from_fn(4, 6, |c, k| {
            let k = k as f64;
            (c as f64 + 1.0) * (3.0 + 0.5 * k + 0.25 * k * k)
        });
        let out = inertia.correction(&loads, dt);
        for r in 0..3 {
            let gsum: f64 = (0..4).map(|c| inertia.g.get(r, c) * (c as f64 + 1.0)).sum();
            assert_eq!(out.get(r, 0), 0.0);
            let step1 = -gsum * 0.75 / (dt * dt);
            assert!((out.get(r, 1) - step1).abs() <= 1e-12 * step1.abs());
            for k in 2..6 {
                let want = -gsum * 0.5 / (dt * dt);
                assert!(
                    (out.get(r, k) - want).abs() <= 1e-12 * want.abs(),
                    "{r} {k}"
                );
            }
        }
        let x = Tensor::from_fn(3, 6, |r, k| (r * k) as f64);
        let back = inertia.remove(&x, &loads, dt);
        for k in 0..6 {
            for r in 0..3 {
                assert!((back.get(r, k) + out.get(r, k) - x.get(r, k)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn outputs_that_are_not_the_models_nodes_are_refused() {
        let model = fom_sim::Model::default();
        let e = Inertia::from_fom(&model, &fom_sim::displacement_columns(5)).unwrap_err();
        assert!(e.to_string().contains("x1..x31"), "{e}");
    }
}
