//! The linear dynamic baseline: an ARX model (auto-regressive with exogenous input) on the
//! leading principal components of the standardised displacements,
//!
//! ```text
//! z_k = A_1 z_{k−1} + … + A_na z_{k−na} + B_0 s_k + … + B_nb s_{k−nb} + c,   x̂_k = V z_k
//! ```
//!
//! with `s` the standardised loads, `V` the `dofs × r` principal directions of the training
//! displacements (standardised per DOF, the NMSE's normalisation) and `z = Vᵀ x̂`. All of
//! `A_i, B_j, c` come from one least-squares fit of the one-step equation over every step of
//! the training cases, each case started from rest (displacements and loads zero before
//! t = 0); prediction is a free run from rest, feeding back its own `z`. With `r` equal to the
//! number of DOFs it is ARX on the outputs themselves; with `na = nb = 1` it is dynamic mode
//! decomposition with control (plus the direct term `B_0`) on the projection. It is the best
//! linear time-invariant model of its order in the equation-error sense, so it shows what the
//! nonlinear ROM must add beyond linear dynamics.

use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use super::check_cases;
use super::lstsq::Lstsq;
use crate::data::case::Case;
use crate::data::scaling::Scaling;
use crate::error::Error;
use crate::evaluate::predictor::Predictor;
use crate::tensor::Tensor;

/// Hyperparameters of the ARX baseline (TOML section `[arx]`).
///
/// The defaults (8 components, 2 output and 2 input lags) were chosen on fom-sim's twelve
/// presets (fits on the 11 training cases, free run of `prod-13`; and fits leaving out
/// `storm-50y` or `prod-05`): every stable order scores about the same steady-state NMSE there
/// (2.8–3.0 % on `prod-13`, the linear static map's 2.86 %: what a linear model can do on the
/// nonlinear soil), 8 components against 4 roughly halve the transient error (9.4 % against
/// 15.6 %), 16 or 62 components bring the free run's pole radius to 0.995 without a steadier
/// result, and 4 lags make the equation-error fit's free run unstable (radius > 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArxConfig {
    /// Principal components `r` of the standardised displacements the model runs on
    /// (1 ≤ r ≤ DOFs; default 8).
    pub components: usize,
    /// Output lags `na` (default 2: a second-order system per component).
    pub output_lags: usize,
    /// Input lags `nb`: the loads `s_k … s_{k−nb}` enter (default 2).
    pub input_lags: usize,
    /// Ridge `λ = ridge · rows` on the coefficients (default 1e-10; the regressors are
    /// standardised, so this only damps numerically collinear directions, as in
    /// [`super::PolyConfig::ridge`]).
    pub ridge: f64,
}

impl Default for ArxConfig {
    fn default() -> Self {
        Self {
            components: 8,
            output_lags: 2,
            input_lags: 2,
            ridge: 1e-10,
        }
    }
}

impl ArxConfig {
    /// Checks ranges against the number of DOFs.
    pub fn validate(&self, dofs: usize) -> Result<(), Error> {
        if self.components == 0 || self.components > dofs {
            return Err(Error::Config(format!(
                "arx: components {} must be in 1..={dofs} (the DOFs)",
                self.components
            )));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(Error::Config(format!(
                "arx: ridge {} must be finite and ≥ 0",
                self.ridge
            )));
        }
        Ok(())
    }
}

/// The fitted ARX baseline (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arx {
    /// The hyperparameters it was fitted with.
    pub config: ArxConfig,
    /// Sample period the dynamics are discretised at (s).
    pub dt_s: f64,
    /// Output DOF names (`x1..xN, y1..yN`).
    pub dof_names: Vec<String>,
    /// Load scaling (N, N·m → standardised).
    pub forcing: Scaling,
    /// Output scaling (m → standardised).
    pub output: Scaling,
    /// Principal directions `V`, `dofs × r`, orthonormal columns, largest variance first.
    pub basis: Tensor,
    /// Share of the standardised training variance each component carries.
    pub explained: Vec<f64>,
    /// Coefficients, `(r·na + loads·(nb + 1) + 1) × r`: rows `z_{k−1} … z_{k−na}`, then
    /// `s_k … s_{k−nb}`, then the constant; column `l` predicts `z_k[l]`.
    pub coef: Tensor,
    /// Projection of the structure at rest (zero displacement).
    pub z_rest: Vec<f64>,
    /// Standardised loads at rest (zero load).
    pub s_rest: Vec<f64>,
}

