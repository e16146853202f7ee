//! Out-of-distribution mudline histories: families of load histories that neither the
//! presets nor the training recipe ([`super::excite`]) contain, for testing whether a trained
//! model learned the pile or only its training spectra.
//!
//! Every family lies inside the presets' per-channel load range ([`PRESET_RANGE`], each
//! history scaled about zero to at most 95 % of it) but leaves the presets' correlation slice
//! (where the thrust at hub height ties my to fx and −mx to fy), and each starts at rest with
//! a 10 s cosine ramp. Normalised units as in [`super::excite`]: shear / [`SHEAR_SCALE_N`],
//! moment / [`MOMENT_SCALE_NM`].
//!
//! | kind | history |
//! |---|---|
//! | `sweep` | a logarithmic sine sweep 0.02 → 2 Hz over the record, constant amplitude 0.25, along a random 4-D direction, about a thrust-like mean (shear 0.1–0.2, moment 0.2–0.35) |
//! | `steps` | step-and-hold: every channel jumps (1 s raised-cosine step) to a level drawn uniformly in 80 % of its preset range and holds it 5–40 s |
//! | `rotate` | a shear of 0.12 and a moment of 0.3 whose direction turns once over the record, the moment 150° from the shear (a thrust has 90°), plus a 0.1 Hz sinusoid of 0.05 along a random 4-D direction (a line spectrum) |
//! | `bimodal` | a thrust-like mean (shear 0.12, moment 0.26) plus swell (0.06–0.08 Hz, σ_f 4 mHz) and wind sea (0.2–0.3 Hz, σ_f 20 mHz) from directions 90° apart, the swell's moment opposing its shear |
//! | `pink` | a thrust-like mean (shear 0.12, moment 0.26) plus 1/f noise between 0.005 and 1 Hz, four unit series mixed by a random matrix (channel std 0.1 on average) |
//!
//! The training recipe has neither sweeps, fast steps, line spectra, 1/f spectra, nor two
//! peaks at once. Thrust-like means blow towards 0–90°, the presets' sector, so that the
//! per-channel range leaves room for the fluctuations. [`ood_cases`] lists the fixed test set, one case of each family.

use std::f64::consts::PI;

use rand_chacha::ChaCha20Rng;

use super::excite::{
    band_psd, cosine_step, mixed, normal, random_mix, rng, uniform, unit_series, LoadKind,
    MOMENT_SCALE_NM, PRESET_RANGE, SHEAR_SCALE_N,
};
use super::{CaseParams, CaseSpec};
use crate::error::{Error, Result};
use crate::io::LoadHistory;

/// Share of the presets' per-channel range an out-of-distribution history may use.
pub const RANGE_SHARE: f64 = 0.95;
/// Length of the cosine ramp from rest that starts every out-of-distribution history (s).
pub const OOD_RAMP_S: f64 = 10.0;

/// The fixed out-of-distribution test set: one 500 s case per family, all held out.
///
/// ```
/// let ood = fom_sim::loads::ood_cases();
/// assert_eq!(ood.len(), 5);
/// assert!(ood.iter().all(|c| c.held_out && c.params.kind.is_ood()));
/// assert_eq!(ood[0].name, "ood-sweep");
/// ```
pub fn ood_cases() -> Vec<CaseSpec> {
    [
        ("ood-sweep", LoadKind::Sweep, 9001),
        ("ood-steps", LoadKind::Steps, 9002),
        ("ood-rotate", LoadKind::Rotate, 9003),
        ("ood-bimodal", LoadKind::Bimodal, 9004),
        ("ood-pink", LoadKind::Pink, 9005),
    ]
    .into_iter()
    .map(|(name, kind, seed)| CaseSpec {
        name: name.to_string(),
        held_out: true,
        params: CaseParams {
            kind,
            seed,
            ..CaseParams::default()
        },
    })
    .collect()
}

/// The out-of-distribution case called `name`, if there is one.
pub fn find_ood(name: &str) -> Option<CaseSpec> {
    ood_cases().into_iter().find(|c| c.name == name)
}

/// A random unit vector of four components.
fn direction(r: &mut ChaCha20Rng) -> [f64; 4] {
    loop {
        let d = [normal(r), normal(r), normal(r), normal(r)];
        let n = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-6 {
            return d.map(|v| v / n);
        }
    }
}

/// A thrust-like mean: shear `f` along `a`, moment `m` at 90° from it.
fn thrust_mean(f: f64, m: f64, a: f64) -> [f64; 4] {
    [f * a.cos(), f * a.sin(), -m * a.sin(), m * a.cos()]
}

