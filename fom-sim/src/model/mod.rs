//! The model file: pile, soil, damping and solver settings as one TOML document, the first
//! stage of the pipeline (model → [`assembly`](crate::assembly) → solvers).
//!
//! The key names are fom-sim's user interface (see the README for every key, its default and
//! unit). Every table rejects unknown keys and every missing key takes the default of the
//! study's monopile ([`Model::default`]). The schema lives here; `validate.rs` holds the range
//! and consistency checks ([`Model::validate`], errors name the field as a dotted path, the
//! value and the requirement), and `toml.rs` the commented printer
//! ([`Model::to_commented_toml`], what `fom-sim model` shows) with the one table of key
//! comments it draws on.

mod toml;
mod validate;

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A complete model: the pile, the soil around it, damping and solver settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Model {
    /// The steel tube.
    pub pile: Pile,
    /// The p-y springs.
    pub soil: Soil,
    /// Rayleigh damping.
    pub damping: Damping,
    /// Time stepping and Newton settings.
    pub solver: Solver,
}

/// Beam theory of the pile elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeamTheory {
    /// Shear-deformable beam with rotary inertia (exact two-node element).
    Timoshenko,
    /// Classical Bernoulli-Euler beam: no shear deformation, no rotary inertia.
    EulerBernoulli,
}

/// Mass matrix type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MassKind {
    /// Consistent with the element's displacement field.
    Consistent,
    /// Translational mass only, half an element's mass at each of its nodes.
    Lumped,
}

/// The pile: a straight steel tube from the mudline (node 1, z = 0) down to the toe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Pile {
    /// Embedded length (m).
    pub length: f64,
    /// Outer diameter (m).
    pub outer_diameter: f64,
    /// Wall thickness (m).
    pub wall_thickness: f64,
    /// Number of equal beam elements (nodes = elements + 1).
    pub elements: usize,
    /// Young's modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio (-), for the shear modulus G = E / (2 (1 + ν)).
    pub poisson_ratio: f64,
    /// Density of the steel (kg/m³).
    pub density: f64,
    /// Beam theory.
    pub beam: BeamTheory,
    /// Shear area over cross-section area (-); 0.5 for a thin-walled tube.
    pub shear_coefficient: f64,
    /// Extra translational mass per metre (kg/m): soil plug, entrained water.
    pub added_mass_per_length: f64,
    /// Mass matrix type.
    pub mass: MassKind,
}

impl Default for Pile {
    fn default() -> Self {
        Pile {
            length: 30.0,
            outer_diameter: 9.5,
            wall_thickness: 0.08,
            elements: 30,
            youngs_modulus: 210e9,
            poisson_ratio: 0.3,
            density: 7850.0,
            beam: BeamTheory::Timoshenko,
            shear_coefficient: 0.5,
            added_mass_per_length: 0.0,
            mass: MassKind::Consistent,
        }
    }
}

impl Pile {
    /// Cross-section area (m²).
    pub fn area(&self) -> f64 {
        let d = self.outer_diameter;
        let di = d - 2.0 * self.wall_thickness;
        std::f64::consts::PI / 4.0 * (d * d - di * di)
    }

    /// Second moment of area about a diameter (m⁴).
    pub fn second_moment(&self) -> f64 {
        let d = self.outer_diameter;
        let di = d - 2.0 * self.wall_thickness;
        std::f64::consts::PI / 64.0 * (d.powi(4) - di.powi(4))
    }

    /// Bending stiffness EI (N·m²).
    pub fn bending_stiffness(&self) -> f64 {
        self.youngs_modulus * self.second_moment()
    }

    /// Shear stiffness κGA (N).
    pub fn shear_stiffness(&self) -> f64 {
        let g = self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio));
        self.shear_coefficient * g * self.area()
    }

    /// Element length (m).
    pub fn element_length(&self) -> f64 {
        self.length / self.elements as f64
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.elements + 1
    }
}

/// How the x and y springs of a node interact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coupling {
    /// Independent x and y springs, each with the p-y law (as in the study).
    Uncoupled,
    /// Resistance along the displacement vector, a function of its magnitude.
    Radial,
}

