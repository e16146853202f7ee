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
use crate::soil::{Backbone, Masing, MasingTrial, PisaNode};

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

/// One spring added to an entry of [`Springs`] beyond the nodes' translational p-y springs:
/// a PISA distributed moment, base shear or base moment.
#[derive(Debug, Clone)]
pub struct Extra {
    /// The entry of [`Springs::index`] whose unknowns it acts on (and whose force and
    /// tangent it adds to).
    pub entry: usize,
    /// The backbone.
    pub backbone: Backbone,
    /// When set, the backbone's force multiplies the magnitude of this node's translational
    /// (distributed lateral) spring force: the PISA sand's distributed moment.
    pub per_lateral_force: Option<usize>,
    masing: [Masing; 2],
    trial: [MasingTrial; 2],
}

/// The soil springs with their trial and committed state.
///
/// Entries `0..nodes` of [`Springs::index`], [`Springs::force`], [`Springs::tangent`] and
/// [`Springs::committed_force`] are the nodes' translational springs on `(ux, uy)`; the
/// PISA laws append one entry per node with a rotational spring, on the node's two
/// rotations `(psi0, psi1)` (see [`crate::assembly`] for their signs), whose force is the
/// moment and tangent the rotational stiffness. Rotational springs couple their two planes
/// as the translational ones do ([`Coupling`]): independent per plane, or radial along the
/// rotation vector.
///
/// The sand's distributed moment m = |p| D m̄(ψ) depends on the lateral force p; its tangent
/// keeps ∂m/∂ψ and omits ∂m/∂v, which would make the matrix unsymmetric (the factorisation
/// is a symmetric LDLᵀ), so Newton's method converges linearly rather than quadratically
/// on such models.
#[derive(Debug, Clone)]
pub struct Springs {
    /// Translational backbone at each node (scaled by the tributary length).
    pub backbones: Vec<Backbone>,
    /// Rotational and base springs (PISA laws).
    pub extras: Vec<Extra>,
    /// x/y interaction.
    pub coupling: Coupling,
    /// Unloading rule.
    pub unloading: Unloading,
    /// Trial force of each entry `[fx, fy]` (N, or N·m for rotational entries) from the
    /// last [`Springs::evaluate`]: the resistance, positive when it opposes a positive
    /// displacement.
    pub force: Vec<[f64; 2]>,
    /// Trial tangent of each entry `[kxx, kxy, kyy]` (N/m, or N·m/rad).
    pub tangent: Vec<[f64; 3]>,
    /// Committed force of each entry.
    pub committed_force: Vec<[f64; 2]>,
    /// Indices of each entry's two unknowns (x and y plane).
    pub index: Vec<[usize; 2]>,
    masing: Vec<[Masing; 2]>,
    trials: Vec<[MasingTrial; 2]>,
    /// Distributed lateral force of each node (before base shear), for the sand's moment.
    lateral: Vec<[f64; 2]>,
    linear: bool,
}

/// Force and tangent of `b` at `(x, y)` along the displacement vector: the force is
/// p(r)·n and K = k n nᵀ + (p/r)(I − n nᵀ), with the initial tangent at the origin.
fn radial(b: &Backbone, x: f64, y: f64) -> ([f64; 2], [f64; 3]) {
    let r = x.hypot(y);
    let (p, k) = b.eval(r);
    // Secant p/r, with its limit (the initial tangent) at the origin.
    let secant = if r > 1e-12 { p / r } else { b.eval(0.0).1 };
    let (nx, ny) = if r > 1e-12 {
        (x / r, y / r)
    } else {
        (0.0, 0.0)
    };
    let d = k - secant;
    (
        [secant * x, secant * y],
        [secant + d * nx * nx, d * nx * ny, secant + d * ny * ny],
    )
}

impl Springs {
    fn new(
        dofs: &Dofs,
        backbones: Vec<Backbone>,
        extras: Vec<ExtraSpec>,
        coupling: Coupling,
        unloading: Unloading,
    ) -> Self {
        let n = backbones.len();
        let mut index: Vec<[usize; 2]> = (0..n)
            .map(|i| [dofs.index(0, i, W), dofs.index(1, i, W)])
            .collect();
        // One rotational entry per node that has a moment spring, in node order.
        let mut rot_entry = vec![None; n];
        let mut list = Vec::with_capacity(extras.len());
        for ExtraSpec {
            node,
            backbone,
            rotational,
            per_lateral_force,
        } in extras
        {
            let entry = if rotational {
                *rot_entry[node].get_or_insert_with(|| {
                    index.push([dofs.index(0, node, PSI), dofs.index(1, node, PSI)]);
                    index.len() - 1
                })
            } else {
                node
            };
            list.push(Extra {
                entry,
                backbone,
                per_lateral_force: per_lateral_force.then_some(node),
                masing: Default::default(),
                trial: Default::default(),
            });
        }
        let extras = list;
        let linear = backbones.iter().all(Backbone::is_linear)
            && extras
                .iter()
                .all(|e| e.backbone.is_linear() && e.per_lateral_force.is_none());
        let m = index.len();
        let mut s = Springs {
            backbones,
            extras,
            coupling,
            unloading,
            force: vec![[0.0; 2]; m],
            tangent: vec![[0.0; 3]; m],
            committed_force: vec![[0.0; 2]; m],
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
            lateral: vec![[0.0; 2]; n],
            linear,
        };
        s.evaluate_xy(|_| (0.0, 0.0));
        s.committed_force.copy_from_slice(&s.force);
        s
    }

