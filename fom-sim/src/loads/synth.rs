//! Spectral synthesis: turns a one-sided power spectral density into a periodic time series
//! by the random-phase method (deterministic amplitudes, uniformly random phases), evaluated
//! with one inverse FFT per series.
//!
//! The record is exactly one period `T = n·dt` long, on the frequency grid `f_k = k/T`,
//! `k = 1 … ⌈n/2⌉−1` (no mean, no Nyquist term). Each component has amplitude
//! `A_k = √(2 S(f_k) Δf)`, so by Parseval the record's variance equals `Σ S(f_k) Δf` to rounding
//! and its periodogram equals the discretised spectrum bin by bin. TurbSim and HydroDyn use the
//! same deterministic-amplitude convention by default.
//!
//! Several series that must be mutually consistent (the wave elevation and the kinematics at
//! each depth, the hub wind and the rotor-effective wind) share one [`Phases`] and differ by a
//! complex transfer function applied per frequency.

use std::f64::consts::PI;
use std::sync::Arc;

use rand::RngExt;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

/// The random phases of one stochastic process on the grid `f_k = k/(n·dt)`.
#[derive(Debug, Clone)]
pub struct Phases {
    /// Number of samples in one period.
    pub n: usize,
    /// Sample interval (s).
    pub dt: f64,
    /// Phase of component `k` (rad), for `k = 0 … n/2`; entry 0 is unused.
    pub phase: Vec<f64>,
}

impl Phases {
    /// Draws uniformly distributed phases in `[0, 2π)` for every component of an `n`-sample
    /// record.
    pub fn draw(n: usize, dt: f64, rng: &mut impl rand::Rng) -> Self {
        let phase = (0..=n / 2)
            .map(|_| 2.0 * PI * rng.random::<f64>())
            .collect();
        Phases { n, dt, phase }
    }

    /// Frequency resolution `Δf = 1/(n·dt)` (Hz).
    pub fn df(&self) -> f64 {
        1.0 / (self.n as f64 * self.dt)
    }

    /// Highest synthesised component index (below the Nyquist frequency).
    pub fn k_max(&self) -> usize {
        (self.n - 1) / 2
    }
}

/// An inverse-FFT plan for one record length, reusable across series.
pub struct Synth {
    fft: Arc<dyn Fft<f64>>,
    scratch: Vec<Complex64>,
    buffer: Vec<Complex64>,
}

impl Synth {
    /// Plans the inverse FFT for `n` samples.
    pub fn new(n: usize) -> Self {
        let fft = FftPlanner::new().plan_fft_inverse(n);
        let scratch = vec![Complex64::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        Synth {
            fft,
            scratch,
            buffer: vec![Complex64::new(0.0, 0.0); n],
        }
    }

    /// Writes into `out` (length `phases.n`) the series
    /// `x(t_j) = Σ_k |H_k| A_k cos(2π f_k t_j + φ_k + arg H_k)`, where `coefficient(k, f_k)`
    /// returns the complex `H_k A_k` (amplitude in the unit of the series).
    ///
    /// # Panics
    /// If `out.len() != phases.n` or the plan was made for another length.
    pub fn series(
        &mut self,
        out: &mut [f64],
        phases: &Phases,
        mut coefficient: impl FnMut(usize, f64) -> Complex64,
    ) {
        assert_eq!(out.len(), phases.n, "output length");
        assert_eq!(self.buffer.len(), phases.n, "plan length");
        self.buffer.fill(Complex64::new(0.0, 0.0));
        let df = phases.df();
        for k in 1..=phases.k_max() {
            let c = coefficient(k, k as f64 * df);
            if c != Complex64::new(0.0, 0.0) {
                self.buffer[k] = c * Complex64::from_polar(1.0, phases.phase[k]);
            }
        }
        // rustfft's inverse transform is unnormalised: x_j = Σ_k X_k e^{+2πi kj/n}.
        self.fft
            .process_with_scratch(&mut self.buffer, &mut self.scratch);
        for (o, b) in out.iter_mut().zip(&self.buffer) {
            *o = b.re;
        }
    }
}

/// Amplitudes `A_k = √(2 S(f_k) Δf)` of a one-sided PSD `S` on the grid of `phases`, scaled so
/// that the record variance `Σ A_k²/2` equals `variance` exactly (when `variance` is given and
/// the discretised spectrum is not all zero). Index 0 is zero.
pub fn amplitudes(phases: &Phases, psd: impl Fn(f64) -> f64, variance: Option<f64>) -> Vec<f64> {
    let df = phases.df();
    let mut a = vec![0.0; phases.k_max() + 1];
    for (k, ak) in a.iter_mut().enumerate().skip(1) {
        *ak = (2.0 * psd(k as f64 * df).max(0.0) * df).sqrt();
    }
    if let Some(target) = variance {
        let have: f64 = a.iter().map(|x| 0.5 * x * x).sum();
        if have > 0.0 {
            let s = (target / have).sqrt();
            a.iter_mut().for_each(|x| *x *= s);
        }
    }
    a
}

/// One-sided periodogram of one period of a record: `P_k = |X_k|²·2/n²` for `k ≥ 1`, so that
/// `Σ_k P_k` is the record variance. Used by the tests and the plots.
pub fn periodogram(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let fft = FftPlanner::new().plan_fft_forward(n);
    let mut buf: Vec<Complex64> = x.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft.process(&mut buf);
    let n2 = (n * n) as f64;
    (0..=(n - 1) / 2)
        .map(|k| {
            if k == 0 {
                0.0
            } else {
                2.0 * buf[k].norm_sqr() / n2
            }
        })
        .collect()
}

/// Mean and (population) standard deviation of a slice.
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn single_component_matches_the_cosine_it_names() {
        // A lone component must reproduce A cos(2π f t + φ + arg H) sample by sample.
        let n = 64;
        let dt = 0.5;
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(3);
        let ph = Phases::draw(n, dt, &mut rng);
        let mut synth = Synth::new(n);
        let mut x = vec![0.0; n];
        let h = Complex64::from_polar(2.5, 0.3);
        synth.series(&mut x, &ph, |k, _| if k == 5 { h } else { 0.0.into() });
        let f = 5.0 / (n as f64 * dt);
        for (j, xj) in x.iter().enumerate() {
            let t = j as f64 * dt;
            let want = 2.5 * (2.0 * PI * f * t + ph.phase[5] + 0.3).cos();
            assert!((xj - want).abs() < 1e-12, "sample {j}: {xj} vs {want}");
        }
    }

    #[test]
    fn periodogram_returns_the_requested_spectrum_and_variance() {
        // Parseval: with deterministic amplitudes the periodogram equals A_k²/2 bin by bin.
        let n = 1000;
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(9);
        let ph = Phases::draw(n, 0.1, &mut rng);
        let psd = |f: f64| 1.0 / (1.0 + (f / 0.3).powi(2));
        let a = amplitudes(&ph, psd, Some(4.0));
        let mut x = vec![0.0; n];
        Synth::new(n).series(&mut x, &ph, |k, _| a[k].into());
        let p = periodogram(&x);
        for k in 1..a.len() {
            assert!((p[k] - 0.5 * a[k] * a[k]).abs() < 1e-12, "bin {k}");
        }
        let (mean, std) = mean_std(&x);
        assert!(mean.abs() < 1e-12);
        assert!((std * std - 4.0).abs() < 1e-10);
    }
}