/// What happens when a spring unloads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Unloading {
    /// Nonlinear-elastic: load and unload along the backbone (as in the study).
    Elastic,
    /// Masing-rule hysteresis on the backbone, with loop memory and return to the backbone.
    Masing,
}

/// Monotonic (static) or cyclic p-y curves, in the API / Matlock sense.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Loading {
    /// Curves for cyclic loading.
    Cyclic,
    /// Curves for static (monotonic) loading.
    Static,
}

/// The shape of the Matlock clay curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClayCurve {
    /// Piecewise linear through the points of API RP 2GEO and DNV-RP-C212 (p/pu at y/y50):
    /// static (0.1, 0.23), (0.3, 0.33), (1, 0.5), (3, 0.72), (8, 1.0), then 1.0; cyclic the
    /// same points to (3, 0.72), then 0.72 below the transition depth XR and, above it, a
    /// straight line to (15, 0.72 z/XR) and that residual beyond; XR = 6D/(γ'D/c + J), not
    /// less than 2.5 D (DNV-RP-C212). The initial stiffness is the first segment's,
    /// 2.3 pu/y50 (N/m per m of pile).
    #[default]
    Points,
    /// Matlock's (1970) closed form p = 0.5 pu (y/y50)^(1/3) to the same corners (8 y50
    /// static, 3 and 15 y50 cyclic, XR without the 2.5 D floor), with its infinite initial
    /// slope replaced by the secant below 0.001 y50.
    CubeRoot,
}

fn cyclic() -> Loading {
    Loading::Cyclic
}

fn half() -> f64 {
    0.5
}

/// A p-y law: lateral soil resistance p (N per metre of pile) against lateral displacement y (m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PyLaw {
    /// API RP 2GEO sand: p = A·pu·tanh(k·z·y / (A·pu)).
    ApiSand {
        /// Friction angle φ' (degrees).
        friction_angle: f64,
        /// Effective (submerged) unit weight γ' (N/m³).
        effective_unit_weight: f64,
        /// Initial modulus of subgrade reaction k (N/m³).
        subgrade_modulus: f64,
        /// Static or cyclic curves.
        #[serde(default = "cyclic")]
        loading: Loading,
    },
    /// Matlock soft clay as API RP 2GEO and DNV-RP-C212 define it (see [`ClayCurve`]):
    /// pu = min((3 + γ'z/c + J z/D) c D, 9 c D), y50 = 2.5 ε50 D.
    MatlockClay {
        /// Undrained shear strength c_u (Pa).
        undrained_shear_strength: f64,
        /// Effective (submerged) unit weight γ' (N/m³).
        effective_unit_weight: f64,
        /// Strain at half the maximum deviator stress ε50 (-).
        epsilon50: f64,
        /// Empirical constant J (-): 0.5 soft clay, 0.25 medium clay.
        #[serde(default = "half")]
        j: f64,
        /// Static or cyclic curves.
        #[serde(default = "cyclic")]
        loading: Loading,
        /// The shape between the characteristic points.
        #[serde(default)]
        curve: ClayCurve,
    },
    /// A site-specific curve: p (N/m) at the given depths (m) and displacements y (m),
    /// interpolated linearly, odd in y, constant beyond the last y.
    Table {
        /// Depths below mudline (m), strictly increasing.
        depths: Vec<f64>,
        /// Displacements (m), non-negative and strictly increasing.
        y: Vec<f64>,
        /// One row per depth, one value per y (N/m), non-negative and non-decreasing.
        p: Vec<Vec<f64>>,
    },
    /// A linear spring p = modulus·y (modulus in N/m per m of pile, i.e. N/m²): for
    /// verification against closed forms and for linear studies.
    Linear {
        /// Spring modulus k_s (N/m²).
        modulus: f64,
    },
    /// The PISA rule-based model for sand (the General Dunkirk Sand Model of Burd et al.
    /// 2020): distributed lateral load and moment, base shear and base moment, normalised by
    /// σ'v = γ'z and G0 (see [`crate::soil::pisa`]).
    PisaSand(PisaSand),
    /// The PISA rule-based model for clay (the Cowden clay model of Byrne et al. 2020),
    /// normalised by su and G0.
    PisaClay(PisaClay),
    /// The PISA model with site-calibrated normalised parameters (boxed: it is by far the
    /// largest variant).
    Pisa(Box<Pisa>),
}

