//! Soil springs: p-y backbones, their hysteresis and the nodal springs built from them.
//!
//! A p-y law gives the soil resistance p (N per metre of pile) for a lateral displacement y
//! (m) at a depth z. [`Backbone::at_node`] evaluates a layer's law at a node's depth and
//! multiplies it by the node's tributary length (half an element at the two end nodes), which
//! gives the nodal spring force. Every backbone is odd in y and returns its analytic tangent
//! with the value ([`Backbone::eval`]); the tangent is what makes Newton's method converge
//! quadratically.
//!
//! [`Masing`] adds unloading and reloading by the Masing rules with loop memory: after a
//! reversal at (y_r, p_r) the branch is p = p_r + 2·f((y − y_r)/2); a branch that passes the
//! reversal point it started from closes its loop and the earlier branch continues, and a
//! branch that reaches the backbone continues on the backbone.
//!
//! The PISA laws ([`pisa`]) add a rotational spring at each node (the distributed moment,
//! [`PisaNode`]) and, at the toe, the base shear (added to the toe's translational
//! spring) and the base moment (added to its rotational spring).

pub mod pisa;

use crate::model::{ClayCurve, Loading, PisaNormalisation, Profile, PyLaw};
use pisa::{Base, Conic, Distributed, ScaledConic};

/// Where a node's springs are evaluated: its depth, the pile and the layer around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    /// Depth below the mudline z (m).
    pub z: f64,
    /// Pile diameter D (m).
    pub diameter: f64,
    /// The node's tributary length (m).
    pub length: f64,
    /// Depth of the layer's top (m).
    pub top: f64,
    /// Depth of the layer's bottom (m).
    pub bottom: f64,
    /// Embedded pile length L (m).
    pub pile_length: f64,
    /// True at the toe node, which carries the base springs.
    pub toe: bool,
}

impl Site {
    /// A node at depth `z` of tributary length `length` in a layer covering a pile of
    /// length `pile_length` from the mudline (the toe when `z` reaches the pile length).
    pub fn in_one_layer(z: f64, diameter: f64, length: f64, pile_length: f64) -> Site {
        Site {
            z,
            diameter,
            length,
            top: 0.0,
            bottom: pile_length,
            pile_length,
            toe: z >= pile_length,
        }
    }

    fn profile(&self, p: &Profile) -> f64 {
        p.at(self.z, self.top, self.bottom)
    }
}

/// A p-y backbone at one node, already scaled by the node's tributary length, so that
/// [`Backbone::eval`] returns the nodal force (N) and stiffness (N/m).
#[derive(Debug, Clone, PartialEq)]
pub enum Backbone {
    /// p = pmax·tanh(k0·y / pmax) (API sand).
    Tanh {
        /// Ultimate nodal force A·pu·length (N).
        pmax: f64,
        /// Initial nodal stiffness k·z·length (N/m).
        k0: f64,
        /// k0 / pmax (1/m), zero when pmax is zero (the mudline node).
        rate: f64,
    },
    /// Matlock's (1970) cube-root soft clay with an initial linear segment (see
    /// [`matlock_initial_fraction`]); the standards' points form is a [`Backbone::Table`].
    Matlock {
        /// Ultimate nodal force pu·length (N).
        pu: f64,
        /// Displacement at half the ultimate resistance y50 = 2.5·ε50·D (m).
        y50: f64,
        /// Cyclic curves, with the residual fraction `z / zr` (capped at 1) beyond 15·y50.
        cyclic: Option<f64>,
    },
    /// Piecewise linear through (0, 0) and the points, constant beyond the last.
    Table {
        /// Displacements (m), starting at 0, strictly increasing.
        y: Vec<f64>,
        /// Nodal forces (N), non-decreasing.
        p: Vec<f64>,
    },
    /// p = k·y.
    Linear {
        /// Nodal stiffness (N/m).
        k: f64,
    },
    /// A PISA conic in physical units.
    Conic(ScaledConic),
}

/// The springs a PISA law adds at a node beyond its translational one.
///
/// The node's moment is M = s·m(ψ) + M_b(ψ): s = 1, or for the sand normalisation the
/// magnitude of the node's distributed lateral force (per bending plane when the springs are
/// uncoupled, of the force vector when radial; see [`pisa`]). The toe's translational
/// force gains H_b(v).
#[derive(Debug, Clone, PartialEq)]
pub struct PisaNode {
    /// The distributed moment at the node (N·m against rad), per newton of lateral force
    /// when `moment_per_lateral_force`.
    pub moment: Backbone,
    /// True when `moment` multiplies the node's lateral force magnitude.
    pub moment_per_lateral_force: bool,
    /// At the toe: the base shear (N against m) and the base moment (N·m against rad).
    pub base: Option<(Backbone, Backbone)>,
}

impl PisaNode {
    /// The extra springs of law `py` at `site`, `None` for laws without them.
    pub fn at_node(py: &PyLaw, site: &Site) -> Option<PisaNode> {
        let (dist, base, scales) = pisa_components(py, site)?;
        let d = site.diameter;
        // Rotation scale ψ/ψ̄, displacement scale v/v̄, and the reaction scales: sand
        // m = |p| D m̄ (|p| the nodal force: the tributary length is in it), H = σ'v D² H̄,
        // M = σ'v D³ M̄; clay m = su D² m̄ · length, H = su D² H̄, M = su D³ M̄.
        let (q, g0, m_scale, per) = match scales {
            Scales::Sand { sigma, g0 } => (sigma, g0, d, true),
            Scales::Clay { su, g0 } => (su, g0, su * d * d * site.length, false),
        };
        let conic = |curve: Conic, x_scale: f64, y_scale: f64| {
            Backbone::Conic(ScaledConic {
                curve,
                x_scale: if g0 > 0.0 { x_scale / g0 } else { 0.0 },
                y_scale,
            })
        };
        Some(PisaNode {
            moment: conic(dist.moment, q, m_scale),
            moment_per_lateral_force: per,
            base: base.map(|b| {
                (
                    conic(b.shear, q * d, q * d * d),
                    conic(b.moment, q, q * d.powi(3)),
                )
            }),
        })
    }
}