impl Arx {
    /// Fits the model on `cases` (see the module docs).
    ///
    /// Fails on a bad configuration, an empty or inconsistent set of cases, or collinear
    /// regressors with `ridge = 0`.
    pub fn fit(cases: &[Case], config: &ArxConfig) -> Result<Self, Error> {
        let (dof_names, dt_s) = check_cases(cases)?;
        let dofs = dof_names.len();
        config.validate(dofs)?;
        let forcing = Scaling::fit(&cases.iter().map(|c| &c.loads).collect::<Vec<_>>());
        let output = Scaling::fit(&cases.iter().map(|c| &c.response).collect::<Vec<_>>());
        let xs: Vec<Tensor> = cases
            .iter()
            .map(|c| output.normalise(&c.response))
            .collect();
        let (basis, explained) = principal_directions(&xs, config.components)?;
        let rest = output.normalise(&Tensor::zeros(dofs, 1));
        let z_rest = (0..config.components)
            .map(|l| {
                basis
                    .col(l)
                    .iter()
                    .zip(rest.col(0))
                    .map(|(v, x)| v * x)
                    .sum()
            })
            .collect();
        let s_rest = forcing
            .normalise(&Tensor::zeros(forcing.len(), 1))
            .data()
            .to_vec();
        let mut model = Self {
            config: config.clone(),
            dt_s,
            dof_names,
            forcing,
            output,
            basis,
            explained,
            coef: Tensor::zeros(0, 0),
            z_rest,
            s_rest,
        };
        let (r, p) = (config.components, model.regressors());
        let mut ls = Lstsq::new(p, r);
        let mut phi = vec![0.0; p];
        for (c, x) in cases.iter().zip(&xs) {
            let z = Tensor::from_fn(r, c.steps(), |l, k| {
                model
                    .basis
                    .col(l)
                    .iter()
                    .zip(x.col(k))
                    .map(|(v, xi)| v * xi)
                    .sum()
            });
            let s = model.forcing.normalise(&c.loads);
            for k in 0..c.steps() {
                model.regressor(&mut phi, k, &z, &s);
                ls.push(&phi, z.col(k));
            }
        }
        let rows = ls.rows();
        model.coef = ls.solve(config.ridge * rows as f64)?.coef;
        Ok(model)
    }

    /// Number of regressors `r·na + loads·(nb + 1) + 1`.
    fn regressors(&self) -> usize {
        self.config.components * self.config.output_lags
            + self.forcing.len() * (self.config.input_lags + 1)
            + 1
    }

    /// Fills `phi` with the regressors of step `k`: the projections of steps `k − 1 …
    /// k − na` (columns of `z`) and the standardised loads of steps `k … k − nb` (columns of
    /// `s`), both at rest before step 0.
    fn regressor(&self, phi: &mut [f64], k: usize, z: &Tensor, s: &Tensor) {
        let r = self.config.components;
        let nl = self.forcing.len();
        for i in 1..=self.config.output_lags {
            let zi = if k >= i {
                z.col(k - i)
            } else {
                &self.z_rest[..]
            };
            phi[(i - 1) * r..i * r].copy_from_slice(zi);
        }
        let off = r * self.config.output_lags;
        for j in 0..=self.config.input_lags {
            let si = if k >= j {
                s.col(k - j)
            } else {
                &self.s_rest[..]
            };
            phi[off + j * nl..off + (j + 1) * nl].copy_from_slice(si);
        }
        phi[off + nl * (self.config.input_lags + 1)] = 1.0;
    }