/// A soil property through a layer: one value, or `[top, bottom]` varying linearly from the
/// layer's top to its bottom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Profile {
    /// The same value through the layer.
    Constant(f64),
    /// Values at the layer's top and bottom, linear in between.
    Linear([f64; 2]),
}

impl Profile {
    /// The value at depth `z` in a layer from `top` to `bottom` (m); held beyond its ends.
    pub fn at(&self, z: f64, top: f64, bottom: f64) -> f64 {
        match *self {
            Profile::Constant(v) => v,
            Profile::Linear([a, b]) => {
                let w = if bottom > top {
                    ((z - top) / (bottom - top)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                a + w * (b - a)
            }
        }
    }

    /// The values at the top and bottom.
    pub fn ends(&self) -> [f64; 2] {
        match *self {
            Profile::Constant(v) => [v, v],
            Profile::Linear(e) => e,
        }
    }
}

/// The PISA sand model's soil parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PisaSand {
    /// Relative density D_R as a fraction (-), in (0, 1]; the calibration covers 0.45–1.
    pub relative_density: f64,
    /// Small-strain shear modulus G0 (Pa).
    pub g0: Profile,
    /// Effective (submerged) unit weight γ' (N/m³), for σ'v = γ'z.
    pub effective_unit_weight: f64,
}

/// The PISA clay model's soil parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PisaClay {
    /// Undrained shear strength su (Pa).
    pub undrained_shear_strength: Profile,
    /// Small-strain shear modulus G0 (Pa).
    pub g0: Profile,
}

/// Which soil quantities normalise a PISA model's reactions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PisaNormalisation {
    /// Drained (sand): σ'v and G0; the distributed moment is normalised by |p|·D.
    Sand,
    /// Undrained (clay): su and G0.
    Clay,
}

/// The four normalised parameters of one conic reaction curve, each through the layer
/// (distributed components) or at the toe (base components, the layer's bottom value).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConicProfile {
    /// Normalised displacement or rotation at the ultimate reaction x̄u (-).
    pub x_u: Profile,
    /// Normalised initial stiffness k̄ (-).
    pub k: Profile,
    /// Curvature n (-), in [0, 1).
    pub n: Profile,
    /// Normalised ultimate reaction ȳu (-).
    pub y_u: Profile,
}

/// The PISA model with site-calibrated normalised parameters (as a numerical calibration
/// of the four components produces them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pisa {
    /// The normalisation of the reactions.
    pub normalisation: PisaNormalisation,
    /// Small-strain shear modulus G0 (Pa).
    pub g0: Profile,
    /// Effective unit weight γ' (N/m³): needed by the sand normalisation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effective_unit_weight: Option<f64>,
    /// Undrained shear strength su (Pa): needed by the clay normalisation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub undrained_shear_strength: Option<Profile>,
    /// Distributed lateral load p(v).
    pub lateral: ConicProfile,
    /// Distributed moment m(ψ).
    pub moment: ConicProfile,
    /// Base shear H(v), used when the toe lies in this layer.
    pub base_shear: ConicProfile,
    /// Base moment M(ψ), used when the toe lies in this layer.
    pub base_moment: ConicProfile,
}

/// A soil layer between two depths below the mudline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    /// Depth of the top (m below mudline).
    pub top: f64,
    /// Depth of the bottom (m below mudline).
    pub bottom: f64,
    /// The p-y law.
    pub py: PyLaw,
}

/// The soil: layers of p-y laws, how x and y interact, how springs unload.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Soil {
    /// x/y interaction.
    pub coupling: Coupling,
    /// Unloading rule.
    pub unloading: Unloading,
    /// Layers from the mudline down, contiguous, covering the pile.
    pub layers: Vec<Layer>,
}