/// Soil quantities normalising the PISA reactions at a site.
enum Scales {
    Sand { sigma: f64, g0: f64 },
    Clay { su: f64, g0: f64 },
}

/// The normalised PISA components of `py` at `site` (base ones at the toe only) and the
/// normalising quantities; `None` for a law that is not PISA.
fn pisa_components(py: &PyLaw, site: &Site) -> Option<(Distributed, Option<Base>, Scales)> {
    let (z_d, z_l) = (site.z / site.diameter, site.z / site.pile_length);
    let l_d = site.pile_length / site.diameter;
    let toe = site.toe;
    Some(match py {
        PyLaw::PisaSand(s) => (
            pisa::dunkirk_sand(s.relative_density, z_d, z_l),
            toe.then(|| pisa::dunkirk_sand_base(s.relative_density, l_d)),
            Scales::Sand {
                sigma: s.effective_unit_weight * site.z,
                g0: site.profile(&s.g0),
            },
        ),
        PyLaw::PisaClay(c) => (
            pisa::cowden_clay(z_d),
            toe.then(|| pisa::cowden_clay_base(l_d)),
            Scales::Clay {
                su: site.profile(&c.undrained_shear_strength),
                g0: site.profile(&c.g0),
            },
        ),
        PyLaw::Pisa(p) => {
            let conic = |c: &crate::model::ConicProfile| Conic {
                x_u: site.profile(&c.x_u),
                k: site.profile(&c.k),
                n: site.profile(&c.n),
                y_u: site.profile(&c.y_u),
            };
            let g0 = site.profile(&p.g0);
            let scales = match p.normalisation {
                PisaNormalisation::Sand => Scales::Sand {
                    sigma: p.effective_unit_weight.unwrap_or(0.0) * site.z,
                    g0,
                },
                PisaNormalisation::Clay => Scales::Clay {
                    su: p
                        .undrained_shear_strength
                        .as_ref()
                        .map_or(0.0, |s| site.profile(s)),
                    g0,
                },
            };
            (
                Distributed {
                    lateral: conic(&p.lateral),
                    moment: conic(&p.moment),
                },
                toe.then(|| Base {
                    shear: conic(&p.base_shear),
                    moment: conic(&p.base_moment),
                }),
                scales,
            )
        }
        _ => return None,
    })
}

/// The translational PISA spring at `site`: p(v) times the tributary length
/// (v̄ = v G0/(q D), p = q D p̄ with q = σ'v or su).
fn pisa_lateral(dist: &Distributed, scales: &Scales, site: &Site) -> Backbone {
    let d = site.diameter;
    let (q, g0) = match *scales {
        Scales::Sand { sigma, g0 } => (sigma, g0),
        Scales::Clay { su, g0 } => (su, g0),
    };
    Backbone::Conic(ScaledConic {
        curve: dist.lateral,
        x_scale: if g0 > 0.0 { q * d / g0 } else { 0.0 },
        y_scale: q * d * site.length,
    })
}

/// Below `matlock_initial_fraction() · y50` the Matlock curve, whose cube-root law has an
/// infinite initial slope, is replaced by its secant: a Newton solver needs a finite tangent.
pub const fn matlock_initial_fraction() -> f64 {
    1e-3
}

/// The points (y/y50, p/pu) that API RP 2GEO and DNV-RP-C212 give for soft clay, static
/// and cyclic alike, up to 3 y50; static loading adds (8, 1.0), cyclic loading above the
/// transition depth (15, 0.72 z/XR).
pub const API_CLAY_POINTS: [[f64; 2]; 4] = [[0.1, 0.23], [0.3, 0.33], [1.0, 0.5], [3.0, 0.72]];

/// The transition depth XR (m) of the cyclic clay curve, 6D/(γ'D/c + J), and not less than
/// 2.5 D (DNV-RP-C212); infinite when γ' and J are both zero.
pub fn api_clay_transition_depth(c: f64, gamma: f64, j: f64, d: f64) -> f64 {
    let denominator = gamma * d / c + j;
    if denominator > 0.0 {
        (6.0 * d / denominator).max(2.5 * d)
    } else {
        f64::INFINITY
    }
}

/// API sand coefficients C1, C2, C3 from the closed forms (API RP 2GEO, after Reese et al.
/// 1974), friction angle in degrees. φ' = 35° gives 2.97, 3.42, 53.8.
pub fn api_sand_coefficients(friction_angle_deg: f64) -> (f64, f64, f64) {
    let phi = friction_angle_deg.to_radians();
    let alpha = phi / 2.0;
    let beta = std::f64::consts::FRAC_PI_4 + phi / 2.0;
    let k0 = 0.4;
    let ka = (1.0 - phi.sin()) / (1.0 + phi.sin());
    let tb = beta.tan();
    let tbp = (beta - phi).tan();
    let c1 = k0 * phi.tan() * beta.sin() / (tbp * alpha.cos())
        + tb * tb * alpha.tan() / tbp
        + k0 * tb * (phi.tan() * beta.sin() - alpha.tan());
    let c2 = tb / tbp - ka;
    let c3 = ka * (tb.powi(8) - 1.0) + k0 * phi.tan() * tb.powi(4);
    (c1, c2, c3)
}

