//! Seeded random but realistic models and forcing, the same on every platform and release: the
//! inputs of tests, benchmarks and the firmware check.

use std::vec::Vec;

use super::{dof_names_for, EnvelopeSpec, InertiaSpec, ModelSpec, PlaySpec, SkipSpec};
use crate::format::Dims;

impl ModelSpec {
    /// A valid random model in realistic ranges, the same for the same `seed` and `dims` on every
    /// platform and release (own SplitMix64 generator, independent of `rand`'s versions).
    ///
    /// Ranges: LSTM weights and biases U(±1.5/√hidden) with the forget-gate bias block shifted by
    /// +1 (PyTorch init, widened as training does), head U(±2/√hidden), `dec1` U(±1.5) with bias
    /// U(±0.5), `dec2` U(±1.5/√dec_hidden) with bias U(±0.1); forcing scales 2–8 MN for the
    /// first half of the channels (forces) and 50–200 MN·m for the rest (moments), offsets within
    /// ±10 % of the scale; latent offsets U(±0.2), scales U(0.15, 0.5), `z_init` U(±0.3); output
    /// scales decaying with depth from 5 cm at the mudline to 0.2 mm at the pile tip; dt 0.05 s.
    ///
    /// # Panics
    /// If a dimension is 0.
    ///
    /// ```
    /// use rom_infer::{Dims, ModelSpec};
    /// let a = ModelSpec::random(3, Dims::STUDY);
    /// assert_eq!(a, ModelSpec::random(3, Dims::STUDY));
    /// assert_eq!(a.w_hh.len(), 4 * 45 * 45);
    /// assert_ne!(a, ModelSpec::random(4, Dims::STUDY));
    /// ```
    pub fn random(seed: u64, dims: Dims) -> ModelSpec {
        let [f, l, h, d, o] = dims.usizes().map(|(_, v)| v);
        assert!(
            f > 0 && l > 0 && h > 0 && d > 0 && o > 0,
            "ModelSpec::random: every dimension must be at least 1, got {dims:?}"
        );
        let mut rng = SplitMix64(seed);
        let mut uni = |n: usize, k: f64| -> Vec<f32> {
            (0..n).map(|_| (k * rng.symmetric()) as f32).collect()
        };
        let kh = 1.5 / (h as f64).sqrt();
        let w_ih = uni(4 * h * (f + l), kh);
        let w_hh = uni(4 * h * h, kh);
        let mut b = uni(4 * h, kh);
        for v in b.iter_mut().skip(h).take(h) {
            *v += 1.0;
        }
        let w_head = uni(l * h, 2.0 / (h as f64).sqrt());
        let b_head = uni(l, 0.1);
        let w_dec1 = uni(d * l, 1.5);
        let b_dec1 = uni(d, 0.5);
        let w_dec2 = uni(o * d, 1.5 / (d as f64).sqrt());
        let b_dec2 = uni(o, 0.1);
        let latent_offset = uni(l, 0.2);
        let z_init = uni(l, 0.3);

        let mut r = SplitMix64(seed ^ 0x5eed_5ca1_e500_0000);
        let forcing_scale: Vec<f32> = (0..f)
            .map(|c| {
                let (lo, hi) = if 2 * c < f {
                    (2.0e6, 8.0e6)
                } else {
                    (5.0e7, 2.0e8)
                };
                (lo + (hi - lo) * r.unit()) as f32
            })
            .collect();
        let forcing_offset = forcing_scale
            .iter()
            .map(|&s| (0.1 * f64::from(s) * r.symmetric()) as f32)
            .collect();
        let latent_scale = (0..l).map(|_| (0.15 + 0.35 * r.unit()) as f32).collect();
        let half = o.div_ceil(2);
        let output_scale: Vec<f32> = (0..o)
            .map(|i| {
                let depth = (i % half) as f64 / half as f64;
                (0.05 * (1.0 - depth).powi(2) + 2.0e-4) as f32
            })
            .collect();
        let output_offset = output_scale
            .iter()
            .map(|&s| (0.1 * f64::from(s) * r.symmetric()) as f32)
            .collect();
        ModelSpec {
            dims,
            dt_s: 0.05,
            dof_names: dof_names_for(o),
            forcing_offset,
            forcing_scale,
            latent_offset,
            latent_scale,
            output_offset,
            output_scale,
            z_init,
            w_ih,
            w_hh,
            b,
            w_head,
            b_head,
            w_dec1,
            b_dec1,
            w_dec2,
            b_dec2,
            play: None,
            envelope: None,
            skip: None,
            inertia: None,
        }
    }

