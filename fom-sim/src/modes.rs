//! Natural frequencies and mode shapes of the pile on its initial soil tangent: the
//! generalised symmetric eigenproblem K0 φ = ω² M φ of each bending plane, with K0 the beam
//! stiffness plus the springs' tangents at zero displacement (the matrix Rayleigh damping is
//! built from) and M the mass matrix. This is what an engineer compares with the measured
//! first frequencies of an installed foundation (`fom-sim modes`).
//!
//! Method: A = K0 + σM is factored as L Lᵀ (σ > 0 a small shift, so that a pile without soil,
//! whose K0 is singular, and a lumped mass, which is singular, are handled alike); the
//! symmetric matrix C = L⁻¹ M L⁻ᵀ has the eigenvalues μ = 1/(ω² + σ), found by the cyclic
//! Jacobi method, which is accurate to rounding for every eigenvalue; φ = L⁻ᵀ ψ. Dense
//! storage: a plane of `2·nodes` unknowns costs O(n³), so models are limited to
//! [`MAX_ELEMENTS`].

use crate::assembly::{System, PSI, W};
use crate::error::{Error, Result};

/// The largest element count for which modes are computed (the work per plane is dense,
/// O(n³) in its 2·(elements + 1) unknowns).
pub const MAX_ELEMENTS: usize = 400;

/// One natural mode of one bending plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Bending plane: 0 = x–z (`ux`, `θy`), 1 = y–z (`uy`, `θx`).
    pub plane: usize,
    /// Natural frequency (Hz).
    pub frequency_hz: f64,
    /// Lateral displacement of each node (node 1 first) in the plane, scaled so that the
    /// largest magnitude is 1 and the mudline value is not negative.
    pub shape: Vec<f64>,
}

/// The `count` lowest modes of each bending plane of `system` on its initial tangent, sorted
/// by frequency (plane 0 first among equal frequencies). Modes whose frequency is infinite
/// (massless rotations of a lumped mass) are never returned.
///
/// # Errors
/// [`Error::Invalid`] naming `pile.elements` when the model exceeds [`MAX_ELEMENTS`], or
/// `pile` when the shifted stiffness cannot be factored.
pub fn natural_modes(system: &System, count: usize) -> Result<Vec<Mode>> {
    let nodes = system.dofs.nodes;
    if nodes - 1 > MAX_ELEMENTS {
        return Err(Error::invalid_value(
            "pile.elements",
            nodes - 1,
            format!("must be at most {MAX_ELEMENTS} for modes (dense eigen solver)"),
        ));
    }
    let k0 = system.initial_stiffness();
    let mut modes = Vec::new();
    for plane in 0..2 {
        let idx: Vec<usize> = (0..nodes)
            .flat_map(|i| {
                [
                    system.dofs.index(plane, i, W),
                    system.dofs.index(plane, i, PSI),
                ]
            })
            .collect();
        let n = idx.len();
        let k = Dense::from_fn(n, |a, b| k0.get(idx[a], idx[b]));
        let m = Dense::from_fn(n, |a, b| system.mass.get(idx[a], idx[b]));
        let pairs = generalized_eigen(&k, &m).ok_or_else(|| {
            Error::invalid(
                "pile",
                "K0 + σM is not positive definite: the stiffness or mass holds a \
                 non-physical value",
            )
        })?;
        for (w2, phi) in pairs.into_iter().take(count) {
            let w: Vec<f64> = (0..nodes).map(|i| phi[2 * i]).collect();
            modes.push(Mode {
                plane,
                frequency_hz: w2.max(0.0).sqrt() / (2.0 * std::f64::consts::PI),
                shape: normalised(w),
            });
        }
    }
    modes.sort_by(|a, b| {
        a.frequency_hz
            .total_cmp(&b.frequency_hz)
            .then(a.plane.cmp(&b.plane))
    });
    Ok(modes)
}

/// Scales `w` to a largest magnitude of 1 with a non-negative first entry (the mudline).
fn normalised(mut w: Vec<f64>) -> Vec<f64> {
    let big = w.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if big > 0.0 {
        let s = if w[0] < 0.0 { -1.0 / big } else { 1.0 / big };
        w.iter_mut().for_each(|v| *v *= s);
    }
    w
}

