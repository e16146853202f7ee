//! A small synthetic stand-in for the FOM: a modal model of a 2-D pile with stiffening
//! (Duffing) modal springs, driven by random multi-sine mudline loads switched on at t = 0.
//!
//! It makes datasets of any size in milliseconds, so the tests can run the whole pipeline
//! (train on some cases, free-run a held-out one) and check that the ROM really learns
//! nonlinear dynamics; it is not a model of the monopile.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::data::case::{Case, LOAD_CHANNELS};
use crate::data::dataset::Dataset;
use crate::tensor::Tensor;

/// Size of a synthetic dataset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SyntheticSpec {
    /// Nodes per direction (DOFs = 2 · nodes).
    pub nodes: usize,
    /// Number of cases.
    pub cases: usize,
    /// Duration of each case (s).
    pub duration_s: f64,
    /// Time step (s).
    pub dt_s: f64,
}

impl Default for SyntheticSpec {
    /// 31 nodes, 12 cases of 500 s at 50 Hz: the shape of the real dataset.
    fn default() -> Self {
        Self {
            nodes: 31,
            cases: 12,
            duration_s: 500.0,
            dt_s: 0.02,
        }
    }
}

/// Modal frequencies (Hz), damping ratios and cubic stiffening of the two modes per direction.
const FREQ_HZ: [f64; 2] = [1.5, 4.5];
const ZETA: [f64; 2] = [0.04, 0.06];
const BETA: [f64; 2] = [0.8, 0.3];

fn shape(mode: usize, depth: f64) -> f64 {
    // Depth normalised to [0, 1]; both shapes are 1 at the mudline.
    match mode {
        0 => (1.0 - depth).powi(2),
        _ => (1.0 - depth) * (1.5 * std::f64::consts::PI * depth).cos(),
    }
}

/// `(frequency Hz, amplitude, phase rad)` of one load component.
type Sine = (f64, f64, f64);

/// One case: loads in N and N·m, displacements in m.
pub fn case(spec: &SyntheticSpec, seed: u64, name: &str) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let steps = (spec.duration_s / spec.dt_s).round() as usize + 1;
    let severity: f64 = rng.random_range(0.4..1.2);
    // Per channel: mean and 5 sines (frequency, amplitude, phase) in the 0.03–0.8 Hz band.
    let chans: Vec<(f64, Vec<Sine>)> = (0..LOAD_CHANNELS)
        .map(|_| {
            let mean = rng.random_range(-0.3..0.6);
            let sines = (0..5)
                .map(|_| {
                    (
                        rng.random_range(0.03..0.8),
                        rng.random_range(0.05..0.35),
                        rng.random_range(0.0..std::f64::consts::TAU),
                    )
                })
                .collect();
            (mean, sines)
        })
        .collect();
    let unit = |ch: usize| if ch < 2 { 2.0e6 } else { 4.0e7 };
    let load = |ch: usize, t: f64| -> f64 {
        let (mean, sines) = &chans[ch];
        let v: f64 = sines
            .iter()
            .map(|(f, a, p)| a * (std::f64::consts::TAU * f * t + p).sin())
            .sum();
        severity * unit(ch) * (mean + v)
    };
    // Generalised modal load of direction d (0 = x, 1 = y), mode m, dimensionless.
    let modal = |d: usize, m: usize, t: f64| -> f64 {
        let f = load(d, t) / unit(d);
        let mo = load(2 + (1 - d), t) / unit(2 + (1 - d));
        if m == 0 {
            f + 0.5 * mo
        } else {
            0.6 * f - 0.8 * mo
        }
    };
    let mut loads = Tensor::zeros(LOAD_CHANNELS, steps);
    let dofs = 2 * spec.nodes;
    let mut resp = Tensor::zeros(dofs, steps);
    // State q, q̇ for (direction, mode).
    let mut q = [[0.0f64; 2]; 4];
    let rhs = |t: f64, q: &[[f64; 2]; 4]| -> [[f64; 2]; 4] {
        let mut out = [[0.0; 2]; 4];
        for d in 0..2 {
            for m in 0..2 {
                let w = std::f64::consts::TAU * FREQ_HZ[m];
                let [x, v] = q[2 * d + m];
                let acc =
                    w * w * (modal(d, m, t) - x - BETA[m] * x * x * x) - 2.0 * ZETA[m] * w * v;
                out[2 * d + m] = [v, acc];
            }
        }
        out
    };
    let sub = 4;
    let h = spec.dt_s / sub as f64;
    for k in 0..steps {
        let t = k as f64 * spec.dt_s;
        for ch in 0..LOAD_CHANNELS {
            loads.set(ch, k, load(ch, t));
        }
        for d in 0..2 {
            for i in 0..spec.nodes {
                let depth = i as f64 / (spec.nodes - 1).max(1) as f64;
                let x: f64 = (0..2).map(|m| shape(m, depth) * q[2 * d + m][0]).sum();
                resp.set(d * spec.nodes + i, k, 0.01 * x);
            }
        }
        // RK4 sub-steps to the next sample.
        for s in 0..sub {
            let t0 = t + s as f64 * h;
            let add = |a: &[[f64; 2]; 4], b: &[[f64; 2]; 4], f: f64| {
                let mut o = *a;
                for i in 0..4 {
                    o[i][0] += f * b[i][0];
                    o[i][1] += f * b[i][1];
                }
                o
            };
            let k1 = rhs(t0, &q);
            let k2 = rhs(t0 + h / 2.0, &add(&q, &k1, h / 2.0));
            let k3 = rhs(t0 + h / 2.0, &add(&q, &k2, h / 2.0));
            let k4 = rhs(t0 + h, &add(&q, &k3, h));
            for i in 0..4 {
                for c in 0..2 {
                    q[i][c] += h / 6.0 * (k1[i][c] + 2.0 * k2[i][c] + 2.0 * k3[i][c] + k4[i][c]);
                }
            }
        }
    }
    Case {
        name: name.to_string(),
        dt: spec.dt_s,
        loads,
        response: resp,
        dof_names: fom_sim::displacement_columns(spec.nodes),
    }
}

/// A dataset: `cases − 1` training cases and one held-out case (the last).
pub fn dataset(spec: &SyntheticSpec, seed: u64) -> Dataset {
    let mut cases: Vec<Case> = (0..spec.cases)
        .map(|c| {
            case(
                spec,
                seed.wrapping_add(c as u64),
                &format!("synthetic-{c:02}"),
            )
        })
        .collect();
    let test = cases.pop().into_iter().collect();
    Dataset {
        train: cases,
        test,
        model: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cases_are_finite_nonlinear_and_reproducible() {
        let spec = SyntheticSpec {
            nodes: 5,
            cases: 2,
            duration_s: 60.0,
            dt_s: 0.02,
        };
        let a = case(&spec, 1, "a");
        a.validate().unwrap();
        assert_eq!(a, case(&spec, 1, "a"));
        // The mudline moves by millimetres to centimetres: the cubic term matters.
        let peak = (0..a.steps())
            .map(|k| a.response.get(0, k).abs())
            .fold(0.0, f64::max);
        assert!(peak > 2e-3 && peak < 0.05, "peak {peak} m");
    }
}
