//! The commented TOML form of a [`Model`] (what `fom-sim model` prints).
//!
//! The values come from the model's own serialisation, so every key the schema writes is
//! printed without a hand-written line per field; the comments come from one table of key
//! documentation ([`KEYS`], [`FORMS`]), which also fixes the order of the keys. A unit test
//! checks that the table covers every key of every variant and that the README's model-file
//! section names every key.

use std::fmt::Write as _;

use ::toml::{Table, Value};

use super::Model;

/// The comment printed after each key, in the order the keys are printed. Paths are dotted
/// from the top of the file; the keys of an array of tables (`soil.layers`) omit the index.
const KEYS: &[(&str, &str)] = &[
    ("pile.length", "embedded length (m)"),
    ("pile.outer_diameter", "outer diameter (m)"),
    ("pile.wall_thickness", "wall thickness (m)"),
    ("pile.elements", "equal beam elements; nodes = elements + 1"),
    ("pile.youngs_modulus", "Young's modulus (Pa)"),
    (
        "pile.poisson_ratio",
        "Poisson's ratio (-); G = E / (2 (1 + nu))",
    ),
    ("pile.density", "steel density (kg/m3)"),
    (
        "pile.beam",
        "\"timoshenko\" (shear + rotary inertia) | \"euler-bernoulli\"",
    ),
    (
        "pile.shear_coefficient",
        "shear area / area (-); 0.5 for a thin tube",
    ),
    (
        "pile.added_mass_per_length",
        "extra translational mass (kg/m): soil plug, entrained water",
    ),
    (
        "pile.mass",
        "\"consistent\" | \"lumped\" (translational only, half an element per node)",
    ),
    (
        "soil.coupling",
        "\"uncoupled\" (independent x and y springs) | \"radial\" (along the displacement vector)",
    ),
    (
        "soil.unloading",
        "\"elastic\" (nonlinear-elastic backbone) | \"masing\" (Masing hysteresis)",
    ),
    ("soil.layers.top", "top depth (m)"),
    ("soil.layers.bottom", "bottom depth (m)"),
    ("soil.layers.py", "p-y law of this layer"),
    (
        "damping.rayleigh",
        "C = alpha M + beta K0 (K0: initial tangent, springs included)",
    ),
    ("solver.dt", "time step (s)"),
    ("solver.integrator", "time integration scheme"),
    (
        "solver.tolerance",
        "Newton: residual inf-norm / load scale (-)",
    ),
    (
        "solver.max_iterations",
        "Newton iterations before the step is cut back",
    ),
    ("solver.output_dt", "output interval (s), a multiple of dt"),
];

/// One form of an inline table: its `type` tag (empty for an untagged form) and its keys
/// with their units or notes (empty when there is none), in print order.
struct Form {
    tag: &'static str,
    keys: &'static [(&'static str, &'static str)],
}

