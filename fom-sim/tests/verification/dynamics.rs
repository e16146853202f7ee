//! Time integration: order of accuracy in dt, energy conservation and dissipation.

use fom_sim::assembly::{Springs, System};
use fom_sim::integrator::Dynamics;
use fom_sim::model::{BeamTheory, Integrator, Rayleigh};
use fom_sim::newton::Convergence;
use fom_sim::{simulate, LoadHistory, Model};

use crate::common::linear_soil_model;

/// A smooth load history sampled every 0.01 s (the coarsest step below, so every step ends
/// on a sample): a thrust rising over 0.5 s plus a 2 Hz component, 1.5 s long.
fn smooth_loads() -> LoadHistory {
    let n = 151;
    let mut h = LoadHistory::zeros(n, 0.01);
    for i in 0..n {
        let t = h.time[i];
        let ramp = if t < 0.5 {
            (std::f64::consts::PI * t / 0.5).sin().powi(2)
        } else {
            1.0
        };
        let wave = (2.0 * std::f64::consts::PI * 2.0 * t).sin();
        h.fx[i] = 8e6 * ramp + 2e6 * wave;
        h.my[i] = 250e6 * ramp + 50e6 * wave;
        h.fy[i] = 3e6 * ramp * wave;
        h.mx[i] = -90e6 * ramp * wave;
    }
    h
}

