//! From a [`Model`] to the discrete system: degree-of-freedom numbering, the banded beam
//! stiffness and mass matrices, Rayleigh damping coefficients and the nodal soil springs.
//!
//! Each node has four unknowns, stored per bending plane as `(w, psi)` (see [`crate::beam`]
//! for the signs): plane 0 is x–z (`ux`, `θy`), plane 1 is y–z (`uy`, `−θx`). With
//! uncoupled springs the planes are independent and are stored one after the other
//! ([`Layout::Split`], half-bandwidth 3); radially coupled springs tie `ux` to `uy` at each
//! node, so the planes are interleaved node by node ([`Layout::Interleaved`], half-bandwidth 5).

use crate::band::Band;
use crate::beam::{Element, Theory};
use crate::error::Result;
use crate::model::{BeamTheory, Coupling, MassKind, Model, Unloading};
use crate::soil::{tributary_length, Backbone, Masing, MasingTrial};

/// How the unknowns are ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// All of plane 0 (node by node, `w, psi`), then all of plane 1.
    Split,
    /// Node by node: `w0, psi0, w1, psi1`.
    Interleaved,
}

/// Degree-of-freedom numbering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Dofs {
    /// Number of nodes.
    pub nodes: usize,
    /// Ordering.
    pub layout: Layout,
}

/// Index of the deflection `w` within a node's plane pair.
pub const W: usize = 0;
/// Index of the rotation `psi` within a node's plane pair.
pub const PSI: usize = 1;

impl Dofs {
    /// Number of unknowns (4 per node).
    pub fn len(&self) -> usize {
        4 * self.nodes
    }

    /// Always false: a pile has at least two nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes == 0
    }

    /// Half-bandwidth of the system matrices.
    pub fn bandwidth(&self) -> usize {
        match self.layout {
            Layout::Split => 3,
            Layout::Interleaved => 5,
        }
    }

    /// Index of unknown `local` (`W` or `PSI`) of `node` in `plane` (0 = x–z, 1 = y–z).
    #[inline]
    pub fn index(&self, plane: usize, node: usize, local: usize) -> usize {
        match self.layout {
            Layout::Split => plane * 2 * self.nodes + 2 * node + local,
            Layout::Interleaved => 4 * node + 2 * plane + local,
        }
    }

    /// True when unknown `i` is a rotation.
    pub fn is_rotation(&self, i: usize) -> bool {
        i % 2 == 1
    }
}

/// The nodal soil springs with their trial and committed state.
#[derive(Debug, Clone)]
pub struct Springs {
    /// Backbone at each node (scaled by the tributary length).
    pub backbones: Vec<Backbone>,
    /// x/y interaction.
    pub coupling: Coupling,
    /// Unloading rule.
    pub unloading: Unloading,
    /// Trial force at each node `[px, py]` (N) from the last [`Springs::evaluate`]: the
    /// resistance, positive when it opposes a positive displacement.
    pub force: Vec<[f64; 2]>,
    /// Trial tangent at each node `[kxx, kxy, kyy]` (N/m).
    pub tangent: Vec<[f64; 3]>,
    /// Committed force at each node (N).
    pub committed_force: Vec<[f64; 2]>,
    /// Indices of each node's `ux` and `uy` unknowns.
    pub index: Vec<[usize; 2]>,
    masing: Vec<[Masing; 2]>,
    trials: Vec<[MasingTrial; 2]>,
    linear: bool,
}