/// The forms of the keys whose value is an inline table.
const FORMS: &[(&str, &[Form])] = &[
    (
        "soil.layers.py",
        &[
            Form {
                tag: "api-sand",
                keys: &[
                    ("friction_angle", "deg"),
                    ("effective_unit_weight", "N/m3"),
                    ("subgrade_modulus", "N/m3"),
                    ("loading", "\"cyclic\" | \"static\""),
                ],
            },
            Form {
                tag: "matlock-clay",
                keys: &[
                    ("undrained_shear_strength", "Pa"),
                    ("effective_unit_weight", "N/m3"),
                    ("epsilon50", "-"),
                    ("j", "-"),
                    ("loading", "\"cyclic\" | \"static\""),
                    ("curve", "\"points\" | \"cube-root\""),
                ],
            },
            Form {
                tag: "table",
                keys: &[("depths", "m"), ("y", "m"), ("p", "N/m, one row per depth")],
            },
            Form {
                tag: "linear",
                keys: &[("modulus", "N/m2")],
            },
            Form {
                tag: "pisa-sand",
                keys: &[
                    ("relative_density", "fraction"),
                    ("g0", "Pa, value or [top, bottom]"),
                    ("effective_unit_weight", "N/m3"),
                ],
            },
            Form {
                tag: "pisa-clay",
                keys: &[
                    ("undrained_shear_strength", "Pa, value or [top, bottom]"),
                    ("g0", "Pa, value or [top, bottom]"),
                ],
            },
            Form {
                tag: "pisa",
                keys: &[
                    ("normalisation", "\"sand\" | \"clay\""),
                    ("g0", "Pa"),
                    ("effective_unit_weight", "N/m3, sand"),
                    ("undrained_shear_strength", "Pa, clay"),
                    ("lateral", "{ x_u, k, n, y_u }"),
                    ("moment", "same"),
                    ("base_shear", "same"),
                    ("base_moment", "same"),
                ],
            },
        ],
    ),
    (
        "soil.layers.py.lateral",
        &[Form {
            tag: "",
            keys: &[("x_u", ""), ("k", ""), ("n", ""), ("y_u", "")],
        }],
    ),
    (
        "soil.layers.py.moment",
        &[Form {
            tag: "",
            keys: &[("x_u", ""), ("k", ""), ("n", ""), ("y_u", "")],
        }],
    ),
    (
        "soil.layers.py.base_shear",
        &[Form {
            tag: "",
            keys: &[("x_u", ""), ("k", ""), ("n", ""), ("y_u", "")],
        }],
    ),
    (
        "soil.layers.py.base_moment",
        &[Form {
            tag: "",
            keys: &[("x_u", ""), ("k", ""), ("n", ""), ("y_u", "")],
        }],
    ),
    (
        "damping.rayleigh",
        &[
            Form {
                tag: "",
                keys: &[("alpha", "1/s"), ("beta", "s")],
            },
            Form {
                tag: "",
                keys: &[("ratio", "-"), ("f1", "Hz"), ("f2", "Hz")],
            },
        ],
    ),
    (
        "solver.integrator",
        &[
            Form {
                tag: "newmark",
                keys: &[("beta", ""), ("gamma", "")],
            },
            Form {
                tag: "hht",
                keys: &[("alpha", "in [-1/3, 0]")],
            },
            Form {
                tag: "generalized-alpha",
                keys: &[("rho_inf", "in [0, 1]")],
            },
        ],
    ),
];

/// The comment of a key that the tables above do not document; the unit test makes sure
/// no printed model contains it.
const UNDOCUMENTED: &str = "(undocumented key)";

impl Model {
    /// The model as TOML with a comment on every key (what `fom-sim model` prints).
    /// Parsing the text gives back the same model.
    pub fn to_commented_toml(&self) -> String {
        let mut s = String::from(
            "# fom-sim model: a monopile on p-y springs. SI units throughout.\n\
             # Coordinates: z up, node 1 at the mudline (z = 0), the last node at the toe.\n\
             # Every key may be omitted; it then takes the value shown here for the default model.\n\n",
        );
        let root = match Value::try_from(self) {
            Ok(Value::Table(t)) => t,
            // A struct of plain fields always serialises to a table.
            _ => unreachable!("a Model serialises to a TOML table"),
        };
        for (i, section) in ["pile", "soil", "damping", "solver"].iter().enumerate() {
            if i > 0 {
                s.push('\n');
            }
            let _ = writeln!(s, "[{section}]");
            let Some(Value::Table(table)) = root.get(*section) else {
                continue;
            };
            print_keys(&mut s, section, table);
            if let Some(Value::Array(layers)) = table.get("layers") {
                for layer in layers {
                    let Value::Table(layer) = layer else { continue };
                    s.push_str(
                        "\n# Layers tile the pile from the mudline down (depths in m below mudline).\n\
                         [[soil.layers]]\n",
                    );
                    print_keys(&mut s, "soil.layers", layer);
                }
            }
        }
        s
    }
}

/// Prints the scalar and inline-table keys of `table` (path `prefix`): documented ones in
/// the order of [`KEYS`], then any others. Arrays of tables are left to the caller.
fn print_keys(s: &mut String, prefix: &str, table: &Table) {
    let is_nested = |v: &Value| matches!(v, Value::Array(a) if a.iter().any(Value::is_table));
    let documented = KEYS.iter().filter_map(|(path, doc)| {
        let key = path.strip_prefix(prefix)?.strip_prefix('.')?;
        (!key.contains('.')).then_some((key, *doc))
    });
    let mut printed = Vec::new();
    for (key, doc) in documented {
        if let Some(v) = table.get(key) {
            if !is_nested(v) {
                let path = format!("{prefix}.{key}");
                print_forms(s, key, &path);
                kv(s, key, &render(&path, v), doc);
            }
            printed.push(key);
        }
    }
    for (key, v) in table {
        if !printed.contains(&key.as_str()) && !is_nested(v) {
            kv(s, key, &render(&format!("{prefix}.{key}"), v), UNDOCUMENTED);
        }
    }
}

fn kv(s: &mut String, key: &str, value: &str, comment: &str) {
    let line = format!("{key} = {value}");
    let _ = writeln!(s, "{line:<34} # {comment}");
}