impl Default for Soil {
    fn default() -> Self {
        Soil {
            coupling: Coupling::Uncoupled,
            unloading: Unloading::Elastic,
            layers: vec![Layer {
                top: 0.0,
                bottom: 30.0,
                py: PyLaw::ApiSand {
                    friction_angle: 35.0,
                    effective_unit_weight: 10_000.0,
                    subgrade_modulus: 25.0e6,
                    loading: Loading::Cyclic,
                },
            }],
        }
    }
}

/// Rayleigh damping C = alpha·M + beta·K0 (K0: initial tangent stiffness, springs included),
/// given either directly (`alpha`, `beta`) or as a damping `ratio` at two frequencies.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rayleigh {
    /// Mass-proportional coefficient (1/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Stiffness-proportional coefficient (s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta: Option<f64>,
    /// Damping ratio (-) reached at `f1` and `f2`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio: Option<f64>,
    /// First frequency (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub f1: Option<f64>,
    /// Second frequency (Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub f2: Option<f64>,
}

impl Rayleigh {
    /// Direct coefficients.
    pub fn coefficients(alpha: f64, beta: f64) -> Self {
        Rayleigh {
            alpha: Some(alpha),
            beta: Some(beta),
            ..Default::default()
        }
    }

    /// A damping ratio at two frequencies (Hz).
    pub fn ratio(ratio: f64, f1: f64, f2: f64) -> Self {
        Rayleigh {
            ratio: Some(ratio),
            f1: Some(f1),
            f2: Some(f2),
            ..Default::default()
        }
    }

    /// `(alpha, beta)` (1/s, s), after [`Model::validate`] has checked the form.
    pub fn alpha_beta(&self) -> Result<(f64, f64)> {
        match *self {
            Rayleigh {
                alpha: Some(a),
                beta: Some(b),
                ratio: None,
                f1: None,
                f2: None,
            } => Ok((a, b)),
            Rayleigh {
                alpha: None,
                beta: None,
                ratio: Some(z),
                f1: Some(f1),
                f2: Some(f2),
            } => {
                let (w1, w2) = (
                    2.0 * std::f64::consts::PI * f1,
                    2.0 * std::f64::consts::PI * f2,
                );
                Ok((2.0 * z * w1 * w2 / (w1 + w2), 2.0 * z / (w1 + w2)))
            }
            _ => Err(Error::invalid(
                "damping.rayleigh",
                "give either { alpha, beta } or { ratio, f1, f2 }",
            )),
        }
    }
}

/// Damping settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Damping {
    /// Rayleigh damping.
    pub rayleigh: Rayleigh,
}

impl Default for Damping {
    fn default() -> Self {
        Damping {
            rayleigh: Rayleigh::ratio(0.02, 3.0, 14.0),
        }
    }
}

/// Time integration scheme.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Integrator {
    /// Newmark-β; `beta = 0.25, gamma = 0.5` is the average-acceleration rule.
    Newmark {
        /// β (-).
        beta: f64,
        /// γ (-).
        gamma: f64,
    },
    /// Hilber-Hughes-Taylor α-method, α ∈ [−1/3, 0].
    Hht {
        /// α (-), 0 = average acceleration, more negative = more high-frequency dissipation.
        alpha: f64,
    },
    /// Chung-Hulbert generalised-α with spectral radius at infinite frequency `rho_inf`.
    GeneralizedAlpha {
        /// ρ∞ ∈ [0, 1] (-).
        rho_inf: f64,
    },
}

/// Solver settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Solver {
    /// Time step (s).
    pub dt: f64,
    /// Time integration scheme.
    pub integrator: Integrator,
    /// Newton convergence: residual ∞-norm relative to the load scale (-).
    pub tolerance: f64,
    /// Newton iterations per step before the step is cut back.
    pub max_iterations: usize,
    /// Output interval (s), a whole multiple of `dt`.
    pub output_dt: f64,
}

impl Default for Solver {
    fn default() -> Self {
        Solver {
            dt: 0.01,
            integrator: Integrator::Hht { alpha: -0.05 },
            tolerance: 1e-8,
            max_iterations: 20,
            output_dt: 0.02,
        }
    }
}

