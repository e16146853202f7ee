//! Persistently exciting mudline histories for training: a seeded recipe that covers the
//! presets' load envelope and beyond, fills the whole 4-D load space `(fx, fy, mx, my)`
//! instead of the presets' slice (where the thrust at hub height ties my to fx), and carries
//! what a model of hysteretic soil has to see: load reversals of many amplitudes with rests,
//! slowly varying means, direction changes, ramps, production followed by storms.
//!
//! Where it sits: a case with `kind = "excite"` (see [`LoadKind`]) is generated here instead of
//! by the wind–wave–turbine model; [`generated_cases`] builds a table of such cases for
//! `fom-sim dataset`, and `gen-NNN` names them (`fom-sim loads --case gen-001`). The
//! out-of-distribution families used only for testing live in [`super::ood`].
//!
//! # The recipe
//!
//! Loads are drawn in normalised units `u = (fx/S_f, fy/S_f, mx/S_m, my/S_m)`, with `S_f` and
//! `S_m` the largest resultant shear and moment of the twelve presets ([`SHEAR_SCALE_N`],
//! [`MOMENT_SCALE_NM`], both from the 50-year storm). One force scale for both horizontal
//! axes and one moment scale keep the recipe isotropic in the horizontal plane, so every
//! direction is as likely as every other.
//!
//! The history is a sequence of segments ([`plan`]) joined by cosine cross-fades of 1–20 s
//! (log-uniform, at most half of either neighbour), the first one faded in from rest, so the
//! history starts at zero load and has no jump anywhere. A segment is one of:
//!
//! | shape | share | length | content |
//! |---|---|---|---|
//! | broadband | 20 % | 20–80 s | mean + Gaussian noise, PSD ∝ 1/(1 + (f/f_c)⁴), f_c 0.3–2 Hz |
//! | narrow-band | 20 % | 80–160 s | mean + Gaussian band, centre 0.03–2 Hz, σ_f 3–15 % of it |
//! | slow mean | 10 % | 60–200 s | mean + Gaussian noise with f_c 0.005–0.03 Hz |
//! | reversals | 25 % | 40–120 s | half-cosine moves between alternating extrema along a random 4-D direction, amplitudes 3–100 % of the segment's peak, moves 0.5–10 s, rests 0–10 s |
//! | rotation | 10 % | 40–160 s | a resultant shear and moment whose direction turns by 60–360° over the segment, the moment 90° ± 60° from the shear (90° is a thrust), plus a narrow band |
//! | production → storm | 15 % | 60–150 s each | the physical model ([`super::generate`]) at a random wind speed 3–25 m/s, direction and misalignment, followed half the time by a parked storm at 25–50 m/s |
//!
//! Means: shear of `0.6 U₁ S_f`, moment of `0.8 U₂ S_m` (U uniform on [0, 1]), each in its own
//! uniformly random direction, so fx, fy, mx and my are drawn independently of each other.
//! Fluctuations: standard deviation `0.2 L` per channel on average, `L` log-uniform on
//! [0.05, 1] per segment (many amplitudes, the median L ≈ 0.22 near the production presets'
//! level); four independent unit series mixed by a random Gaussian 4×4 matrix, so any
//! correlation between the channels occurs. A synthetic segment whose peak resultant exceeds
//! [`PEAK_CAP`] (1.2 times the presets' largest shear or moment) is scaled down to it.
//!
//! Frequency content: real mudline loads live in 0–1 Hz (waves 0.05–0.3 Hz, 1P/3P 0.1–0.5 Hz,
//! the tower mode 0.25 Hz); the recipe excites 0.002–2 Hz with a fourth-order roll-off above
//! at most 2 Hz, so the loads stay quasi-static for the pile (first mode 12.5 Hz: the dynamic
//! amplification at 2 Hz is (2/12.5)² ≈ 2.6 %) and a 50 Hz model sees no aliasing.

use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

use super::synth::{self, Phases, Synth};
use super::turbine::Mode;
use super::{CaseParams, CaseSpec};
use crate::error::{Error, Result};
use crate::io::LoadHistory;

/// Largest resultant mudline shear `√(fx² + fy²)` of the twelve presets (N; storm-50y). The
/// force scale of the normalised loads.
pub const SHEAR_SCALE_N: f64 = 9.63e6;
/// Largest resultant mudline moment `√(mx² + my²)` of the twelve presets (N·m; storm-50y).
/// The moment scale of the normalised loads.
pub const MOMENT_SCALE_NM: f64 = 582.0e6;
/// Per-channel range `[min, max]` of the twelve presets (N, N, N·m, N·m, in the order fx, fy,
/// mx, my), rounded outwards to three digits.
pub const PRESET_RANGE: [[f64; 2]; 4] = [
    [-4.73e6, 7.57e6],
    [-4.97e6, 5.96e6],
    [-305.0e6, 94.0e6],
    [-81.8e6, 496.0e6],
];
/// Largest normalised resultant shear or moment of a synthetic segment: 1.2 times the
/// presets' largest.
pub const PEAK_CAP: f64 = 1.2;
/// Version of the recipe this build generates, recorded with every `excite` case
/// ([`crate::loads::CaseParams::recipe`]) so that a dataset made by another version is
/// regenerated instead of reused: 1, narrow bands centred at 0.03–1 Hz; 2 (this build),
/// 0.03–2 Hz.
pub const RECIPE_VERSION: u32 = 2;
/// Seed of `gen-001` when a generated case is named rather than listed (`fom-sim loads --case
/// gen-007` uses seed `GENERATED_FIRST_SEED + 6`).
pub const GENERATED_FIRST_SEED: u64 = 1001;
/// Shortest history a synthetic kind accepts (s): room for one segment and its fade.
pub const MIN_DURATION_S: f64 = 20.0;

