//! Pile-head response on a linear Winkler foundation against Hetényi's closed form for a
//! free–free beam of finite length loaded at one end.

use fom_sim::model::BeamTheory;
use fom_sim::pushover::solve_static;

use crate::common::{linear_soil_model, rel};

/// Hetényi (1946), beam of length L on a foundation of modulus k (N/m²), end force H and
/// end moment M (both driving the end the same way): end deflection and rotation. Written
/// from the general solution y = e^{λx}(A cos λx + B sin λx) + e^{−λx}(C cos λx + D sin λx),
/// λ = (k / 4EI)^{1/4}, with free-end conditions at both ends.
fn hetenyi(k: f64, ei: f64, l: f64, h: f64, m: f64) -> (f64, f64) {
    let lam = (k / (4.0 * ei)).powf(0.25);
    let x = lam * l;
    let (s, c, sh, ch) = (x.sin(), x.cos(), x.sinh(), x.cosh());
    let den = sh * sh - s * s;
    let y0 = 2.0 * h * lam / k * (sh * ch - s * c) / den
        + 2.0 * m * lam * lam / k * (sh * sh + s * s) / den;
    let t0 = 2.0 * h * lam * lam / k * (sh * sh + s * s) / den
        + 4.0 * m * lam.powi(3) / k * (sh * ch + s * c) / den;
    (y0, t0)
}

const K_S: f64 = 100e6;
const H: f64 = 10e6;
const M: f64 = 300e6;

#[test]
fn closed_form_reproduces_the_reference_figures() {
    // The reference values for the study's tube (E = 210 GPa): y0 = 36.30 mm, θ0 = 2.681e-3 rad.
    let m = linear_soil_model(K_S, BeamTheory::EulerBernoulli, 30);
    let (y0, t0) = hetenyi(K_S, m.pile.bending_stiffness(), 30.0, H, M);
    assert!((y0 * 1e3 - 36.30).abs() < 0.005, "{y0}");
    assert!((t0 * 1e3 - 2.681).abs() < 0.0005, "{t0}");
}

#[test]
fn euler_bernoulli_head_matches_hetenyi_and_converges() {
    let mut errors = Vec::new();
    for elements in [30, 60, 120] {
        let m = linear_soil_model(K_S, BeamTheory::EulerBernoulli, elements);
        let (y0, t0) = hetenyi(K_S, m.pile.bending_stiffness(), 30.0, H, M);
        // +fx and +my both push node 1 towards +x.
        let e = solve_static(&m, [H, 0.0, 0.0, M], 1).unwrap();
        let [ux, uy, tx, ty] = e.nodes[0];
        assert_eq!((uy, tx), (0.0, 0.0));
        let (ey, et) = (rel(ux, y0), rel(ty, t0));
        println!("{elements} elements: y0 {ux:.6e} ({ey:.2e}), θ0 {ty:.6e} ({et:.2e})");
        assert!(ey < 5e-3 && et < 5e-3, "{elements}: {ey} {et}");
        errors.push(ey.max(et));
    }
    // Lumping the foundation at the nodes is second order in the element length: halving
    // it must cut the error by clearly more than half.
    assert!(
        errors[1] < 0.5 * errors[0] && errors[2] < 0.5 * errors[1],
        "{errors:?}"
    );
}

#[test]
fn timoshenko_is_a_few_percent_softer() {
    let eb = solve_static(
        &linear_soil_model(K_S, BeamTheory::EulerBernoulli, 30),
        [H, 0.0, 0.0, M],
        1,
    )
    .unwrap();
    let ti = solve_static(
        &linear_soil_model(K_S, BeamTheory::Timoshenko, 30),
        [H, 0.0, 0.0, M],
        1,
    )
    .unwrap();
    let ratio = ti.nodes[0][0] / eb.nodes[0][0];
    println!("Timoshenko / Euler-Bernoulli head displacement: {ratio}");
    assert!(ratio > 1.005 && ratio < 1.10, "{ratio}");
}
