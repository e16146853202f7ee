//! Range and consistency checks of a [`Model`]: every error is an [`Error::Invalid`] that
//! names the field as a dotted TOML path, the offending value and the requirement it breaks.

use super::{Coupling, Integrator, Model, PyLaw, Unloading};
use crate::error::{non_negative, positive, Error, Result};
use crate::soil::Backbone;

/// Layers must tile `[0, pile.length]` without gaps or overlaps; a millimetre of slack
/// absorbs decimal round-off in hand-written files.
const LAYER_SLACK_M: f64 = 1e-3;

/// Largest accepted `pile.elements`: 100 000 elements are ~10 MB of banded matrices and
/// ~0.5 s per time step, far beyond what a p-y model resolves (the default is 30), and the
/// bound keeps every size computed from the count far from overflow.
pub const MAX_ELEMENTS: usize = 100_000;

impl Model {
    /// Checks ranges and consistency; the error names the field as a dotted path.
    pub fn validate(&self) -> Result<()> {
        self.validate_pile()?;
        self.validate_soil()?;
        self.validate_damping()?;
        self.validate_solver()
    }

    fn validate_pile(&self) -> Result<()> {
        let p = &self.pile;
        positive("pile.length", p.length)?;
        positive("pile.outer_diameter", p.outer_diameter)?;
        positive("pile.wall_thickness", p.wall_thickness)?;
        if p.wall_thickness * 2.0 > p.outer_diameter {
            return Err(Error::invalid_value(
                "pile.wall_thickness",
                p.wall_thickness,
                format!(
                    "must not exceed half the outer diameter {}",
                    p.outer_diameter
                ),
            ));
        }
        if p.elements == 0 {
            return Err(Error::invalid_value(
                "pile.elements",
                0,
                "must be at least 1",
            ));
        }
        if p.elements > MAX_ELEMENTS {
            return Err(Error::invalid_value(
                "pile.elements",
                p.elements,
                format!(
                    "must be at most {MAX_ELEMENTS} (the matrices grow with the element count; \
                     the p-y method needs no more than a few hundred)"
                ),
            ));
        }
        positive("pile.youngs_modulus", p.youngs_modulus)?;
        if !(p.poisson_ratio > -1.0 && p.poisson_ratio < 0.5) {
            return Err(Error::invalid_value(
                "pile.poisson_ratio",
                p.poisson_ratio,
                "must lie in (-1, 0.5)",
            ));
        }
        positive("pile.density", p.density)?;
        positive("pile.shear_coefficient", p.shear_coefficient)?;
        if p.shear_coefficient > 1.0 {
            return Err(Error::invalid_value(
                "pile.shear_coefficient",
                p.shear_coefficient,
                "must not exceed 1 (shear area > area)",
            ));
        }
        non_negative("pile.added_mass_per_length", p.added_mass_per_length)
    }

