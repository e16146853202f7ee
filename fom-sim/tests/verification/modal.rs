//! Natural frequencies of the linearised system against beam theory, from a generalised
//! symmetric eigenproblem K φ = ω² M φ solved densely (nalgebra) on the assembled matrices.

use fom_sim::assembly::{System, PSI, W};
use fom_sim::model::{BeamTheory, MassKind};
use nalgebra::{DMatrix, SymmetricEigen};

use crate::common::{linear_soil_model, rel};

/// Frequencies (Hz), ascending, of one bending plane of `system`'s K x = ω² M x with the
/// unknowns in `fixed` removed (clamped), K = beam + `spring_scale` × initial spring tangents.
fn plane_frequencies(system: &System, fixed: &[usize], with_springs: bool) -> Vec<f64> {
    let d = system.dofs;
    let k_band = if with_springs {
        system.initial_stiffness()
    } else {
        system.stiffness.clone()
    };
    let free: Vec<usize> = (0..d.nodes)
        .flat_map(|i| [d.index(0, i, W), d.index(0, i, PSI)])
        .filter(|i| !fixed.contains(i))
        .collect();
    let n = free.len();
    let k = DMatrix::from_fn(n, n, |a, b| k_band.get(free[a], free[b]));
    let m = DMatrix::from_fn(n, n, |a, b| system.mass.get(free[a], free[b]));
    // M = L Lᵀ; L⁻¹ K L⁻ᵀ has the same eigenvalues ω².
    let l = m
        .cholesky()
        .expect("consistent mass is positive definite")
        .l();
    let li = l.clone().try_inverse().expect("invertible");
    let a = &li * k * li.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let mut w2: Vec<f64> = SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
    w2.sort_by(f64::total_cmp);
    w2.iter()
        .map(|v| v.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
        .collect()
}

#[test]
fn euler_bernoulli_cantilever_matches_beam_theory() {
    // Clamped at the toe (node 31), free at the mudline, no soil: fₙ = (βₙL)²/(2π)·√(EI/(ρA L⁴))
    // with β₁L = 1.875104, β₂L = 4.694091, β₃L = 7.854757. f1 = 10.71 Hz for the study's tube.
    let mut model = linear_soil_model(0.0, BeamTheory::EulerBernoulli, 30);
    model.pile.mass = MassKind::Consistent;
    let s = System::new(&model).unwrap();
    let toe = s.dofs.nodes - 1;
    let f = plane_frequencies(
        &s,
        &[s.dofs.index(0, toe, W), s.dofs.index(0, toe, PSI)],
        false,
    );
    let p = &model.pile;
    let base = (p.bending_stiffness() / (p.density * p.area() * p.length.powi(4))).sqrt()
        / (2.0 * std::f64::consts::PI);
    let exact: Vec<f64> = [1.875104f64, 4.694091, 7.854757]
        .iter()
        .map(|b| b * b * base)
        .collect();
    println!("cantilever FE {:?} vs theory {exact:?}", &f[..3]);
    assert!((exact[0] - 10.7).abs() < 0.05, "{}", exact[0]);
    for (fe, th) in f.iter().zip(&exact) {
        assert!(rel(*fe, *th) < 0.01, "{fe} vs {th}");
    }
}

#[test]
fn timoshenko_cantilever_is_lower_and_converges() {
    // Shear deformation and rotary inertia lower every frequency of this stocky tube
    // (L/D ≈ 3); refinement converges (the 60- and 120-element results agree to 0.1 %).
    let freq = |beam, elements| {
        let s = System::new(&linear_soil_model(0.0, beam, elements)).unwrap();
        let toe = s.dofs.nodes - 1;
        plane_frequencies(
            &s,
            &[s.dofs.index(0, toe, W), s.dofs.index(0, toe, PSI)],
            false,
        )
    };
    let eb = freq(BeamTheory::EulerBernoulli, 30);
    let t60 = freq(BeamTheory::Timoshenko, 60);
    let t120 = freq(BeamTheory::Timoshenko, 120);
    println!("Timoshenko cantilever f1..3: {:?}", &t120[..3]);
    for i in 0..3 {
        assert!(t120[i] < eb[i]);
        assert!(
            rel(t60[i], t120[i]) < 1e-3,
            "mode {i}: {} {}",
            t60[i],
            t120[i]
        );
    }
}

#[test]
fn default_model_modes_on_the_initial_soil_stiffness() {
    // The linearised default model (free pile on the initial p-y tangents). Compared against
    // the same computation at twice the mesh density: the 30-element model's first three
    // modes are converged to 1 %, and they lie in the 3–14 Hz band the solver defaults are
    // chosen for (README).
    let f30 = {
        let s = System::new(&fom_sim::Model::default()).unwrap();
        plane_frequencies(&s, &[], true)
    };
    let f60 = {
        let mut m = fom_sim::Model::default();
        m.pile.elements = 60;
        let s = System::new(&m).unwrap();
        plane_frequencies(&s, &[], true)
    };
    println!("default model f1..4 (Hz): {:?}", &f30[..4]);
    for i in 0..3 {
        assert!(
            rel(f30[i], f60[i]) < 0.01,
            "mode {i}: {} {}",
            f30[i],
            f60[i]
        );
    }
    assert!(f30[0] > 3.0 && f30[0] < 14.0, "{:?}", &f30[..3]);
}