/// The normalised channels of an out-of-distribution kind, `n` samples at `dt`.
#[allow(clippy::needless_range_loop)] // one sample index runs over the four channels at once
fn channels(kind: LoadKind, seed: u64, n: usize, dt: f64) -> Result<[Vec<f64>; 4]> {
    let mut r = rng(seed, 0);
    let big_t = (n.max(2) - 1) as f64 * dt;
    let time = |j: usize| j as f64 * dt;
    Ok(match kind {
        LoadKind::Sweep => {
            let (f0, f1): (f64, f64) = (0.02, 2.0);
            let mean = thrust_mean(
                uniform(&mut r, 0.1, 0.2),
                uniform(&mut r, 0.2, 0.35),
                uniform(&mut r, 0.0, PI / 2.0),
            );
            let d = direction(&mut r);
            let k = (f1 / f0).ln();
            std::array::from_fn(|i| {
                (0..n)
                    .map(|j| {
                        // Instantaneous frequency f0 (f1/f0)^(t/T): phase 2π f0 T (e^{k t/T} − 1)/k.
                        let ph = 2.0 * PI * f0 * big_t * ((k * time(j) / big_t).exp() - 1.0) / k;
                        mean[i] + 0.25 * d[i] * ph.sin()
                    })
                    .collect()
            })
        }
        LoadKind::Steps => {
            let scale = [
                SHEAR_SCALE_N,
                SHEAR_SCALE_N,
                MOMENT_SCALE_NM,
                MOMENT_SCALE_NM,
            ];
            let mut x: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; n]);
            for (c, xc) in x.iter_mut().enumerate() {
                let [lo, hi] = PRESET_RANGE[c];
                let mut rc = rng(seed, 1 + c as u64);
                let (mut from, mut to, mut t0) = (0.0, 0.0, 0.0);
                let mut hold = 0.0;
                for (j, v) in xc.iter_mut().enumerate() {
                    let t = time(j);
                    while t >= t0 + 1.0 + hold {
                        t0 += 1.0 + hold;
                        from = to;
                        to = uniform(&mut rc, 0.8 * lo, 0.8 * hi) / scale[c];
                        hold = uniform(&mut rc, 5.0, 40.0);
                    }
                    *v = from + (to - from) * cosine_step(t - t0);
                }
            }
            x
        }
        LoadKind::Rotate => {
            let a0 = uniform(&mut r, 0.0, 2.0 * PI);
            let d = direction(&mut r);
            let phase = uniform(&mut r, 0.0, 2.0 * PI);
            let offset = 150f64.to_radians();
            let mut x: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; n]);
            for j in 0..n {
                let a = a0 + 2.0 * PI * time(j) / big_t;
                let wave = 0.05 * (2.0 * PI * 0.1 * time(j) + phase).sin();
                let v = [
                    0.12 * a.cos(),
                    0.12 * a.sin(),
                    0.3 * (a + offset).cos(),
                    0.3 * (a + offset).sin(),
                ];
                for i in 0..4 {
                    x[i][j] = v[i] + d[i] * wave;
                }
            }
            x
        }
        LoadKind::Bimodal => {
            let a = uniform(&mut r, 0.0, PI / 2.0);
            let mean = thrust_mean(0.12, 0.26, a);
            let swell = unit_series(n, dt, band_psd(uniform(&mut r, 0.06, 0.08), 0.004), &mut r);
            let sea = unit_series(n, dt, band_psd(uniform(&mut r, 0.2, 0.3), 0.02), &mut r);
            let b = a + PI / 2.0;
            // Swell: shear 0.06 along a, moment 0.03 against the thrust relation; wind sea:
            // shear 0.04 along b with a moment of 0.03 in the thrust relation.
            let swell_dir = [
                0.06 * a.cos(),
                0.06 * a.sin(),
                0.03 * a.sin(),
                -0.03 * a.cos(),
            ];
            let sea_dir = [
                0.04 * b.cos(),
                0.04 * b.sin(),
                -0.03 * b.sin(),
                0.03 * b.cos(),
            ];
            std::array::from_fn(|i| {
                (0..n)
                    .map(|j| mean[i] + swell_dir[i] * swell[0][j] + sea_dir[i] * sea[0][j])
                    .collect()
            })
        }
        LoadKind::Pink => {
            let mean = thrust_mean(0.12, 0.26, uniform(&mut r, 0.0, PI / 2.0));
            let mix = random_mix(&mut r, 0.1);
            let pink = |f: f64| {
                if (0.005..=1.0).contains(&f) {
                    1.0 / f
                } else {
                    0.0
                }
            };
            mixed(mean, &mix, &unit_series(n, dt, pink, &mut r))
        }
        LoadKind::Physical | LoadKind::Excite => {
            return Err(Error::invalid(
                "kind",
                format!("`{}` is not an out-of-distribution family", kind.name()),
            ))
        }
    })
}

/// Scales `h` about zero so that every channel lies within `RANGE_SHARE` of the presets'
/// range; returns the factor used (≤ 1).
pub fn fit_inside(h: &mut LoadHistory) -> f64 {
    let mut s: f64 = 1.0;
    for (c, ch) in h.channels().iter().enumerate() {
        let [lo, hi] = PRESET_RANGE[c];
        for &v in ch.iter() {
            if v > RANGE_SHARE * hi {
                s = s.min(RANGE_SHARE * hi / v);
            } else if v < RANGE_SHARE * lo {
                s = s.min(RANGE_SHARE * lo / v);
            }
        }
    }
    if s < 1.0 {
        for v in
            h.fx.iter_mut()
                .chain(&mut h.fy)
                .chain(&mut h.mx)
                .chain(&mut h.my)
        {
            *v *= s;
        }
    }
    s
}