impl Backbone {
    /// The translational spring of law `py` at `site`: the p-y law at the node's depth
    /// times its tributary length (and, for the PISA laws at the toe, plus the base shear).
    pub fn at_node(py: &PyLaw, site: &Site) -> Backbone {
        let (z, d, length) = (site.z, site.diameter, site.length);
        if let Some((dist, _, scales)) = pisa_components(py, site) {
            return pisa_lateral(&dist, &scales, site);
        }
        match py {
            PyLaw::ApiSand {
                friction_angle,
                effective_unit_weight: g,
                subgrade_modulus,
                loading,
            } => {
                let (c1, c2, c3) = api_sand_coefficients(*friction_angle);
                let pu = ((c1 * z + c2 * d) * g * z).min(c3 * d * g * z);
                let a = match loading {
                    Loading::Cyclic => 0.9,
                    Loading::Static => (3.0 - 0.8 * z / d).max(0.9),
                };
                let (pmax, k0) = (a * pu * length, subgrade_modulus * z * length);
                Backbone::Tanh {
                    pmax,
                    k0,
                    rate: if pmax > 0.0 { k0 / pmax } else { 0.0 },
                }
            }
            PyLaw::MatlockClay {
                undrained_shear_strength: c,
                effective_unit_weight: g,
                epsilon50,
                j,
                loading,
                curve: ClayCurve::Points,
            } => {
                let pu = ((3.0 + g * z / c + j * z / d) * c * d).min(9.0 * c * d) * length;
                let y50 = 2.5 * epsilon50 * d;
                let xr = api_clay_transition_depth(*c, *g, *j, d);
                let mut points = API_CLAY_POINTS.to_vec();
                match loading {
                    Loading::Static => points.push([8.0, 1.0]),
                    // Below XR the curve holds 0.72 pu beyond 3 y50 (the table's last point).
                    Loading::Cyclic if z >= xr => {}
                    Loading::Cyclic => points.push([15.0, 0.72 * z / xr]),
                }
                Backbone::Table {
                    y: std::iter::once(0.0)
                        .chain(points.iter().map(|[f, _]| f * y50))
                        .collect(),
                    p: std::iter::once(0.0)
                        .chain(points.iter().map(|[_, q]| q * pu))
                        .collect(),
                }
            }
            PyLaw::MatlockClay {
                undrained_shear_strength: c,
                effective_unit_weight: g,
                epsilon50,
                j,
                loading,
                curve: ClayCurve::CubeRoot,
            } => {
                let pu = ((3.0 + g * z / c + j * z / d) * c * d).min(9.0 * c * d);
                // Depth at which the two expressions for pu meet.
                let zr = 6.0 * c * d / (g * d + j * c);
                let cyclic = match loading {
                    Loading::Cyclic => Some(if zr.is_finite() {
                        (z / zr).min(1.0)
                    } else {
                        0.0
                    }),
                    Loading::Static => None,
                };
                Backbone::Matlock {
                    pu: pu * length,
                    y50: 2.5 * epsilon50 * d,
                    cyclic,
                }
            }
            PyLaw::Table { depths, y, p } => {
                // Interpolate the rows to this depth (held beyond the first and last depth).
                let k = depths.partition_point(|&dz| dz <= z);
                let row: Vec<f64> = if k == 0 {
                    p[0].clone()
                } else if k == depths.len() {
                    p[k - 1].clone()
                } else {
                    let w = (z - depths[k - 1]) / (depths[k] - depths[k - 1]);
                    p[k - 1]
                        .iter()
                        .zip(&p[k])
                        .map(|(a, b)| a + w * (b - a))
                        .collect()
                };
                let (mut ys, mut ps) = (
                    Vec::with_capacity(y.len() + 1),
                    Vec::with_capacity(y.len() + 1),
                );
                if y[0] > 0.0 {
                    ys.push(0.0);
                    ps.push(0.0);
                }
                ys.extend_from_slice(y);
                ps.extend(row.iter().map(|v| v * length));
                Backbone::Table { y: ys, p: ps }
            }
            PyLaw::Linear { modulus } => Backbone::Linear {
                k: modulus * length,
            },
            // Handled above.
            PyLaw::PisaSand(_) | PyLaw::PisaClay(_) | PyLaw::Pisa(_) => Backbone::Linear { k: 0.0 },
        }
    }

    /// Nodal force p(y) (N) and tangent dp/dy (N/m). Odd in y; the tangent is even.
    #[inline]
    pub fn eval(&self, y: f64) -> (f64, f64) {
        let a = y.abs();
        let s = if y < 0.0 { -1.0 } else { 1.0 };
        match *self {
            Backbone::Tanh { pmax, k0, rate } => {
                let t = tanh_abs(rate * a);
                (s * pmax * t, k0 * (1.0 - t * t))
            }
            Backbone::Linear { k } => (k * y, k),
            Backbone::Matlock { pu, y50, cyclic } => {
                let (p, k) = matlock(a, pu, y50, cyclic);
                (s * p, k)
            }
            Backbone::Table { ref y, ref p } => {
                let n = y.len();
                if a >= y[n - 1] {
                    return (s * p[n - 1], 0.0);
                }
                // First point beyond a; the segment is [j-1, j].
                let j = y.partition_point(|&v| v <= a).max(1);
                let k = (p[j] - p[j - 1]) / (y[j] - y[j - 1]);
                (s * (p[j - 1] + k * (a - y[j - 1])), k)
            }
            Backbone::Conic(ref c) => {
                let (p, k) = c.eval(a);
                (s * p, k)
            }
        }
    }