impl Springs {
    fn new(
        dofs: &Dofs,
        backbones: Vec<Backbone>,
        coupling: Coupling,
        unloading: Unloading,
    ) -> Self {
        let n = backbones.len();
        let index = (0..n)
            .map(|i| [dofs.index(0, i, W), dofs.index(1, i, W)])
            .collect();
        let linear = backbones.iter().all(Backbone::is_linear);
        let mut s = Springs {
            backbones,
            coupling,
            unloading,
            force: vec![[0.0; 2]; n],
            tangent: vec![[0.0; 3]; n],
            committed_force: vec![[0.0; 2]; n],
            index,
            masing: if unloading == Unloading::Masing {
                vec![Default::default(); n]
            } else {
                Vec::new()
            },
            trials: if unloading == Unloading::Masing {
                vec![Default::default(); n]
            } else {
                Vec::new()
            },
            linear,
        };
        s.evaluate_xy(|_| (0.0, 0.0));
        s
    }

    /// True when every spring is linear, so the tangent never changes.
    pub fn is_linear(&self) -> bool {
        self.linear
    }

    /// Initial tangents `[kxx, kxy, kyy]` at zero displacement (N/m).
    pub fn initial_tangent(&self, node: usize) -> [f64; 3] {
        let k = self.backbones[node].initial_stiffness();
        [k, 0.0, k]
    }

    /// Trial evaluation at the displacements `u` (force and tangent, no state change).
    pub fn evaluate(&mut self, u: &[f64]) {
        let index = std::mem::take(&mut self.index);
        self.evaluate_xy(|i| {
            let [ix, iy] = index[i];
            (u[ix], u[iy])
        });
        self.index = index;
    }

    fn evaluate_xy(&mut self, xy: impl Fn(usize) -> (f64, f64)) {
        match (self.coupling, self.unloading) {
            (Coupling::Uncoupled, Unloading::Elastic) => {
                for (i, b) in self.backbones.iter().enumerate() {
                    let (x, y) = xy(i);
                    let (px, kx) = b.eval(x);
                    let (py, ky) = b.eval(y);
                    self.force[i] = [px, py];
                    self.tangent[i] = [kx, 0.0, ky];
                }
            }
            (Coupling::Uncoupled, Unloading::Masing) => {
                for (i, b) in self.backbones.iter().enumerate() {
                    let (x, y) = xy(i);
                    let (px, kx, tx) = self.masing[i][0].trial(b, x);
                    let (py, ky, ty) = self.masing[i][1].trial(b, y);
                    self.trials[i] = [tx, ty];
                    self.force[i] = [px, py];
                    self.tangent[i] = [kx, 0.0, ky];
                }
            }
            (Coupling::Radial, _) => {
                for (i, b) in self.backbones.iter().enumerate() {
                    let (x, y) = xy(i);
                    let r = x.hypot(y);
                    let (p, k) = b.eval(r);
                    // Secant p/r, with its limit (the initial tangent) at the origin.
                    let secant = if r > 1e-12 { p / r } else { b.eval(0.0).1 };
                    let (nx, ny) = if r > 1e-12 {
                        (x / r, y / r)
                    } else {
                        (0.0, 0.0)
                    };
                    self.force[i] = [secant * x, secant * y];
                    // K = k n nᵀ + (p/r)(I − n nᵀ).
                    let d = k - secant;
                    self.tangent[i] = [secant + d * nx * nx, d * nx * ny, secant + d * ny * ny];
                }
            }
        }
    }

    /// Makes the last trial evaluation the committed state.
    pub fn commit(&mut self) {
        self.committed_force.copy_from_slice(&self.force);
        if self.unloading == Unloading::Masing {
            for (m, t) in self.masing.iter_mut().zip(&self.trials) {
                m[0].commit(&t[0]);
                m[1].commit(&t[1]);
            }
        }
    }
}

/// Adds `scale` times the spring tangents `[kxx, kxy, kyy]` of every node to `a`.
pub fn add_spring_tangents(index: &[[usize; 2]], a: &mut Band, tangents: &[[f64; 3]], scale: f64) {
    for (&[ix, iy], k) in index.iter().zip(tangents) {
        a.add(ix, ix, scale * k[0]);
        a.add(iy, iy, scale * k[2]);
        if k[1] != 0.0 {
            a.add(ix, iy, scale * k[1]);
        }
    }
}

