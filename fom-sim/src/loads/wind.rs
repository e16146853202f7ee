//! Turbulent wind: the hub-height longitudinal wind speed from the Kaimal spectrum, and the
//! rotor-effective wind speed that drives the thrust, from the same phases filtered by the
//! rotor-averaging admittance of the IEC exponential coherence model.
//!
//! - Kaimal (IEC 61400-1, one-sided): `S_u(f) = 4 σ² (L_u/V) / (1 + 6 f L_u/V)^{5/3}`,
//!   `L_u = 8.1 Λ₁ = 340.2 m` for hubs above 60 m.
//! - Normal turbulence model, class B (`I_ref = 0.14`): `σ = I_ref (0.75 V + 5.6)`.
//! - Rotor averaging: with coherence `Coh(s, f) = exp(−a √((f s/V)² + (0.12 s/L_c)²))`
//!   (`a = 12`, `L_c = 340.2 m`) between two points a distance `s` apart, the variance of the
//!   disc-averaged wind at frequency `f` is `χ²(f) S_u(f)` with
//!   `χ²(f) = ∫₀^{2R} p(s) Coh(s, f) ds`, where `p(s)` is the density of the distance between
//!   two uniformly random points of a disc of radius `R`:
//!   `p(s) = (4 s/(π R²)) [acos(s/2R) − (s/2R) √(1 − (s/2R)²)]`.
//!
//! The requested σ is the standard deviation of the record itself (IEC defines σ over the
//! 10-minute record): the discretised Kaimal spectrum is scaled so the hub wind's variance is
//! exactly σ², which keeps the shape and puts back the variance that a finite record cannot
//! hold below `1/T`.

use std::f64::consts::PI;

use super::quad::GaussLegendre;
use super::synth::{amplitudes, Phases, Synth};

/// IEC 61400-1 reference turbulence intensity of class B.
pub const IREF_CLASS_B: f64 = 0.14;

/// Normal turbulence model, class B: turbulence intensity `σ/V` at hub wind speed `v` (m/s).
///
/// ```
/// let ti = fom_sim::loads::wind::ntm_class_b(11.0);
/// assert!((ti - 0.14 * (0.75 * 11.0 + 5.6) / 11.0).abs() < 1e-15);
/// ```
pub fn ntm_class_b(v: f64) -> f64 {
    IREF_CLASS_B * (0.75 * v + 5.6) / v
}

/// Kaimal one-sided PSD of the longitudinal wind ((m/s)²/Hz) at frequency `f` (Hz), for
/// standard deviation `sigma` (m/s), mean speed `v` (m/s) and length scale `l` (m).
pub fn kaimal_psd(f: f64, sigma: f64, v: f64, l: f64) -> f64 {
    let tl = l / v;
    4.0 * sigma * sigma * tl / (1.0 + 6.0 * f * tl).powf(5.0 / 3.0)
}

/// Density of the distance `s` between two independent uniform points of a disc of radius
/// `r` (1/m); zero outside `[0, 2r]`.
pub fn disc_distance_pdf(s: f64, r: f64) -> f64 {
    if !(0.0..=2.0 * r).contains(&s) {
        return 0.0;
    }
    let x = s / (2.0 * r);
    4.0 * s / (PI * r * r) * (x.acos() - x * (1.0 - x * x).max(0.0).sqrt())
}

/// The rotor-averaging admittance `χ²(f)` of a disc of radius `r` (m) in wind of mean speed
/// `v` (m/s), for the IEC coherence with decay `a` and scale `lc` (m); see the module docs.
pub struct RotorAdmittance {
    /// Quadrature nodes on `[0, 2R]` and the weights times `p(s)`.
    nodes: Vec<(f64, f64)>,
    v: f64,
    a: f64,
    lc: f64,
}

impl RotorAdmittance {
    /// Prepares the quadrature for a rotor of radius `r`.
    pub fn new(r: f64, v: f64, a: f64, lc: f64) -> Self {
        // p(s) has a square-root kink at s = 2R; 64 Gauss points keep χ² to ~1e-6 (checked
        // against the closed-form mean distance in the tests).
        let gl = GaussLegendre::new(64);
        let nodes = gl
            .on(0.0, 2.0 * r)
            .map(|(s, w)| (s, w * disc_distance_pdf(s, r)))
            .collect();
        RotorAdmittance { nodes, v, a, lc }
    }

    /// `χ²(f)`, between 0 and 1.
    pub fn at(&self, f: f64) -> f64 {
        self.nodes
            .iter()
            .map(|&(s, w)| {
                let x = f * s / self.v;
                let y = 0.12 * s / self.lc;
                w * (-self.a * (x * x + y * y).sqrt()).exp()
            })
            .sum()
    }
}

/// The two wind series of one case, sampled every `dt` over one period.
#[derive(Debug, Clone)]
pub struct WindSeries {
    /// Hub-height point wind speed (m/s): mean `V`, standard deviation σ.
    pub hub: Vec<f64>,
    /// Rotor-effective (disc-averaged) wind speed (m/s): mean `V`, smaller variance.
    pub rotor: Vec<f64>,
}

