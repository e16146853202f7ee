//! Irregular long-crested waves and their Morison load on the monopile in the water column.
//!
//! - JONSWAP (DNV-RP-C205 form, one-sided in Hz):
//!   `S(f) = A_γ (5/16) Hs² fp⁴ f⁻⁵ exp(−1.25 (fp/f)⁴) γ^{exp(−(f−fp)²/(2σ²fp²))}`,
//!   `A_γ = 1 − 0.287 ln γ`, `σ = 0.07` below the peak and `0.09` above, `fp = 1/Tp`.
//!   The discretised spectrum is scaled so `4·std(η) = Hs` exactly.
//! - Peak enhancement by the DNV rule: `γ = 5` for `Tp/√Hs ≤ 3.6`, `1` for `≥ 5`, else
//!   `exp(5.75 − 1.15 Tp/√Hs)`.
//! - Dispersion `ω² = g k tanh(k d)`, linear (Airy) kinematics at the pile axis up to the
//!   mean water level: `u = ω a cosh(k(z+d))/sinh(kd)`, acceleration `iω u`.
//! - Morison per unit length: `f = ρ C_m (πD²/4) u̇ + ½ ρ C_d D u|u|`, integrated over
//!   `−d ≤ z ≤ 0` by Gauss–Legendre into the mudline shear, the mudline moment (lever `z + d`)
//!   and the generalised force of the tower mode (weight `φ(z)`).
//!
//! Not modelled: free-surface stretching above z = 0, MacCamy–Fuchs diffraction (matters for
//! waves shorter than about 6 D), second-order waves, breaking.

use std::f64::consts::PI;

use rustfft::num_complex::Complex64;

use super::quad::GaussLegendre;
use super::synth::{amplitudes, Phases, Synth};

/// JONSWAP peak-enhancement factor by the DNV rule from `Tp/√Hs`.
///
/// ```
/// use fom_sim::loads::waves::dnv_gamma;
/// assert_eq!(dnv_gamma(4.0, 6.0), 5.0); // Tp/√Hs = 3.0
/// assert_eq!(dnv_gamma(1.0, 6.0), 1.0); // Tp/√Hs = 6.0
/// ```
pub fn dnv_gamma(hs: f64, tp: f64) -> f64 {
    let r = tp / hs.sqrt();
    if r <= 3.6 {
        5.0
    } else if r >= 5.0 {
        1.0
    } else {
        (5.75 - 1.15 * r).exp()
    }
}

/// JONSWAP one-sided PSD of the elevation (m²/Hz) at `f` (Hz).
pub fn jonswap_psd(f: f64, hs: f64, tp: f64, gamma: f64) -> f64 {
    if f <= 0.0 || hs <= 0.0 {
        return 0.0;
    }
    let fp = 1.0 / tp;
    let sigma = if f <= fp { 0.07 } else { 0.09 };
    let r = (-(f - fp).powi(2) / (2.0 * sigma * sigma * fp * fp)).exp();
    let a_gamma = 1.0 - 0.287 * gamma.ln();
    a_gamma
        * (5.0 / 16.0)
        * hs
        * hs
        * fp.powi(4)
        * f.powi(-5)
        * (-1.25 * (fp / f).powi(4)).exp()
        * gamma.powf(r)
}

/// Wave number `k` (rad/m) of angular frequency `omega` (rad/s) in depth `d` (m) from the
/// linear dispersion relation `ω² = g k tanh(k d)`, by Newton's method.
///
/// ```
/// use fom_sim::loads::waves::wave_number;
/// let (w, d, g) = (0.9, 30.0, 9.81);
/// let k = wave_number(w, d, g);
/// assert!((g * k * (k * d).tanh() - w * w).abs() < 1e-12);
/// ```
pub fn wave_number(omega: f64, d: f64, g: f64) -> f64 {
    if omega <= 0.0 {
        return 0.0;
    }
    let k_deep = omega * omega / g;
    // A good start for all depths: the deep-water number corrected by tanh.
    let mut k = k_deep / (k_deep * d).tanh().sqrt();
    for _ in 0..50 {
        let t = (k * d).tanh();
        let f = g * k * t - omega * omega;
        let df = g * t + g * k * d * (1.0 - t * t);
        let step = f / df;
        k -= step;
        if step.abs() <= 1e-15 * k {
            break;
        }
    }
    k
}

/// `cosh(k(z+d))/sinh(kd)` for `−d ≤ z ≤ 0`, without overflow for large `kd`.
pub fn depth_factor(k: f64, z: f64, d: f64) -> f64 {
    if k <= 0.0 {
        return 0.0;
    }
    ((k * z).exp() + (-k * (z + 2.0 * d)).exp()) / (1.0 - (-2.0 * k * d).exp())
}