/// The discrete model: matrices that do not change during a run, the springs, damping.
#[derive(Debug, Clone)]
pub struct System {
    /// Numbering.
    pub dofs: Dofs,
    /// Beam stiffness (N/m, N, N·m per unit of the unknowns).
    pub stiffness: Band,
    /// Mass (kg, kg·m, kg·m²).
    pub mass: Band,
    /// True when the mass matrix is diagonal with zero rotational entries (lumped).
    pub lumped: bool,
    /// The soil springs.
    pub springs: Springs,
    /// Rayleigh coefficients `(alpha, beta)`: C = alpha·M + beta·K0.
    pub rayleigh: (f64, f64),
    /// Node depths below the mudline (m).
    pub depths: Vec<f64>,
}

impl System {
    /// Assembles the model (which must be valid, see [`Model::validate`]).
    pub fn new(model: &Model) -> Result<System> {
        model.validate()?;
        let pile = &model.pile;
        let nodes = pile.nodes();
        let layout = match model.soil.coupling {
            Coupling::Uncoupled => Layout::Split,
            Coupling::Radial => Layout::Interleaved,
        };
        let dofs = Dofs { nodes, layout };
        let (n, b) = (dofs.len(), dofs.bandwidth());
        let l = pile.element_length();
        let element = Element {
            length_m: l,
            ei_nm2: pile.bending_stiffness(),
            shear_n: pile.shear_stiffness(),
            mass_per_length: pile.density * pile.area() + pile.added_mass_per_length,
            rotary_per_length: pile.density * pile.second_moment(),
            theory: match pile.beam {
                BeamTheory::Timoshenko => Theory::Timoshenko,
                BeamTheory::EulerBernoulli => Theory::EulerBernoulli,
            },
        };
        let ke = element.stiffness();
        let me = match pile.mass {
            MassKind::Consistent => element.consistent_mass(),
            MassKind::Lumped => element.lumped_mass(),
        };
        let mut stiffness = Band::zeros(n, b);
        let mut mass = Band::zeros(n, b);
        for e in 0..pile.elements {
            // Node e is the upper end (z = −e·l), node e+1 the lower end; the element's local
            // order is [w_lower, psi_lower, w_upper, psi_upper].
            let local_node = [e + 1, e + 1, e, e];
            let local_dof = [W, PSI, W, PSI];
            for plane in 0..2 {
                let idx: [usize; 4] =
                    std::array::from_fn(|a| dofs.index(plane, local_node[a], local_dof[a]));
                for a in 0..4 {
                    // Band::add fills both triangles, so each pair is added once.
                    for c in 0..=a {
                        stiffness.add(idx[a], idx[c], ke[a][c]);
                        mass.add(idx[a], idx[c], me[a][c]);
                    }
                }
            }
        }
        let depths: Vec<f64> = (0..nodes).map(|i| i as f64 * l).collect();
        let mut backbones = Vec::with_capacity(nodes);
        for (i, &z) in depths.iter().enumerate() {
            // A node on a layer boundary takes the lower layer's law (the last node the last
            // layer's); the layers tile the pile, so one always matches.
            let layers = &model.soil.layers;
            let layer = layers
                .iter()
                .find(|ly| z >= ly.top - 1e-9 && z < ly.bottom - 1e-9)
                .unwrap_or(&layers[layers.len() - 1]);
            backbones.push(Backbone::at_node(
                &layer.py,
                z,
                pile.outer_diameter,
                tributary_length(i, nodes, l),
            ));
        }
        let springs = Springs::new(&dofs, backbones, model.soil.coupling, model.soil.unloading);
        Ok(System {
            dofs,
            stiffness,
            mass,
            lumped: pile.mass == MassKind::Lumped,
            springs,
            rayleigh: model.damping.rayleigh.alpha_beta()?,
            depths,
        })
    }