    /// Number of entries (translational springs, then rotational ones).
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True when there are no springs (never for a valid model).
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// True when every spring is linear, so the tangent never changes.
    pub fn is_linear(&self) -> bool {
        self.linear
    }

    /// Initial tangents `[kxx, kxy, kyy]` of entry `entry` at zero displacement (N/m, or
    /// N·m/rad). A sand distributed moment, proportional to the lateral force, has none.
    pub fn initial_tangent(&self, entry: usize) -> [f64; 3] {
        let mut k = match self.backbones.get(entry) {
            Some(b) => b.initial_stiffness(),
            None => 0.0,
        };
        for e in &self.extras {
            if e.entry == entry && e.per_lateral_force.is_none() {
                k += e.backbone.initial_stiffness();
            }
        }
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
                    let (f, k) = radial(b, x, y);
                    self.force[i] = f;
                    self.tangent[i] = k;
                }
            }
        }
        if self.extras.is_empty() {
            return;
        }
        let n = self.backbones.len();
        self.lateral.copy_from_slice(&self.force[..n]);
        for i in n..self.force.len() {
            self.force[i] = [0.0; 2];
            self.tangent[i] = [0.0; 3];
        }
        for e in &mut self.extras {
            let (x, y) = xy(e.entry);
            let (mut f, mut k) = match self.unloading {
                Unloading::Masing => {
                    // Uncoupled only (validated): each plane on its own.
                    let (fx, kx, tx) = e.masing[0].trial(&e.backbone, x);
                    let (fy, ky, ty) = e.masing[1].trial(&e.backbone, y);
                    e.trial = [tx, ty];
                    ([fx, fy], [kx, 0.0, ky])
                }
                Unloading::Elastic => match self.coupling {
                    Coupling::Uncoupled => {
                        let ((fx, kx), (fy, ky)) = (e.backbone.eval(x), e.backbone.eval(y));
                        ([fx, fy], [kx, 0.0, ky])
                    }
                    Coupling::Radial => radial(&e.backbone, x, y),
                },
            };
            if let Some(node) = e.per_lateral_force {
                let [px, py] = self.lateral[node];
                let s = match self.coupling {
                    Coupling::Uncoupled => [px.abs(), py.abs()],
                    Coupling::Radial => [px.hypot(py); 2],
                };
                f = [s[0] * f[0], s[1] * f[1]];
                k = [s[0] * k[0], s[0] * k[1], s[1] * k[2]];
            }
            let (fo, ko) = (&mut self.force[e.entry], &mut self.tangent[e.entry]);
            fo[0] += f[0];
            fo[1] += f[1];
            ko[0] += k[0];
            ko[1] += k[1];
            ko[2] += k[2];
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
            for e in &mut self.extras {
                e.masing[0].commit(&e.trial[0]);
                e.masing[1].commit(&e.trial[1]);
            }
        }
    }
}

/// What [`Springs::new`] makes an [`Extra`] from.
struct ExtraSpec {
    node: usize,
    backbone: Backbone,
    /// On the node's rotations (else on its displacements).
    rotational: bool,
    per_lateral_force: bool,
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
        let mut extras = Vec::new();
        let mut base = Vec::new();
        for i in 0..nodes {
            // A node on a layer boundary takes the lower layer's law (Model::node_soil).
            let (layer, site) = model.node_soil(i).ok_or_else(|| {
                crate::error::Error::invalid("soil.layers", "no soil layers to place springs in")
            })?;
            backbones.push(Backbone::at_node(&layer.py, &site));
            if let Some(p) = PisaNode::at_node(&layer.py, &site) {
                extras.push(ExtraSpec {
                    node: i,
                    backbone: p.moment,
                    rotational: true,
                    per_lateral_force: p.moment_per_lateral_force,
                });
                if let Some((shear, moment)) = p.base {
                    base.push(ExtraSpec {
                        node: i,
                        backbone: shear,
                        rotational: false,
                        per_lateral_force: false,
                    });
                    base.push(ExtraSpec {
                        node: i,
                        backbone: moment,
                        rotational: true,
                        per_lateral_force: false,
                    });
                }
            }
        }
        extras.extend(base);
        let springs = Springs::new(
            &dofs,
            backbones,
            extras,
            model.soil.coupling,
            model.soil.unloading,
        );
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
        let t: Vec<[f64; 3]> = (0..self.springs.len())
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