/// Parameters of one sea state and of the pile in it.
#[derive(Debug, Clone, Copy)]
pub struct SeaState {
    /// Significant wave height (m).
    pub hs: f64,
    /// Peak period (s).
    pub tp: f64,
    /// Peak enhancement factor.
    pub gamma: f64,
    /// Highest synthesised wave frequency (Hz).
    pub f_max: f64,
    /// Water depth (m).
    pub depth: f64,
    /// Pile diameter in the water column (m).
    pub diameter: f64,
    /// Morison inertia coefficient.
    pub cm: f64,
    /// Morison drag coefficient.
    pub cd: f64,
    /// Water density (kg/m³).
    pub rho: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

/// Wave loads along the wave direction, sampled over one period.
#[derive(Debug, Clone)]
pub struct WaveLoads {
    /// Surface elevation at the pile (m).
    pub elevation: Vec<f64>,
    /// Mudline shear (N).
    pub shear: Vec<f64>,
    /// Mudline moment (N·m), positive for a positive force above the mudline.
    pub moment: Vec<f64>,
    /// Generalised force on the tower mode, `∫ f(z) φ(z) dz` (N).
    pub modal: Vec<f64>,
}

/// Number of Gauss points over the depth: 20 points integrate the depth profile
/// `cosh(k(z+d))` to ~1e-9 up to kd = 30 (checked against the closed form in the tests).
const DEPTH_POINTS: usize = 20;

/// Synthesises the elevation and the Morison loads of `sea` on the grid of `phases`; `phi(z)`
/// is the tower mode shape at height `z` (m, 0 at the mean water level).
pub fn synthesize(phases: &Phases, sea: &SeaState, phi: impl Fn(f64) -> f64) -> WaveLoads {
    let n = phases.n;
    let mut out = WaveLoads {
        elevation: vec![0.0; n],
        shear: vec![0.0; n],
        moment: vec![0.0; n],
        modal: vec![0.0; n],
    };
    if sea.hs <= 0.0 {
        return out;
    }
    let f_max = sea.f_max;
    let psd = |f: f64| {
        if f <= f_max {
            jonswap_psd(f, sea.hs, sea.tp, sea.gamma)
        } else {
            0.0
        }
    };
    let m0 = (sea.hs / 4.0).powi(2);
    let amp = amplitudes(phases, psd, Some(m0));
    let df = phases.df();
    let k_of: Vec<f64> = (0..amp.len())
        .map(|k| wave_number(2.0 * PI * k as f64 * df, sea.depth, sea.g))
        .collect();
    let mut synth = Synth::new(n);
    synth.series(&mut out.elevation, phases, |k, _| amp[k].into());

    let area = PI * sea.diameter * sea.diameter / 4.0;
    let inertia = sea.rho * sea.cm * area;
    let drag = 0.5 * sea.rho * sea.cd * sea.diameter;
    let mut u = vec![0.0; n];
    let mut a = vec![0.0; n];
    let gl = GaussLegendre::new(DEPTH_POINTS);
    for (z, w) in gl.on(-sea.depth, 0.0) {
        // Velocity u = ω a F(z) and acceleration iω u of every component at this level.
        synth.series(&mut u, phases, |k, f| {
            (2.0 * PI * f * amp[k] * depth_factor(k_of[k], z, sea.depth)).into()
        });
        synth.series(&mut a, phases, |k, f| {
            let om = 2.0 * PI * f;
            Complex64::new(0.0, om * om * amp[k] * depth_factor(k_of[k], z, sea.depth))
        });
        let (lever, weight) = (z + sea.depth, phi(z));
        for j in 0..n {
            let f = w * (inertia * a[j] + drag * u[j] * u[j].abs());
            out.shear[j] += f;
            out.moment[j] += f * lever;
            out.modal[j] += f * weight;
        }
    }
    out
}

/// Closed-form amplitudes of the Morison *inertia* shear and mudline moment for one regular
/// wave of amplitude `a` (m) and angular frequency `omega`: `ρ C_m A ω² a / k` and
/// `ρ C_m A ω² a [d sinh(kd)/k − (cosh(kd) − 1)/k²] / sinh(kd)`.
pub fn inertia_amplitudes(sea: &SeaState, a: f64, omega: f64) -> (f64, f64) {
    let k = wave_number(omega, sea.depth, sea.g);
    let c = sea.rho * sea.cm * PI * sea.diameter * sea.diameter / 4.0 * omega * omega * a;
    let kd = k * sea.depth;
    let shear = c / k;
    let moment = c * (sea.depth / k - (kd.cosh() - 1.0) / (k * k * kd.sinh()));
    (shear, moment)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loads::synth::{mean_std, periodogram};
    use rand::SeedableRng;

    fn sea(hs: f64, tp: f64) -> SeaState {
        SeaState {
            hs,
            tp,
            gamma: dnv_gamma(hs, tp),
            f_max: 0.5,
            depth: 30.0,
            diameter: 9.5,
            cm: 2.0,
            cd: 1.0,
            rho: 1025.0,
            g: 9.81,
        }
    }

    #[test]
    fn dispersion_has_the_deep_and_shallow_limits() {
        // Deep water (kd ≫ 1): k = ω²/g. Shallow (kd ≪ 1): k = ω/√(g d).
        let g = 9.81;
        let kd = wave_number(3.0, 1000.0, g);
        assert!((kd / (9.0 / g) - 1.0).abs() < 1e-12);
        let ks = wave_number(0.01, 10.0, g);
        assert!((ks / (0.01 / (g * 10.0).sqrt()) - 1.0).abs() < 1e-4);
    }

    #[test]
    fn depth_integrated_inertia_matches_the_closed_form() {
        // Second computation: integrate ρ C_m A ω² a cosh(k(z+d))/sinh(kd) over the depth with
        // the production quadrature and compare with the closed forms, from shallow (kd ≈ 0.5)
        // to deep (kd ≈ 30) water.
        let s = sea(1.0, 8.0);
        let gl = GaussLegendre::new(DEPTH_POINTS);
        let area = PI * s.diameter * s.diameter / 4.0;
        for omega in [0.25, 0.6, 1.0, 2.0, PI] {
            let k = wave_number(omega, s.depth, s.g);
            let (mut f, mut m) = (0.0, 0.0);
            for (z, w) in gl.on(-s.depth, 0.0) {
                let q = w * s.rho * s.cm * area * omega * omega * depth_factor(k, z, s.depth);
                f += q;
                m += q * (z + s.depth);
            }
            let (fc, mc) = inertia_amplitudes(&s, 1.0, omega);
            assert!((f / fc - 1.0).abs() < 1e-8, "shear ω={omega}: {f} vs {fc}");
            assert!((m / mc - 1.0).abs() < 1e-8, "moment ω={omega}: {m} vs {mc}");
        }
    }

    fn generate(hs: f64, tp: f64, seed: u64) -> (Phases, WaveLoads) {
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(seed);
        let ph = Phases::draw(25_000, 0.02, &mut rng);
        let w = synthesize(&ph, &sea(hs, tp), |_| 0.0);
        (ph, w)
    }

    #[test]
    fn elevation_has_the_requested_hs_and_peaks_at_one_over_tp() {
        // Closed forms: 4·std(η) = Hs (scaled exactly), and the JONSWAP spectrum is maximal at
        // fp = 1/Tp, so with deterministic amplitudes the periodogram's largest bin is within
        // one frequency step of 1/Tp.
        let (ph, w) = generate(2.0, 7.0, 5);
        let (_, s) = mean_std(&w.elevation);
        assert!((4.0 * s - 2.0).abs() < 1e-9);
        let p = periodogram(&w.elevation);
        let kmax = argmax(&p);
        assert!(
            (kmax as f64 * ph.df() - 1.0 / 7.0).abs() <= ph.df(),
            "peak bin {kmax}"
        );
    }

    #[test]
    fn wave_shear_spectrum_peaks_at_one_over_tp() {
        // The shear is inertia-dominated at Hs = 2 m (KC ≈ 1); its spectrum is the JONSWAP
        // spectrum times |H_F|² with H_F = ρ C_m A g tanh(kd), nearly flat near fp. Compare the
        // smoothed periodogram's peak with the peak of that closed-form product, and with 1/Tp.
        let (ph, w) = generate(2.0, 7.0, 6);
        let s = sea(2.0, 7.0);
        let p = smooth(&periodogram(&w.shear), 5);
        let kmax = argmax(&p);
        let model: Vec<f64> = (0..p.len())
            .map(|k| {
                let f = k as f64 * ph.df();
                let (h, _) = inertia_amplitudes(&s, 1.0, 2.0 * PI * f);
                if f > 0.0 {
                    h * h * jonswap_psd(f, s.hs, s.tp, s.gamma)
                } else {
                    0.0
                }
            })
            .collect();
        let kmodel = argmax(&smooth(&model, 5));
        let df = ph.df();
        assert!(
            kmax.abs_diff(kmodel) <= 2,
            "peak {kmax} vs closed form {kmodel}"
        );
        assert!(
            (kmax as f64 * df * 7.0 - 1.0).abs() < 0.05,
            "peak at {} Hz",
            kmax as f64 * df
        );
    }

    fn argmax(p: &[f64]) -> usize {
        p.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, _)| k)
            .unwrap_or(0)
    }

    fn smooth(p: &[f64], half: usize) -> Vec<f64> {
        (0..p.len())
            .map(|k| {
                let lo = k.saturating_sub(half);
                let hi = (k + half + 1).min(p.len());
                p[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
            })
            .collect()
    }
}
