//! Two-node beam element matrices in one bending plane.
//!
//! The pile bends in two independent planes, x–z and y–z (a straight tube of circular
//! section has no coupling between them). In each plane a node carries a deflection `w` and a
//! section rotation `psi`, with `psi = dw/dz` for a Bernoulli-Euler beam. With z up:
//! - x–z plane: `w = ux`, `psi = θy` (a rotation about +y moves +z points toward +x,
//!   so ux' = +θy); the load conjugate to `psi` is `my`.
//! - y–z plane: `w = uy`, `psi = −θx` (uy' = −θx); the load conjugate to `psi` is `−mx`.
//!
//! The element's local order is `[w_a, psi_a, w_b, psi_b]` where node `a` is the lower end
//! (smaller z) and `b` the upper end, so that the matrices below are the textbook ones for an
//! axis pointing from `a` to `b`. [`crate::assembly`] scatters them into the global system.

/// 4×4 element matrix.
pub type Mat4 = [[f64; 4]; 4];

/// Beam theory of an element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Theory {
    /// Shear deformation and rotary inertia included (exact two-node element).
    Timoshenko,
    /// Bernoulli-Euler: plane sections stay normal, no rotary inertia.
    EulerBernoulli,
}

/// Section and length of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    /// Length (m).
    pub length_m: f64,
    /// Bending stiffness EI (N·m²).
    pub ei_nm2: f64,
    /// Shear stiffness κGA (N).
    pub shear_n: f64,
    /// Translational mass per length ρA + added mass (kg/m).
    pub mass_per_length: f64,
    /// Rotary inertia per length ρI (kg·m).
    pub rotary_per_length: f64,
    /// Beam theory.
    pub theory: Theory,
}

impl Element {
    /// Shear-flexibility parameter Φ = 12 EI / (κGA l²); zero for Bernoulli-Euler.
    pub fn phi(&self) -> f64 {
        match self.theory {
            Theory::Timoshenko => 12.0 * self.ei_nm2 / (self.shear_n * self.length_m.powi(2)),
            Theory::EulerBernoulli => 0.0,
        }
    }

    /// Exact stiffness matrix. For Timoshenko this is the element whose shape functions solve
    /// the homogeneous Timoshenko equations (cubic deflection, quadratic rotation), so nodal
    /// displacements of an unloaded span are exact.
    pub fn stiffness(&self) -> Mat4 {
        let l = self.length_m;
        let p = self.phi();
        let c = self.ei_nm2 / ((1.0 + p) * l * l * l);
        let (a, b, d, e) = (
            12.0 * c,
            6.0 * l * c,
            (4.0 + p) * l * l * c,
            (2.0 - p) * l * l * c,
        );
        [[a, b, -a, b], [b, d, -b, e], [-a, -b, a, -b], [b, e, -b, d]]
    }

    /// Consistent mass matrix with the same shape functions as [`Element::stiffness`]
    /// (translational part plus, for Timoshenko, rotary inertia).
    pub fn consistent_mass(&self) -> Mat4 {
        let l = self.length_m;
        let p = self.phi();
        let s = self.mass_per_length * l / ((1.0 + p) * (1.0 + p));
        let p2 = p * p;
        let m11 = s * (13.0 / 35.0 + 7.0 * p / 10.0 + p2 / 3.0);
        let m12 = s * (11.0 / 210.0 + 11.0 * p / 120.0 + p2 / 24.0) * l;
        let m13 = s * (9.0 / 70.0 + 3.0 * p / 10.0 + p2 / 6.0);
        let m14 = -s * (13.0 / 420.0 + 3.0 * p / 40.0 + p2 / 24.0) * l;
        let m22 = s * (1.0 / 105.0 + p / 60.0 + p2 / 120.0) * l * l;
        let m24 = -s * (1.0 / 140.0 + p / 60.0 + p2 / 120.0) * l * l;
        let mut m = [
            [m11, m12, m13, m14],
            [m12, m22, -m14, m24],
            [m13, -m14, m11, -m12],
            [m14, m24, -m12, m22],
        ];
        if self.theory == Theory::Timoshenko && self.rotary_per_length > 0.0 {
            let r = self.rotary_per_length / ((1.0 + p) * (1.0 + p) * l);
            let r11 = r * 6.0 / 5.0;
            let r12 = r * (1.0 / 10.0 - p / 2.0) * l;
            let r22 = r * (2.0 / 15.0 + p / 6.0 + p2 / 3.0) * l * l;
            let r24 = r * (-1.0 / 30.0 - p / 6.0 + p2 / 6.0) * l * l;
            let rot = [
                [r11, r12, -r11, r12],
                [r12, r22, -r12, r24],
                [-r11, -r12, r11, -r12],
                [r12, r24, -r12, r22],
            ];
            for (mr, rr) in m.iter_mut().zip(&rot) {
                for (v, r) in mr.iter_mut().zip(rr) {
                    *v += r;
                }
            }
        }
        m
    }