    /// This spec with a random latent skip of the layouts rom-train fits: every product of at
    /// most three scaled forcing channels (the constant included: 35 terms for 4 channels), then
    /// each play output linearly (32 more for 8 operators on 4 channels) and, if
    /// `play_products`, each play output times each forcing channel (128 more: 195 in all).
    /// Weights U(±0.3 · 4⁻ᵈ) for a term of degree `d`, so a cubic term at the scaled forcing's
    /// typical ±2.5 moves the normalised latent by a few hundredths, as a fitted map's do.
    /// Seeded like [`ModelSpec::random`].
    ///
    /// ```
    /// use rom_infer::{Dims, ModelSpec};
    /// let s = ModelSpec::random_with_play(3, Dims::STUDY, 8, true).with_random_skip(3, false);
    /// assert_eq!(s.skip_terms(), 35 + 32);
    /// ```
    pub fn with_random_skip(mut self, seed: u64, play_products: bool) -> ModelSpec {
        let f = self.dims.forcing as usize;
        let l = self.dims.latent as usize;
        let ops = f * self.play_count();
        let mut factors: Vec<Vec<usize>> = vec![Vec::new()];
        for a in 0..f {
            factors.push(vec![a]);
        }
        for a in 0..f {
            for b in a..f {
                factors.push(vec![a, b]);
            }
        }
        for a in 0..f {
            for b in a..f {
                for c in b..f {
                    factors.push(vec![a, b, c]);
                }
            }
        }
        factors.extend((f..f + ops).map(|q| vec![q]));
        if play_products {
            for a in 0..f {
                factors.extend((f..f + ops).map(|q| vec![a, q]));
            }
        }
        let mut rng = SplitMix64(seed ^ 0x5c1f_0000_0000_0004);
        let w = (0..l)
            .flat_map(|_| factors.iter().map(|f| f.len() as i32).collect::<Vec<_>>())
            .map(|d| (0.3 * 0.25f64.powi(d) * rng.symmetric()) as f32)
            .collect();
        self.skip = Some(SkipSpec { factors, w });
        self
    }

