//! Shared proptest configuration and strategies, error metrics and tolerances (each with its
//! derivation), so every test file measures agreement the same way.
//!
//! Determinism: every property runs from the fixed seed [`SEED`] (override with proptest's own
//! `PROPTEST_RNG_SEED`); the case count of every property is its default unless
//! `SSI_ROM_PROPTEST_CASES` sets one for all. Failures shrink (steps, gains and seeds towards
//! their smallest values) and print the minimal input; no regression files are written, since
//! with a fixed seed a failure reproduces by rerunning.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rom_infer::{random_forcing, Dims, ModelSpec};

/// Seed of every property test unless `PROPTEST_RNG_SEED` is set.
pub const SEED: u64 = 0x0551_c0de_2026;

/// Unit roundoff of f32 (round to nearest): 2⁻²⁴ ≈ 5.96e-8.
pub const U32: f64 = f32::EPSILON as f64 / 2.0;

/// Unit roundoff of f64: 2⁻⁵³ ≈ 1.11e-16.
pub const U64: f64 = f64::EPSILON / 2.0;

/// Required agreement of the embedded engine with the host model: max |Δ| over the
/// whole sequence relative to each channel's range, 1e-4. See `README.md` for the bound it
/// rests on.
pub const EQUIV_REL: f64 = 1e-4;

/// proptest configuration with the fixed seed and `default_cases` cases (or
/// `SSI_ROM_PROPTEST_CASES`).
pub fn config(default_cases: u32) -> Config {
    let cases = std::env::var("SSI_ROM_PROPTEST_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(default_cases);
    let base = Config::default();
    let rng_seed = if std::env::var_os("PROPTEST_RNG_SEED").is_some() {
        base.rng_seed
    } else {
        RngSeed::Fixed(SEED)
    };
    Config {
        cases,
        rng_seed,
        failure_persistence: None,
        ..base
    }
}

/// A random model and forcing: what a failing case shrinks.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Seed of [`ModelSpec::random`] (weights and scalings in its documented realistic ranges).
    pub model_seed: u64,
    /// Factor on every LSTM weight and bias (0.5–2: from near-linear gates to saturated ones,
    /// the range a trained model's weights span relative to the initialisation).
    pub lstm_gain: f32,
    /// Seed of [`random_forcing`] (storm-like multi-sines plus noise, scaled forcing ≈ ±2.5).
    pub forcing_seed: u64,
    /// Factor on the forcing's deviation from its offset (0.1–3: calm sea to beyond the
    /// training storms, where gates and clamp saturate).
    pub forcing_gain: f32,
    /// Steps of the free run.
    pub steps: usize,
}

/// Scenarios with up to `max_steps` steps (at least 16, so a run's range is meaningful).
pub fn scenario(max_steps: usize) -> impl Strategy<Value = Scenario> {
    (
        any::<u64>(),
        0.5f32..=2.0,
        any::<u64>(),
        0.1f32..=3.0,
        16usize..=max_steps.max(16),
    )
        .prop_map(
            |(model_seed, lstm_gain, forcing_seed, forcing_gain, steps)| Scenario {
                model_seed,
                lstm_gain,
                forcing_seed,
                forcing_gain,
                steps,
            },
        )
}

impl Scenario {
    /// The model of this scenario for `dims`.
    pub fn spec(&self, dims: Dims) -> ModelSpec {
        self.spec_play(dims, 0, false)
    }

    /// The model of this scenario with `play` play operators per channel and, if `envelope`,
    /// a training envelope (`ModelSpec::random_with_play`); `spec(dims)` for 0 and false.
    pub fn spec_play(&self, dims: Dims, play: usize, envelope: bool) -> ModelSpec {
        let mut spec = ModelSpec::random_with_play(self.model_seed, dims, play, envelope);
        for w in spec
            .w_ih
            .iter_mut()
            .chain(&mut spec.w_hh)
            .chain(&mut spec.b)
        {
            *w *= self.lstm_gain;
        }
        spec
    }

    /// [`spec_play`](Self::spec_play) with a random play mix
    /// (`ModelSpec::with_random_play_mix`, seeded from the model seed): every operator on its
    /// own unit-length combination of the scaled forcing (format version 5).
    pub fn spec_mixed(&self, dims: Dims, play: usize, envelope: bool) -> ModelSpec {
        self.spec_play(dims, play, envelope)
            .with_random_play_mix(self.model_seed ^ 0x0a1c)
    }