    /// Lumped mass: translational only, half the element's mass at each node.
    pub fn lumped_mass(&self) -> Mat4 {
        let h = 0.5 * self.mass_per_length * self.length_m;
        let mut m = [[0.0; 4]; 4];
        m[0][0] = h;
        m[2][2] = h;
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn element(theory: Theory) -> Element {
        Element {
            length_m: 1.0,
            ei_nm2: 5.5e12,
            shear_n: 2.0e11,
            mass_per_length: 18_000.0,
            rotary_per_length: 2.0e5,
            theory,
        }
    }

    fn mul(k: &Mat4, u: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| (0..4).map(|j| k[i][j] * u[j]).sum())
    }

    #[test]
    fn rigid_body_modes_carry_no_force() {
        // Translation [1, 0, 1, 0] and rotation about node a [0, 1, l, 1]: K u = 0 exactly in
        // exact arithmetic; compare against the matrix scale.
        for theory in [Theory::Timoshenko, Theory::EulerBernoulli] {
            let e = element(theory);
            let k = e.stiffness();
            let scale = k[1][1];
            for u in [[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, e.length_m, 1.0]] {
                for f in mul(&k, u) {
                    assert!(f.abs() < 1e-12 * scale, "{theory:?}: {f}");
                }
            }
        }
    }

    #[test]
    fn cantilever_tip_deflection_is_exact() {
        // One element, node a clamped, tip force P at node b: the exact Timoshenko tip
        // deflection is P l³/(3EI) + P l/(κGA); its tip rotation P l²/(2EI).
        let e = element(Theory::Timoshenko);
        let k = e.stiffness();
        let (l, p) = (e.length_m, 1.0e6);
        // Solve the 2×2 system for (w_b, psi_b).
        let (a, b, c, d) = (k[2][2], k[2][3], k[3][2], k[3][3]);
        let det = a * d - b * c;
        let w = d * p / det;
        let psi = -c * p / det;
        let w_exact = p * l.powi(3) / (3.0 * e.ei_nm2) + p * l / e.shear_n;
        let psi_exact = p * l * l / (2.0 * e.ei_nm2);
        assert!((w / w_exact - 1.0).abs() < 1e-12, "{w} vs {w_exact}");
        assert!(
            (psi / psi_exact - 1.0).abs() < 1e-12,
            "{psi} vs {psi_exact}"
        );
    }

    #[test]
    fn mass_matrices_carry_the_element_mass() {
        // A unit rigid translation has kinetic-energy mass uᵀ M u = ρA l (rotary inertia
        // contributes nothing to a translation).
        for theory in [Theory::Timoshenko, Theory::EulerBernoulli] {
            let e = element(theory);
            let total = e.mass_per_length * e.length_m;
            for m in [e.consistent_mass(), e.lumped_mass()] {
                let u = [1.0, 0.0, 1.0, 0.0];
                let mu = mul(&m, u);
                let ke: f64 = (0..4).map(|i| u[i] * mu[i]).sum();
                assert!(
                    (ke / total - 1.0).abs() < 1e-12,
                    "{theory:?}: {ke} vs {total}"
                );
                for (i, row) in m.iter().enumerate() {
                    for (j, v) in row.iter().enumerate() {
                        assert_eq!(*v, m[j][i], "symmetric");
                    }
                }
            }
        }
    }

    /// The exact Timoshenko element's shape functions (ξ = x/l), written out independently
    /// of the matrices above: deflection w = Σ N_w,k q_k and rotation ψ = Σ N_ψ,k q_k.
    fn shape(xi: f64, l: f64, p: f64) -> ([f64; 4], [f64; 4], [f64; 4], [f64; 4]) {
        let c = 1.0 / (1.0 + p);
        let (x2, x3) = (xi * xi, xi * xi * xi);
        let nw = [
            c * (2.0 * x3 - 3.0 * x2 - p * xi + 1.0 + p),
            c * l * (x3 - (2.0 + p / 2.0) * x2 + (1.0 + p / 2.0) * xi),
            -c * (2.0 * x3 - 3.0 * x2 - p * xi),
            c * l * (x3 - (1.0 - p / 2.0) * x2 - p / 2.0 * xi),
        ];
        // d/dx = (1/l) d/dξ
        let dnw = [
            c * (6.0 * x2 - 6.0 * xi - p) / l,
            c * (3.0 * x2 - (4.0 + p) * xi + (1.0 + p / 2.0)),
            -c * (6.0 * x2 - 6.0 * xi - p) / l,
            c * (3.0 * x2 - (2.0 - p) * xi - p / 2.0),
        ];
        let npsi = [
            c * 6.0 * (x2 - xi) / l,
            c * (3.0 * x2 - (4.0 + p) * xi + 1.0 + p),
            -c * 6.0 * (x2 - xi) / l,
            c * (3.0 * x2 - (2.0 - p) * xi),
        ];
        let dnpsi = [
            c * 6.0 * (2.0 * xi - 1.0) / (l * l),
            c * (6.0 * xi - (4.0 + p)) / l,
            -c * 6.0 * (2.0 * xi - 1.0) / (l * l),
            c * (6.0 * xi - (2.0 - p)) / l,
        ];
        (nw, dnw, npsi, dnpsi)
    }