    /// This spec with a random play mix (format version 5): every play operator reads its own
    /// combination of the scaled forcing, a row of weights U(±1) scaled to unit Euclidean
    /// length (as rom-train's bending-plane directions are), so the mixed inputs span about
    /// the range of the scaled forcing and the thresholds of
    /// [`random_with_play`](Self::random_with_play) keep their meaning. Thresholds, rest
    /// inputs and weights are unchanged; without a play stage the spec is returned as it is.
    /// Seeded like [`ModelSpec::random`].
    ///
    /// ```
    /// use rom_infer::{Dims, ModelSpec};
    /// let s = ModelSpec::random_with_play(3, Dims::STUDY, 8, false).with_random_play_mix(3);
    /// let mix = s.play.as_ref().and_then(|p| p.mix.as_ref()).unwrap();
    /// assert_eq!(mix.len(), 4 * 8 * 4); // 32 operators, 4 weights each
    /// ```
    pub fn with_random_play_mix(mut self, seed: u64) -> ModelSpec {
        let f = self.dims.forcing as usize;
        let mut rng = SplitMix64(seed ^ 0x0a1c_0000_0000_0005);
        if let Some(p) = &mut self.play {
            let mut mix = Vec::with_capacity(f * p.per_channel * f);
            for _ in 0..f * p.per_channel {
                let row: Vec<f64> = (0..f).map(|_| rng.symmetric()).collect();
                let norm = row.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12);
                mix.extend(row.iter().map(|v| (v / norm) as f32));
            }
            p.mix = Some(mix);
        }
        self
    }

    /// This spec with a random inertia correction (format version 6): weights
    /// `w[r][j] = INERTIA_GAIN · output_scale[r] · U(±1)` metres per scaled unit of second
    /// difference, `INERTIA_GAIN = 0.005`. [`random_forcing`]'s noise term makes its second
    /// difference about 0.4 scaled units RMS per channel, so over 2000 steps the correction
    /// moves a DOF by at most 1–5 % of its range (the median DOF; 0.1–15 % over all, checked
    /// in the model tests); a smooth forcing (`d` ≈ 1e-2) moves it 40 times less. Everything
    /// else is unchanged. Seeded like [`ModelSpec::random`].
    ///
    /// ```
    /// use rom_infer::{Dims, ModelSpec};
    /// let s = ModelSpec::random(3, Dims::STUDY).with_random_inertia(3);
    /// assert_eq!(s.inertia.as_ref().unwrap().w.len(), 62 * 4);
    /// ```
    pub fn with_random_inertia(mut self, seed: u64) -> ModelSpec {
        const INERTIA_GAIN: f64 = 0.005;
        let f = self.dims.forcing as usize;
        let mut rng = SplitMix64(seed ^ 0x1e27_0000_0000_0006);
        let w = self
            .output_scale
            .iter()
            .flat_map(|&scale| vec![f64::from(scale); f])
            .map(|scale| (INERTIA_GAIN * scale * rng.symmetric()) as f32)
            .collect();
        self.inertia = Some(InertiaSpec { w });
        self
    }

    /// [`ModelSpec::random`] with `play` play operators per forcing channel (none for 0) and,
    /// if `envelope`, a training envelope; the study-style part of the model (every array of
    /// `random(seed, dims)` but `w_ih`) is unchanged.
    ///
    /// Play thresholds `r_j = 1.2 · j / play` (j = 0..play, so the first is the identity) in
    /// scaled units, rest inputs `−forcing_offset / forcing_scale` (zero physical forcing); the
    /// play columns of `w_ih` U(±1.5/√hidden), inserted after the forcing columns. Envelope:
    /// mean U(±0.2), `Σ⁻¹ = L Lᵀ` with `L` lower triangular, diagonal U(0.5, 0.9), below it
    /// U(±0.2), limit 2.5 and bounds ±U(2.0, 2.6): [`random_forcing`] (scaled amplitude about
    /// ±2.5) leaves it on a few per cent of its samples, by either test.
    ///
    /// # Panics
    /// If a dimension is 0.
    ///
    /// ```
    /// use rom_infer::{Dims, ModelSpec};
    /// let s = ModelSpec::random_with_play(3, Dims::STUDY, 8, true);
    /// assert_eq!(s.play_count(), 8);
    /// assert_eq!(s.w_ih.len(), 4 * 45 * (4 * 9 + 4));
    /// assert!(s.envelope.is_some());
    /// ```
    pub fn random_with_play(seed: u64, dims: Dims, play: usize, envelope: bool) -> ModelSpec {
        let mut spec = ModelSpec::random(seed, dims);
        let [f, l, h, _, _] = dims.usizes().map(|(_, v)| v);
        let mut rng = SplitMix64(seed ^ 0x91a7_0000_0000_0001);
        if play > 0 {
            let kh = 1.5 / (h as f64).sqrt();
            let mut w_ih = Vec::with_capacity(4 * h * (f * (1 + play) + l));
            for row in spec.w_ih.chunks(f + l) {
                let (forcing, latent) = row.split_at(f.min(row.len()));
                w_ih.extend_from_slice(forcing);
                w_ih.extend((0..f * play).map(|_| (kh * rng.symmetric()) as f32));
                w_ih.extend_from_slice(latent);
            }
            spec.w_ih = w_ih;
            let thresholds = (0..f)
                .flat_map(|_| (0..play).map(move |j| (1.2 * j as f64 / play as f64) as f32))
                .collect();
            let rest = spec
                .forcing_offset
                .iter()
                .zip(&spec.forcing_scale)
                .map(|(o, s)| -o / s)
                .collect();
            spec.play = Some(PlaySpec {
                per_channel: play,
                thresholds,
                rest,
                mix: None,
            });
        }
        if envelope {
            // Row i of L: U(±0.2) left of the diagonal, U(0.5, 0.9) on it, zeros right of it.
            let lower: Vec<Vec<f64>> = (0..f)
                .map(|i| {
                    (0..f)
                        .map(|j| match j.cmp(&i) {
                            core::cmp::Ordering::Less => 0.2 * rng.symmetric(),
                            core::cmp::Ordering::Equal => 0.5 + 0.4 * rng.unit(),
                            core::cmp::Ordering::Greater => 0.0,
                        })
                        .collect()
                })
                .collect();
            let inv_cov = lower
                .iter()
                .flat_map(|ri| {
                    lower
                        .iter()
                        .map(move |rj| ri.iter().zip(rj).map(|(a, b)| a * b).sum::<f64>() as f32)
                })
                .collect();
            let mean = (0..f).map(|_| (0.2 * rng.symmetric()) as f32).collect();
            let half: Vec<f32> = (0..f).map(|_| (2.0 + 0.6 * rng.unit()) as f32).collect();
            spec.envelope = Some(EnvelopeSpec {
                mean,
                inv_cov,
                limit: 2.5,
                min: half.iter().map(|v| -v).collect(),
                max: half,
            });
        }
        spec
    }
}

