//! A synthetic but realistic mudline load history, for the benchmark and for tests.
//!
//! It imitates what an aeroelastic simulation of a ~15 MW turbine in operation hands to the
//! foundation model (the study's 12 histories are not public):
//! - mean thrust-like loads: fx = 2 MN, my = 150 MN·m (thrust about 75 m above the mudline);
//! - waves at 0.1 Hz: ±0.6 MN, ±30 MN·m in x, and a smaller cross component in y;
//! - rotor harmonics 1P (0.13 Hz) and 3P (0.39 Hz): ±0.15 MN / ±12 MN·m and ±0.08 MN / ±6 MN·m;
//! - broadband turbulence: a first-order low-pass (corner 0.5 Hz) of seeded white noise,
//!   standard deviation 0.25 MN and 18 MN·m in x, half that in y;
//! - a 20 s cosine ramp from rest, so that the run starts without a shock.
//!
//! Sampled at `dt`; fully determined by the seed (ChaCha8).

use std::f64::consts::PI;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::io::LoadHistory;

/// A standard normal sample (Box–Muller), so that the history does not depend on a
/// distribution crate's algorithm choices.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    use rand::RngExt;
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// The benchmark load history: `duration` seconds sampled every `dt`, from `seed`.
///
/// # Panics
/// If `dt` is not positive or `duration` is negative.
pub fn operational_loads(duration: f64, dt: f64, seed: u64) -> LoadHistory {
    assert!(dt > 0.0 && duration >= 0.0);
    let n = (duration / dt + 1e-6).floor() as usize + 1;
    let mut h = LoadHistory::zeros(n, dt);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // AR(1) discretisation of a first-order low-pass with corner fc: unit variance.
    let fc = 0.5;
    let phi = (-2.0 * PI * fc * dt).exp();
    let gain = (1.0 - phi * phi).sqrt();
    let mut noise = [
        normal(&mut rng),
        normal(&mut rng),
        normal(&mut rng),
        normal(&mut rng),
    ];
    let (wave, p1, p3) = (0.1, 0.13, 0.39);
    for i in 0..n {
        let t = h.time[i];
        for x in noise.iter_mut() {
            *x = phi * *x + gain * normal(&mut rng);
        }
        let ramp = if t < 20.0 {
            0.5 * (1.0 - (PI * t / 20.0).cos())
        } else {
            1.0
        };
        let s = |f: f64, phase: f64| (2.0 * PI * f * t + phase).sin();
        let fx = 2.0e6
            + 0.6e6 * s(wave, 0.0)
            + 0.15e6 * s(p1, 0.3)
            + 0.08e6 * s(p3, 1.1)
            + 0.25e6 * noise[0];
        let my =
            150e6 + 30e6 * s(wave, 0.2) + 12e6 * s(p1, 0.3) + 6e6 * s(p3, 1.1) + 18e6 * noise[1];
        let fy = 0.2e6 * s(wave, 1.3) + 0.05e6 * s(p3, 0.4) + 0.125e6 * noise[2];
        let mx = -(10e6 * s(wave, 1.5) + 4e6 * s(p3, 0.4) + 9e6 * noise[3]);
        h.fx[i] = ramp * fx;
        h.fy[i] = ramp * fy;
        h.mx[i] = ramp * mx;
        h.my[i] = ramp * my;
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_valid_and_near_the_intended_means() {
        let a = operational_loads(200.0, 0.01, 7);
        assert_eq!(a, operational_loads(200.0, 0.01, 7));
        assert_ne!(a, operational_loads(200.0, 0.01, 8));
        a.validate().unwrap();
        assert_eq!(a.len(), 20_001);
        assert_eq!(a.sample(0), [0.0; 4]);
        // After the ramp the mean is the designed mean; the noise and harmonics average out
        // over 180 s to within a few percent (noise σ/√(effective samples) ≈ 1 %).
        let tail = |c: &[f64]| c[2000..].iter().sum::<f64>() / (c.len() - 2000) as f64;
        assert!((tail(&a.fx) / 2e6 - 1.0).abs() < 0.05, "{}", tail(&a.fx));
        assert!((tail(&a.my) / 150e6 - 1.0).abs() < 0.05, "{}", tail(&a.my));
    }
}