impl Default for Model {
    /// The study's monopile: 30 m embedded, D = 9.5 m, t = 0.08 m, 30 elements, in a dense
    /// sand (φ' = 35°), springs at every node in x and y.
    fn default() -> Self {
        Model {
            pile: Pile::default(),
            soil: Soil::default(),
            damping: Damping::default(),
            solver: Solver::default(),
        }
    }
}

impl Model {
    /// Parses a model from TOML text; `path` names the source in error messages.
    /// The model is validated.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Model> {
        let model: Model = ::toml::from_str(text).map_err(|e| Error::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        model.validate().map_err(|e| e.in_file(path))?;
        Ok(model)
    }

    /// Reads and validates a model file.
    pub fn load(path: &Path) -> Result<Model> {
        let text = crate::io::read_text(path, crate::io::MAX_TOML_BYTES)?;
        Model::from_toml_str(&text, path)
    }
}

impl Model {
    /// The soil layer of node `i` (0 at the mudline) and the node's [`crate::soil::Site`]: a
    /// node on a layer boundary takes the lower layer's law, a node below every layer (the
    /// last, where the layers end at the toe) the last layer's; `None` without layers. The
    /// assembly and the lateral-resistance check both place the springs through it.
    pub fn node_soil(&self, i: usize) -> Option<(&Layer, crate::soil::Site)> {
        let pile = &self.pile;
        let (nodes, l) = (pile.nodes(), pile.element_length());
        let z = i as f64 * l;
        let layers = &self.soil.layers;
        let layer = layers
            .iter()
            .find(|ly| z >= ly.top - 1e-9 && z < ly.bottom - 1e-9)
            .or(layers.last())?;
        let site = crate::soil::Site {
            z,
            diameter: pile.outer_diameter,
            length: crate::soil::tributary_length(i, nodes, l),
            top: layer.top,
            bottom: layer.bottom,
            pile_length: pile.length,
            toe: i + 1 == nodes,
        };
        Some((layer, site))
    }
}