fn head_history(model: &Model, loads: &LoadHistory) -> Vec<f64> {
    let r = simulate(model, loads).unwrap();
    let mut v = r.column("x1").unwrap();
    v.extend(r.column("y1").unwrap());
    v
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn integrators_are_second_order_in_dt() {
    // Nonlinear default soil, smooth loads; error of the pile-head history (x1, y1 at every
    // 0.01 s) against a run at 1/64 of the coarsest step (its own error is ~4000× smaller).
    // dt = 0.01 is not yet asymptotic for the 50 Hz mode (ratio 3.4), so the steps are 5, 2.5
    // and 1.25 ms. Halving dt must cut the error by 4 (second order): ratio within 3.5–4.6.
    let loads = smooth_loads();
    for integrator in [
        Integrator::Newmark {
            beta: 0.25,
            gamma: 0.5,
        },
        Integrator::Hht { alpha: -0.05 },
        Integrator::GeneralizedAlpha { rho_inf: 0.8 },
    ] {
        let run = |dt: f64| {
            let mut m = Model::default();
            m.solver.integrator = integrator;
            m.solver.tolerance = 1e-12;
            m.solver.dt = dt;
            m.solver.output_dt = 0.01;
            head_history(&m, &loads)
        };
        let reference = run(0.005 / 64.0);
        let errors: Vec<f64> = [0.005, 0.0025, 0.00125]
            .iter()
            .map(|&dt| max_diff(&run(dt), &reference))
            .collect();
        let ratios = [errors[0] / errors[1], errors[1] / errors[2]];
        println!("{integrator:?}: errors {errors:?}, ratios {ratios:?}");
        assert!(
            ratios.iter().all(|r| *r > 3.5 && *r < 4.6),
            "{integrator:?}: {ratios:?}"
        );
    }
}

fn energy(system: &System, springs: &Springs, u: &[f64], v: &[f64]) -> f64 {
    // ½ vᵀ M v + ½ uᵀ K u + ½ Σ k y² (linear springs of modulus k).
    let n = u.len();
    let (mut mv, mut ku) = (vec![0.0; n], vec![0.0; n]);
    system.mass.mul(&mut mv, v);
    system.stiffness.mul(&mut ku, u);
    let mut e = 0.5
        * (v.iter().zip(&mv).map(|(a, b)| a * b).sum::<f64>()
            + u.iter().zip(&ku).map(|(a, b)| a * b).sum::<f64>());
    for (b, &[ix, iy]) in springs.backbones.iter().zip(&springs.index) {
        let k = b.initial_stiffness();
        e += 0.5 * k * (u[ix] * u[ix] + u[iy] * u[iy]);
    }
    e
}

fn free_vibration(integrator: Integrator) -> Vec<f64> {
    // Linear springs, no damping; a 0.1 s force/moment pulse, then 300 steps of free
    // vibration whose energy is recorded.
    let mut m = linear_soil_model(100e6, BeamTheory::Timoshenko, 30);
    m.damping.rayleigh = Rayleigh::coefficients(0.0, 0.0);
    m.solver.integrator = integrator;
    let conv = Convergence {
        tolerance: 1e-12,
        force_n: 1e7,
        moment_nm: 1e8,
        max_iterations: 10,
    };
    let mut d = Dynamics::new(&m, [0.0; 4], conv).unwrap();
    let pulse = |t: f64| {
        if t <= 0.1 + 1e-9 {
            [5e6, 2e6, -60e6, 150e6]
        } else {
            [0.0; 4]
        }
    };
    let dt = 0.01;
    let mut e = Vec::new();
    for k in 1..=320 {
        d.advance(dt, &pulse).unwrap();
        d.t = k as f64 * dt;
        if k > 20 {
            e.push(energy(&d.system, &d.system.springs, &d.u, &d.v));
        }
    }
    e
}

#[test]
fn average_acceleration_conserves_energy_in_free_vibration() {
    // Newmark β = 1/4, γ = 1/2 conserves the energy of a linear undamped system exactly;
    // what remains is rounding (and the 1e-12 Newton tolerance), far below 1e-9.
    let e = free_vibration(Integrator::Newmark {
        beta: 0.25,
        gamma: 0.5,
    });
    let spread = e.iter().fold(0.0f64, |m, v| m.max((v - e[0]).abs())) / e[0];
    println!("energy {:e} J, relative drift {spread:e}", e[0]);
    assert!(e[0] > 0.0 && spread < 1e-9, "{spread}");
}

#[test]
fn hht_and_generalized_alpha_dissipate() {
    // With ρ∞ < 1 every mode's amplification factor is below one, so the free vibration
    // decays. (The physical energy ½vᵀMv + ½uᵀKu is not monotone step by step for these
    // schemes, so the test compares its envelope: the peak over the last 100 steps against
    // the peak over the first 100.)
    for integrator in [
        Integrator::Hht { alpha: -0.1 },
        Integrator::GeneralizedAlpha { rho_inf: 0.6 },
    ] {
        let e = free_vibration(integrator);
        let peak = |s: &[f64]| s.iter().fold(0.0f64, |m, v| m.max(*v));
        let (first, last) = (peak(&e[..100]), peak(&e[e.len() - 100..]));
        println!("{integrator:?}: energy peak {first:e} → {last:e}");
        assert!(last < 0.99 * first, "{integrator:?}: {first} → {last}");
    }
}

#[test]
fn simulate_starts_at_rest_and_samples_at_output_dt() {
    let loads = smooth_loads();
    let r = simulate(&Model::default(), &loads).unwrap();
    assert_eq!(r.rows(), 76); // 1.5 s at 0.02 s, t = 0 included
    assert!(r.row(0).iter().all(|v| *v == 0.0));
    for (i, t) in r.time.iter().enumerate() {
        assert!((t - 0.02 * i as f64).abs() < 1e-12);
    }
}

#[test]
fn masing_springs_dissipate_energy_and_elastic_ones_do_not() {
    // Five load cycles at 0.2 Hz with a cosine ramp up and down, then rest: the work the
    // pile does on the springs of node 3, ∮ p dy (trapezoidal rule on the 50 Hz output), is
    // zero for a nonlinear-elastic spring (a potential) up to the rule's O(dt²) error, and
    // positive for Masing hysteresis (the loop area).
    let n = 3001;
    let mut loads = LoadHistory::zeros(n, 0.01);
    for i in 0..n {
        let t = loads.time[i];
        let env = if t < 25.0 {
            (std::f64::consts::PI * t / 25.0).sin().powi(2)
        } else {
            0.0
        };
        let s = (2.0 * std::f64::consts::PI * 0.2 * t).sin();
        loads.fx[i] = 12e6 * env * s;
        loads.my[i] = 360e6 * env * s;
    }
    let options = fom_sim::Options {
        outputs: fom_sim::Outputs {
            rotations: true,
            spring_forces: true,
        },
    };
    let mut work = Vec::new();
    for unloading in [
        fom_sim::model::Unloading::Elastic,
        fom_sim::model::Unloading::Masing,
    ] {
        let mut m = Model::default();
        m.soil.unloading = unloading;
        let (r, _) = fom_sim::simulate_with(&m, &loads, &options, &mut |_| {}).unwrap();
        assert_eq!(r.columns.len(), 4 * 31 + 2 * 31);
        let (y, p) = (r.column("x3").unwrap(), r.column("px3").unwrap());
        let w: f64 = (1..y.len())
            .map(|i| 0.5 * (p[i] + p[i - 1]) * (y[i] - y[i - 1]))
            .sum();
        let peak = p.iter().fold(0.0f64, |a, b| a.max(b.abs()))
            * y.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        println!("{unloading:?}: ∮p dy = {w:e} J (peak p·y {peak:e})");
        work.push((w, peak));
    }
    let ((we, pe), (wm, _)) = (work[0], work[1]);
    assert!(we.abs() < 1e-3 * pe, "elastic: {we} vs {pe}");
    assert!(wm > 0.05 * pe, "Masing dissipates: {wm} vs {pe}");
}