/// Random physical forcing for `steps` samples, row-major `[step][channel]`, in the units of
/// `spec`'s forcing (N, N·m): per channel `offset + scale · (a₁ sin(2π f₁ t + φ₁) +
/// a₂ sin(2π f₂ t + φ₂) + 0.3 n)`, `t = k · dt_s`, with f₁ ∈ [0.05, 0.3] Hz (waves),
/// f₂ ∈ [0.3, 1.5] Hz, amplitudes a ∈ [0.3, 1.2] and n uniform in ±1, so the scaled forcing
/// spans roughly ±2.5, like a storm record normalised by its training statistics.
///
/// ```
/// use rom_infer::{random_forcing, Dims, ModelSpec};
/// let spec = ModelSpec::random(1, Dims::STUDY);
/// let forcing = random_forcing(9, &spec, 100);
/// assert_eq!(forcing.len(), 100 * 4);
/// ```
pub fn random_forcing(seed: u64, spec: &ModelSpec, steps: usize) -> Vec<f32> {
    let mut r = SplitMix64(seed);
    let channels: Vec<[f64; 6]> = (0..spec.forcing_scale.len())
        .map(|_| {
            [
                0.05 + 0.25 * r.unit(),
                0.3 + 1.2 * r.unit(),
                0.3 + 0.9 * r.unit(),
                0.3 + 0.9 * r.unit(),
                std::f64::consts::TAU * r.unit(),
                std::f64::consts::TAU * r.unit(),
            ]
        })
        .collect();
    let mut out = Vec::with_capacity(steps * channels.len());
    for k in 0..steps {
        let t = k as f64 * f64::from(spec.dt_s);
        for ((c, off), scale) in channels
            .iter()
            .zip(&spec.forcing_offset)
            .zip(&spec.forcing_scale)
        {
            let [f1, f2, a1, a2, p1, p2] = *c;
            let tau = std::f64::consts::TAU;
            let s = a1 * (tau * f1 * t + p1).sin()
                + a2 * (tau * f2 * t + p2).sin()
                + 0.3 * r.symmetric();
            out.push((f64::from(*off) + f64::from(*scale) * s) as f32);
        }
    }
    out
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, seedable, and fixed forever, so seeded models in
/// tests and the firmware check never change under a dependency update.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [−1, 1).
    fn symmetric(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
}