    /// The initial tangent stiffness K0 = beam + springs at zero displacement.
    pub fn initial_stiffness(&self) -> Band {
        let mut k0 = self.stiffness.clone();
        let t: Vec<[f64; 3]> = (0..self.dofs.nodes)
            .map(|i| self.springs.initial_tangent(i))
            .collect();
        add_spring_tangents(&self.springs.index, &mut k0, &t, 1.0);
        k0
    }

    /// Writes the mudline loads `[fx, fy, mx, my]` into the generalised-force vector `f`
    /// (zero elsewhere): `fx` and `my` on plane 0's `w` and `psi = θy`; `fy` and `−mx` on
    /// plane 1's `w` and `psi = −θx`.
    pub fn load_vector(&self, f: &mut [f64], loads: [f64; 4]) {
        f.fill(0.0);
        let d = &self.dofs;
        f[d.index(0, 0, W)] = loads[0];
        f[d.index(0, 0, PSI)] = loads[3];
        f[d.index(1, 0, W)] = loads[1];
        f[d.index(1, 0, PSI)] = -loads[2];
    }

    /// Nodal results from the unknowns: `ux, uy` (m) and `θx, θy` (rad) of `node`.
    pub fn node_result(&self, u: &[f64], node: usize) -> [f64; 4] {
        let d = &self.dofs;
        [
            u[d.index(0, node, W)],
            u[d.index(1, node, W)],
            0.0 - u[d.index(1, node, PSI)],
            u[d.index(0, node, PSI)],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_number_every_unknown_once_within_the_band() {
        for layout in [Layout::Split, Layout::Interleaved] {
            let d = Dofs { nodes: 5, layout };
            let mut seen = vec![false; d.len()];
            for plane in 0..2 {
                for node in 0..5 {
                    for local in [W, PSI] {
                        let i = d.index(plane, node, local);
                        assert!(!seen[i]);
                        seen[i] = true;
                        assert_eq!(d.is_rotation(i), local == PSI);
                        if node > 0 {
                            // Neighbouring-node couplings stay within the half-bandwidth.
                            let j = d.index(plane, node - 1, W);
                            assert!(i - j <= d.bandwidth());
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn assembled_mass_is_the_pile_mass() {
        // Rigid translation in x: uᵀ M u = ρ A L (+ added mass), both mass kinds.
        for mass in [MassKind::Consistent, MassKind::Lumped] {
            let mut m = Model::default();
            m.pile.mass = mass;
            m.pile.added_mass_per_length = 1000.0;
            let s = System::new(&m).unwrap();
            let mut u = vec![0.0; s.dofs.len()];
            for i in 0..s.dofs.nodes {
                u[s.dofs.index(0, i, W)] = 1.0;
            }
            let mut mu = vec![0.0; u.len()];
            s.mass.mul(&mut mu, &u);
            let total: f64 = u.iter().zip(&mu).map(|(a, b)| a * b).sum();
            let expect = (m.pile.density * m.pile.area() + 1000.0) * m.pile.length;
            assert!(
                (total / expect - 1.0).abs() < 1e-12,
                "{mass:?}: {total} vs {expect}"
            );
        }
    }

    #[test]
    fn beam_stiffness_has_two_rigid_modes_per_plane() {
        // Rigid rotation about the mudline in plane 0: w = θ·z (z = −depth), psi = θ.
        let s = System::new(&Model::default()).unwrap();
        let mut u = vec![0.0; s.dofs.len()];
        for i in 0..s.dofs.nodes {
            u[s.dofs.index(0, i, W)] = -s.depths[i] * 1e-3;
            u[s.dofs.index(0, i, PSI)] = 1e-3;
        }
        let mut f = vec![0.0; u.len()];
        s.stiffness.mul(&mut f, &u);
        let scale = s.stiffness.get(1, 1) * 1e-3;
        assert!(f.iter().all(|v| v.abs() < 1e-9 * scale), "{f:?}");
    }
}
