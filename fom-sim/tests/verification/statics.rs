//! Nonlinear static solutions: equilibrium checked independently of the solver, monotone
//! pushover, x/y symmetry, radial isotropy, Masing permanent set.

use fom_sim::assembly::{System, W};
use fom_sim::model::{Coupling, Unloading};
use fom_sim::pushover::{pushover, solve_static, Static};
use fom_sim::Model;

use crate::common::rel;

#[test]
fn residual_of_the_converged_state_is_below_tolerance() {
    // Recompute R = F − K u − f_s(u) from the assembled beam matrix and the backbones
    // directly (not through the Newton workspace) at the converged state.
    let model = Model::default();
    let loads = [8e6, 3e6, -90e6, 250e6];
    let mut s = Static::new(&model, loads).unwrap();
    let e = s.advance_to(1.0, loads).unwrap();
    let sys = System::new(&model).unwrap();
    let u = s.unknowns().to_vec();
    let mut r = vec![0.0; u.len()];
    sys.stiffness.mul(&mut r, &u);
    let mut f = vec![0.0; u.len()];
    sys.load_vector(&mut f, loads);
    for (ri, fi) in r.iter_mut().zip(&f) {
        *ri = fi - *ri;
    }
    for (i, b) in sys.springs.backbones.iter().enumerate() {
        for plane in 0..2 {
            let k = sys.dofs.index(plane, i, W);
            r[k] -= b.eval(u[k]).0;
        }
    }
    // Scales as the solver's: force 8.5 MN (|F|) vs moment/D = 28 MN; moment 266 MN·m.
    let force_scale = (8e6f64.hypot(3e6)).max(90e6f64.hypot(250e6) / 9.5);
    let moment_scale = 90e6f64.hypot(250e6).max(force_scale * 9.5);
    let worst = r
        .iter()
        .enumerate()
        .map(|(i, v)| {
            v.abs()
                / if sys.dofs.is_rotation(i) {
                    moment_scale
                } else {
                    force_scale
                }
        })
        .fold(0.0, f64::max);
    println!("independent residual {worst:e}, solver's {:e}", e.residual);
    assert!(worst <= model.solver.tolerance, "{worst}");
    // The head moved with the loads: +fx/+my → +x; +fy/−mx → +y.
    assert!(e.nodes[0][0] > 0.0 && e.nodes[0][1] > 0.0);
}

#[test]
fn pushover_is_monotone_and_softening() {
    let curve = pushover(&Model::default(), [20e6, 0.0, 0.0, 600e6], 40).unwrap();
    assert_eq!(curve[0].nodes[0][0], 0.0);
    let mut last_secant = f64::INFINITY;
    for w in curve.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(
            b.nodes[0][0] > a.nodes[0][0],
            "head displacement rises with the load"
        );
        // Tangent stiffness of the curve falls as the soil yields.
        let secant = (b.loads[0] - a.loads[0]) / (b.nodes[0][0] - a.nodes[0][0]);
        assert!(
            secant <= last_secant * (1.0 + 1e-9),
            "{secant} after {last_secant}"
        );
        last_secant = secant;
    }
    let first = curve[1].loads[0] / curve[1].nodes[0][0];
    println!(
        "pushover head: {} m at 20 MN / 600 MN·m; stiffness {first:e} → {last_secant:e} N/m",
        curve[40].nodes[0][0]
    );
    assert!(
        last_secant < 0.5 * first,
        "the soil must yield noticeably at these loads"
    );
}

#[test]
fn x_and_y_are_symmetric() {
    // The y-direction twin of a load (fx, my) is (fy, −mx): the responses are identical.
    let m = Model::default();
    let ex = solve_static(&m, [6e6, 0.0, 0.0, 200e6], 4).unwrap();
    let ey = solve_static(&m, [0.0, 6e6, -200e6, 0.0], 4).unwrap();
    for (a, b) in ex.nodes.iter().zip(&ey.nodes) {
        assert!(
            (a[0] - b[1]).abs() <= 1e-12 * ex.nodes[0][0].abs(),
            "ux {} uy {}",
            a[0],
            b[1]
        );
        assert!(
            (a[3] + b[2]).abs() <= 1e-12 * ex.nodes[0][3].abs(),
            "θy {} θx {}",
            a[3],
            b[2]
        );
        assert_eq!((a[1], a[2]), (0.0, 0.0));
    }
}

#[test]
fn radial_springs_are_isotropic() {
    // Radial coupling: a load at 30° from x gives the x-load's response rotated by 30°.
    let mut m = Model::default();
    m.soil.coupling = Coupling::Radial;
    let (h, mo) = (6e6, 200e6);
    let ex = solve_static(&m, [h, 0.0, 0.0, mo], 4).unwrap();
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let er = solve_static(&m, [h * c, h * s, -mo * s, mo * c], 4).unwrap();
    for (a, b) in ex.nodes.iter().zip(&er.nodes) {
        let scale = ex.nodes[0][0].abs();
        assert!((b[0] - a[0] * c).abs() < 1e-9 * scale && (b[1] - a[0] * s).abs() < 1e-9 * scale);
    }
    // Along an axis, radial and uncoupled springs are the same springs.
    let eu = solve_static(&Model::default(), [h, 0.0, 0.0, mo], 4).unwrap();
    assert!(rel(eu.nodes[0][0], ex.nodes[0][0]) < 1e-9);
}

#[test]
fn masing_leaves_a_permanent_set_and_elastic_does_not() {
    // Load to 600 MN·m-equivalent and back to zero: the elastic backbone returns to rest;
    // Masing unloading leaves a residual head displacement in the loading direction.
    let peak = [20e6, 0.0, 0.0, 600e6];
    for unloading in [Unloading::Elastic, Unloading::Masing] {
        let mut m = Model::default();
        m.soil.unloading = unloading;
        let mut s = Static::new(&m, peak).unwrap();
        for k in 1..=10 {
            s.advance_to(k as f64 / 10.0, peak).unwrap();
        }
        let top = s.advance_to(1.0, peak).unwrap().nodes[0][0];
        let mut rest = 0.0;
        for k in (0..10).rev() {
            rest = s.advance_to(k as f64 / 10.0, peak).unwrap().nodes[0][0];
        }
        println!("{unloading:?}: peak {top:e} m, after unloading {rest:e} m");
        match unloading {
            // Back at zero load to within what the Newton tolerance allows: tolerance × force
            // scale (600 MN·m / 9.5 m) over the head's initial stiffness (3.7e8 N/m, above).
            Unloading::Elastic => assert!(rest.abs() < m.solver.tolerance * 600e6 / 9.5 / 3.7e8),
            Unloading::Masing => assert!(rest > 0.01 * top, "{rest} vs {top}"),
        }
    }
}