    #[test]
    fn timoshenko_matrices_equal_the_integrals_of_the_exact_shape_functions() {
        // Independent check of the closed forms: K = ∫ EI ψ'ᵀψ' + κGA γᵀγ dx (γ = w' − ψ) and
        // M = ∫ ρA wᵀw + ρI ψᵀψ dx by 5-point Gauss quadrature (exact for these degree ≤ 6
        // polynomials), for a shear-dominated element (Φ ≈ 700, as in the study's 1 m
        // elements) and a slender one. First, the shape functions themselves: nodal values,
        // and the homogeneous Timoshenko equations EI ψ'' + κGA γ = 0 with γ constant.
        let gauss = [
            (-0.906_179_845_938_664, 0.236_926_885_056_189),
            (-0.538_469_310_105_683, 0.478_628_670_499_366),
            (0.0, 0.568_888_888_888_889),
            (0.538_469_310_105_683, 0.478_628_670_499_366),
            (0.906_179_845_938_664, 0.236_926_885_056_189),
        ];
        for shear in [9.56e10, 5e13] {
            let mut e = element(Theory::Timoshenko);
            e.shear_n = shear;
            let (l, p) = (e.length_m, e.phi());
            let (nw0, _, np0, _) = shape(0.0, l, p);
            let (nw1, _, np1, _) = shape(1.0, l, p);
            let unit = |k: usize| std::array::from_fn::<f64, 4, _>(|j| f64::from(u8::from(j == k)));
            for (vals, k) in [(nw0, 0), (np0, 1), (nw1, 2), (np1, 3)] {
                for (a, b) in vals.iter().zip(unit(k)) {
                    assert!((a - b).abs() < 1e-12, "nodal value {k}");
                }
            }
            for xi in [0.1, 0.5, 0.77] {
                let (_, dnw, npsi, _) = shape(xi, l, p);
                let (_, dnw2, npsi2, _) = shape(0.3, l, p);
                for k in 0..4 {
                    let gamma = dnw[k] - npsi[k];
                    assert!((gamma - (dnw2[k] - npsi2[k])).abs() < 1e-12 * (1.0 + gamma.abs()));
                    // ψ'' is constant for a quadratic ψ: (dnpsi(1) − dnpsi(0)) / l.
                    let d2 = (shape(1.0, l, p).3[k] - shape(0.0, l, p).3[k]) / l;
                    let eq = e.ei_nm2 * d2 + e.shear_n * gamma;
                    assert!(eq.abs() < 1e-9 * e.ei_nm2 * (1.0 + d2.abs()), "k={k}: {eq}");
                }
            }
            let (mut k_int, mut m_int) = ([[0.0; 4]; 4], [[0.0; 4]; 4]);
            for (g, w) in gauss {
                let xi = 0.5 * (g + 1.0);
                let wl = 0.5 * w * l;
                let (nw, dnw, np, dnp) = shape(xi, l, p);
                for i in 0..4 {
                    for j in 0..4 {
                        let gi = dnw[i] - np[i];
                        let gj = dnw[j] - np[j];
                        k_int[i][j] += wl * (e.ei_nm2 * dnp[i] * dnp[j] + e.shear_n * gi * gj);
                        m_int[i][j] += wl
                            * (e.mass_per_length * nw[i] * nw[j]
                                + e.rotary_per_length * np[i] * np[j]);
                    }
                }
            }
            let (k, m) = (e.stiffness(), e.consistent_mass());
            for i in 0..4 {
                for j in 0..4 {
                    assert!(
                        (k[i][j] - k_int[i][j]).abs() < 1e-9 * k[1][1],
                        "K[{i}][{j}] Φ={p}: {} vs {}",
                        k[i][j],
                        k_int[i][j]
                    );
                    assert!(
                        (m[i][j] - m_int[i][j]).abs() < 1e-9 * m[0][0],
                        "M[{i}][{j}] Φ={p}: {} vs {}",
                        m[i][j],
                        m_int[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn timoshenko_reduces_to_euler_bernoulli_when_shear_is_stiff() {
        let mut t = element(Theory::Timoshenko);
        t.shear_n = 1e30;
        t.rotary_per_length = 0.0;
        let b = element(Theory::EulerBernoulli);
        let (kt, kb, mt, mb) = (
            t.stiffness(),
            b.stiffness(),
            t.consistent_mass(),
            b.consistent_mass(),
        );
        for i in 0..4 {
            for j in 0..4 {
                assert!((kt[i][j] - kb[i][j]).abs() <= 1e-9 * kb[1][1]);
                assert!((mt[i][j] - mb[i][j]).abs() <= 1e-9 * mb[0][0]);
            }
        }
    }
}