/// The forms of `path`, one per entry: `tag { key (unit), ... }`.
fn forms_lines(path: &str) -> Vec<String> {
    let forms = FORMS
        .iter()
        .find(|(p, _)| *p == path)
        .map_or(&[][..], |(_, f)| *f);
    forms
        .iter()
        .map(|form| {
            let keys: Vec<String> = form
                .keys
                .iter()
                .map(|(k, unit)| {
                    if unit.is_empty() {
                        k.to_string()
                    } else {
                        format!("{k} ({unit})")
                    }
                })
                .collect();
            let tag = if form.tag.is_empty() {
                String::new()
            } else {
                format!("{} ", form.tag)
            };
            format!("{tag}{{ {} }}", keys.join(", "))
        })
        .collect()
}

/// Comment lines listing the forms of `path` (nothing for a key without forms): on one line
/// when it is short, else one form per line.
fn print_forms(s: &mut String, key: &str, path: &str) {
    let lines = forms_lines(path);
    let one = lines.join(" | ");
    if one.is_empty() {
        return;
    }
    if one.len() + key.len() <= 96 {
        let _ = writeln!(s, "# {key}: {one}");
    } else {
        let pad = " ".repeat(key.len() + 2);
        for (k, line) in lines.iter().enumerate() {
            if k == 0 {
                let _ = writeln!(s, "# {key}: {line}");
            } else {
                let _ = writeln!(s, "# {pad}{line}");
            }
        }
    }
}

/// A value in TOML syntax; floats read back to the same bits, inline tables list `type`
/// first and then their keys in the order of their [`FORMS`] entry.
fn render(path: &str, v: &Value) -> String {
    match v {
        Value::Float(x) => float(*x),
        Value::Array(items) => {
            let items: Vec<String> = items.iter().map(|x| render(path, x)).collect();
            format!("[{}]", items.join(", "))
        }
        Value::Table(t) => {
            let order = form_of(path, t).map_or(&[][..], |f| f.keys);
            let mut keys: Vec<&str> = Vec::new();
            if t.contains_key("type") {
                keys.push("type");
            }
            keys.extend(order.iter().map(|(k, _)| *k).filter(|k| t.contains_key(*k)));
            keys.extend(
                t.keys()
                    .map(String::as_str)
                    .filter(|k| !keys.contains(k))
                    .collect::<Vec<_>>(),
            );
            let parts: Vec<String> = keys
                .iter()
                .map(|k| format!("{k} = {}", render(&format!("{path}.{k}"), &t[*k])))
                .collect();
            format!("{{ {} }}", parts.join(", "))
        }
        other => other.to_string(),
    }
}

/// The form of the inline table `t` at `path`: by its `type` tag, or else the untagged form
/// whose keys it holds.
fn form_of(path: &str, t: &Table) -> Option<&'static Form> {
    let forms = FORMS.iter().find(|(p, _)| *p == path)?.1;
    match t.get("type") {
        Some(Value::String(tag)) => forms.iter().find(|f| f.tag == tag),
        _ => forms
            .iter()
            .find(|f| f.keys.iter().any(|(k, _)| t.contains_key(*k))),
    }
}