    /// Free-run projections `z_k` (`r × steps`) for loads (`4 × steps`, SI), from rest.
    ///
    /// # Panics
    /// If `loads` has another number of channels than the training loads.
    pub fn predict_projection(&self, loads: &Tensor) -> Tensor {
        assert_eq!(loads.rows(), self.forcing.len(), "load channels");
        let r = self.config.components;
        let s = self.forcing.normalise(loads);
        let mut z = Tensor::zeros(r, loads.cols());
        let mut phi = vec![0.0; self.regressors()];
        let mut zk = vec![0.0; r];
        for k in 0..loads.cols() {
            self.regressor(&mut phi, k, &z, &s);
            for (l, v) in zk.iter_mut().enumerate() {
                *v = self.coef.col(l).iter().zip(&phi).map(|(c, f)| c * f).sum();
            }
            z.col_mut(k).copy_from_slice(&zk);
        }
        z
    }

    /// Displacements (`dofs × steps`, m) for loads (`4 × steps`, N and N·m): the free run
    /// from rest, in the shapes and units of [`crate::Rom::predict`].
    ///
    /// # Panics
    /// If `loads` has another number of channels than the training loads.
    pub fn predict(&self, loads: &Tensor) -> Tensor {
        let z = self.predict_projection(loads);
        let dofs = self.dof_names.len();
        let x = Tensor::from_fn(dofs, z.cols(), |j, k| {
            (0..z.rows())
                .map(|l| self.basis.get(j, l) * z.get(l, k))
                .sum()
        });
        self.output.denormalise(&x)
    }

    /// Largest modulus of the free run's poles (eigenvalues of the companion matrix of
    /// `A_1 … A_na`): below 1 the free run forgets its initial state; above 1 it diverges.
    pub fn spectral_radius(&self) -> Result<f64, Error> {
        let (r, na) = (self.config.components, self.config.output_lags);
        let n = r * na;
        let c = Mat::<f64>::from_fn(n, n, |i, j| {
            if i < r {
                // A_{lag}[i, m] is the coefficient of z_{k−lag}[m] in z_k[i].
                self.coef.get(j, i)
            } else if j + r == i {
                1.0
            } else {
                0.0
            }
        });
        let ev = c.eigenvalues().map_err(|e| {
            Error::Model(format!("arx: eigenvalues of the companion matrix: {e:?}"))
        })?;
        Ok(ev.iter().map(|z| z.norm()).fold(0.0, f64::max))
    }
}

/// The `r` leading eigenvectors of the scatter matrix `Σ x xᵀ` of the standardised snapshots
/// (zero mean over the training data by construction, so it is their covariance up to the
/// factor N), and each one's share of the total variance.
fn principal_directions(xs: &[Tensor], r: usize) -> Result<(Tensor, Vec<f64>), Error> {
    let dofs = xs[0].rows();
    let mut cov = Mat::<f64>::zeros(dofs, dofs);
    for x in xs {
        faer::linalg::matmul::matmul(
            cov.as_mut(),
            faer::Accum::Add,
            x.mat(),
            x.mat().transpose(),
            1.0,
            faer::Par::Seq,
        );
    }
    let eig = cov
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| Error::Data(format!("arx: principal directions: {e:?}")))?;
    // Eigenvalues come in nondecreasing order: the leading directions are the last columns.
    let (u, s) = (eig.U(), eig.S().column_vector());
    let total: f64 = (0..dofs).map(|i| s[i].max(0.0)).sum();
    let basis = Tensor::from_fn(dofs, r, |i, l| u[(i, dofs - 1 - l)]);
    let explained = (0..r)
        .map(|l| s[dofs - 1 - l].max(0.0) / total.max(f64::MIN_POSITIVE))
        .collect();
    Ok((basis, explained))
}

impl Predictor for Arx {
    fn label(&self) -> String {
        format!(
            "ARX({}, {}) on {} principal components",
            self.config.output_lags, self.config.input_lags, self.config.components
        )
    }

    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
        Ok(Arx::predict(self, loads))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A damped oscillator `q̈ + 2ζω q̇ + ω² q = g u(t)`, discretised exactly for inputs held
    /// constant over each step (zero-order hold): `[q, q̇]_{k+1} = Φ [q, q̇]_k + Γ g u_k` with
    /// `Φ = e^{A dt}` in closed form and `Γ = A⁻¹ (Φ − I) [0, 1]ᵀ`.
    struct Oscillator {
        omega: f64,
        zeta: f64,
        gain: f64,
    }