    /// Initial tangent dp/dy at y = 0 (N/m).
    pub fn initial_stiffness(&self) -> f64 {
        self.eval(0.0).1
    }

    /// True when the tangent never changes (a linear spring): the solver then factors its
    /// matrix once.
    pub fn is_linear(&self) -> bool {
        matches!(self, Backbone::Linear { .. })
    }
}

/// tanh(x) for x ≥ 0 as (1 − e^{−2x}) / (1 + e^{−2x}): one `exp` instead of libm's `tanh`
/// (which spends its time in `expm1`), the hottest function of a run. The cancellation for
/// small x costs relative accuracy there, but the absolute error of p = pmax·tanh stays at
/// pmax·1e-16, far below any residual tolerance.
#[inline]
fn tanh_abs(x: f64) -> f64 {
    let e = (-2.0 * x).exp();
    (1.0 - e) / (1.0 + e)
}

/// Matlock's curve for y ≥ 0: (p, dp/dy).
fn matlock(y: f64, pu: f64, y50: f64, cyclic: Option<f64>) -> (f64, f64) {
    if pu <= 0.0 || y50 <= 0.0 {
        return (0.0, 0.0);
    }
    let y_lin = matlock_initial_fraction() * y50;
    let cube = |y: f64| 0.5 * pu * (y / y50).cbrt();
    if y < y_lin {
        let k = cube(y_lin) / y_lin;
        return (k * y, k);
    }
    let rising = |y: f64| (cube(y), cube(y) / (3.0 * y));
    match cyclic {
        None => {
            if y <= 8.0 * y50 {
                rising(y)
            } else {
                (pu, 0.0)
            }
        }
        Some(zr_fraction) => {
            // 0.72 pu in Matlock's paper is 0.5·3^(1/3) = 0.7211 rounded; the unrounded value
            // keeps the curve continuous at 3·y50.
            let p3 = cube(3.0 * y50);
            if y <= 3.0 * y50 {
                rising(y)
            } else if zr_fraction >= 1.0 {
                (p3, 0.0)
            } else if y <= 15.0 * y50 {
                let p15 = p3 * zr_fraction;
                let k = (p15 - p3) / (12.0 * y50);
                (p3 + k * (y - 3.0 * y50), k)
            } else {
                (p3 * zr_fraction, 0.0)
            }
        }
    }
}

/// Committed Masing state of one spring: the reversal points still open (oldest first),
/// the last displacement and force and the direction of motion (+1, −1; 0 at rest).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Masing {
    stack: Vec<[f64; 2]>,
    y: f64,
    p: f64,
    dir: f64,
}

/// The outcome of a trial evaluation, to be committed if the step converges.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MasingTrial {
    len: usize,
    push: Option<[f64; 2]>,
    y: f64,
    p: f64,
    dir: f64,
}

impl Masing {
    /// Force and tangent at displacement `y` reached from the committed state, and the
    /// state to commit.
    pub fn trial(&self, backbone: &Backbone, y: f64) -> (f64, f64, MasingTrial) {
        let mut dir = self.dir;
        let mut push = None;
        let dy = y - self.y;
        if dy != 0.0 {
            let s = dy.signum();
            if self.dir != 0.0 && s != self.dir {
                push = Some([self.y, self.p]);
            }
            dir = s;
        }
        let stored = self.stack.len();
        let elem = |i: usize| -> [f64; 2] {
            if i < stored {
                self.stack[i]
            } else {
                push.unwrap_or([0.0, 0.0])
            }
        };
        let mut len = stored + usize::from(push.is_some());
        // Close every loop whose starting reversal point has been passed.
        while len > 0 {
            let closure = if len >= 2 {
                elem(len - 2)[0]
            } else {
                -elem(0)[0]
            };
            if (y - closure) * dir > 0.0 {
                len = len.saturating_sub(2);
            } else {
                break;
            }
        }
        let (p, k) = if len == 0 {
            backbone.eval(y)
        } else {
            let [yr, pr] = elem(len - 1);
            let (f, k) = backbone.eval(0.5 * (y - yr));
            (pr + 2.0 * f, k)
        };
        let push = if len > stored { push } else { None };
        (
            p,
            k,
            MasingTrial {
                len: len.min(stored),
                push,
                y,
                p,
                dir,
            },
        )
    }

    /// Makes a trial state the committed one.
    pub fn commit(&mut self, t: &MasingTrial) {
        self.stack.truncate(t.len);
        if let Some(r) = t.push {
            self.stack.push(r);
        }
        self.y = t.y;
        self.p = t.p;
        self.dir = t.dir;
    }

    /// Number of open reversal points (for tests and diagnostics).
    pub fn depth(&self) -> usize {
        self.stack.len()
    }
}