/// A float in TOML syntax that reads back to the same bits.
fn float(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E', 'n', 'i']) {
        s
    } else {
        format!("{s}.0")
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::super::*;
    use super::{forms_lines, FORMS, KEYS, UNDOCUMENTED};

    fn parse(text: &str) -> Result<Model> {
        Model::from_toml_str(text, Path::new("m.toml"))
    }

    /// A model that uses every documented variant: Euler-Bernoulli, lumped, radial, every
    /// p-y law, direct Rayleigh coefficients, generalised-α.
    fn every_variant() -> Vec<Model> {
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
                    curve: ClayCurve::CubeRoot,
                },
            },
            Layer {
                top: 10.0,
                bottom: 20.0,
                py: PyLaw::Table {
                    depths: vec![10.0, 20.0],
                    y: vec![0.0, 0.01, 0.1],
                    p: vec![vec![0.0, 1e5, 2e5], vec![0.0, 3e5, 4e5]],
                },
            },
            Layer {
                top: 20.0,
                bottom: 30.0,
                py: PyLaw::Linear { modulus: 1e8 },
            },
        ];
        other.damping.rayleigh = Rayleigh::coefficients(0.1, 1e-3);
        other.solver.integrator = Integrator::GeneralizedAlpha { rho_inf: 0.8 };
        let mut pisa = Model::default();
        pisa.soil.layers = vec![
            Layer {
                top: 0.0,
                bottom: 10.0,
                py: PyLaw::PisaSand(PisaSand {
                    relative_density: 0.75,
                    g0: Profile::Linear([20e6, 60e6]),
                    effective_unit_weight: 10e3,
                }),
            },
            Layer {
                top: 10.0,
                bottom: 20.0,
                py: PyLaw::PisaClay(PisaClay {
                    undrained_shear_strength: Profile::Constant(100e3),
                    g0: Profile::Linear([50e6, 60e6]),
                }),
            },
            Layer {
                top: 20.0,
                bottom: 30.0,
                py: PyLaw::Pisa(Box::new(Pisa {
                    normalisation: PisaNormalisation::Clay,
                    g0: Profile::Constant(80e6),
                    effective_unit_weight: None,
                    undrained_shear_strength: Some(Profile::Linear([150e3, 200e3])),
                    lateral: ConicProfile {
                        x_u: Profile::Constant(240.0),
                        k: Profile::Linear([8.0, 6.0]),
                        n: Profile::Constant(0.9),
                        y_u: Profile::Constant(10.0),
                    },
                    moment: ConicProfile {
                        x_u: Profile::Constant(0.2),
                        k: Profile::Constant(1.2),
                        n: Profile::Constant(0.0),
                        y_u: Profile::Constant(0.15),
                    },
                    base_shear: ConicProfile {
                        x_u: Profile::Constant(235.0),
                        k: Profile::Constant(1.6),
                        n: Profile::Constant(0.78),
                        y_u: Profile::Constant(0.55),
                    },
                    base_moment: ConicProfile {
                        x_u: Profile::Constant(173.0),
                        k: Profile::Constant(0.2),
                        n: Profile::Constant(0.74),
                        y_u: Profile::Constant(0.55),
                    },
                })),
            },
        ];
        let mut newmark = Model::default();
        newmark.solver.integrator = Integrator::Newmark {
            beta: 0.25,
            gamma: 0.5,
        };
        vec![Model::default(), other, newmark, pisa]
    }

    #[test]
    fn commented_toml_round_trips_and_documents_every_key() {
        for m in every_variant() {
            let text = m.to_commented_toml();
            assert_eq!(parse(&text).unwrap(), m, "{text}");
            assert!(!text.contains(UNDOCUMENTED), "{text}");
        }
    }

    #[test]
    fn default_model_prints_as_documented() {
        // A spot check of the layout against hand-written lines: padding, float syntax,
        // inline-table order, generated form lists.
        let text = Model::default().to_commented_toml();
        for line in [
            "[pile]\nlength = 30.0                      # embedded length (m)\n",
            "youngs_modulus = 210000000000.0    # Young's modulus (Pa)\n",
            "py = { type = \"api-sand\", friction_angle = 35.0, effective_unit_weight = 10000.0, \
             subgrade_modulus = 25000000.0, loading = \"cyclic\" }",
            "# rayleigh: { alpha (1/s), beta (s) } | { ratio (-), f1 (Hz), f2 (Hz) }\n\
             rayleigh = { ratio = 0.02, f1 = 3.0, f2 = 14.0 }",
            "# py: api-sand { friction_angle (deg), effective_unit_weight (N/m3), \
             subgrade_modulus (N/m3), loading (\"cyclic\" | \"static\") }\n\
             #     matlock-clay {",
            "integrator = { type = \"hht\", alpha = -0.05 }",
            "tolerance = 1e-8 ",
        ] {
            assert!(text.contains(line), "missing {line:?} in\n{text}");
        }
    }

    #[test]
    fn readme_names_every_key() {
        // The README's model-file section is the user's reference: every key the printer
        // documents must appear there too.
        let readme = include_str!("../../README.md");
        let section = readme
            .split("## Model file")
            .nth(1)
            .and_then(|s| s.split("\n## ").next())
            .expect("README has a model-file section");
        let mut keys: Vec<&str> = KEYS
            .iter()
            .map(|(p, _)| p.rsplit('.').next().unwrap_or(p))
            .collect();
        for (_, forms) in FORMS {
            for f in *forms {
                keys.extend(f.keys.iter().map(|(k, _)| *k));
                if !f.tag.is_empty() {
                    keys.push(f.tag);
                }
            }
        }
        for k in keys {
            assert!(section.contains(k), "README model-file section lacks `{k}`");
        }
        assert_eq!(forms_lines("soil.layers.py").len(), 7);
    }
}