    impl Oscillator {
        fn wd(&self) -> f64 {
            self.omega * (1.0 - self.zeta * self.zeta).sqrt()
        }

        fn matrices(&self, dt: f64) -> ([[f64; 2]; 2], [f64; 2]) {
            let (w, z, wd) = (self.omega, self.zeta, self.wd());
            let e = (-z * w * dt).exp();
            let (c, s) = ((wd * dt).cos(), (wd * dt).sin());
            let phi = [
                [e * (c + z * w / wd * s), e * s / wd],
                [-e * w * w / wd * s, e * (c - z * w / wd * s)],
            ];
            // A⁻¹ = [[−2ζ/ω, −1/ω²], [1, 0]]; (Φ − I) [0, 1]ᵀ = [Φ01, Φ11 − 1]ᵀ.
            let (a, b) = (phi[0][1], phi[1][1] - 1.0);
            let gamma = [-2.0 * z / w * a - b / (w * w), a];
            (phi, gamma)
        }

        /// Positions `q_k` for inputs `u_k` held over `[k dt, (k + 1) dt)`, from rest.
        fn simulate(&self, u: &[f64], dt: f64) -> Vec<f64> {
            let (phi, gamma) = self.matrices(dt);
            let mut x = [0.0, 0.0];
            u.iter()
                .map(|uk| {
                    let q = x[0];
                    let g = self.gain * uk;
                    x = [
                        phi[0][0] * x[0] + phi[0][1] * x[1] + gamma[0] * g,
                        phi[1][0] * x[0] + phi[1][1] * x[1] + gamma[1] * g,
                    ];
                    q
                })
                .collect()
        }

