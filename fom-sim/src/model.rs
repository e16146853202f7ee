//! The model file: pile, soil, damping and solver settings as one TOML document.
//!
//! The key names are fom-sim's user interface (see the README for every key, its default and
//! unit). Every table rejects unknown keys, every missing key takes the default of the
//! study's monopile ([`Model::default`]), and [`Model::validate`] names the offending field as
//! a dotted path. [`Model::to_commented_toml`] prints a model with a comment per key; that is
//! what `fom-sim model` shows.

use std::fmt::Write as _;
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
    /// Matlock (1970) soft clay.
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

fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(field, format!("{v} must be positive")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            field,
            format!("{v} must be zero or positive"),
        ))
    }
}

impl Model {
    /// Parses a model from TOML text; `path` names the source in error messages.
    /// The model is validated.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Model> {
        let model: Model = toml::from_str(text).map_err(|e| Error::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        model.validate().map_err(|e| match e {
            Error::Invalid { field, message } => Error::Toml {
                path: path.to_path_buf(),
                message: format!("invalid `{field}`: {message}"),
            },
            other => other,
        })?;
        Ok(model)
    }

    /// Reads and validates a model file.
    pub fn load(path: &Path) -> Result<Model> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Model::from_toml_str(&text, path)
    }

    /// Checks ranges and consistency; the error names the field as a dotted path.
    pub fn validate(&self) -> Result<()> {
        let p = &self.pile;
        positive("pile.length", p.length)?;
        positive("pile.outer_diameter", p.outer_diameter)?;
        positive("pile.wall_thickness", p.wall_thickness)?;
        if p.wall_thickness * 2.0 > p.outer_diameter {
            return Err(Error::invalid(
                "pile.wall_thickness",
                format!(
                    "{} exceeds half the outer diameter {}",
                    p.wall_thickness, p.outer_diameter
                ),
            ));
        }
        if p.elements == 0 {
            return Err(Error::invalid("pile.elements", "must be at least 1"));
        }
        positive("pile.youngs_modulus", p.youngs_modulus)?;
        if !(p.poisson_ratio > -1.0 && p.poisson_ratio < 0.5) {
            return Err(Error::invalid(
                "pile.poisson_ratio",
                format!("{} must lie in (-1, 0.5)", p.poisson_ratio),
            ));
        }
        positive("pile.density", p.density)?;
        positive("pile.shear_coefficient", p.shear_coefficient)?;
        if p.shear_coefficient > 1.0 {
            return Err(Error::invalid(
                "pile.shear_coefficient",
                format!("{} exceeds 1 (shear area > area)", p.shear_coefficient),
            ));
        }
        non_negative("pile.added_mass_per_length", p.added_mass_per_length)?;

        self.validate_soil()?;

        let r = &self.damping.rayleigh;
        let (a, b) = r.alpha_beta()?;
        if let Some(z) = r.ratio {
            non_negative("damping.rayleigh.ratio", z)?;
            let (f1, f2) = (r.f1.unwrap_or(0.0), r.f2.unwrap_or(0.0));
            positive("damping.rayleigh.f1", f1)?;
            positive("damping.rayleigh.f2", f2)?;
            if f2 <= f1 {
                return Err(Error::invalid(
                    "damping.rayleigh.f2",
                    format!("{f2} must exceed f1 = {f1}"),
                ));
            }
        }
        non_negative("damping.rayleigh.alpha", a)?;
        non_negative("damping.rayleigh.beta", b)?;

        let s = &self.solver;
        positive("solver.dt", s.dt)?;
        positive("solver.output_dt", s.output_dt)?;
        positive("solver.tolerance", s.tolerance)?;
        if s.max_iterations == 0 {
            return Err(Error::invalid(
                "solver.max_iterations",
                "must be at least 1",
            ));
        }
        let ratio = s.output_dt / s.dt;
        if (ratio - ratio.round()).abs() > 1e-6 * ratio || ratio.round() < 1.0 {
            return Err(Error::invalid(
                "solver.output_dt",
                format!(
                    "{} is not a whole multiple of solver.dt = {}",
                    s.output_dt, s.dt
                ),
            ));
        }
        match s.integrator {
            Integrator::Newmark { beta, gamma } => {
                if !(gamma >= 0.5 && gamma.is_finite()) {
                    return Err(Error::invalid(
                        "solver.integrator.gamma",
                        format!("{gamma} must be at least 0.5 (unstable otherwise)"),
                    ));
                }
                if !(beta > 0.0 && beta.is_finite()) {
                    return Err(Error::invalid(
                        "solver.integrator.beta",
                        format!("{beta} must be positive (explicit schemes are not supported)"),
                    ));
                }
            }
            Integrator::Hht { alpha } => {
                if !(-1.0 / 3.0 - 1e-12..=0.0).contains(&alpha) {
                    return Err(Error::invalid(
                        "solver.integrator.alpha",
                        format!("{alpha} must lie in [-1/3, 0]"),
                    ));
                }
            }
            Integrator::GeneralizedAlpha { rho_inf } => {
                if !(0.0..=1.0).contains(&rho_inf) {
                    return Err(Error::invalid(
                        "solver.integrator.rho_inf",
                        format!("{rho_inf} must lie in [0, 1]"),
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_soil(&self) -> Result<()> {
        if self.soil.coupling == Coupling::Radial && self.soil.unloading == Unloading::Masing {
            return Err(Error::invalid(
                "soil.unloading",
                "\"masing\" is implemented for coupling = \"uncoupled\" only (a Masing rule for \
                 two-dimensional radial springs is not defined here)",
            ));
        }
        let layers = &self.soil.layers;
        if layers.is_empty() {
            return Err(Error::invalid(
                "soil.layers",
                "at least one layer is needed",
            ));
        }
        // Layers must tile [0, pile.length] without gaps or overlaps; a millimetre of slack
        // absorbs decimal round-off in hand-written files.
        let eps = 1e-3;
        for (i, l) in layers.iter().enumerate() {
            let f = |k: &str| format!("soil.layers[{i}].{k}");
            non_negative(&f("top"), l.top)?;
            positive(&f("bottom"), l.bottom)?;
            if l.bottom <= l.top {
                return Err(Error::invalid(
                    f("bottom"),
                    format!("{} is not below top = {}", l.bottom, l.top),
                ));
            }
            if i == 0 && l.top.abs() > eps {
                return Err(Error::invalid(
                    f("top"),
                    format!("{}: the first layer must start at the mudline (0)", l.top),
                ));
            }
            if i > 0 {
                let prev = layers[i - 1].bottom;
                if l.top > prev + eps {
                    return Err(Error::invalid(
                        f("top"),
                        format!(
                            "gap: layer starts at {} but the layer above ends at {prev}",
                            l.top
                        ),
                    ));
                }
                if l.top < prev - eps {
                    return Err(Error::invalid(
                        f("top"),
                        format!(
                            "overlap: layer starts at {} but the layer above ends at {prev}",
                            l.top
                        ),
                    ));
                }
            }
            validate_py(&f("py"), &l.py)?;
        }
        let last = layers[layers.len() - 1].bottom;
        if last < self.pile.length - eps {
            return Err(Error::invalid(
                format!("soil.layers[{}].bottom", layers.len() - 1),
                format!(
                    "{last}: the layers end above the pile toe at {}",
                    self.pile.length
                ),
            ));
        }
        Ok(())
    }

    /// The model as TOML with a comment on every key (what `fom-sim model` prints).
    /// Parsing the text gives back the same model.
    pub fn to_commented_toml(&self) -> String {
        let mut s = String::new();
        let p = &self.pile;
        let _ = writeln!(
            s,
            "# fom-sim model: a monopile on p-y springs. SI units throughout.\n\
             # Coordinates: z up, node 1 at the mudline (z = 0), the last node at the toe.\n\
             # Every key may be omitted; it then takes the value shown here for the default model.\n"
        );
        let _ = writeln!(s, "[pile]");
        kv(&mut s, "length", f(p.length), "embedded length (m)");
        kv(
            &mut s,
            "outer_diameter",
            f(p.outer_diameter),
            "outer diameter (m)",
        );
        kv(
            &mut s,
            "wall_thickness",
            f(p.wall_thickness),
            "wall thickness (m)",
        );
        kv(
            &mut s,
            "elements",
            p.elements.to_string(),
            "equal beam elements; nodes = elements + 1",
        );
        kv(
            &mut s,
            "youngs_modulus",
            f(p.youngs_modulus),
            "Young's modulus (Pa)",
        );
        kv(
            &mut s,
            "poisson_ratio",
            f(p.poisson_ratio),
            "Poisson's ratio (-); G = E / (2 (1 + nu))",
        );
        kv(&mut s, "density", f(p.density), "steel density (kg/m3)");
        kv(
            &mut s,
            "beam",
            q(match p.beam {
                BeamTheory::Timoshenko => "timoshenko",
                BeamTheory::EulerBernoulli => "euler-bernoulli",
            }),
            "\"timoshenko\" (shear + rotary inertia) | \"euler-bernoulli\"",
        );
        kv(
            &mut s,
            "shear_coefficient",
            f(p.shear_coefficient),
            "shear area / area (-); 0.5 for a thin tube",
        );
        kv(
            &mut s,
            "added_mass_per_length",
            f(p.added_mass_per_length),
            "extra translational mass (kg/m): soil plug, entrained water",
        );
        kv(
            &mut s,
            "mass",
            q(match p.mass {
                MassKind::Consistent => "consistent",
                MassKind::Lumped => "lumped",
            }),
            "\"consistent\" | \"lumped\" (translational only, half an element per node)",
        );

        let so = &self.soil;
        let _ = writeln!(s, "\n[soil]");
        kv(
            &mut s,
            "coupling",
            q(match so.coupling {
                Coupling::Uncoupled => "uncoupled",
                Coupling::Radial => "radial",
            }),
            "\"uncoupled\" (independent x and y springs) | \"radial\" (along the displacement vector)",
        );
        kv(
            &mut s,
            "unloading",
            q(match so.unloading {
                Unloading::Elastic => "elastic",
                Unloading::Masing => "masing",
            }),
            "\"elastic\" (nonlinear-elastic backbone) | \"masing\" (Masing hysteresis)",
        );
        for l in &so.layers {
            s.push_str(
                "\n# Layers tile the pile from the mudline down (depths in m below mudline).\n\
                 # py: api-sand { friction_angle (deg), effective_unit_weight (N/m3), subgrade_modulus (N/m3), loading }\n\
                 #     matlock-clay { undrained_shear_strength (Pa), effective_unit_weight (N/m3), epsilon50, j, loading }\n\
                 #     table { depths (m), y (m), p (N/m, one row per depth) }   linear { modulus (N/m2) }\n\
                 [[soil.layers]]\n",
            );
            kv(&mut s, "top", f(l.top), "top depth (m)");
            kv(&mut s, "bottom", f(l.bottom), "bottom depth (m)");
            let py = match &l.py {
                PyLaw::ApiSand {
                    friction_angle,
                    effective_unit_weight,
                    subgrade_modulus,
                    loading,
                } => format!(
                    "{{ type = \"api-sand\", friction_angle = {}, effective_unit_weight = {}, subgrade_modulus = {}, loading = {} }}",
                    f(*friction_angle),
                    f(*effective_unit_weight),
                    f(*subgrade_modulus),
                    loading_str(*loading)
                ),
                PyLaw::MatlockClay {
                    undrained_shear_strength,
                    effective_unit_weight,
                    epsilon50,
                    j,
                    loading,
                } => format!(
                    "{{ type = \"matlock-clay\", undrained_shear_strength = {}, effective_unit_weight = {}, epsilon50 = {}, j = {}, loading = {} }}",
                    f(*undrained_shear_strength),
                    f(*effective_unit_weight),
                    f(*epsilon50),
                    f(*j),
                    loading_str(*loading)
                ),
                PyLaw::Table { depths, y, p } => format!(
                    "{{ type = \"table\", depths = {}, y = {}, p = [{}] }}",
                    list(depths),
                    list(y),
                    p.iter().map(|r| list(r)).collect::<Vec<_>>().join(", ")
                ),
                PyLaw::Linear { modulus } => {
                    format!("{{ type = \"linear\", modulus = {} }}", f(*modulus))
                }
            };
            kv(&mut s, "py", py, "p-y law of this layer");
        }

        s.push_str(
            "\n[damping]\n# C = alpha M + beta K0 (K0: initial tangent, springs included);\n\
             # give { alpha (1/s), beta (s) } or { ratio (-), f1 (Hz), f2 (Hz) }\n",
        );
        let r = &self.damping.rayleigh;
        let mut parts = Vec::new();
        for (k, v) in [
            ("alpha", r.alpha),
            ("beta", r.beta),
            ("ratio", r.ratio),
            ("f1", r.f1),
            ("f2", r.f2),
        ] {
            if let Some(v) = v {
                parts.push(format!("{k} = {}", f(v)));
            }
        }
        let _ = writeln!(s, "rayleigh = {{ {} }}", parts.join(", "));

        let so = &self.solver;
        let _ = writeln!(s, "\n[solver]");
        kv(&mut s, "dt", f(so.dt), "time step (s)");
        let integ = match so.integrator {
            Integrator::Newmark { beta, gamma } => format!(
                "{{ type = \"newmark\", beta = {}, gamma = {} }}",
                f(beta),
                f(gamma)
            ),
            Integrator::Hht { alpha } => format!("{{ type = \"hht\", alpha = {} }}", f(alpha)),
            Integrator::GeneralizedAlpha { rho_inf } => {
                format!(
                    "{{ type = \"generalized-alpha\", rho_inf = {} }}",
                    f(rho_inf)
                )
            }
        };
        kv(
            &mut s,
            "integrator",
            integ,
            "newmark { beta, gamma } | hht { alpha in [-1/3, 0] } | generalized-alpha { rho_inf }",
        );
        kv(
            &mut s,
            "tolerance",
            f(so.tolerance),
            "Newton: residual inf-norm / load scale (-)",
        );
        kv(
            &mut s,
            "max_iterations",
            so.max_iterations.to_string(),
            "Newton iterations before the step is cut back",
        );
        kv(
            &mut s,
            "output_dt",
            f(so.output_dt),
            "output interval (s), a multiple of dt",
        );
        s
    }
}

fn validate_py(field: &str, py: &PyLaw) -> Result<()> {
    let sub = |k: &str| format!("{field}.{k}");
    match py {
        PyLaw::ApiSand {
            friction_angle,
            effective_unit_weight,
            subgrade_modulus,
            ..
        } => {
            if !(*friction_angle > 0.0 && *friction_angle < 60.0) {
                return Err(Error::invalid(
                    sub("friction_angle"),
                    format!("{friction_angle} must lie in (0, 60) degrees"),
                ));
            }
            positive(&sub("effective_unit_weight"), *effective_unit_weight)?;
            positive(&sub("subgrade_modulus"), *subgrade_modulus)?;
        }
        PyLaw::MatlockClay {
            undrained_shear_strength,
            effective_unit_weight,
            epsilon50,
            j,
            ..
        } => {
            positive(&sub("undrained_shear_strength"), *undrained_shear_strength)?;
            non_negative(&sub("effective_unit_weight"), *effective_unit_weight)?;
            positive(&sub("epsilon50"), *epsilon50)?;
            non_negative(&sub("j"), *j)?;
        }
        PyLaw::Table { depths, y, p } => {
            if depths.is_empty() {
                return Err(Error::invalid(
                    sub("depths"),
                    "at least one depth is needed",
                ));
            }
            for (i, d) in depths.iter().enumerate() {
                non_negative(&format!("{field}.depths[{i}]"), *d)?;
                if i > 0 && *d <= depths[i - 1] {
                    return Err(Error::invalid(
                        format!("{field}.depths[{i}]"),
                        format!("{d} after {}: depths must increase strictly", depths[i - 1]),
                    ));
                }
            }
            if y.is_empty() {
                return Err(Error::invalid(sub("y"), "at least one point is needed"));
            }
            for (i, v) in y.iter().enumerate() {
                non_negative(&format!("{field}.y[{i}]"), *v)?;
                if i > 0 && *v <= y[i - 1] {
                    return Err(Error::invalid(
                        format!("{field}.y[{i}]"),
                        format!("{v} after {}: y must increase strictly", y[i - 1]),
                    ));
                }
            }
            if p.len() != depths.len() {
                return Err(Error::invalid(
                    sub("p"),
                    format!("{} rows but {} depths", p.len(), depths.len()),
                ));
            }
            for (r, row) in p.iter().enumerate() {
                if row.len() != y.len() {
                    return Err(Error::invalid(
                        format!("{field}.p[{r}]"),
                        format!("{} values but {} y points", row.len(), y.len()),
                    ));
                }
                for (i, v) in row.iter().enumerate() {
                    non_negative(&format!("{field}.p[{r}][{i}]"), *v)?;
                    if i > 0 && *v < row[i - 1] {
                        return Err(Error::invalid(
                            format!("{field}.p[{r}][{i}]"),
                            format!(
                                "{v} after {}: p must not decrease with y (non-monotonic table)",
                                row[i - 1]
                            ),
                        ));
                    }
                }
                if y[0] == 0.0 && row[0] != 0.0 {
                    return Err(Error::invalid(
                        format!("{field}.p[{r}][0]"),
                        format!("{}: p must be 0 at y = 0 (the curve is odd in y)", row[0]),
                    ));
                }
            }
        }
        PyLaw::Linear { modulus } => non_negative(&sub("modulus"), *modulus)?,
    }
    Ok(())
}

fn kv(s: &mut String, key: &str, value: String, comment: &str) {
    let line = format!("{key} = {value}");
    let _ = writeln!(s, "{line:<34} # {comment}");
}

/// A float in TOML syntax that reads back to the same bits.
fn f(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E', 'n', 'i']) {
        s
    } else {
        format!("{s}.0")
    }
}

fn q(s: &str) -> String {
    format!("\"{s}\"")
}

fn list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| f(*x)).collect::<Vec<_>>().join(", ")
    )
}

fn loading_str(l: Loading) -> &'static str {
    match l {
        Loading::Cyclic => "\"cyclic\"",
        Loading::Static => "\"static\"",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Model> {
        Model::from_toml_str(text, Path::new("m.toml"))
    }

    #[test]
    fn commented_toml_round_trips_to_the_same_model() {
        let m = Model::default();
        let text = m.to_commented_toml();
        assert_eq!(parse(&text).unwrap(), m, "{text}");
        let mut other = Model::default();
        other.pile.beam = BeamTheory::EulerBernoulli;
        other.pile.mass = MassKind::Lumped;
        other.soil.coupling = Coupling::Radial;
        other.soil.layers = vec![
            Layer {
                top: 0.0,
                bottom: 10.0,
                py: PyLaw::MatlockClay {
                    undrained_shear_strength: 50e3,
                    effective_unit_weight: 8e3,
                    epsilon50: 0.01,
                    j: 0.25,
                    loading: Loading::Static,
                },
            },
            Layer {
                top: 10.0,
                bottom: 30.0,
                py: PyLaw::Table {
                    depths: vec![10.0, 30.0],
                    y: vec![0.0, 0.01, 0.1],
                    p: vec![vec![0.0, 1e5, 2e5], vec![0.0, 3e5, 4e5]],
                },
            },
        ];
        other.damping.rayleigh = Rayleigh::coefficients(0.1, 1e-3);
        other.solver.integrator = Integrator::GeneralizedAlpha { rho_inf: 0.8 };
        assert_eq!(parse(&other.to_commented_toml()).unwrap(), other);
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

    #[test]
    fn negative_sizes_name_the_field() {
        let e = parse("[pile]\nwall_thickness = -0.08\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.toml") && e.contains("pile.wall_thickness"),
            "{e}"
        );
        let e = parse("[pile]\nelements = 0\n").unwrap_err().to_string();
        assert!(e.contains("pile.elements"), "{e}");
    }

    fn two_layers(top2: f64) -> String {
        format!(
            "[soil]\n[[soil.layers]]\ntop = 0.0\nbottom = 10.0\npy = {{ type = \"linear\", modulus = 1e8 }}\n\
             [[soil.layers]]\ntop = {top2:?}\nbottom = 30.0\npy = {{ type = \"linear\", modulus = 1e8 }}\n"
        )
    }

    #[test]
    fn layer_gaps_and_overlaps_are_rejected() {
        assert!(parse(&two_layers(10.0)).is_ok());
        let e = parse(&two_layers(12.0)).unwrap_err().to_string();
        assert!(e.contains("soil.layers[1].top") && e.contains("gap"), "{e}");
        let e = parse(&two_layers(8.0)).unwrap_err().to_string();
        assert!(
            e.contains("soil.layers[1].top") && e.contains("overlap"),
            "{e}"
        );
    }

    #[test]
    fn non_monotonic_table_is_rejected() {
        let text = "[soil]\n[[soil.layers]]\ntop = 0.0\nbottom = 30.0\n\
                    py = { type = \"table\", depths = [0.0, 30.0], y = [0.0, 0.1, 0.2], p = [[0.0, 2.0, 1.0], [0.0, 1.0, 2.0]] }\n";
        let e = parse(text).unwrap_err().to_string();
        assert!(
            e.contains("soil.layers[0].py.p[0][2]") && e.contains("non-monotonic"),
            "{e}"
        );
    }

    #[test]
    fn damping_forms() {
        let (a, b) = Rayleigh::ratio(0.02, 3.0, 14.0).alpha_beta().unwrap();
        // Both frequencies get exactly the ratio: zeta(w) = a/(2w) + b w/2.
        for f in [3.0, 14.0] {
            let w = 2.0 * std::f64::consts::PI * f;
            assert!((a / (2.0 * w) + b * w / 2.0 - 0.02).abs() < 1e-12);
        }
        let e = parse("[damping]\nrayleigh = { alpha = 1.0, ratio = 0.02 }\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("damping.rayleigh"), "{e}");
    }

    #[test]
    fn radial_masing_is_refused_by_name() {
        let e = parse("[soil]\ncoupling = \"radial\"\nunloading = \"masing\"\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("soil.unloading") && e.contains("uncoupled"),
            "{e}"
        );
    }

    #[test]
    fn output_dt_must_be_a_multiple_of_dt() {
        let e = parse("[solver]\ndt = 0.01\noutput_dt = 0.025\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("solver.output_dt"), "{e}");
    }
}