/// Which family a case's history comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadKind {
    /// The wind–wave–turbine model of the presets (`mode`, `wind_speed`, …).
    #[default]
    Physical,
    /// The training recipe of this module.
    Excite,
    /// Out of distribution: a logarithmic sine sweep 0.02–2 Hz ([`super::ood`]).
    Sweep,
    /// Out of distribution: step-and-hold sequences with 1 s steps.
    Steps,
    /// Out of distribution: a load whose direction turns once over the record.
    Rotate,
    /// Out of distribution: swell plus wind sea, two narrow peaks from two directions.
    Bimodal,
    /// Out of distribution: 1/f ("pink") noise 0.005–1 Hz.
    Pink,
}

impl LoadKind {
    /// True for the wind–wave–turbine model.
    pub fn is_physical(&self) -> bool {
        *self == LoadKind::Physical
    }

    /// True for the out-of-distribution families (never meant for training).
    pub fn is_ood(&self) -> bool {
        !matches!(self, LoadKind::Physical | LoadKind::Excite)
    }

    /// The TOML name (`"excite"`, `"sweep"`, …).
    pub fn name(&self) -> &'static str {
        match self {
            LoadKind::Physical => "physical",
            LoadKind::Excite => "excite",
            LoadKind::Sweep => "sweep",
            LoadKind::Steps => "steps",
            LoadKind::Rotate => "rotate",
            LoadKind::Bimodal => "bimodal",
            LoadKind::Pink => "pink",
        }
    }
}

/// One segment of a generated history.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start of the segment (s): the centre of the cross-fade from the previous one.
    pub start_s: f64,
    /// End of the segment (s): the centre of the cross-fade into the next one.
    pub end_s: f64,
    /// Length of the cross-fade centred on `start_s` (s); for the first segment, the fade from
    /// rest over `[0, fade_s]`.
    pub fade_s: f64,
    /// What the segment holds.
    pub shape: Shape,
}

/// The content of a [`Segment`], in normalised units (see the module docs) except
/// [`Shape::Physical`].
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Mean plus mixed Gaussian noise with PSD ∝ 1/(1 + (f/f_c)⁴).
    Broadband {
        /// Mean load (normalised).
        mean: [f64; 4],
        /// Mixing of four unit-variance series into the channels.
        mix: [[f64; 4]; 4],
        /// Corner frequency f_c (Hz).
        corner_hz: f64,
    },
    /// Mean plus mixed Gaussian noise with a Gaussian-shaped PSD around `centre_hz`.
    NarrowBand {
        /// Mean load (normalised).
        mean: [f64; 4],
        /// Mixing of four unit-variance series into the channels.
        mix: [[f64; 4]; 4],
        /// Centre of the band (Hz).
        centre_hz: f64,
        /// Standard deviation of the PSD's Gaussian shape (Hz).
        width_hz: f64,
    },
    /// Load reversals along one direction: half-cosine moves between targets, with rests.
    Reversals {
        /// The load the moves are about (normalised).
        mean: [f64; 4],
        /// Unit direction of the moves (normalised units).
        direction: [f64; 4],
        /// The moves, in order.
        moves: Vec<Move>,
    },
    /// A resultant shear and moment turning in the horizontal plane, plus a narrow band.
    Rotation {
        /// Normalised resultant shear.
        shear: f64,
        /// Normalised resultant moment.
        moment: f64,
        /// Direction of the shear at the segment's start (rad from +x towards +y).
        start_rad: f64,
        /// Total turn over the segment (rad, signed).
        turn_rad: f64,
        /// Direction of the moment minus that of the shear (rad; π/2 for a thrust).
        moment_offset_rad: f64,
        /// Fluctuation on top: mixing and band as in [`Shape::NarrowBand`] (zero mean).
        mix: [[f64; 4]; 4],
        /// Centre of the fluctuation's band (Hz).
        centre_hz: f64,
        /// Width of the fluctuation's band (Hz).
        width_hz: f64,
    },
    /// The physical wind–wave–turbine model for this stretch (a production or storm case).
    Physical(Box<CaseParams>),
}

/// One move of a [`Shape::Reversals`] segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// Target along the direction (normalised, signed).
    pub target: f64,
    /// Duration of the half-cosine move (s).
    pub move_s: f64,
    /// Rest at the target (s).
    pub rest_s: f64,
}