    /// The forcing of this scenario (`[step][channel]`, N and N·m) for `spec`.
    pub fn forcing(&self, spec: &ModelSpec) -> Vec<f32> {
        let mut u = random_forcing(self.forcing_seed, spec, self.steps);
        let channels = spec.forcing_offset.len();
        for (i, v) in u.iter_mut().enumerate() {
            let off = spec.forcing_offset[i % channels];
            *v = off + self.forcing_gain * (*v - off);
        }
        u
    }
}

/// The worst deviation of one run from a reference run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Deviation {
    /// max |test − reference| / denominator of that channel.
    pub rel: f64,
    /// Step of the maximum.
    pub step: usize,
    /// Channel of the maximum.
    pub channel: usize,
    /// |test − reference| there (absolute, in the channel's units).
    pub abs: f64,
}

/// Per-channel range (max − min over the steps) of a row-major `[step][channel]` series.
pub fn ranges(series: &[f64], width: usize) -> Vec<f64> {
    let mut lo = vec![f64::INFINITY; width];
    let mut hi = vec![f64::NEG_INFINITY; width];
    for row in series.chunks_exact(width) {
        for ((l, h), &v) in lo.iter_mut().zip(&mut hi).zip(row) {
            *l = l.min(v);
            *h = h.max(v);
        }
    }
    hi.iter().zip(&lo).map(|(h, l)| h - l).collect()
}

/// Per-channel denominators of [`deviation`] and [`rms_relative`]: each channel's range over
/// the reference run, floored at `floor[channel]`; checks the series' shapes first.
fn denominators(test: &[f64], reference: &[f64], width: usize, floor: &[f64]) -> Vec<f64> {
    assert_eq!(test.len(), reference.len(), "series lengths");
    assert_eq!(test.len() % width, 0, "whole rows");
    ranges(reference, width)
        .iter()
        .zip(floor)
        .map(|(r, f)| r.max(*f))
        .collect()
}

/// The largest `|test − reference|` relative to the reference's range of that channel over the
/// run, the range floored at `floor[channel]`.
///
/// The floor keeps a channel that barely moves (a clamped latent, an output held by a
/// saturated decoder) from turning plain f32 rounding of a constant into a huge ratio; callers
/// set it to 1 % of the channel's normalisation scale (see [`output_floor`]).
///
/// # Panics
/// If the series differ in length or are not whole rows of `width`.
pub fn deviation(test: &[f64], reference: &[f64], width: usize, floor: &[f64]) -> Deviation {
    let den = denominators(test, reference, width, floor);
    let mut worst = Deviation {
        rel: 0.0,
        step: 0,
        channel: 0,
        abs: 0.0,
    };
    for (k, (t, r)) in test
        .chunks_exact(width)
        .zip(reference.chunks_exact(width))
        .enumerate()
    {
        for (c, ((a, b), d)) in t.iter().zip(r).zip(&den).enumerate() {
            let abs = (a - b).abs();
            // NaN anywhere must fail, so it counts as infinitely far.
            let rel = if abs.is_nan() { f64::INFINITY } else { abs / d };
            if rel > worst.rel || (rel.is_infinite() && worst.rel.is_finite()) {
                worst = Deviation {
                    rel,
                    step: k,
                    channel: c,
                    abs,
                };
            }
        }
    }
    worst
}

/// Range floors for the outputs of `spec`: 1 % of each DOF's normalisation scale (m).
///
/// Why 1 %: the f32 engine's output carries the rounding of `x̂ · scale + offset` alone, up to
/// about 2u·(|x̂|·scale + |offset|) ≈ 1e-6 of the scale for |x̂| ≲ 3; against a floor of 1 % of
/// the scale that is 1e-4 · 1e-2, so a constant DOF cannot fail [`EQUIV_REL`] on rounding of
/// the constant, yet any real disagreement above 1e-6 of the scale still does.
pub fn output_floor(spec: &ModelSpec) -> Vec<f64> {
    spec.output_scale
        .iter()
        .map(|&s| 0.01 * f64::from(s))
        .collect()
}

/// Range floors for the latents of `spec`: 1 % of each latent's normalisation scale (same
/// reasoning as [`output_floor`]; a latent clamped at ±1 is constant).
pub fn latent_floor(spec: &ModelSpec) -> Vec<f64> {
    spec.latent_scale
        .iter()
        .map(|&s| 0.01 * f64::from(s))
        .collect()
}

/// `γ_n = n·u / (1 − n·u)`: Higham's bound on the relative error of n f32 roundings in a
/// product or a sum of absolute values (Accuracy and Stability of Numerical Algorithms, §3.1).
pub fn gamma(n: usize) -> f64 {
    let nu = n as f64 * U32;
    nu / (1.0 - nu)
}