        /// Closed-form response to a unit step applied at t = 0, from rest.
        fn step_response(&self, t: f64) -> f64 {
            let (w, z, wd) = (self.omega, self.zeta, self.wd());
            self.gain / (w * w)
                * (1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin()))
        }
    }

    const DT: f64 = 0.02;

    fn oscillators() -> [Oscillator; 2] {
        [
            Oscillator {
                omega: 2.0 * std::f64::consts::PI * 1.3,
                zeta: 0.05,
                gain: 3e-7,
            },
            Oscillator {
                omega: 2.0 * std::f64::consts::PI * 0.4,
                zeta: 0.2,
                gain: 5e-8,
            },
        ]
    }

    /// Three outputs `[q_a, q_b, q_a + 2 q_b]` (rank 2) of oscillator a driven by load 0 and b
    /// by load 1; loads 2 and 3 are random and act on nothing.
    fn case(loads: Tensor, name: &str) -> Case {
        let [a, b] = oscillators();
        let row = |c: usize| {
            (0..loads.cols())
                .map(|k| loads.get(c, k))
                .collect::<Vec<_>>()
        };
        let (qa, qb) = (a.simulate(&row(0), DT), b.simulate(&row(1), DT));
        let response = Tensor::from_fn(3, loads.cols(), |j, k| match j {
            0 => qa[k],
            1 => qb[k],
            _ => qa[k] + 2.0 * qb[k],
        });
        Case {
            name: name.into(),
            dt: DT,
            loads,
            response,
            dof_names: vec!["x1".into(), "x2".into(), "x3".into()],
        }
    }

    /// Piecewise-constant random loads (SI-like magnitudes), held 1–40 steps: persistently
    /// exciting for a second-order system.
    fn random_loads(rng: &mut ChaCha8Rng, steps: usize) -> Tensor {
        let scale = [1e6, 2e6, 3e7, 1e8];
        let mut t = Tensor::zeros(4, steps);
        for (c, sc) in scale.iter().enumerate() {
            let mut k = 0;
            while k < steps {
                let hold = rng.random_range(1..40usize);
                let v = sc * rng.random_range(-1.0..1.0);
                for j in k..(k + hold).min(steps) {
                    t.set(c, j, v);
                }
                k += hold;
            }
        }
        t
    }

    fn fitted() -> Arx {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let cases: Vec<Case> = (0..3)
            .map(|i| case(random_loads(&mut rng, 3000), &format!("train-{i}")))
            .collect();
        let cfg = ArxConfig {
            components: 2,
            output_lags: 2,
            input_lags: 2,
            ridge: 0.0,
        };
        Arx::fit(&cases, &cfg).unwrap()
    }

    #[test]
    fn identifies_damped_oscillators_and_free_runs_their_closed_form_step_response() {
        // Independent truth: the sampled step response of each oscillator in closed form.
        // Exact discretisation makes the sampled system exactly ARX(2, 2) in (q_a, q_b), and
        // the rank-2 outputs are exactly 2 principal components, so the identification is
        // exact up to rounding and so is a free run on a new input.
        let m = fitted();
        assert!(
            m.explained.iter().sum::<f64>() > 1.0 - 1e-12,
            "{:?}",
            m.explained
        );
        let steps = 1500; // 30 s: several periods of both modes and their decay
        let (ua, ub) = (7e5, -1.3e6);
        let loads = Tensor::from_fn(4, steps, |c, _| [ua, ub, 0.0, 0.0][c]);
        let x = m.predict(&loads);
        let [a, b] = oscillators();
        let mut worst = 0.0f64;
        let peak = ua * a.gain / (a.omega * a.omega) * 2.0;
        for k in 0..steps {
            let t = k as f64 * DT;
            let (qa, qb) = (ua * a.step_response(t), ub * b.step_response(t));
            for (j, want) in [qa, qb, qa + 2.0 * qb].into_iter().enumerate() {
                worst = worst.max((x.get(j, k) - want).abs());
            }
        }
        // Outputs are O(1e-2 m); 1e-9 of the peak allows the rounding of the fit and of a
        // 1500-step recursion whose poles have modulus ≤ 0.992.
        assert!(
            worst < 1e-9 * peak.abs(),
            "worst {worst:.3e} m, peak {peak:.3e} m"
        );
    }

    #[test]
    fn poles_are_the_exact_discretisation_of_the_oscillators() {
        // The companion matrix's largest pole modulus is e^{−ζω dt} of the less damped mode
        // (closed form of the exact discretisation's eigenvalues e^{(−ζω ± iω_d) dt}).
        let m = fitted();
        let want = oscillators()
            .iter()
            .map(|o| (-o.zeta * o.omega * DT).exp())
            .fold(0.0, f64::max);
        let got = m.spectral_radius().unwrap();
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        assert_eq!(m.label(), "ARX(2, 2) on 2 principal components");
    }

    #[test]
    fn too_low_an_order_cannot_and_bad_configs_are_refused() {
        // A first-order model (DMD with control) of a second-order system leaves an error
        // in the step response, so the exact match above is not an artefact of the fit.
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let cases = vec![case(random_loads(&mut rng, 3000), "t")];
        let cfg = ArxConfig {
            components: 2,
            output_lags: 1,
            input_lags: 0,
            ridge: 0.0,
        };
        let m = Arx::fit(&cases, &cfg).unwrap();
        let loads = Tensor::from_fn(4, 500, |c, _| if c == 0 { 7e5 } else { 0.0 });
        let x = m.predict(&loads);
        let a = &oscillators()[0];
        let err: f64 = (0..500)
            .map(|k| (x.get(0, k) - 7e5 * a.step_response(k as f64 * DT)).abs())
            .fold(0.0, f64::max);
        assert!(err > 1e-3 * 7e5 * a.gain / (a.omega * a.omega), "{err}");
        for bad in [
            ArxConfig {
                components: 0,
                ..ArxConfig::default()
            },
            ArxConfig {
                components: 4,
                ..ArxConfig::default()
            },
            ArxConfig {
                ridge: f64::NAN,
                components: 2,
                ..ArxConfig::default()
            },
        ] {
            let err = Arx::fit(&cases, &bad).unwrap_err().to_string();
            assert!(err.contains("arx:"), "{err}");
        }
    }
}
