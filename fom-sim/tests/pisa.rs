//! The PISA soil reaction model through the whole solver: equilibrium with the moment and
//! base springs, the site-calibrated form against the rule-based one, hysteresis, and
//! validation errors naming the field.

use std::path::Path;

use fom_sim::model::Model;
use fom_sim::pushover::{pushover, Static};

const SAND: &str = r#"{ type = "pisa-sand", relative_density = 0.75, g0 = [20e6, 120e6], effective_unit_weight = 10e3 }"#;
const CLAY: &str = r#"{ type = "pisa-clay", undrained_shear_strength = 200e3, g0 = 80e6 }"#;

fn model(py: &str, soil: &str) -> Model {
    let text = format!(
        "[pile]\nelements = 30\n[soil]\n{soil}\n[[soil.layers]]\ntop = 0.0\nbottom = 30.0\npy = {py}\n"
    );
    Model::from_toml_str(&text, Path::new("pisa.toml")).unwrap()
}

fn error(text: &str) -> String {
    Model::from_toml_str(text, Path::new("pisa.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn rigid_body_balance_includes_the_moment_and_base_springs() {
    // At equilibrium the residual vanishes along the beam's rigid modes, so in plane x–z
    // fx = Σ P_i (base shear in the toe's P) and my + Σ P_i z_i = Σ m_i (rotation about the
    // mudline, z_i the node depth); in plane y–z fy = Σ P_y and −mx + Σ P_y z_i = Σ m_y. The
    // distributed and base moments must carry a real share of the moment.
    for py in [SAND, CLAY] {
        for coupling in ["uncoupled", "radial"] {
            let m = model(py, &format!("coupling = \"{coupling}\""));
            let (fx, fy, mx, my) = (5e6, 2e6, -6e7, 1.5e8);
            let curve = pushover(&m, [fx, fy, mx, my], 20).unwrap();
            let eq = curve.last().unwrap();
            let n = m.pile.nodes();
            let l = m.pile.element_length();
            assert!(eq.springs.len() > n, "{py}: no rotational springs");
            let lateral = &eq.springs[..n];
            let moments = &eq.springs[n..];
            let sum = |k: usize| lateral.iter().map(|p| p[k]).sum::<f64>();
            let lever = |k: usize| {
                lateral
                    .iter()
                    .enumerate()
                    .map(|(i, p)| p[k] * i as f64 * l)
                    .sum::<f64>()
            };
            let rot = |k: usize| moments.iter().map(|p| p[k]).sum::<f64>();
            let tol = 1e-6;
            assert!((sum(0) - fx).abs() < tol * fx, "{py} {coupling}");
            assert!((sum(1) - fy).abs() < tol * fx, "{py} {coupling}");
            assert!((my + lever(0) - rot(0)).abs() < tol * my, "{py} {coupling}");
            assert!(
                (-mx + lever(1) - rot(1)).abs() < tol * my,
                "{py} {coupling}"
            );
            assert!(rot(0) > 0.05 * my, "{py} {coupling}: {} of {my}", rot(0));
        }
    }
}

#[test]
fn site_calibrated_form_with_the_dunkirk_parameters_matches_pisa_sand() {
    // The Dunkirk sand parameters are linear in depth for this pile, so a `pisa` table
    // with their values at the layer's top and bottom reproduces `pisa-sand` exactly.
    let (dr, d, l): (f64, f64, f64) = (0.75, 9.5, 30.0);
    let (ld, top, bottom) = (l / d, 0.0, 1.0);
    let k = |z_d: f64| 8.731 - 0.6982 * dr - 0.9178 * z_d;
    let pu = |z_l: f64| 0.3667 + 25.89 * dr + (0.3375 - 8.9 * dr) * z_l;
    let mu = |z_l: f64| 0.2605 + (-0.1989 + 0.2019 * dr) * z_l;
    let custom = format!(
        "{{ type = \"pisa\", normalisation = \"sand\", g0 = [20e6, 120e6], \
         effective_unit_weight = 10e3, \
         lateral = {{ x_u = {}, k = [{}, {}], n = {}, y_u = [{}, {}] }}, \
         moment = {{ x_u = [{}, {}], k = 17.0, n = 0.0, y_u = [{}, {}] }}, \
         base_shear = {{ x_u = {}, k = {}, n = {}, y_u = {} }}, \
         base_moment = {{ x_u = 44.89, k = 0.3515, n = {}, y_u = {} }} }}",
        146.1 - 92.11 * dr,
        k(top),
        k(ld),
        0.917 + 0.06193 * dr,
        pu(top),
        pu(bottom),
        mu(top) / 17.0,
        mu(bottom) / 17.0,
        mu(top),
        mu(bottom),
        0.5150 + 2.883 * dr + (0.1695 - 0.7018 * dr) * ld,
        6.505 - 2.985 * dr + (-0.007969 - 0.4299 * dr) * ld,
        0.09978 + 0.7974 * dr + (0.004994 - 0.07005 * dr) * ld,
        0.09952 + 0.7996 * dr + (0.03988 - 0.1606 * dr) * ld,
        0.3 + 0.4986 * dr,
        0.09981 + 0.3710 * dr + (0.01998 - 0.09041 * dr) * ld,
    );
    let loads = [5e6, 0.0, 0.0, 1.5e8];
    let a = pushover(&model(SAND, ""), loads, 10).unwrap();
    let b = pushover(&model(&custom, ""), loads, 10).unwrap();
    let (ua, ub) = (a.last().unwrap().nodes[0][0], b.last().unwrap().nodes[0][0]);
    assert!(ua > 0.0 && (ua - ub).abs() < 1e-9 * ua, "{ua} {ub}");
}

#[test]
fn masing_unloading_leaves_a_permanent_displacement() {
    // Load to 10 MN / 300 MN·m and back to zero: the nonlinear-elastic springs return the
    // pile to rest, the Masing springs (all four components) leave it displaced.
    for py in [SAND, CLAY] {
        let peak = [1e7, 0.0, 0.0, 3e8];
        let mut rest = Vec::new();
        for unloading in ["elastic", "masing"] {
            let m = model(py, &format!("unloading = \"{unloading}\""));
            let mut s = Static::new(&m, peak).unwrap();
            let top = s.advance_to(1.0, peak).unwrap().nodes[0][0];
            let back = s.advance_to(0.0, peak).unwrap().nodes[0][0];
            assert!(top > 0.005, "{py} {unloading}: {top}");
            rest.push(back / top);
        }
        assert!(rest[0].abs() < 1e-6, "{py}: elastic {}", rest[0]);
        assert!(rest[1] > 0.02, "{py}: masing {}", rest[1]);
    }
}

#[test]
fn bad_pisa_input_names_the_field() {
    let layer = |py: &str, extra: &str| {
        format!("{extra}[[soil.layers]]\ntop = 0.0\nbottom = 30.0\npy = {py}\n")
    };
    // A percentage where a fraction is meant.
    let e = error(&layer(
        r#"{ type = "pisa-sand", relative_density = 75.0, g0 = 5e7, effective_unit_weight = 1e4 }"#,
        "",
    ));
    assert!(
        e.contains("soil.layers[0].py.relative_density") && e.contains("fraction"),
        "{e}"
    );
    let e = error(&layer(
        r#"{ type = "pisa-clay", undrained_shear_strength = [100e3, -1.0], g0 = 5e7 }"#,
        "",
    ));
    assert!(
        e.contains("soil.layers[0].py.undrained_shear_strength"),
        "{e}"
    );
    // A slender pile (L/D = 8) leaves the Cowden calibration: the distributed moment's
    // ultimate value turns negative below z/D ≈ 6.
    let e = error(&format!(
        "[pile]\nlength = 76.0\n{}",
        layer(CLAY, "").replace("bottom = 30.0", "bottom = 76.0")
    ));
    assert!(
        e.contains("soil.layers[0].py") && e.contains("calibration") && e.contains("moment"),
        "{e}"
    );
    // The site-calibrated form: the normalisation's soil quantity, a curvature out of range.
    let conic = "{ x_u = 1.0, k = 2.0, n = 0.5, y_u = 0.5 }";
    let bad_n = "{ x_u = 1.0, k = 2.0, n = 1.0, y_u = 0.5 }";
    let pisa = |norm: &str, extra: &str, moment: &str| {
        format!(
            "{{ type = \"pisa\", normalisation = \"{norm}\", g0 = 5e7{extra}, lateral = {conic}, \
             moment = {moment}, base_shear = {conic}, base_moment = {conic} }}"
        )
    };
    let e = error(&layer(&pisa("clay", "", conic), ""));
    assert!(
        e.contains("soil.layers[0].py.undrained_shear_strength") && e.contains("clay"),
        "{e}"
    );
    let e = error(&layer(
        &pisa("sand", ", effective_unit_weight = 1e4", bad_n),
        "",
    ));
    assert!(e.contains("soil.layers[0].py.moment.n"), "{e}");
    // An unknown key inside a component names itself.
    let e = error(&layer(
        &pisa(
            "sand",
            ", effective_unit_weight = 1e4",
            "{ x_u = 1.0, k = 2.0, n = 0.5, y_u = 0.5, m = 1 }",
        ),
        "",
    ));
    assert!(e.contains("pisa.toml") && e.contains("`m`"), "{e}");
}