/// Synthesises the hub and rotor-effective wind on the grid of `phases` for mean speed `v`,
/// standard deviation `sigma`, Kaimal length `l_u`, rotor radius `r`, coherence decay `a` and
/// scale `lc`.
pub fn synthesize(
    phases: &Phases,
    v: f64,
    sigma: f64,
    l_u: f64,
    r: f64,
    a: f64,
    lc: f64,
) -> WindSeries {
    let n = phases.n;
    let amp = amplitudes(
        phases,
        |f| kaimal_psd(f, sigma, v, l_u),
        Some(sigma * sigma),
    );
    let chi = RotorAdmittance::new(r, v, a, lc);
    let mut synth = Synth::new(n);
    let mut hub = vec![0.0; n];
    let mut rotor = vec![0.0; n];
    synth.series(&mut hub, phases, |k, _| amp[k].into());
    synth.series(&mut rotor, phases, |k, f| {
        if amp[k] == 0.0 {
            0.0.into()
        } else {
            (amp[k] * chi.at(f).sqrt()).into()
        }
    });
    hub.iter_mut().for_each(|u| *u += v);
    rotor.iter_mut().for_each(|u| *u += v);
    WindSeries { hub, rotor }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loads::synth::{mean_std, periodogram};
    use rand::SeedableRng;

    #[test]
    fn kaimal_integrates_to_the_variance() {
        // Closed form: ∫₀^∞ S_u df = σ². Integrate numerically after the substitution
        // f = x/(1−x), which maps [0, ∞) to [0, 1).
        let (sigma, v, l) = (1.7, 11.0, 340.2);
        let gl = GaussLegendre::new(64);
        let total: f64 = gl
            .on(0.0, 1.0)
            .map(|(x, w)| {
                let f = x / (1.0 - x);
                w * kaimal_psd(f, sigma, v, l) / ((1.0 - x) * (1.0 - x))
            })
            .sum();
        assert!((total / (sigma * sigma) - 1.0).abs() < 1e-4, "{total}");
    }

    #[test]
    fn disc_distance_density_has_the_closed_form_moments() {
        // Closed forms for disc line picking: ∫p = 1 and mean distance 128 R/(45π).
        let r = 83.5;
        let gl = GaussLegendre::new(64);
        let (m0, m1) = gl.on(0.0, 2.0 * r).fold((0.0, 0.0), |(a, b), (s, w)| {
            let p = disc_distance_pdf(s, r);
            (a + w * p, b + w * p * s)
        });
        assert!((m0 - 1.0).abs() < 1e-5, "{m0}");
        let mean = 128.0 * r / (45.0 * PI);
        assert!((m1 / mean - 1.0).abs() < 1e-5, "{m1} vs {mean}");
    }

    #[test]
    fn admittance_is_one_for_full_coherence_and_falls_with_frequency() {
        // With a = 0 the coherence is 1 everywhere, so χ² = ∫p = 1 (closed form).
        let full = RotorAdmittance::new(83.5, 11.0, 0.0, 340.2);
        assert!((full.at(0.3) - 1.0).abs() < 1e-5);
        let chi = RotorAdmittance::new(83.5, 11.0, 12.0, 340.2);
        let (a, b, c) = (chi.at(0.0), chi.at(0.05), chi.at(0.5));
        assert!(a < 1.0 && b < a && c < b && c > 0.0, "{a} {b} {c}");
    }

    #[test]
    fn generated_wind_has_the_requested_mean_and_std() {
        // Bound: over one full period the random-phase method has no sampling error of the
        // mean (there is no f = 0 component) and its variance is Σ A_k²/2, scaled to σ²
        // (Parseval), so mean and std must match to rounding: 1e-9 relative.
        let (v, ti) = (11.0, ntm_class_b(11.0));
        let sigma = ti * v;
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(42);
        let ph = Phases::draw(25_000, 0.02, &mut rng);
        let w = synthesize(&ph, v, sigma, 340.2, 83.5, 12.0, 340.2);
        let (m, s) = mean_std(&w.hub);
        assert!((m - v).abs() < 1e-9 * v, "mean {m}");
        assert!((s - sigma).abs() < 1e-9 * sigma, "std {s} vs {sigma}");
        // The rotor-effective wind keeps the mean and loses variance to spatial averaging.
        let (mr, sr) = mean_std(&w.rotor);
        assert!((mr - v).abs() < 1e-9 * v);
        assert!(sr < s && sr > 0.3 * s, "rotor std {sr}");
        // And the hub wind's periodogram has the Kaimal shape: the ratio of two bins equals the
        // ratio of the PSD at their frequencies (closed form), to rounding.
        let p = periodogram(&w.hub);
        let df = ph.df();
        let (k1, k2) = (10, 1000);
        let want =
            kaimal_psd(k1 as f64 * df, 1.0, v, 340.2) / kaimal_psd(k2 as f64 * df, 1.0, v, 340.2);
        assert!((p[k1] / p[k2] / want - 1.0).abs() < 1e-8);
    }
}