/// A dense square matrix, row-major.
#[derive(Debug, Clone)]
struct Dense {
    n: usize,
    a: Vec<f64>,
}

impl Dense {
    fn from_fn(n: usize, f: impl Fn(usize, usize) -> f64) -> Dense {
        let mut a = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                a.push(f(i, j));
            }
        }
        Dense { n, a }
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> f64 {
        self.a[i * self.n + j]
    }

    #[inline]
    fn at_mut(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.a[i * self.n + j]
    }

    /// Lower Cholesky factor of a symmetric matrix, or `None` when a pivot is not positive.
    fn cholesky(&self) -> Option<Dense> {
        let n = self.n;
        let mut l = Dense::from_fn(n, |_, _| 0.0);
        for j in 0..n {
            let mut d = self.at(j, j);
            for k in 0..j {
                d -= l.at(j, k) * l.at(j, k);
            }
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            let d = d.sqrt();
            *l.at_mut(j, j) = d;
            for i in j + 1..n {
                let mut s = self.at(i, j);
                for k in 0..j {
                    s -= l.at(i, k) * l.at(j, k);
                }
                *l.at_mut(i, j) = s / d;
            }
        }
        Some(l)
    }

    /// Solves L x = b in place (L lower triangular, `self`).
    fn forward(&self, b: &mut [f64]) {
        for i in 0..self.n {
            let s: f64 = (0..i).map(|k| self.at(i, k) * b[k]).sum();
            b[i] = (b[i] - s) / self.at(i, i);
        }
    }

    /// Solves Lᵀ x = b in place (L lower triangular, `self`).
    fn backward_transposed(&self, b: &mut [f64]) {
        for i in (0..self.n).rev() {
            let s: f64 = (i + 1..self.n).map(|k| self.at(k, i) * b[k]).sum();
            b[i] = (b[i] - s) / self.at(i, i);
        }
    }
}

/// The finite eigenpairs (ω², φ) of K φ = ω² M φ, ascending in ω², for symmetric K and M
/// with K + σM positive definite (K, M positive semi-definite without a common null vector).
/// `None` when K + σM is not positive definite.
fn generalized_eigen(k: &Dense, m: &Dense) -> Option<Vec<(f64, Vec<f64>)>> {
    let n = k.n;
    // σ small against the stiffness-to-mass scale, so 1/μ − σ keeps full relative accuracy
    // for every mode above a rigid-body one.
    let trace = |d: &Dense| (0..n).map(|i| d.at(i, i)).sum::<f64>();
    let sigma = 1e-6 * trace(k) / trace(m).max(f64::MIN_POSITIVE);
    let shifted = Dense::from_fn(n, |i, j| k.at(i, j) + sigma * m.at(i, j));
    let l = shifted.cholesky()?;
    // C = L⁻¹ M L⁻ᵀ: X = L⁻¹ M column by column (M is symmetric, so its rows serve), then
    // C = L⁻¹ Xᵀ.
    let mut x = Dense::from_fn(n, |_, _| 0.0);
    let mut col = vec![0.0; n];
    for j in 0..n {
        col.iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = m.at(i, j));
        l.forward(&mut col);
        for (i, v) in col.iter().enumerate() {
            *x.at_mut(i, j) = *v;
        }
    }
    let mut c = Dense::from_fn(n, |_, _| 0.0);
    for j in 0..n {
        col.iter_mut()
            .enumerate()
            .for_each(|(i, v)| *v = x.at(j, i));
        l.forward(&mut col);
        for (i, v) in col.iter().enumerate() {
            *c.at_mut(i, j) = *v;
        }
    }
    let c = Dense::from_fn(n, |i, j| 0.5 * (c.at(i, j) + c.at(j, i)));
    let (mu, v) = jacobi(c);
    let scale = mu.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let mut pairs: Vec<(f64, Vec<f64>)> = (0..n)
        // μ at rounding level of the largest is an infinite frequency (a massless unknown).
        .filter(|&j| mu[j] > 1e-12 * scale)
        .map(|j| {
            let mut phi: Vec<f64> = (0..n).map(|i| v.at(i, j)).collect();
            l.backward_transposed(&mut phi);
            (1.0 / mu[j] - sigma, phi)
        })
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(pairs)
}