/// The history of a case with an out-of-distribution `kind`: `period_samples() + 1` samples,
/// ramped in over [`OOD_RAMP_S`] (and the case's own `ramp`), scaled into the presets' range.
#[allow(clippy::needless_range_loop)] // one sample index runs over the four channels at once
pub fn generate(params: &CaseParams) -> Result<LoadHistory> {
    let n = params.period_samples() + 1;
    let x = channels(params.kind, params.seed, n, params.dt)?;
    let mut h = LoadHistory::zeros(n, params.dt);
    let scale = [
        SHEAR_SCALE_N,
        SHEAR_SCALE_N,
        MOMENT_SCALE_NM,
        MOMENT_SCALE_NM,
    ];
    for j in 0..n {
        let w = cosine_step(h.time[j] / OOD_RAMP_S);
        h.fx[j] = w * scale[0] * x[0][j];
        h.fy[j] = w * scale[1] * x[1][j];
        h.mx[j] = w * scale[2] * x[2][j];
        h.my[j] = w * scale[3] * x[3][j];
    }
    super::excite::apply_ramp(&mut h, params.ramp);
    fit_inside(&mut h);
    h.validate()?;
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loads::synth::periodogram;

    #[test]
    fn every_family_starts_at_rest_inside_the_presets_range_and_is_seeded() {
        for c in ood_cases() {
            let h = generate(&c.params).unwrap();
            assert_eq!(h.len(), 25_001, "{}", c.name);
            assert_eq!(h.sample(0), [0.0; 4], "{}", c.name);
            for (k, ch) in h.channels().iter().enumerate() {
                let [lo, hi] = PRESET_RANGE[k];
                let (mn, mx) = ch
                    .iter()
                    .fold((0.0f64, 0.0f64), |a, &v| (a.0.min(v), a.1.max(v)));
                assert!(
                    mn >= RANGE_SHARE * lo * (1.0 + 1e-12)
                        && mx <= RANGE_SHARE * hi * (1.0 + 1e-12),
                    "{} channel {k}",
                    c.name
                );
                // Not a degenerate history: each channel uses at least 5 % of its range.
                assert!(
                    mx - mn > 0.05 * (hi - lo),
                    "{} channel {k}: {mn}..{mx}",
                    c.name
                );
            }
            assert_eq!(h, generate(&c.params).unwrap());
            let other = generate(&CaseParams {
                seed: c.params.seed + 1,
                ..c.params.clone()
            })
            .unwrap();
            assert_ne!(h, other, "{}", c.name);
        }
    }

    #[test]
    fn the_sweep_passes_through_its_band_in_order() {
        // The instantaneous frequency f0 (f1/f0)^(t/T): the dominant frequency of the first
        // and last 50 s must lie near 0.02·100^(25/500) ≈ 0.025 Hz and 0.02·100^(475/500) ≈ 1.6
        // Hz (periodogram peak within the bin width plus the sweep's spread over 50 s).
        let p = CaseParams {
            kind: LoadKind::Sweep,
            seed: 9001,
            ..CaseParams::default()
        };
        let h = generate(&p).unwrap();
        let peak = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            let d: Vec<f64> = x.iter().map(|v| v - m).collect();
            let per = periodogram(&d);
            let k = (1..per.len())
                .max_by(|a, b| per[*a].total_cmp(&per[*b]))
                .unwrap();
            k as f64 / (x.len() as f64 * p.dt)
        };
        let late = peak(&h.fx[22_500..25_000]);
        let want = 0.02 * 100f64.powf(475.0 / 500.0);
        assert!((late / want - 1.0).abs() < 0.15, "late {late} vs {want}");
        let early = peak(&h.fx[12_500..15_000]);
        let want = 0.02 * 100f64.powf(275.0 / 500.0);
        assert!((early / want - 1.0).abs() < 0.15, "mid {early} vs {want}");
    }

    #[test]
    fn steps_hold_their_levels() {
        // Between steps every channel is constant: most samples repeat their predecessor.
        let p = CaseParams {
            kind: LoadKind::Steps,
            seed: 3,
            ..CaseParams::default()
        };
        let h = generate(&p).unwrap();
        let flat = h.fx.windows(2).skip(1000).filter(|w| w[0] == w[1]).count();
        assert!(flat as f64 > 0.85 * (h.len() - 1001) as f64, "{flat}");
    }

    #[test]
    fn training_kinds_are_refused() {
        let e = channels(LoadKind::Excite, 1, 100, 0.02).unwrap_err();
        assert!(e.to_string().contains("kind"), "{e}");
    }
}