/// Tributary length of node `i` of `nodes` equally spaced at `l` (m): half an element at the
/// two end nodes, a whole element elsewhere.
pub fn tributary_length(i: usize, nodes: usize, l: f64) -> f64 {
    if i == 0 || i + 1 == nodes {
        0.5 * l
    } else {
        l
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sand(loading: Loading) -> PyLaw {
        PyLaw::ApiSand {
            friction_angle: 35.0,
            effective_unit_weight: 10_000.0,
            subgrade_modulus: 25e6,
            loading,
        }
    }

    fn clay_with(loading: Loading, curve: ClayCurve) -> PyLaw {
        PyLaw::MatlockClay {
            undrained_shear_strength: 40e3,
            effective_unit_weight: 8e3,
            epsilon50: 0.01,
            j: 0.5,
            loading,
            curve,
        }
    }

    /// Matlock's cube-root form.
    fn clay(loading: Loading) -> PyLaw {
        clay_with(loading, ClayCurve::CubeRoot)
    }

    /// The standards' points form.
    fn api_clay(loading: Loading) -> PyLaw {
        clay_with(loading, ClayCurve::Points)
    }

    #[test]
    fn api_clay_passes_through_the_standard_points() {
        // Deep (z ≥ XR, pu = 9 c D), D = 2 m, tributary length 1.5 m: p/pu at y/y50 as
        // tabulated by API RP 2GEO / DNV-RP-C212, linear in between, 1.0 beyond 8 y50.
        let (c, d, len) = (40e3, 2.0, 1.5);
        let b = Backbone::at_node(
            &api_clay(Loading::Static),
            &Site::in_one_layer(40.0, d, len, 30.0),
        );
        let (pu, y50) = (9.0 * c * d * len, 2.5 * 0.01 * d);
        for [f, q] in [
            [0.1, 0.23],
            [0.3, 0.33],
            [1.0, 0.5],
            [3.0, 0.72],
            [8.0, 1.0],
            [20.0, 1.0],
        ] {
            assert!((b.eval(f * y50).0 - q * pu).abs() < 1e-9 * pu, "{f}");
            assert!((b.eval(-f * y50).0 + q * pu).abs() < 1e-9 * pu, "{f}");
        }
        // Midway between 1 and 3 y50: (0.5 + 0.72)/2; initial stiffness 2.3 pu / y50.
        assert!((b.eval(2.0 * y50).0 - 0.61 * pu).abs() < 1e-9 * pu);
        assert!((b.initial_stiffness() - 2.3 * pu / y50).abs() < 1e-9 * pu / y50);
        // Cyclic below XR: 0.72 held beyond 3 y50.
        let b = Backbone::at_node(
            &api_clay(Loading::Cyclic),
            &Site::in_one_layer(40.0, d, len, 30.0),
        );
        assert_eq!(b.eval(10.0 * y50).0, b.eval(3.0 * y50).0);
        assert!((b.eval(30.0 * y50).0 - 0.72 * pu).abs() < 1e-9 * pu);
    }

    #[test]
    fn api_clay_cyclic_above_the_transition_depth_softens_to_its_residual() {
        // D = 9.5 m, c = 40 kPa, γ' = 8 kN/m³, J = 0.5: XR = 6D/(γ'D/c + J) = 23.75 m, equal
        // to the 2.5 D floor; z = XR/2: pu = (3 + γ'z/c + Jz/D) c D, 0.72 pu at 3 y50
        // falling linearly to 0.72 pu z/XR = 0.36 pu at 15 y50, held beyond.
        let (c, g, j, d) = (40e3, 8e3, 0.5, 9.5);
        let xr = api_clay_transition_depth(c, g, j, d);
        assert!((xr - 23.75).abs() < 1e-12, "{xr}");
        let z = 0.5 * xr;
        let pu = (3.0 + g * z / c + j * z / d) * c * d;
        let y50 = 2.5 * 0.01 * d;
        let b = Backbone::at_node(
            &api_clay(Loading::Cyclic),
            &Site::in_one_layer(z, d, 1.0, 30.0),
        );
        assert!((b.eval(3.0 * y50).0 - 0.72 * pu).abs() < 1e-9 * pu);
        assert!((b.eval(9.0 * y50).0 - 0.54 * pu).abs() < 1e-9 * pu);
        assert!((b.eval(15.0 * y50).0 - 0.36 * pu).abs() < 1e-9 * pu);
        assert!((b.eval(40.0 * y50).0 - 0.36 * pu).abs() < 1e-9 * pu);
        // The floor: a stiff clay whose formula gives XR < 2.5 D takes XR = 2.5 D.
        assert_eq!(api_clay_transition_depth(40e3, 20e3, 0.5, 9.5), 2.5 * 9.5);
    }

    fn table() -> PyLaw {
        PyLaw::Table {
            depths: vec![2.0, 20.0],
            y: vec![0.005, 0.02, 0.1],
            p: vec![vec![1e5, 2e5, 2.5e5], vec![1e6, 3e6, 4e6]],
        }
    }

    #[test]
    fn api_coefficients_match_the_published_values() {
        // API RP 2GEO figure values for φ' = 35°: 2.97, 3.42, 53.8 (3 significant digits).
        let (c1, c2, c3) = api_sand_coefficients(35.0);
        assert!(
            (c1 - 2.97).abs() < 0.005 && (c2 - 3.42).abs() < 0.005,
            "{c1} {c2}"
        );
        assert!((c3 - 53.8).abs() < 0.05, "{c3}");
    }

    #[test]
    fn fast_tanh_matches_libm() {
        // Against std's tanh: absolute error at rounding level over the whole range.
        for i in 0..20_000 {
            let x = i as f64 * 1e-3;
            assert!((tanh_abs(x) - x.tanh()).abs() < 4e-16, "{x}");
        }
    }

    #[test]
    fn api_sand_hand_values() {
        // z = 2 m, D = 9.5 m, γ' = 10 kN/m³, cyclic: pu = min((2.97·2 + 3.42·9.5)·1e4·2,
        // 53.8·9.5·1e4·2) = 768 kN/m (shallow wedge governs), A = 0.9; k·z = 50 MN/m².
        let b = Backbone::at_node(
            &sand(Loading::Cyclic),
            &Site::in_one_layer(2.0, 9.5, 1.0, 30.0),
        );
        let (c1, c2, _) = api_sand_coefficients(35.0);
        let pu = (c1 * 2.0 + c2 * 9.5) * 1e4 * 2.0;
        let (p, k) = b.eval(0.01);
        let expect = 0.9 * pu * (25e6 * 2.0 * 0.01 / (0.9 * pu)).tanh();
        assert!((p - expect).abs() < 1e-9 * expect, "{p} {expect}");
        assert!((b.initial_stiffness() - 50e6).abs() < 1e-6);
        assert!(k < 50e6);
        // Static: A = 3 − 0.8·2/9.5.
        let s = Backbone::at_node(
            &sand(Loading::Static),
            &Site::in_one_layer(2.0, 9.5, 1.0, 30.0),
        );
        let Backbone::Tanh { pmax, .. } = s else {
            panic!("tanh")
        };
        assert!((pmax - (3.0 - 0.8 * 2.0 / 9.5) * pu).abs() < 1e-6 * pmax);
    }

    #[test]
    fn matlock_hand_values() {
        // Static, deep (pu = 9 c D): p(y50) = 0.5 pu, p(8 y50) = pu.
        let d = 2.0;
        let b = Backbone::at_node(
            &clay(Loading::Static),
            &Site::in_one_layer(40.0, d, 1.0, 30.0),
        );
        let Backbone::Matlock { pu, y50, .. } = b else {
            panic!("matlock")
        };
        assert!((pu - 9.0 * 40e3 * d).abs() < 1e-6);
        assert!((b.eval(y50).0 - 0.5 * pu).abs() < 1e-9 * pu);
        assert!((b.eval(8.0 * y50).0 - pu).abs() < 1e-9 * pu);
        assert_eq!(b.eval(9.0 * y50), (pu, 0.0));
        // Cyclic, shallow: softens from 0.72 pu at 3 y50 to 0.72 pu z/zr at 15 y50.
        let (c, g, j) = (40e3, 8e3, 0.5);
        let zr = 6.0 * c * d / (g * d + j * c);
        let z = 0.5 * zr;
        let b = Backbone::at_node(&clay(Loading::Cyclic), &Site::in_one_layer(z, d, 1.0, 30.0));
        let Backbone::Matlock { pu, y50, .. } = b else {
            panic!("matlock")
        };
        let p3 = 0.5 * 3f64.cbrt() * pu;
        assert!((b.eval(3.0 * y50).0 - p3).abs() < 1e-9 * pu);
        assert!((b.eval(15.0 * y50).0 - 0.5 * p3).abs() < 1e-9 * pu);
        assert!((b.eval(20.0 * y50).0 - 0.5 * p3).abs() < 1e-9 * pu);
    }

    #[test]
    fn table_interpolates_in_depth_and_y() {
        // Midway in depth (z = 11) the row is the mean of the two rows; y = 0.0125 is midway
        // between 0.005 and 0.02.
        let b = Backbone::at_node(&table(), &Site::in_one_layer(11.0, 9.5, 2.0, 30.0));
        let (p, k) = b.eval(-0.0125);
        let row = [0.55e6, 1.6e6];
        assert!((p + 2.0 * 0.5 * (row[0] + row[1])).abs() < 1e-6, "{p}");
        assert!((k - 2.0 * (row[1] - row[0]) / 0.015).abs() < 1e-3);
        assert_eq!(b.eval(1.0), (2.0 * 0.5 * (2.5e5 + 4e6), 0.0));
        // Through the origin before the first point.
        assert!((b.eval(0.0025).0 - 2.0 * 0.5 * 0.55e6).abs() < 1e-6);
    }

    fn laws() -> Vec<Backbone> {
        let mut v = Vec::new();
        for z in [0.5, 3.0, 12.0, 29.0] {
            for law in [
                sand(Loading::Cyclic),
                sand(Loading::Static),
                clay(Loading::Static),
                api_clay(Loading::Static),
                table(),
            ] {
                v.push(Backbone::at_node(
                    &law,
                    &Site::in_one_layer(z, 9.5, 1.0, 30.0),
                ));
            }
            // Cyclic Matlock below zr = 6cD/(γ'D + Jc) = 23.75 m here has no softening branch.
            if z > 23.75 {
                v.push(Backbone::at_node(
                    &clay(Loading::Cyclic),
                    &Site::in_one_layer(z, 9.5, 1.0, 30.0),
                ));
                v.push(Backbone::at_node(
                    &api_clay(Loading::Cyclic),
                    &Site::in_one_layer(z, 9.5, 1.0, 30.0),
                ));
            }
        }
        v.push(Backbone::Linear { k: 3e7 });
        // PISA: translational, rotational and base springs of both rule-based models.
        for z in [0.0, 3.0, 12.0, 30.0] {
            let site = Site::in_one_layer(z, 9.5, 1.0, 30.0);
            for law in [pisa_sand(), pisa_clay()] {
                v.push(Backbone::at_node(&law, &site));
                let p = PisaNode::at_node(&law, &site).expect("a PISA law");
                v.push(p.moment);
                if let Some((shear, moment)) = p.base {
                    v.push(shear);
                    v.push(moment);
                }
            }
        }
        v
    }

    fn pisa_sand() -> PyLaw {
        PyLaw::PisaSand(crate::model::PisaSand {
            relative_density: 0.75,
            g0: Profile::Linear([20e6, 120e6]),
            effective_unit_weight: 10e3,
        })
    }

    fn pisa_clay() -> PyLaw {
        PyLaw::PisaClay(crate::model::PisaClay {
            undrained_shear_strength: Profile::Constant(200e3),
            g0: Profile::Constant(80e6),
        })
    }

    #[test]
    fn pisa_springs_scale_the_normalised_curves() {
        // Clay, z = 3 m, D = 9.5 m, tributary 1 m, su = 200 kPa, G0 = 80 MPa: p = su D p̄(v̄)
        // with v̄ = v G0/(su D); m = su D² m̄(ψ̄), ψ̄ = ψ G0/su; at the toe H = su D² H̄.
        let (su, g0, d) = (200e3, 80e6, 9.5);
        let site = Site::in_one_layer(3.0, d, 1.0, 30.0);
        let b = Backbone::at_node(&pisa_clay(), &site);
        let c = pisa::cowden_clay(3.0 / d);
        let v = 0.004;
        let expect = su * d * c.lateral.eval(v * g0 / (su * d)).0;
        assert!((b.eval(v).0 - expect).abs() < 1e-9 * expect);
        assert!((b.initial_stiffness() - c.lateral.k * g0).abs() < 1e-9 * c.lateral.k * g0);
        let p = PisaNode::at_node(&pisa_clay(), &site).unwrap();
        assert!(!p.moment_per_lateral_force && p.base.is_none());
        let psi = 1e-4;
        let expect = su * d * d * c.moment.eval(psi * g0 / su).0;
        assert!((p.moment.eval(psi).0 - expect).abs() < 1e-9 * expect);
        let toe = Site::in_one_layer(30.0, d, 0.5, 30.0);
        let (shear, _) = PisaNode::at_node(&pisa_clay(), &toe).unwrap().base.unwrap();
        let bc = pisa::cowden_clay_base(30.0 / d);
        let expect = su * d * d * bc.shear.eval(v * g0 / (su * d)).0;
        assert!((shear.eval(v).0 - expect).abs() < 1e-9 * expect);
        // Sand at the mudline: σ'v = 0, no reaction; below, m per newton of lateral force.
        let top = Site::in_one_layer(0.0, d, 0.5, 30.0);
        assert_eq!(Backbone::at_node(&pisa_sand(), &top).eval(0.01), (0.0, 0.0));
        let p = PisaNode::at_node(&pisa_sand(), &site).unwrap();
        assert!(p.moment_per_lateral_force);
        let sigma = 10e3 * 3.0;
        let g0 = 20e6 + 100e6 * 3.0 / 30.0;
        let m = pisa::dunkirk_sand(0.75, 3.0 / d, 0.1).moment;
        let expect = d * m.eval(psi * g0 / sigma).0;
        assert!((p.moment.eval(psi).0 - expect).abs() < 1e-12 * expect);
    }

    /// Points within `h` of a kink (Matlock's corners, table points) are skipped by the
    /// finite-difference check, where the one-sided slopes legitimately differ.
    fn near_kink(b: &Backbone, y: f64, h: f64) -> bool {
        let a = y.abs();
        match b {
            Backbone::Matlock { y50, .. } => [matlock_initial_fraction(), 3.0, 8.0, 15.0]
                .iter()
                .any(|f| (a - f * y50).abs() <= 2.0 * h),
            Backbone::Table { y, .. } => y.iter().any(|v| (a - v).abs() <= 2.0 * h),
            // The ultimate point, and the corner of a bilinear (n = 0) conic.
            Backbone::Conic(c) => {
                let corner = c.curve.y_u / c.curve.k * c.x_scale;
                [c.curve.x_u * c.x_scale, corner]
                    .iter()
                    .any(|v| (a - v).abs() <= 2.0 * h)
            }
            _ => false,
        }
    }

    proptest! {
        #[test]
        fn softening_api_clay_is_odd_with_exact_tangents(z in 0.5f64..23.0, y in -3.0f64..3.0) {
            // Cyclic API clay above XR = 23.75 m: rising to 3 y50, falling to 15 y50, flat.
            let b = Backbone::at_node(&api_clay(Loading::Cyclic), &Site::in_one_layer(z, 9.5, 1.0, 30.0));
            let (p, k) = b.eval(y);
            prop_assert_eq!((p, k), (-b.eval(-y).0, b.eval(-y).1));
            let y50 = 2.5 * 0.01 * 9.5;
            let a = y.abs();
            let rising = a < 3.0 * y50;
            prop_assert!((rising && k > 0.0) || (!rising && k <= 0.0), "y={} k={}", y, k);
            let h = 1e-7;
            prop_assume!(!near_kink(&b, y, h) && a > 2.0 * h);
            let fd = (b.eval(y + h).0 - b.eval(y - h).0) / (2.0 * h);
            prop_assert!((fd - k).abs() <= 1e-5 * b.initial_stiffness(), "fd={} k={}", fd, k);
        }

        #[test]
        fn backbones_are_odd(idx in 0usize..64, y in -2.0f64..2.0) {
            let all = laws();
            let b = &all[idx % all.len()];
            let (p, k) = b.eval(y);
            let (pm, km) = b.eval(-y);
            prop_assert_eq!(p, -pm);
            prop_assert_eq!(k, km);
        }

        #[test]
        fn backbones_are_monotone(idx in 0usize..64, y in -2.0f64..2.0, dy in 1e-6f64..0.5) {
            let all = laws();
            let b = &all[idx % all.len()];
            prop_assert!(b.eval(y + dy).0 >= b.eval(y).0);
            prop_assert!(b.eval(y).1 >= 0.0);
        }

        #[test]
        fn tangent_matches_central_difference(idx in 0usize..64, y in -0.5f64..0.5) {
            let all = laws();
            let b = &all[idx % all.len()];
            // Step relative to the displacement scale; central differences have O(h²)
            // truncation error, so 1e-5 relative to the initial stiffness is generous for
            // h = 1e-7 m on curves whose curvature scale is ≥ 1e-4 m.
            let h = 1e-7;
            prop_assume!(!near_kink(b, y, h) && y.abs() > 2.0 * h);
            let fd = (b.eval(y + h).0 - b.eval(y - h).0) / (2.0 * h);
            let k = b.eval(y).1;
            let scale = b.initial_stiffness().max(1.0);
            prop_assert!((fd - k).abs() <= 1e-5 * scale, "y={} fd={} k={}", y, fd, k);
        }

        #[test]
        fn masing_tangent_matches_finite_difference(y1 in 0.001f64..0.2, back in 0.1f64..1.9, y in -0.3f64..0.3) {
            // After loading to y1 and unloading to y2, the trial branch's tangent is the
            // derivative of the trial force.
            let b = Backbone::at_node(&sand(Loading::Cyclic), &Site::in_one_layer(5.0, 9.5, 1.0, 30.0));
            let mut m = Masing::default();
            let y2 = y1 * (1.0 - back);
            for target in [y1, y2] {
                let (_, _, t) = m.trial(&b, target);
                m.commit(&t);
            }
            let h = 1e-8;
            prop_assume!((y - y1).abs() > 2.0 * h && (y - y2).abs() > 2.0 * h && (y + y1).abs() > 2.0 * h);
            let fd = (m.trial(&b, y + h).0 - m.trial(&b, y - h).0) / (2.0 * h);
            let k = m.trial(&b, y).1;
            prop_assert!((fd - k).abs() <= 1e-5 * b.initial_stiffness(), "fd={} k={}", fd, k);
        }
    }

    #[test]
    fn masing_loop_closes_and_returns_to_the_backbone() {
        let b = Backbone::at_node(
            &sand(Loading::Cyclic),
            &Site::in_one_layer(5.0, 9.5, 1.0, 30.0),
        );
        let mut m = Masing::default();
        let go = |m: &mut Masing, y: f64| {
            let (p, k, t) = m.trial(&b, y);
            m.commit(&t);
            (p, k)
        };
        // Virgin loading follows the backbone.
        let (p1, _) = go(&mut m, 0.05);
        assert_eq!(p1, b.eval(0.05).0);
        // Unloading: p = p1 + 2 f((y − y1)/2), initial stiffness at the reversal.
        let (p, k) = go(&mut m, 0.04);
        assert!((p - (p1 + 2.0 * b.eval(-0.005).0)).abs() < 1e-9 * p1.abs());
        assert!((k - b.eval(-0.005).1).abs() < 1e-9 * k);
        assert_eq!(m.depth(), 1);
        // Inner loop: reverse at 0.0, reload to 0.03 (inside), then pass 0.04's branch...
        go(&mut m, 0.0);
        let (p_in, _) = go(&mut m, 0.03);
        assert_eq!(m.depth(), 2);
        assert!(p_in < b.eval(0.03).0);
        // ...and beyond the first reversal point 0.05 the backbone is regained exactly.
        let (p, k) = go(&mut m, 0.06);
        assert_eq!(m.depth(), 0);
        assert_eq!((p, k), b.eval(0.06));
        // Unloading all the way: the Masing branch meets the backbone at −0.06 and follows it.
        let (p, _) = go(&mut m, -0.06);
        assert!((p - b.eval(-0.06).0).abs() < 1e-9 * p.abs());
        let (p, k) = go(&mut m, -0.07);
        assert_eq!((p, k), b.eval(-0.07));
        assert_eq!(m.depth(), 0);
    }

    #[test]
    fn masing_inner_loop_closure_restores_the_outer_branch() {
        let b = Backbone::at_node(
            &sand(Loading::Cyclic),
            &Site::in_one_layer(5.0, 9.5, 1.0, 30.0),
        );
        let mut m = Masing::default();
        let go = |m: &mut Masing, y: f64| {
            let (p, _, t) = m.trial(&b, y);
            m.commit(&t);
            p
        };
        go(&mut m, 0.05);
        go(&mut m, -0.02); // outer unloading branch from 0.05
        let outer = |y: f64| b.eval(0.05).0 + 2.0 * b.eval(0.5 * (y - 0.05)).0;
        go(&mut m, 0.01); // inner reloading branch
        go(&mut m, -0.03); // passes −0.02: closes the inner loop, back on the outer branch
        let p = go(&mut m, -0.03);
        assert!(
            (p - outer(-0.03)).abs() < 1e-9 * outer(-0.03).abs(),
            "{p} {}",
            outer(-0.03)
        );
        assert_eq!(m.depth(), 1);
    }

    #[test]
    fn tributary_lengths_sum_to_the_pile_length() {
        let total: f64 = (0..31).map(|i| tributary_length(i, 31, 1.0)).sum();
        assert_eq!(total, 30.0);
    }
}