/// Absolute error of rom-infer's f32 `tanh(x) = 1 − 2/(e^{2x} + 1)` against the exact tanh:
/// its exponential is within 4 ulp (8u relative, rom-infer's own test against f64); through
/// `−2/(E + 1)`, whose derivative in E is at most 1/2 in relative-to-E terms, that is ≤ 4u; the
/// rounding of `E + 1` and of the division (each ≤ u relative on a quotient ≤ 2) add ≤ 4u and
/// the final subtraction ≤ u: 9u; 12u leaves room for the host's f64 tanh (≤ 1e-15).
pub const TANH_ABS: f64 = 12.0 * U32;

/// A rigorous bound on |x_f32 − x_exact| for every DOF of the decoder of `spec` applied to the
/// latent `z` (docs/rom-math.md steps 6–7), f32 arithmetic in any summation order:
///
/// - `a = b₁ + W₁z`: ≤ γ_{L+1}·(|b₁| + |W₁||z|) (Higham, inner products);
/// - `d = tanh(a)`: ≤ [`TANH_ABS`] + the error of `a` (tanh is 1-Lipschitz);
/// - `x̂ = b₂ + W₂d`: ≤ γ_{D+1}·(|b₂| + |W₂||d|) + |W₂|·(error of d);
/// - `x = x̂·s + o`: ≤ s·(error of x̂) + 2u·(s·|x̂| + |o|) (one product, one sum),
///
/// plus the host's own f64 rounding, ≤ 2⁸·u₆₄ times the same magnitudes (256 roundings of a
/// quantity ≤ that size, far more than the host performs).
pub fn decoder_bound(spec: &ModelSpec, z: &[f32]) -> Vec<f64> {
    let (l, dh) = (spec.dims.latent as usize, spec.dims.dec_hidden as usize);
    let mut d = vec![0.0f64; dh];
    let mut err_d = vec![0.0f64; dh];
    for r in 0..dh {
        let mut mag = f64::from(spec.b_dec1[r]).abs();
        let mut a = f64::from(spec.b_dec1[r]);
        for (w, zk) in spec.w_dec1[r * l..(r + 1) * l].iter().zip(z) {
            mag += f64::from(*w).abs() * f64::from(*zk).abs();
            a += f64::from(*w) * f64::from(*zk);
        }
        d[r] = a.tanh();
        err_d[r] = gamma(l + 1) * mag + TANH_ABS + 256.0 * U64 * mag;
    }
    spec.w_dec2
        .chunks_exact(dh)
        .zip(&spec.b_dec2)
        .zip(spec.output_scale.iter().zip(&spec.output_offset))
        .map(|((row, b2), (s, o))| {
            let (s, o) = (f64::from(*s), f64::from(*o));
            let mut mag = f64::from(*b2).abs();
            let mut prop = 0.0;
            let mut xh = f64::from(*b2);
            for ((w, dr), er) in row.iter().zip(&d).zip(&err_d) {
                let w = f64::from(*w);
                // |d̂| ≤ |d| + its error: the magnitude the f32 sum actually sees.
                mag += w.abs() * (dr.abs() + er);
                prop += w.abs() * er;
                xh += w * dr;
            }
            let err_xh = gamma(dh + 1) * mag + prop;
            let size = s * (xh.abs() + err_xh) + o.abs();
            s * err_xh + 2.0 * U32 * size + 256.0 * U64 * (s * mag + o.abs())
        })
        .collect()
}

/// Documented worst cost of int8 weights (rom-infer/README.md, "Accuracy cost of int8": max
/// |Δx| / range up to 4.0 % over eight 20 000-step free runs of the study architecture).
pub const INT8_MAX_REL: f64 = 0.04;

/// Documented RMS cost of int8 weights (same table: RMS Δx / range up to 0.59 %, rounded up).
pub const INT8_RMS_REL: f64 = 0.006;

/// RMS over steps and channels of `(test − reference) / range`, with the ranges and floors of
/// [`deviation`].
///
/// # Panics
/// If the series differ in length or are not whole rows of `width`.
pub fn rms_relative(test: &[f64], reference: &[f64], width: usize, floor: &[f64]) -> f64 {
    let den = denominators(test, reference, width, floor);
    let sum: f64 = test
        .iter()
        .zip(reference)
        .enumerate()
        .map(|(i, (a, b))| ((a - b) / den[i % width]).powi(2))
        .sum();
    (sum / test.len().max(1) as f64).sqrt()
}