impl Model {
    /// Checks the PISA layers: soil parameters positive, and every conic, at every node
    /// depth of the layer (and at the toe for the base components), a valid curve: x̄u > 0,
    /// k̄ > 0, n in [0, 1), ȳu ≥ 0. The rule-based depth functions leave that range outside
    /// their calibration (e.g. the Cowden clay distributed moment beyond z/D ≈ 6).
    fn validate_pisa(&self) -> Result<()> {
        let pile = &self.pile;
        let l = pile.element_length();
        for (i, layer) in self.soil.layers.iter().enumerate() {
            let field = format!("soil.layers[{i}].py");
            let sub = |k: &str| format!("{field}.{k}");
            let positive_profile = |k: &str, p: &Profile| -> Result<()> {
                for v in p.ends() {
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(Error::invalid_value(sub(k), v, "must be positive"));
                    }
                }
                Ok(())
            };
            let positive = |k: &str, v: f64| -> Result<()> {
                if v > 0.0 && v.is_finite() {
                    Ok(())
                } else {
                    Err(Error::invalid_value(sub(k), v, "must be positive"))
                }
            };
            match &layer.py {
                PyLaw::PisaSand(s) => {
                    if !(s.relative_density > 0.0 && s.relative_density <= 1.0) {
                        return Err(Error::invalid_value(
                            sub("relative_density"),
                            s.relative_density,
                            "must lie in (0, 1] (a fraction, not a percentage)",
                        ));
                    }
                    positive_profile("g0", &s.g0)?;
                    positive("effective_unit_weight", s.effective_unit_weight)?;
                }
                PyLaw::PisaClay(c) => {
                    positive_profile("undrained_shear_strength", &c.undrained_shear_strength)?;
                    positive_profile("g0", &c.g0)?;
                }
                PyLaw::Pisa(p) => {
                    positive_profile("g0", &p.g0)?;
                    match p.normalisation {
                        PisaNormalisation::Sand => match p.effective_unit_weight {
                            Some(g) => positive("effective_unit_weight", g)?,
                            None => {
                                return Err(Error::invalid(
                                    sub("effective_unit_weight"),
                                    "is needed by normalisation = \"sand\" (σ'v = γ'z)",
                                ))
                            }
                        },
                        PisaNormalisation::Clay => match &p.undrained_shear_strength {
                            Some(su) => positive_profile("undrained_shear_strength", su)?,
                            None => {
                                return Err(Error::invalid(
                                    sub("undrained_shear_strength"),
                                    "is needed by normalisation = \"clay\"",
                                ))
                            }
                        },
                    }
                    for (name, c) in [
                        ("lateral", &p.lateral),
                        ("moment", &p.moment),
                        ("base_shear", &p.base_shear),
                        ("base_moment", &p.base_moment),
                    ] {
                        for end in [0, 1] {
                            let conic = crate::soil::pisa::Conic {
                                x_u: c.x_u.ends()[end],
                                k: c.k.ends()[end],
                                n: c.n.ends()[end],
                                y_u: c.y_u.ends()[end],
                            };
                            if let Some((k, v, req)) = crate::soil::pisa::conic_defect(&conic) {
                                return Err(Error::invalid_value(
                                    format!("{field}.{name}.{k}"),
                                    v,
                                    req,
                                ));
                            }
                        }
                    }
                    continue;
                }
                _ => continue,
            }
            // Rule-based laws: their depth functions at every node of the layer.
            let (d, big_l) = (pile.outer_diameter, pile.length);
            for node in 0..pile.nodes() {
                let z = node as f64 * l;
                let toe = node + 1 == pile.nodes();
                let inside = z >= layer.top - 1e-9 && (z < layer.bottom - 1e-9 || toe);
                if !inside {
                    continue;
                }
                let (dist, base) = match &layer.py {
                    PyLaw::PisaSand(s) => (
                        crate::soil::pisa::dunkirk_sand(s.relative_density, z / d, z / big_l),
                        crate::soil::pisa::dunkirk_sand_base(s.relative_density, big_l / d),
                    ),
                    _ => (
                        crate::soil::pisa::cowden_clay(z / d),
                        crate::soil::pisa::cowden_clay_base(big_l / d),
                    ),
                };
                let mut check = vec![("distributed lateral load", dist.lateral)];
                check.push(("distributed moment", dist.moment));
                if toe {
                    check.push(("base shear", base.shear));
                    check.push(("base moment", base.moment));
                }
                for (what, c) in check {
                    if let Some((k, v, req)) = crate::soil::pisa::conic_defect(&c) {
                        return Err(Error::invalid(
                            field.clone(),
                            format!(
                                "the rule-based {what} parameter {k} = {v} at z = {z} m \
                                 (z/D = {:.2}, L/D = {:.2}) {req}: the pile lies outside the \
                                 model's calibration (L/D about 2 to 6); give site-calibrated \
                                 parameters with type = \"pisa\"",
                                z / d,
                                big_l / d
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Model> {
        Model::from_toml_str(text, Path::new("m.toml"))
    }

    #[test]
    fn missing_keys_take_defaults_and_integers_read_as_floats() {
        let m = parse("[pile]\nelements = 60\nlength = 40\n[[soil.layers]]\ntop = 0\nbottom = 40\npy = { type = \"linear\", modulus = 1e8 }\n").unwrap();
        assert_eq!(m.pile.elements, 60);
        assert_eq!(m.pile.length, 40.0);
        let m = parse("[pile]\nelements = 60\n").unwrap();
        assert_eq!(m.pile.length, 30.0);
        assert_eq!(m.solver.output_dt, 0.02);
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let e = parse("[pile]\nlength = 30.0\nlenght = 31.0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.toml") && e.contains("lenght") && e.contains("line 3"),
            "{e}"
        );
        let e = parse("[soil]\n[[soil.layers]]\ntop = 0.0\nbottom = 30.0\npy = { type = \"api-sand\", friction_angle = 30.0, effective_unit_weight = 1e4, subgrade_modulus = 1e7, colour = 1 }\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("colour"), "{e}");
    }
}