    fn validate_soil(&self) -> Result<()> {
        if self.soil.coupling == Coupling::Radial && self.soil.unloading == Unloading::Masing {
            return Err(Error::invalid_value(
                "soil.unloading",
                "\"masing\"",
                "is implemented for coupling = \"uncoupled\" only (a Masing rule for \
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
        let eps = LAYER_SLACK_M;
        for (i, l) in layers.iter().enumerate() {
            let f = |k: &str| format!("soil.layers[{i}].{k}");
            non_negative(&f("top"), l.top)?;
            positive(&f("bottom"), l.bottom)?;
            if l.bottom <= l.top {
                return Err(Error::invalid_value(
                    f("bottom"),
                    l.bottom,
                    format!("must be below top = {}", l.top),
                ));
            }
            if i == 0 && l.top.abs() > eps {
                return Err(Error::invalid_value(
                    f("top"),
                    l.top,
                    "must be 0: the first layer starts at the mudline",
                ));
            }
            if i > 0 {
                let prev = layers[i - 1].bottom;
                if l.top > prev + eps {
                    return Err(Error::invalid_value(
                        f("top"),
                        l.top,
                        format!("leaves a gap: the layer above ends at {prev}"),
                    ));
                }
                if l.top < prev - eps {
                    return Err(Error::invalid_value(
                        f("top"),
                        l.top,
                        format!("makes an overlap: the layer above ends at {prev}"),
                    ));
                }
            }
            validate_py(&f("py"), &l.py)?;
        }
        self.validate_pisa()?;
        let last = layers[layers.len() - 1].bottom;
        if last < self.pile.length - eps {
            return Err(Error::invalid_value(
                format!("soil.layers[{}].bottom", layers.len() - 1),
                last,
                format!(
                    "must reach the pile toe at {}: the layers end above it",
                    self.pile.length
                ),
            ));
        }
        Ok(())
    }

    /// A pile needs soil resistance at two nodes at least, or it moves as a rigid body
    /// (translation plus rotation about the one resisting node): the static stiffness is then
    /// singular and a dynamic run drifts on the mass term alone. A node resists when its
    /// spring carries a force at the failure displacement 0.1 D ([`crate::failure`]), so a
    /// table of zeros, a `linear` modulus of 0 or a sand layer alone at the mudline (pu = 0
    /// at z = 0) does not count.
    ///
    /// Checked by the runs under load ([`simulate`](crate::simulate()) and
    /// [`pushover`](crate::pushover)) on top of [`Model::validate`]; a pile without soil is
    /// still a valid model for the natural modes of a clamped or free beam.
    pub fn validate_lateral_resistance(&self) -> Result<()> {
        self.validate()?;
        let nodes = self.pile.nodes();
        let y = crate::failure::limit_m(self.pile.outer_diameter);
        let resisting = (0..nodes)
            .filter(|&i| {
                self.node_soil(i)
                    .is_some_and(|(ly, site)| Backbone::at_node(&ly.py, &site).eval(y).0 > 0.0)
            })
            .count();
        if resisting < 2 {
            return Err(Error::invalid(
                "soil.layers",
                format!(
                    "the soil resists lateral displacement at {resisting} of the {nodes} nodes; \
                     at least two are needed, or the pile has no lateral resistance and moves \
                     as a rigid body (every p-y law zero, e.g. a table of zeros or a linear \
                     modulus of 0, or too few elements)"
                ),
            ));
        }
        Ok(())
    }

    fn validate_damping(&self) -> Result<()> {
        let r = &self.damping.rayleigh;
        let (a, b) = r.alpha_beta()?;
        if let Some(z) = r.ratio {
            non_negative("damping.rayleigh.ratio", z)?;
            let (f1, f2) = (r.f1.unwrap_or(0.0), r.f2.unwrap_or(0.0));
            positive("damping.rayleigh.f1", f1)?;
            positive("damping.rayleigh.f2", f2)?;
            if f2 <= f1 {
                return Err(Error::invalid_value(
                    "damping.rayleigh.f2",
                    f2,
                    format!("must exceed f1 = {f1}"),
                ));
            }
        }
        non_negative("damping.rayleigh.alpha", a)?;
        non_negative("damping.rayleigh.beta", b)
    }

    fn validate_solver(&self) -> Result<()> {
        let s = &self.solver;
        positive("solver.dt", s.dt)?;
        positive("solver.output_dt", s.output_dt)?;
        positive("solver.tolerance", s.tolerance)?;
        if s.max_iterations == 0 {
            return Err(Error::invalid_value(
                "solver.max_iterations",
                0,
                "must be at least 1",
            ));
        }
        let ratio = s.output_dt / s.dt;
        if (ratio - ratio.round()).abs() > 1e-6 * ratio || ratio.round() < 1.0 {
            return Err(Error::invalid_value(
                "solver.output_dt",
                s.output_dt,
                format!("must be a whole multiple of solver.dt = {}", s.dt),
            ));
        }
        match s.integrator {
            Integrator::Newmark { beta, gamma } => {
                if !(gamma >= 0.5 && gamma.is_finite()) {
                    return Err(Error::invalid_value(
                        "solver.integrator.gamma",
                        gamma,
                        "must be at least 0.5 (unstable otherwise)",
                    ));
                }
                if !(beta > 0.0 && beta.is_finite()) {
                    return Err(Error::invalid_value(
                        "solver.integrator.beta",
                        beta,
                        "must be positive (explicit schemes are not supported)",
                    ));
                }
            }
            Integrator::Hht { alpha } => {
                if !(-1.0 / 3.0 - 1e-12..=0.0).contains(&alpha) {
                    return Err(Error::invalid_value(
                        "solver.integrator.alpha",
                        alpha,
                        "must lie in [-1/3, 0]",
                    ));
                }
            }
            Integrator::GeneralizedAlpha { rho_inf } => {
                if !(0.0..=1.0).contains(&rho_inf) {
                    return Err(Error::invalid_value(
                        "solver.integrator.rho_inf",
                        rho_inf,
                        "must lie in [0, 1]",
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Checks that `v` (at `field`) increases strictly after `prev`.
fn increasing(field: String, v: f64, prev: f64, what: &str) -> Result<()> {
    if v > prev {
        Ok(())
    } else {
        Err(Error::invalid_value(
            field,
            v,
            format!("must exceed the previous {what} {prev}: {what}s increase strictly"),
        ))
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
                return Err(Error::invalid_value(
                    sub("friction_angle"),
                    friction_angle,
                    "must lie in (0, 60) degrees",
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
                if i > 0 {
                    increasing(format!("{field}.depths[{i}]"), *d, depths[i - 1], "depth")?;
                }
            }
            if y.is_empty() {
                return Err(Error::invalid(sub("y"), "at least one point is needed"));
            }
            for (i, v) in y.iter().enumerate() {
                non_negative(&format!("{field}.y[{i}]"), *v)?;
                if i > 0 {
                    increasing(format!("{field}.y[{i}]"), *v, y[i - 1], "y")?;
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
                        return Err(Error::invalid_value(
                            format!("{field}.p[{r}][{i}]"),
                            v,
                            format!(
                                "must not be below the previous value {}: p must not \
                                 decrease with y (non-monotonic table)",
                                row[i - 1]
                            ),
                        ));
                    }
                }
                if y[0] == 0.0 && row[0] != 0.0 {
                    return Err(Error::invalid_value(
                        format!("{field}.p[{r}][0]"),
                        row[0],
                        "must be 0 at y = 0 (the curve is odd in y)",
                    ));
                }
            }
        }
        PyLaw::Linear { modulus } => non_negative(&sub("modulus"), *modulus)?,
        // Checked with the pile's geometry by Model::validate_pisa.
        PyLaw::PisaSand(_) | PyLaw::PisaClay(_) | PyLaw::Pisa(_) => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::super::*;
    use crate::error::{Error, Result};

    fn parse(text: &str) -> Result<Model> {
        Model::from_toml_str(text, Path::new("m.toml"))
    }

    /// [`parse`] plus the check the runs under load add.
    fn loaded(text: &str) -> Result<Model> {
        let m = parse(text)?;
        m.validate_lateral_resistance()?;
        Ok(m)
    }

    #[test]
    fn errors_carry_field_value_and_requirement() {
        let e = parse("[pile]\nwall_thickness = -0.08\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "m.toml: invalid `pile.wall_thickness`: -0.08 must be positive"
        );
        let Error::Invalid {
            file,
            field,
            value,
            requirement,
        } = e
        else {
            panic!("{e:?}")
        };
        assert_eq!(file.as_deref(), Some(Path::new("m.toml")));
        assert_eq!(field, "pile.wall_thickness");
        assert_eq!(value.as_deref(), Some("-0.08"));
        assert_eq!(requirement, "must be positive");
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

    #[test]
    fn a_pile_without_lateral_resistance_is_refused() {
        let table_of_zeros = "[[soil.layers]]\ntop = 0.0\nbottom = 30.0\n\
             py = { type = \"table\", depths = [0.0], y = [0.01, 0.1], p = [[0.0, 0.0]] }\n";
        let linear_zero = "[[soil.layers]]\ntop = 0.0\nbottom = 30.0\n\
             py = { type = \"linear\", modulus = 0.0 }\n";
        for text in [table_of_zeros, linear_zero] {
            for elements in [1, 30] {
                let e = loaded(&format!("[pile]\nelements = {elements}\n{text}"))
                    .unwrap_err()
                    .to_string();
                assert!(e.contains("`soil.layers`") && e.contains("0 of the"), "{e}");
            }
        }
        // One element on sand: pu = 0 at the mudline, so only the toe resists (a mechanism).
        let e = loaded("[pile]\nelements = 1\n").unwrap_err().to_string();
        assert!(e.contains("1 of the 2 nodes"), "{e}");
        assert!(loaded("[pile]\nelements = 2\n").is_ok());
        // Without soil the model itself stays valid (natural modes of a free beam).
        assert!(parse(linear_zero).is_ok());
        // Soil only over the lower half still holds the pile.
        let lower = "[[soil.layers]]\ntop = 0.0\nbottom = 15.0\n\
             py = { type = \"linear\", modulus = 0.0 }\n\
             [[soil.layers]]\ntop = 15.0\nbottom = 30.0\n\
             py = { type = \"linear\", modulus = 1e7 }\n";
        assert!(loaded(lower).is_ok());
    }

    #[test]
    fn element_count_is_bounded() {
        for n in ["1000000000", "9223372036854775807"] {
            let e = parse(&format!("[pile]\nelements = {n}\n"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("`pile.elements`") && e.contains("at most"),
                "{e}"
            );
        }
    }
}