/// A standard normal sample (Box–Muller), independent of any distribution crate's choices.
pub(crate) fn normal(rng: &mut ChaCha20Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// Uniform on `[lo, hi)`.
pub(crate) fn uniform(rng: &mut ChaCha20Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Log-uniform on `[lo, hi)`.
pub(crate) fn log_uniform(rng: &mut ChaCha20Rng, lo: f64, hi: f64) -> f64 {
    (uniform(rng, lo.ln(), hi.ln())).exp()
}

/// The cosine step: 0 for `x ≤ 0`, 1 for `x ≥ 1`, `(1 − cos πx)/2` between.
pub(crate) fn cosine_step(x: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x >= 1.0 {
        1.0
    } else {
        0.5 * (1.0 - (PI * x).cos())
    }
}

/// The RNG of stream `stream` of `seed`.
pub(crate) fn rng(seed: u64, stream: u64) -> ChaCha20Rng {
    let mut r = ChaCha20Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// A random 4×4 mixing matrix with Gaussian entries, scaled so that the channels' variances
/// average `std²` (`Σ_ik M_ik² = 4 std²`).
pub(crate) fn random_mix(rng: &mut ChaCha20Rng, std: f64) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for row in &mut m {
        for v in row.iter_mut() {
            *v = normal(rng);
        }
    }
    let total: f64 = m.iter().flatten().map(|v| v * v).sum();
    let s = std * (4.0 / total).sqrt();
    for v in m.iter_mut().flatten() {
        *v *= s;
    }
    m
}

/// A random unit vector of four components.
fn random_direction(rng: &mut ChaCha20Rng) -> [f64; 4] {
    loop {
        let d = [normal(rng), normal(rng), normal(rng), normal(rng)];
        let n = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 1e-6 {
            return d.map(|v| v / n);
        }
    }
}

/// A random mean: shear `0.6 U S_f` and moment `0.8 U S_m`, each in its own direction.
fn random_mean(rng: &mut ChaCha20Rng) -> [f64; 4] {
    let (rf, af) = (0.6 * rng.random::<f64>(), uniform(rng, 0.0, 2.0 * PI));
    let (rm, am) = (0.8 * rng.random::<f64>(), uniform(rng, 0.0, 2.0 * PI));
    [rf * af.cos(), rf * af.sin(), rm * am.cos(), rm * am.sin()]
}

/// Four independent unit-variance Gaussian series of `n` samples with the one-sided PSD
/// shape `psd` (random-phase synthesis, one period of `n·dt`), from `rng`.
pub(crate) fn unit_series(
    n: usize,
    dt: f64,
    psd: impl Fn(f64) -> f64 + Copy,
    rng: &mut ChaCha20Rng,
) -> [Vec<f64>; 4] {
    let mut plan = Synth::new(n);
    std::array::from_fn(|_| {
        let ph = Phases::draw(n, dt, rng);
        let a = synth::amplitudes(&ph, psd, Some(1.0));
        let mut x = vec![0.0; n];
        plan.series(&mut x, &ph, |k, _| a[k].into());
        x
    })
}

/// `mean + mix · z` sample by sample.
pub(crate) fn mixed(mean: [f64; 4], mix: &[[f64; 4]; 4], z: &[Vec<f64>; 4]) -> [Vec<f64>; 4] {
    let n = z[0].len();
    std::array::from_fn(|i| {
        (0..n)
            .map(|j| mean[i] + (0..4).map(|k| mix[i][k] * z[k][j]).sum::<f64>())
            .collect()
    })
}

/// The PSD shape of the broadband and slow-mean segments.
pub fn low_pass_psd(corner_hz: f64) -> impl Fn(f64) -> f64 + Copy {
    move |f: f64| 1.0 / (1.0 + (f / corner_hz).powi(4))
}

/// The PSD shape of the narrow-band segments: a Gaussian of standard deviation `width_hz`
/// around `centre_hz`.
pub fn band_psd(centre_hz: f64, width_hz: f64) -> impl Fn(f64) -> f64 + Copy {
    move |f: f64| (-0.5 * ((f - centre_hz) / width_hz).powi(2)).exp()
}

/// The narrowest band a record of `length_s` resolves: 1.5 frequency bins.
pub fn min_band_width_hz(length_s: f64) -> f64 {
    1.5 / length_s
}

/// Draws the segments of a history of `duration_s` from `seed`.
///
/// The physical segments take `turbine` and `site` from `base` (every other physical key of
/// `base` is replaced by the draw). Deterministic in `seed`.
pub fn plan(seed: u64, duration_s: f64, base: &CaseParams) -> Vec<Segment> {
    let mut r = rng(seed, 0);
    let mut segments: Vec<Segment> = Vec::new();
    let mut t = 0.0;
    let mut storm_next = false;
    while t < duration_s - 1e-9 {
        let index = segments.len() as u64;
        let mut sr = rng(seed, 1 + index);
        let (shape, length) = if storm_next {
            storm_next = false;
            let length = uniform(&mut r, 60.0, 150.0);
            (storm(&mut sr, base, length), length)
        } else {
            let pick = r.random::<f64>();
            let level = log_uniform(&mut r, 0.05, 1.0);
            let std = 0.2 * level;
            if pick < 0.20 {
                let length = uniform(&mut r, 20.0, 80.0);
                let shape = Shape::Broadband {
                    mean: random_mean(&mut sr),
                    mix: random_mix(&mut sr, std),
                    corner_hz: log_uniform(&mut sr, 0.3, 2.0),
                };
                (shape, length)
            } else if pick < 0.40 {
                let length = uniform(&mut r, 80.0, 160.0);
                let centre = log_uniform(&mut sr, 0.03_f64.max(6.0 / length), 2.0);
                let width = (centre * uniform(&mut sr, 0.03, 0.15)).max(min_band_width_hz(length));
                let shape = Shape::NarrowBand {
                    mean: random_mean(&mut sr),
                    mix: random_mix(&mut sr, std),
                    centre_hz: centre,
                    width_hz: width,
                };
                (shape, length)
            } else if pick < 0.50 {
                let length = uniform(&mut r, 60.0, 200.0);
                let shape = Shape::Broadband {
                    mean: random_mean(&mut sr),
                    mix: random_mix(&mut sr, 1.5 * std),
                    corner_hz: log_uniform(&mut sr, 0.005, 0.03),
                };
                (shape, length)
            } else if pick < 0.75 {
                let length = uniform(&mut r, 40.0, 120.0);
                (reversals(&mut sr, level, length), length)
            } else if pick < 0.85 {
                let length = uniform(&mut r, 40.0, 160.0);
                let centre = log_uniform(&mut sr, 0.05_f64.max(6.0 / length), 1.0);
                let sign = if sr.random::<bool>() { 1.0 } else { -1.0 };
                let shape = Shape::Rotation {
                    shear: uniform(&mut sr, 0.05, 0.5),
                    moment: uniform(&mut sr, 0.05, 0.7),
                    start_rad: uniform(&mut sr, 0.0, 2.0 * PI),
                    turn_rad: sign * uniform(&mut sr, PI / 3.0, 2.0 * PI),
                    moment_offset_rad: PI / 2.0 + uniform(&mut sr, -PI / 3.0, PI / 3.0),
                    mix: random_mix(&mut sr, 0.3 * std),
                    centre_hz: centre,
                    width_hz: (0.1 * centre).max(min_band_width_hz(length)),
                };
                (shape, length)
            } else {
                let length = uniform(&mut r, 60.0, 150.0);
                storm_next = r.random::<bool>();
                (production(&mut sr, base, length), length)
            }
        };
        // No sliver at the end: a remainder shorter than 20 s joins the last segment.
        let length = if duration_s - (t + length) < 20.0 {
            duration_s - t
        } else {
            length
        };
        let fade = if segments.is_empty() {
            log_uniform(&mut r, 2.0, 20.0).min(0.5 * length)
        } else {
            let prev = segments
                .last()
                .map(|s| s.end_s - s.start_s)
                .unwrap_or(length);
            log_uniform(&mut r, 1.0, 20.0).min(0.5 * prev.min(length))
        };
        segments.push(Segment {
            start_s: t,
            end_s: t + length,
            fade_s: fade,
            shape,
        });
        t += length;
    }
    segments
}

/// Reversals between alternating extrema of random amplitudes, returns to the mean, rests.
fn reversals(r: &mut ChaCha20Rng, level: f64, length: f64) -> Shape {
    let peak = 0.7 * level;
    let mut moves = Vec::new();
    let mut sign = if r.random::<bool>() { 1.0 } else { -1.0 };
    let mut t = 0.0;
    while t < length {
        let target = if r.random::<f64>() < 0.2 {
            0.0
        } else {
            sign = -sign;
            sign * peak * log_uniform(r, 0.03, 1.0)
        };
        let move_s = log_uniform(r, 0.5, 10.0);
        let rest_s = if r.random::<f64>() < 0.3 {
            0.0
        } else {
            uniform(r, 0.5, 10.0)
        };
        moves.push(Move {
            target,
            move_s,
            rest_s,
        });
        t += move_s + rest_s;
    }
    Shape::Reversals {
        mean: random_mean(r),
        direction: random_direction(r),
        moves,
    }
}

/// Fraction of the water depth the generated sea states' Hs is capped at. A sea state is
/// depth-limited in shallow water (waves break near H ≈ 0.78 d, and Hs ≈ H_max / 1.86), and
/// [`CaseParams`] refuses Hs > 0.42 d; the wind-driven rules below would exceed that on sites
/// shallower than about 25 m (a 50 m/s storm asks for Hs ≈ 10 m).
const DEPTH_LIMITED_HS: f64 = 0.4;

/// The wind rule's Hs, limited by the depth of `base`'s site ([`DEPTH_LIMITED_HS`]).
fn sea_state_height(rule_hs: f64, base: &CaseParams) -> f64 {
    rule_hs.min(DEPTH_LIMITED_HS * base.site.water_depth)
}

/// A production case at a random wind speed, direction and misalignment, with the presets'
/// sea-state rule (Hs ≈ 0.23 V, Tp ≈ 4.3 + 0.24 V, each ±20 %; Hs ≤ 0.4 d).
fn production(r: &mut ChaCha20Rng, base: &CaseParams, length: f64) -> Shape {
    let v = uniform(r, 3.0, 25.0);
    let hs = 0.23 * v * uniform(r, 0.8, 1.2);
    let tp = (4.3 + 0.24 * v) * uniform(r, 0.8, 1.2);
    physical(r, base, length, Mode::Production, v, (hs, tp), 90.0)
}

/// A parked storm at 25–50 m/s with the storm preset's sea-state rule (Hs ≈ 0.19 V,
/// Tp ≈ 4 + 0.2 V, each ±10 %; Hs ≤ 0.4 d), from a random direction.
fn storm(r: &mut ChaCha20Rng, base: &CaseParams, length: f64) -> Shape {
    let v = uniform(r, 25.0, 50.0);
    let hs = 0.19 * v * uniform(r, 0.9, 1.1);
    let tp = (4.0 + 0.2 * v) * uniform(r, 0.9, 1.1);
    physical(r, base, length, Mode::Idle, v, (hs, tp), 45.0)
}

/// A physical segment of `base`'s turbine and site at wind speed `v` with the sea state
/// `(Hs, Tp)` (Hs capped by [`sea_state_height`]), from a random wind direction with a
/// misalignment within ±`misalignment` degrees, NTM turbulence, no ramp.
fn physical(
    r: &mut ChaCha20Rng,
    base: &CaseParams,
    length: f64,
    mode: Mode,
    v: f64,
    (hs, tp): (f64, f64),
    misalignment: f64,
) -> Shape {
    Shape::Physical(Box::new(CaseParams {
        kind: LoadKind::Physical,
        mode,
        wind_speed: v,
        turbulence_intensity: None,
        wave_height: sea_state_height(hs, base),
        wave_period: tp,
        wave_gamma: None,
        wind_direction: uniform(r, 0.0, 360.0),
        misalignment: uniform(r, -misalignment, misalignment),
        duration: length,
        seed: r.random::<u64>(),
        ramp: 0.0,
        ..base.clone()
    }))
}

/// Renders a segment's shape over `n` samples at `dt` from its local t = 0, in normalised
/// units (physical segments are divided by the scales). Synthetic shapes whose peak
/// resultant exceeds [`PEAK_CAP`] are scaled down to it.
#[allow(clippy::needless_range_loop)] // one sample index runs over the four channels at once
pub fn render_shape(shape: &Shape, n: usize, dt: f64, seed: u64) -> Result<[Vec<f64>; 4]> {
    let mut r = rng(seed, 1 << 32);
    // A random-phase record is one period long; synthesise over at least 16 samples.
    let m = n.max(16);
    let mut x = match shape {
        Shape::Broadband {
            mean,
            mix,
            corner_hz,
        } => mixed(
            *mean,
            mix,
            &unit_series(m, dt, low_pass_psd(*corner_hz), &mut r),
        ),
        Shape::NarrowBand {
            mean,
            mix,
            centre_hz,
            width_hz,
        } => mixed(
            *mean,
            mix,
            &unit_series(m, dt, band_psd(*centre_hz, *width_hz), &mut r),
        ),
        Shape::Reversals {
            mean,
            direction,
            moves,
        } => {
            let s = reversal_path(moves, m, dt);
            std::array::from_fn(|i| s.iter().map(|v| mean[i] + direction[i] * v).collect())
        }
        Shape::Rotation {
            shear,
            moment,
            start_rad,
            turn_rad,
            moment_offset_rad,
            mix,
            centre_hz,
            width_hz,
        } => {
            let z = unit_series(m, dt, band_psd(*centre_hz, *width_hz), &mut r);
            let mut x = mixed([0.0; 4], mix, &z);
            let total = (m - 1).max(1) as f64;
            for j in 0..m {
                let a = start_rad + turn_rad * j as f64 / total;
                let b = a + moment_offset_rad;
                x[0][j] += shear * a.cos();
                x[1][j] += shear * a.sin();
                x[2][j] += moment * b.cos();
                x[3][j] += moment * b.sin();
            }
            x
        }
        Shape::Physical(p) => {
            let p = CaseParams {
                duration: (m as f64 * dt).max(p.duration),
                dt,
                ..(**p).clone()
            };
            let h = super::generate(&p)?;
            let scale = [
                SHEAR_SCALE_N,
                SHEAR_SCALE_N,
                MOMENT_SCALE_NM,
                MOMENT_SCALE_NM,
            ];
            let ch = h.channels();
            return Ok(std::array::from_fn(|i| {
                ch[i][..n].iter().map(|v| v / scale[i]).collect()
            }));
        }
    };
    let peak = (0..m)
        .map(|j| {
            let f = x[0][j].hypot(x[1][j]);
            let mm = x[2][j].hypot(x[3][j]);
            f.max(mm)
        })
        .fold(0.0, f64::max);
    if peak > PEAK_CAP {
        let s = PEAK_CAP / peak;
        x.iter_mut().flatten().for_each(|v| *v *= s);
    }
    for c in &mut x {
        c.truncate(n);
    }
    Ok(x)
}

/// The scalar path of a reversal sequence over `n` samples at `dt`, starting at 0: a
/// half-cosine move to each target, then its rest; the last value holds to the end.
pub fn reversal_path(moves: &[Move], n: usize, dt: f64) -> Vec<f64> {
    let mut out = vec![0.0; n];
    let (mut from, mut t0, mut k) = (0.0, 0.0, 0);
    for (j, o) in out.iter_mut().enumerate() {
        let t = j as f64 * dt;
        while k < moves.len() && t >= t0 + moves[k].move_s + moves[k].rest_s {
            from = moves[k].target;
            t0 += moves[k].move_s + moves[k].rest_s;
            k += 1;
        }
        *o = match moves.get(k) {
            None => from,
            Some(mv) => from + (mv.target - from) * cosine_step((t - t0) / mv.move_s),
        };
    }
    out
}

/// Renders a plan into a history of `n + 1` samples at `dt` (t = 0 … n·dt), in newtons and
/// newton-metres. Segment `i` renders from seed `seed` stream `i`.
pub fn render(segments: &[Segment], n: usize, dt: f64, seed: u64) -> Result<LoadHistory> {
    let mut h = LoadHistory::zeros(n + 1, dt);
    let scale = [
        SHEAR_SCALE_N,
        SHEAR_SCALE_N,
        MOMENT_SCALE_NM,
        MOMENT_SCALE_NM,
    ];
    for (i, s) in segments.iter().enumerate() {
        // The segment's support: from the start of the fade into it to the end of the fade
        // out of it.
        let from = if i == 0 {
            0.0
        } else {
            s.start_s - 0.5 * s.fade_s
        };
        let to = segments
            .get(i + 1)
            .map_or(n as f64 * dt, |next| next.start_s + 0.5 * next.fade_s);
        let j0 = ((from / dt).floor().max(0.0) as usize).min(n);
        let j1 = ((to / dt).ceil() as usize).min(n);
        let x = render_shape(&s.shape, j1 - j0 + 1, dt, seed.wrapping_add(i as u64))?;
        let rise = |t: f64| {
            if i == 0 {
                cosine_step(t / s.fade_s)
            } else {
                cosine_step((t - from) / s.fade_s)
            }
        };
        let fall = |t: f64| match segments.get(i + 1) {
            None => 1.0,
            Some(next) => 1.0 - cosine_step((t - (next.start_s - 0.5 * next.fade_s)) / next.fade_s),
        };
        let ch = [&mut h.fx, &mut h.fy, &mut h.mx, &mut h.my];
        for (c, out) in ch.into_iter().enumerate() {
            for j in j0..=j1 {
                let t = j as f64 * dt;
                let w = rise(t) * fall(t);
                out[j] += w * scale[c] * x[c][j - j0];
            }
        }
    }
    Ok(h)
}

/// The history of a case with `kind = "excite"`: [`plan`] then [`render`], then the case's
/// optional cosine `ramp`.
pub fn generate(params: &CaseParams) -> Result<LoadHistory> {
    let n = params.period_samples();
    let segments = plan(params.seed, n as f64 * params.dt, params);
    let mut h = render(&segments, n, params.dt, params.seed)?;
    apply_ramp(&mut h, params.ramp);
    h.validate()?;
    Ok(h)
}

/// Multiplies the history by a cosine ramp from 0 over the first `ramp_s` seconds.
pub(crate) fn apply_ramp(h: &mut LoadHistory, ramp_s: f64) {
    if ramp_s <= 0.0 {
        return;
    }
    for j in 0..h.len() {
        let w = cosine_step(h.time[j] / ramp_s);
        h.fx[j] *= w;
        h.fy[j] *= w;
        h.mx[j] *= w;
        h.my[j] *= w;
    }
}

/// Checks the parameters a synthetic kind uses; the error names the field.
pub(crate) fn validate_synthetic(params: &CaseParams) -> Result<()> {
    if params.duration < MIN_DURATION_S {
        return Err(Error::invalid(
            "duration",
            format!(
                "{} s: kind = \"{}\" needs at least {MIN_DURATION_S} s",
                params.duration,
                params.kind.name()
            ),
        ));
    }
    Ok(())
}

/// `n` generated training cases of `duration_s` seconds, named `gen-001`, `gen-002`, …
/// with seeds `first_seed`, `first_seed + 1`, …, none held out; for a case table:
///
/// ```
/// let mut table = fom_sim::loads::presets();
/// table.cases.extend(fom_sim::loads::generated_cases(3, 60.0, 1001));
/// assert_eq!(table.cases[12].name, "gen-001");
/// assert_eq!(table.cases[12].params.kind, fom_sim::loads::LoadKind::Excite);
/// table.check_names().unwrap();
/// ```
pub fn generated_cases(n: usize, duration_s: f64, first_seed: u64) -> Vec<CaseSpec> {
    (0..n)
        .map(|i| CaseSpec {
            name: format!("gen-{:03}", i + 1),
            held_out: false,
            params: CaseParams {
                kind: LoadKind::Excite,
                duration: duration_s,
                seed: first_seed + i as u64,
                ..CaseParams::default()
            },
        })
        .collect()
}

/// The case `gen-NNN` (N ≥ 1) of [`generated_cases`] with the default 500 s and
/// [`GENERATED_FIRST_SEED`]; `None` for other names.
pub fn find_generated(name: &str) -> Option<CaseSpec> {
    let digits = name.strip_prefix("gen-")?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let k: u64 = digits.parse().ok()?;
    if k == 0 {
        return None;
    }
    Some(CaseSpec {
        name: name.to_string(),
        held_out: false,
        params: CaseParams {
            kind: LoadKind::Excite,
            seed: GENERATED_FIRST_SEED + k - 1,
            ..CaseParams::default()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loads::synth::{mean_std, periodogram};

    fn excite(seed: u64, duration: f64) -> CaseParams {
        CaseParams {
            kind: LoadKind::Excite,
            seed,
            duration,
            ..CaseParams::default()
        }
    }

    #[test]
    fn same_seed_same_history_other_seed_other() {
        let a = generate(&excite(5, 200.0)).unwrap();
        assert_eq!(a, generate(&excite(5, 200.0)).unwrap());
        let b = generate(&excite(6, 200.0)).unwrap();
        let differ = a.fx.iter().zip(&b.fx).filter(|(x, y)| x != y).count();
        assert!(differ > a.len() / 2);
        assert_eq!(a.len(), 10_001);
    }

    #[test]
    fn starts_at_rest_and_never_jumps() {
        // Continuity: between two samples a cross-fade, a 0.5 s half-cosine move or a 2 Hz
        // band can change the load by at most a small fraction of the scale. A jump (a
        // segment switched without its fade) would move a channel by up to PEAK_CAP·scale.
        // Bound: 2 Hz content at the capped peak moves ≤ 2π·2·1.2·dt ≈ 0.3 of the scale per
        // sample; the fades and moves of ≥ 0.5 s are far below. 0.35 leaves margin.
        for seed in 1..=6 {
            let h = generate(&excite(seed, 500.0)).unwrap();
            assert_eq!(h.sample(0), [0.0; 4], "seed {seed}");
            let scale = [
                SHEAR_SCALE_N,
                SHEAR_SCALE_N,
                MOMENT_SCALE_NM,
                MOMENT_SCALE_NM,
            ];
            for (c, ch) in h.channels().iter().enumerate() {
                let max_step = ch
                    .windows(2)
                    .map(|w| (w[1] - w[0]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    max_step < 0.35 * scale[c],
                    "seed {seed} channel {c}: {max_step}"
                );
            }
        }
    }

    #[test]
    fn sea_states_on_a_shallow_site_stay_below_the_breaking_limit() {
        // 12 m of water: the wind rules ask for Hs up to ~10 m; CaseParams refuses > 0.42 d.
        let mut base = CaseParams::default();
        base.site.water_depth = 12.0;
        let (mut physical, mut capped) = (0, 0);
        for seed in 1..=40 {
            for seg in plan(seed, 500.0, &base) {
                if let Shape::Physical(p) = &seg.shape {
                    physical += 1;
                    assert!(
                        p.wave_height <= 0.4 * 12.0 + 1e-12,
                        "seed {seed}: {}",
                        p.wave_height
                    );
                    capped += usize::from(p.wave_height == 0.4 * 12.0);
                    p.validate().unwrap();
                }
            }
        }
        // The cap acted (the test would pass vacuously on a deep site) but not everywhere.
        assert!(
            capped > 0 && capped < physical,
            "{capped} of {physical} capped"
        );
        let shallow = CaseParams {
            site: base.site.clone(),
            ..excite(4, 400.0)
        };
        generate(&shallow).unwrap();
    }

    #[test]
    fn segments_tile_the_record_with_fades_inside_their_neighbours() {
        for seed in 1..=20 {
            let segs = plan(seed, 500.0, &CaseParams::default());
            assert_eq!(segs[0].start_s, 0.0);
            assert!((segs.last().unwrap().end_s - 500.0).abs() < 1e-9);
            for w in segs.windows(2) {
                assert_eq!(w[0].end_s, w[1].start_s);
                let (a, b) = (w[0].end_s - w[0].start_s, w[1].end_s - w[1].start_s);
                assert!(w[1].fade_s <= 0.5 * a.min(b) + 1e-12);
            }
        }
    }

    #[test]
    fn a_single_segment_renders_exactly_its_shape() {
        // With one segment and no fade the history is the shape itself (scaled to SI),
        // a second computation of `render` by `render_shape`.
        let dt = 0.02;
        let n = 2500;
        let shape = Shape::Broadband {
            mean: [0.1, -0.05, 0.2, 0.3],
            mix: random_mix(&mut rng(3, 0), 0.05),
            corner_hz: 1.0,
        };
        let seg = Segment {
            start_s: 0.0,
            end_s: n as f64 * dt,
            fade_s: 1e-9,
            shape: shape.clone(),
        };
        let h = render(&[seg], n, dt, 9).unwrap();
        let x = render_shape(&shape, n + 1, dt, 9).unwrap();
        for (j, (fx, my)) in h.fx.iter().zip(&h.my).enumerate().skip(1) {
            assert!((fx - SHEAR_SCALE_N * x[0][j]).abs() < 1e-6);
            assert!((my - MOMENT_SCALE_NM * x[3][j]).abs() < 1e-3);
        }
    }

    #[test]
    fn broadband_mean_covariance_and_band_follow_the_recipe() {
        // Random-phase synthesis over one period: the mean has no sampling error and each
        // unit series has variance 1 exactly (Parseval), so channel i has mean m_i and the
        // covariance M Mᵀ up to the cross-correlation of independent phase sets, which is
        // O(1/√bins) (bins ≈ 2000 here: < 0.08 relative to the channel std, the bound).
        let (n, dt) = (10_000, 0.02);
        let mix = random_mix(&mut rng(4, 0), 0.1);
        let mean = [0.2, -0.1, 0.05, 0.4];
        let shape = Shape::Broadband {
            mean,
            mix,
            corner_hz: 0.5,
        };
        let x = render_shape(&shape, n, dt, 11).unwrap();
        for i in 0..4 {
            let (m, s) = mean_std(&x[i]);
            assert!((m - mean[i]).abs() < 1e-12, "mean {i}");
            let want: f64 = mix[i].iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((s / want - 1.0).abs() < 0.08, "std {i}: {s} vs {want}");
            // Band: the PSD 1/(1+(f/0.5)^4) puts ∫₄^∞ dx/(1+x⁴) / (π/2√2) ≈ 0.47 % of the
            // variance above 2 Hz (x = f/0.5; the tail integral ≈ 1/(3·4³)); allow 1 %.
            let p = periodogram(&x[i]);
            let df = 1.0 / (n as f64 * dt);
            let total: f64 = p.iter().sum();
            let above: f64 = p
                .iter()
                .enumerate()
                .filter(|(k, _)| *k as f64 * df > 2.0)
                .map(|(_, v)| v)
                .sum();
            assert!(above / total < 0.01, "channel {i}: {}", above / total);
        }
    }

    #[test]
    fn narrow_band_carries_its_variance_within_four_widths_of_the_centre() {
        // A Gaussian PSD of width σ_f holds all but 6e-5 of its mass within ±4σ_f; the random
        // mixing does not move frequencies. Bound 1e-3 allows for the grid.
        let (n, dt) = (7_500, 0.02);
        let (centre, width) = (0.12, 0.01);
        let shape = Shape::NarrowBand {
            mean: [0.0; 4],
            mix: random_mix(&mut rng(8, 0), 0.1),
            centre_hz: centre,
            width_hz: width,
        };
        let x = render_shape(&shape, n, dt, 2).unwrap();
        let df = 1.0 / (n as f64 * dt);
        for c in &x {
            let p = periodogram(c);
            let total: f64 = p.iter().sum();
            let inside: f64 = p
                .iter()
                .enumerate()
                .filter(|(k, _)| ((*k as f64 * df) - centre).abs() <= 4.0 * width)
                .map(|(_, v)| v)
                .sum();
            assert!(1.0 - inside / total < 1e-3, "{}", 1.0 - inside / total);
        }
    }

    #[test]
    fn reversal_path_reaches_every_target_and_rests_there() {
        let moves = [
            Move {
                target: 1.0,
                move_s: 2.0,
                rest_s: 3.0,
            },
            Move {
                target: -0.3,
                move_s: 0.5,
                rest_s: 0.0,
            },
            Move {
                target: 0.05,
                move_s: 4.0,
                rest_s: 1.0,
            },
        ];
        let dt = 0.01;
        let s = reversal_path(&moves, 1200, dt);
        let at = |t: f64| s[(t / dt).round() as usize];
        assert_eq!(at(0.0), 0.0);
        assert!((at(1.0) - 0.5).abs() < 1e-12, "half-way at half the move");
        for t in [2.0, 3.5, 4.99] {
            assert!((at(t) - 1.0).abs() < 1e-9, "rest at {t}");
        }
        assert!((at(5.5) + 0.3).abs() < 1e-9);
        assert!((at(9.5) - 0.05).abs() < 1e-9);
        assert_eq!(at(11.9), 0.05, "holds the last target");
    }

    #[test]
    fn recipe_reaches_every_shape_and_stays_below_the_cap() {
        let mut seen = [false; 6];
        for seed in 1..=30 {
            for s in plan(seed, 500.0, &CaseParams::default()) {
                let k = match s.shape {
                    Shape::Broadband { corner_hz, .. } if corner_hz < 0.1 => 2,
                    Shape::Broadband { .. } => 0,
                    Shape::NarrowBand { .. } => 1,
                    Shape::Reversals { .. } => 3,
                    Shape::Rotation { .. } => 4,
                    Shape::Physical(_) => 5,
                };
                seen[k] = true;
            }
        }
        assert_eq!(seen, [true; 6]);
        // The cap: no synthetic segment exceeds 1.2 S_f or 1.2 S_m; the physical storms stay
        // within the presets' own envelope, so the whole history stays below the cap too,
        // up to the overlap of two fading segments (a convex combination: still below).
        for seed in 1..=8 {
            let h = generate(&excite(seed, 500.0)).unwrap();
            for j in 0..h.len() {
                let f = h.fx[j].hypot(h.fy[j]) / SHEAR_SCALE_N;
                let m = h.mx[j].hypot(h.my[j]) / MOMENT_SCALE_NM;
                assert!(
                    f <= PEAK_CAP * 1.01 && m <= PEAK_CAP * 1.01,
                    "seed {seed} at {j}: {f} {m}"
                );
            }
        }
    }

    #[test]
    fn the_envelope_constants_are_the_presets_envelope() {
        // Recomputed from the twelve presets: the constants bracket it and are rounded
        // outwards by less than 0.5 % (three digits).
        let (mut lo, mut hi, mut shear, mut moment) =
            ([f64::MAX; 4], [f64::MIN; 4], 0.0f64, 0.0f64);
        for c in crate::loads::presets().cases {
            let h = crate::loads::generate(&c.params).unwrap();
            for j in 0..h.len() {
                let s = h.sample(j);
                for i in 0..4 {
                    lo[i] = lo[i].min(s[i]);
                    hi[i] = hi[i].max(s[i]);
                }
                shear = shear.max(s[0].hypot(s[1]));
                moment = moment.max(s[2].hypot(s[3]));
            }
        }
        let close = |constant: f64, actual: f64| {
            constant.abs() >= actual.abs() && constant.abs() <= 1.005 * actual.abs()
        };
        for i in 0..4 {
            assert!(close(PRESET_RANGE[i][0], lo[i]), "min {i}: {}", lo[i]);
            assert!(close(PRESET_RANGE[i][1], hi[i]), "max {i}: {}", hi[i]);
        }
        assert!(close(SHEAR_SCALE_N, shear), "{shear}");
        assert!(close(MOMENT_SCALE_NM, moment), "{moment}");
    }

    #[test]
    fn named_generated_cases_match_the_listed_ones() {
        let listed = generated_cases(12, 500.0, GENERATED_FIRST_SEED);
        assert_eq!(find_generated("gen-012").unwrap(), listed[11]);
        assert_eq!(find_generated("gen-001").unwrap(), listed[0]);
        for bad in ["gen-", "gen-000", "gen-1a", "prod-11", "gen--1"] {
            assert!(find_generated(bad).is_none(), "{bad}");
        }
    }
}