/// Eigenvalues and eigenvectors (columns) of a symmetric matrix by the cyclic Jacobi method:
/// rotations zero each off-diagonal entry in turn until the off-diagonal mass is at rounding
/// level of the diagonal.
fn jacobi(mut a: Dense) -> (Vec<f64>, Dense) {
    let n = a.n;
    let mut v = Dense::from_fn(n, |i, j| if i == j { 1.0 } else { 0.0 });
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a.at(i, j) * a.at(i, j))
            .sum();
        let diag: f64 = (0..n).map(|i| a.at(i, i) * a.at(i, i)).sum();
        if off <= 1e-30 * diag {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = a.at(p, q);
                if apq == 0.0 {
                    continue;
                }
                // The rotation angle that zeroes a[p][q] (Golub & Van Loan, symmetric Schur).
                let theta = (a.at(q, q) - a.at(p, p)) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let cs = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * cs;
                for k in 0..n {
                    let (akp, akq) = (a.at(k, p), a.at(k, q));
                    *a.at_mut(k, p) = cs * akp - sn * akq;
                    *a.at_mut(k, q) = sn * akp + cs * akq;
                }
                for k in 0..n {
                    let (apk, aqk) = (a.at(p, k), a.at(q, k));
                    *a.at_mut(p, k) = cs * apk - sn * aqk;
                    *a.at_mut(q, k) = sn * apk + cs * aqk;
                }
                for k in 0..n {
                    let (vkp, vkq) = (v.at(k, p), v.at(k, q));
                    *v.at_mut(k, p) = cs * vkp - sn * vkq;
                    *v.at_mut(k, q) = sn * vkp + cs * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a.at(i, i)).collect(), v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BeamTheory, Layer, MassKind, PyLaw};
    use crate::Model;
    use nalgebra::{DMatrix, SymmetricEigen};

    fn linear(k_s: f64, beam: BeamTheory, mass: MassKind, elements: usize) -> Model {
        let mut m = Model::default();
        m.pile.beam = beam;
        m.pile.mass = mass;
        m.pile.elements = elements;
        m.soil.layers = vec![Layer {
            top: 0.0,
            bottom: m.pile.length,
            py: PyLaw::Linear { modulus: k_s },
        }];
        m
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a / b - 1.0).abs()
    }

    #[test]
    fn jacobi_diagonalises_a_known_matrix() {
        // [[2, 1], [1, 2]] has eigenvalues 1 and 3 with eigenvectors (1, ∓1)/√2.
        let (mut mu, v) = jacobi(Dense::from_fn(2, |i, j| if i == j { 2.0 } else { 1.0 }));
        let order = if mu[0] < mu[1] { [0, 1] } else { [1, 0] };
        mu = order.iter().map(|&j| mu[j]).collect();
        assert!(
            (mu[0] - 1.0).abs() < 1e-15 && (mu[1] - 3.0).abs() < 1e-15,
            "{mu:?}"
        );
        let j = order[0];
        assert!((v.at(0, j).abs() - 0.5f64.sqrt()).abs() < 1e-15);
        assert!((v.at(0, j) + v.at(1, j)).abs() < 1e-15);
    }

    #[test]
    fn uniform_winkler_with_lumped_mass_shifts_every_mode_by_ks_over_m() {
        // Nodal springs k_s·l_i and lumped masses m·l_i are proportional, so K0 = K_beam +
        // (k_s/m) M exactly: the free-free pile's two rigid-body modes (translation, rotation
        // about any point) both move to ω² = k_s/m, to rounding.
        let k_s = 1e8;
        let model = linear(k_s, BeamTheory::EulerBernoulli, MassKind::Lumped, 30);
        let s = System::new(&model).unwrap();
        let modes = natural_modes(&s, 3).unwrap();
        let m = model.pile.density * model.pile.area();
        let exact = (k_s / m).sqrt() / (2.0 * std::f64::consts::PI);
        for mode in &modes[..4] {
            assert!(rel(mode.frequency_hz, exact) < 1e-9, "{mode:?} vs {exact}");
        }
        assert!(modes[4].frequency_hz > 1.5 * exact);
    }

    #[test]
    fn uniform_winkler_bending_modes_match_the_continuous_closed_form() {
        // Free-free Bernoulli-Euler beam on a uniform Winkler foundation: ω² = (βL)⁴ EI/(m L⁴)
        // + k_s/m, with β₁L = 4.730041 and β₂L = 7.853205 for the first two bending modes.
        // Consistent mass, 120 elements: discretisation error well below 0.1 %.
        let k_s = 1e8;
        let model = linear(k_s, BeamTheory::EulerBernoulli, MassKind::Consistent, 120);
        let s = System::new(&model).unwrap();
        let modes = natural_modes(&s, 4).unwrap();
        let x: Vec<&Mode> = modes.iter().filter(|m| m.plane == 0).collect();
        let p = &model.pile;
        let m = p.density * p.area();
        let ei = p.bending_stiffness();
        for (mode, bl) in x[2..4].iter().zip([4.730041f64, 7.853205]) {
            let w2 = bl.powi(4) * ei / (m * p.length.powi(4)) + k_s / m;
            let exact = w2.sqrt() / (2.0 * std::f64::consts::PI);
            assert!(
                rel(mode.frequency_hz, exact) < 1e-3,
                "{} vs {exact}",
                mode.frequency_hz
            );
        }
        // Rigid modes: consistent (not lumped) mass and lumped springs differ by O(l²).
        let rigid = (k_s / m).sqrt() / (2.0 * std::f64::consts::PI);
        assert!(
            rel(x[0].frequency_hz, rigid) < 1e-3,
            "{:?}",
            x[0].frequency_hz
        );
    }

    #[test]
    fn default_model_matches_nalgebra_on_the_same_matrices() {
        // Second implementation: nalgebra's Cholesky of M and symmetric eigen solver on
        // L⁻¹ K0 L⁻ᵀ, plane 0 of the default model (API sand, Timoshenko, consistent mass).
        let s = System::new(&Model::default()).unwrap();
        let k0 = s.initial_stiffness();
        let idx: Vec<usize> = (0..s.dofs.nodes)
            .flat_map(|i| [s.dofs.index(0, i, W), s.dofs.index(0, i, PSI)])
            .collect();
        let n = idx.len();
        let k = DMatrix::from_fn(n, n, |a, b| k0.get(idx[a], idx[b]));
        let m = DMatrix::from_fn(n, n, |a, b| s.mass.get(idx[a], idx[b]));
        let l = m.cholesky().unwrap().l();
        let li = l.try_inverse().unwrap();
        let a = &li * k * li.transpose();
        let a = (&a + a.transpose()) * 0.5;
        let mut w2: Vec<f64> = SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
        w2.sort_by(f64::total_cmp);
        let theirs: Vec<f64> = w2
            .iter()
            .map(|v| v.sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        let ours: Vec<f64> = natural_modes(&s, 8)
            .unwrap()
            .into_iter()
            .filter(|m| m.plane == 0)
            .map(|m| m.frequency_hz)
            .collect();
        for (a, b) in ours.iter().zip(&theirs) {
            assert!(rel(*a, *b) < 1e-8, "{ours:?} vs {theirs:?}");
        }
        // The planes are identical (same springs in x and y).
        let all = natural_modes(&s, 3).unwrap();
        for pair in all.chunks(2) {
            assert_eq!((pair[0].plane, pair[1].plane), (0, 1));
            assert!(rel(pair[0].frequency_hz, pair[1].frequency_hz) < 1e-9);
        }
    }

    #[test]
    fn shapes_are_normalised_and_the_first_mode_moves_the_mudline_most() {
        let s = System::new(&Model::default()).unwrap();
        let modes = natural_modes(&s, 3).unwrap();
        for m in &modes {
            let big = m.shape.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!((big - 1.0).abs() < 1e-12 && m.shape[0] >= 0.0);
        }
        // The first mode of a pile on soil moves the mudline most (it rocks about a point
        // near the toe).
        assert!(
            (modes[0].shape[0] - 1.0).abs() < 1e-12,
            "{:?}",
            modes[0].shape
        );
    }

    #[test]
    fn too_many_elements_is_refused_by_name() {
        let mut m = Model::default();
        m.pile.elements = MAX_ELEMENTS + 1;
        let e = natural_modes(&System::new(&m).unwrap(), 1).unwrap_err();
        assert!(e.to_string().contains("pile.elements"), "{e}");
    }
}
