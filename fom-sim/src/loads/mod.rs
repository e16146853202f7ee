//! Mudline load cases: synthetic load histories `(fx, fy, mx, my)` at node 1 of the pile, the
//! named presets, import of real simulator output, and the file dispatcher used by the CLI.
//!
//! Where it sits: `loads` produces the [`LoadHistory`] that `simulate` consumes; `dataset`
//! runs both for a table of cases. The physics is split by ingredient:
//! [`wind`] (Kaimal, rotor averaging), [`waves`] (JONSWAP, dispersion, Morison),
//! [`turbine`] (thrust curve, rotor speed, drag, tower mode), [`synth`] (random-phase
//! synthesis). [`cases`] holds the twelve presets and the `cases.toml` format, [`openfast`]
//! the `.out` reader, [`operational`] the simpler seeded history of the benchmark. Beyond the
//! physical model: [`excite`], the seeded training recipe that fills the 4-D load space (`kind = "excite"`, cases `gen-NNN`); [`ood`], the
//! out-of-distribution test families (`ood-*`); [`coverage`], the statistics that compare them.
//!
//! Axes and signs (fom-sim's convention): z up, node 1 at the mudline; a force along the unit
//! horizontal direction `e` at height `z` above the mudline contributes `F e` to `(fx, fy)`
//! and `z F (e_z × e)` to `(mx, my)`: thrust along +x gives +fx and +my, along +y gives +fy
//! and −mx. Directions are in degrees from +x towards +y, the direction the wind blows *to*.

pub mod cases;
pub mod coverage;
pub mod excite;
pub mod ood;
pub mod openfast;
pub mod operational;
pub mod quad;
pub mod synth;
pub mod turbine;
pub mod waves;
pub mod wind;

use std::f64::consts::PI;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::io::LoadHistory;

pub use cases::{find_preset, presets, CaseSpec, CaseTable};
pub use excite::{find_generated, generated_cases, LoadKind};
pub use ood::{find_ood, ood_cases};
pub use openfast::{read_openfast, OpenFastImport};
pub use operational::operational_loads;
pub use turbine::{Mode, Turbine};

/// Site, pile and environment constants. Every field has the documented default and can be
/// overridden in a case's `[site]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Site {
    /// Water depth at the mean sea level (m). Default 30.
    pub water_depth: f64,
    /// Monopile diameter through the water column (m). Default 9.5.
    pub pile_diameter: f64,
    /// Morison inertia coefficient C_m. Default 2.
    pub inertia_coefficient: f64,
    /// Morison drag coefficient C_d. Default 1.
    pub drag_coefficient: f64,
    /// Air density (kg/m³). Default 1.225.
    pub air_density: f64,
    /// Water density (kg/m³). Default 1025.
    pub water_density: f64,
    /// Gravity (m/s²). Default 9.81.
    pub gravity: f64,
    /// Power-law wind shear exponent (for the tower drag profile). Default 0.14.
    pub shear_exponent: f64,
    /// Kaimal longitudinal length scale L_u (m). Default 340.2 (IEC: 8.1 Λ₁, Λ₁ = 42 m).
    pub turbulence_length_scale: f64,
    /// IEC coherence decay constant a. Default 12.
    pub coherence_decay: f64,
    /// IEC coherence scale L_c (m). Default 340.2.
    pub coherence_scale: f64,
    /// Highest synthesised wave frequency (Hz). Default 0.5 (shorter waves are diffracted by
    /// a 9.5 m pile and carry little energy).
    pub wave_max_frequency: f64,
}

impl Default for Site {
    fn default() -> Self {
        Site {
            water_depth: 30.0,
            pile_diameter: 9.5,
            inertia_coefficient: 2.0,
            drag_coefficient: 1.0,
            air_density: 1.225,
            water_density: 1025.0,
            gravity: 9.81,
            shear_exponent: 0.14,
            turbulence_length_scale: 340.2,
            coherence_decay: 12.0,
            coherence_scale: 340.2,
            wave_max_frequency: 0.5,
        }
    }
}

impl Site {
    /// Checks every field; the error names the field as `site.<name>`.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("water_depth", self.water_depth),
            ("pile_diameter", self.pile_diameter),
            ("air_density", self.air_density),
            ("water_density", self.water_density),
            ("gravity", self.gravity),
            ("turbulence_length_scale", self.turbulence_length_scale),
            ("coherence_scale", self.coherence_scale),
            ("wave_max_frequency", self.wave_max_frequency),
        ];
        for (name, v) in positive {
            crate::error::positive(&format!("site.{name}"), v)?;
        }
        let non_negative = [
            ("inertia_coefficient", self.inertia_coefficient),
            ("drag_coefficient", self.drag_coefficient),
            ("shear_exponent", self.shear_exponent),
            ("coherence_decay", self.coherence_decay),
        ];
        for (name, v) in non_negative {
            crate::error::non_negative(&format!("site.{name}"), v)?;
        }
        Ok(())
    }
}

/// The parameters of one load case, as read from TOML (`fom-sim loads --config`, a
/// `[[case]]` of `cases.toml`) or flags. Unknown keys are errors.
///
/// Defaults: production at 11 m/s, NTM class B turbulence, Hs 2 m, Tp 7 s, DNV γ, wind along
/// +x, no misalignment, 500 s at 0.02 s, seed 1, no ramp.
///
/// ```
/// let p: fom_sim::loads::CaseParams = toml::from_str("wind_speed = 13.0\nwave_height = 2.5").unwrap();
/// assert_eq!(p.wind_speed, 13.0);
/// assert_eq!(p.duration, 500.0);
/// p.validate().unwrap();
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaseParams {
    /// Which family makes the history: `"physical"` (default: the wind, waves and turbine of
    /// the keys below), `"excite"` (the training recipe of [`excite`]) or an
    /// out-of-distribution family of [`ood`] (`"sweep"`, `"steps"`, `"rotate"`, `"bimodal"`,
    /// `"pink"`). The synthetic kinds use `duration`, `dt`, `seed` and `ramp`; `excite` also
    /// `[turbine]` and `[site]` for its physical segments; the other keys do not apply.
    /// Omitted from files when physical, so physical cases read and write as before.
    #[serde(skip_serializing_if = "LoadKind::is_physical")]
    pub kind: LoadKind,
    /// `"production"` or `"idle"`.
    pub mode: Mode,
    /// Hub-height 10-minute mean wind speed (m/s).
    pub wind_speed: f64,
    /// Turbulence intensity σ/V; absent = IEC 61400-1 NTM class B, σ = 0.14 (0.75 V + 5.6).
    pub turbulence_intensity: Option<f64>,
    /// Significant wave height Hs (m); 0 = calm sea.
    pub wave_height: f64,
    /// Peak period Tp (s).
    pub wave_period: f64,
    /// JONSWAP peak enhancement γ; absent = the DNV rule from Tp/√Hs.
    pub wave_gamma: Option<f64>,
    /// Direction the wind blows towards (deg, from +x towards +y).
    pub wind_direction: f64,
    /// Wave direction relative to the wind (deg).
    pub misalignment: f64,
    /// Record length (s).
    pub duration: f64,
    /// Sample interval (s).
    pub dt: f64,
    /// Seed of the random phases.
    pub seed: u64,
    /// Length of the cosine ramp that brings the loads in from zero (s); 0 = the loads act
    /// in full from t = 0, as in the study (the tower mode then starts in its stationary
    /// state).
    pub ramp: f64,
    /// Turbine overrides (`[turbine]`).
    pub turbine: Turbine,
    /// Site overrides (`[site]`).
    pub site: Site,
    /// The `excite` recipe's version ([`excite::RECIPE_VERSION`]), which
    /// [`CaseParams::resolved`] records for an `excite` case so that a dataset case made by
    /// another version does not match and is made anew; absent otherwise. A case may name
    /// only this build's version.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recipe: Option<u32>,
}

impl Default for CaseParams {
    fn default() -> Self {
        CaseParams {
            kind: LoadKind::Physical,
            mode: Mode::Production,
            wind_speed: 11.0,
            turbulence_intensity: None,
            wave_height: 2.0,
            wave_period: 7.0,
            wave_gamma: None,
            wind_direction: 0.0,
            misalignment: 0.0,
            duration: 500.0,
            dt: 0.02,
            seed: 1,
            ramp: 0.0,
            turbine: Turbine::default(),
            site: Site::default(),
            recipe: None,
        }
    }
}

/// Largest accepted sample interval (s): it must resolve the 3P harmonic (≈ 0.5 Hz) and the
/// tower mode with many samples per period.
pub const MAX_DT: f64 = 0.1;

/// Most samples a generated history may have (`duration / dt`): 10⁷ samples (27 h at
/// 0.01 s) take ~0.4 GB as load arrays, far more than a training case needs; beyond it the
/// allocation itself would abort.
pub const MAX_SAMPLES: usize = 10_000_000;

impl CaseParams {
    /// Reads a case from a TOML file (same keys as the struct).
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::io::read_text(path, crate::io::MAX_TOML_BYTES)?;
        let p: CaseParams = toml::from_str(&text).map_err(|e| Error::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        p.validate()?;
        Ok(p)
    }

    /// The turbulence intensity in use (the NTM class B value when not given).
    pub fn turbulence_intensity(&self) -> f64 {
        self.turbulence_intensity
            .unwrap_or_else(|| wind::ntm_class_b(self.wind_speed))
    }

    /// The JONSWAP γ in use (the DNV rule when not given).
    pub fn wave_gamma(&self) -> f64 {
        self.wave_gamma
            .unwrap_or_else(|| waves::dnv_gamma(self.wave_height, self.wave_period))
    }

    /// A copy with the defaulted `turbulence_intensity` and `wave_gamma` filled in, so the
    /// record of a case (the dataset manifest) states every number it was made with.
    pub fn resolved(&self) -> Self {
        CaseParams {
            turbulence_intensity: Some(self.turbulence_intensity()),
            wave_gamma: Some(self.wave_gamma()),
            recipe: (self.kind == LoadKind::Excite).then_some(excite::RECIPE_VERSION),
            ..self.clone()
        }
    }

    /// Number of samples in one synthesis period, `round(duration/dt)`; the history has one
    /// more (t = 0 … duration).
    pub fn period_samples(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// Checks every parameter; the error names the field.
    pub fn validate(&self) -> Result<()> {
        self.turbine.validate()?;
        self.site.validate()?;
        if let Some(r) = self.recipe {
            if self.kind != LoadKind::Excite || r != excite::RECIPE_VERSION {
                return Err(Error::invalid(
                    "recipe",
                    format!(
                        "{r}: only a kind = \"excite\" case names a recipe, and this build \
                         generates version {} only",
                        excite::RECIPE_VERSION
                    ),
                ));
            }
        }
        let finite = |name: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::invalid(name, format!("{v} is not finite")))
            }
        };
        finite("wind_speed", self.wind_speed)?;
        finite("wind_direction", self.wind_direction)?;
        finite("misalignment", self.misalignment)?;
        finite("duration", self.duration)?;
        finite("dt", self.dt)?;
        finite("ramp", self.ramp)?;
        if self.wind_speed < 0.0 {
            return Err(Error::invalid(
                "wind_speed",
                format!("{} m/s is negative", self.wind_speed),
            ));
        }
        if self.mode == Mode::Production {
            let (lo, hi) = self.turbine.ct_range();
            if self.wind_speed < lo || self.wind_speed > hi {
                return Err(Error::invalid(
                    "wind_speed",
                    format!(
                        "{} m/s is beyond the thrust curve's range {lo}–{hi} m/s (cut-in to \
                         cut-out); use mode = \"idle\" outside it",
                        self.wind_speed
                    ),
                ));
            }
        } else if self.wind_speed > 80.0 {
            return Err(Error::invalid(
                "wind_speed",
                format!("{} m/s exceeds any design storm (80 m/s)", self.wind_speed),
            ));
        }
        if let Some(ti) = self.turbulence_intensity {
            if !(0.0..1.0).contains(&ti) {
                return Err(Error::invalid(
                    "turbulence_intensity",
                    format!("{ti} is not in [0, 1)"),
                ));
            }
        }
        if self.wave_height.is_nan() || self.wave_height < 0.0 {
            return Err(Error::invalid(
                "wave_height",
                format!("{} m: Hs must be ≥ 0", self.wave_height),
            ));
        }
        // A linear sea state in depth d breaks well before Hs reaches 0.6 d (Hmax ≈ 1.86 Hs
        // against the breaking limit 0.78 d).
        let d = self.site.water_depth;
        if self.wave_height > 0.42 * d {
            return Err(Error::invalid(
                "wave_height",
                format!(
                    "{} m: waves this high break in {d} m of water (limit 0.42 d = {:.1} m)",
                    self.wave_height,
                    0.42 * d
                ),
            ));
        }
        if self.wave_height > 0.0 && !(self.wave_period > 0.0 && self.wave_period.is_finite()) {
            return Err(Error::invalid(
                "wave_period",
                format!("{} s: Tp must be positive", self.wave_period),
            ));
        }
        if self.wave_height > 0.0 && 1.0 / self.wave_period >= self.site.wave_max_frequency {
            return Err(Error::invalid(
                "wave_period",
                format!(
                    "{} s: the peak lies above site.wave_max_frequency = {} Hz",
                    self.wave_period, self.site.wave_max_frequency
                ),
            ));
        }
        if let Some(g) = self.wave_gamma {
            if !(1.0..=10.0).contains(&g) {
                return Err(Error::invalid(
                    "wave_gamma",
                    format!("{g} is not in [1, 10]"),
                ));
            }
        }
        if self.dt <= 0.0 {
            return Err(Error::invalid(
                "dt",
                format!("{} s must be positive", self.dt),
            ));
        }
        if self.dt > MAX_DT {
            return Err(Error::invalid(
                "dt",
                format!(
                    "{} s is coarser than {MAX_DT} s, too coarse for 3P and the tower mode",
                    self.dt
                ),
            ));
        }
        if self.dt >= self.duration {
            return Err(Error::invalid(
                "dt",
                format!(
                    "{} s is not smaller than the duration {} s",
                    self.dt, self.duration
                ),
            ));
        }
        if self.duration / self.dt > MAX_SAMPLES as f64 {
            return Err(Error::invalid(
                "duration",
                format!(
                    "{} s at dt = {} s is more than {MAX_SAMPLES} samples",
                    self.duration, self.dt
                ),
            ));
        }
        if self.period_samples() < 16 {
            return Err(Error::invalid(
                "duration",
                format!(
                    "{} s holds fewer than 16 samples of {} s",
                    self.duration, self.dt
                ),
            ));
        }
        if !(0.0..=self.duration).contains(&self.ramp) {
            return Err(Error::invalid(
                "ramp",
                format!("{} s is not in [0, duration]", self.ramp),
            ));
        }
        if !self.kind.is_physical() {
            excite::validate_synthetic(self)?;
        }
        Ok(())
    }
}

/// The parts of a generated case, in the wind-aligned axes (fore-aft = along the wind,
/// side-side = 90° to its left), one period of samples each. For tests, plots and checks;
/// [`generate`] combines them into the mudline history.
#[derive(Debug, Clone)]
pub struct LoadParts {
    /// Hub-height wind (m/s).
    pub wind_hub: Vec<f64>,
    /// Rotor-effective wind (m/s).
    pub wind_rotor: Vec<f64>,
    /// Rotor force along the wind (N): thrust in production, drag when idle.
    pub rotor_force: Vec<f64>,
    /// Wave elevation at the pile (m).
    pub wave_elevation: Vec<f64>,
    /// Wave shear along the wave direction (N).
    pub wave_shear: Vec<f64>,
    /// Wave mudline moment for the wave direction (N·m).
    pub wave_moment: Vec<f64>,
    /// Tower-mode acceleration fore-aft and side-side (m/s²).
    pub tower_acc: [Vec<f64>; 2],
    /// Mudline shear fore-aft and side-side (N).
    pub shear: [Vec<f64>; 2],
    /// Mudline moment fore-aft and side-side (N·m), positive for a positive shear above.
    pub moment: [Vec<f64>; 2],
}

/// Generates the mudline load history of one case: `period_samples() + 1` samples from
/// t = 0 to `duration` (the synthesis is periodic, so the last sample repeats the first).
///
/// ```
/// let p = fom_sim::loads::CaseParams { duration: 20.0, ..Default::default() };
/// let h = fom_sim::loads::generate(&p).unwrap();
/// assert_eq!(h.len(), 1001);
/// assert!(h.my[0] > 0.0); // thrust along +x bends the pile about +y
/// ```
pub fn generate(params: &CaseParams) -> Result<LoadHistory> {
    match params.kind {
        LoadKind::Physical => {}
        LoadKind::Excite => return params.validate().and_then(|()| excite::generate(params)),
        _ => return params.validate().and_then(|()| ood::generate(params)),
    }
    let parts = generate_parts(params)?;
    let n = params.period_samples();
    let theta = params.wind_direction.to_radians();
    let (c, s) = (theta.cos(), theta.sin());
    let mut h = LoadHistory::zeros(n + 1, params.dt);
    for j in 0..=n {
        let i = j % n;
        let (sf, ss) = (parts.shear[0][i], parts.shear[1][i]);
        let (mf, ms) = (parts.moment[0][i], parts.moment[1][i]);
        // e_fa = (c, s), e_ss = (−s, c); e_z × e_fa = (−s, c), e_z × e_ss = (−c, −s).
        h.fx[j] = sf * c - ss * s;
        h.fy[j] = sf * s + ss * c;
        h.mx[j] = -mf * s - ms * c;
        h.my[j] = mf * c - ms * s;
    }
    h.validate()?;
    Ok(h)
}

/// RNG streams of one seed: independent phases for each ingredient.
const STREAM_WIND: u64 = 1;
const STREAM_WAVES: u64 = 2;
const STREAM_ROTOR: u64 = 3;

fn rng(seed: u64, stream: u64) -> ChaCha20Rng {
    let mut r = ChaCha20Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// Computes every part of a case (see [`LoadParts`]).
pub fn generate_parts(params: &CaseParams) -> Result<LoadParts> {
    params.validate()?;
    if !params.kind.is_physical() {
        return Err(Error::invalid(
            "kind",
            format!(
                "`{}` histories have no wind, wave and turbine parts",
                params.kind.name()
            ),
        ));
    }
    let (t, site) = (&params.turbine, &params.site);
    let n = params.period_samples();
    let dt = params.dt;
    let d = site.water_depth;
    let lever = t.hub_height + d;
    let phi = |z: f64| ((z + d) / lever).powi(2);

    // Wind.
    let v = params.wind_speed;
    let sigma = params.turbulence_intensity() * v;
    let wind = if v > 0.0 {
        let ph = synth::Phases::draw(n, dt, &mut rng(params.seed, STREAM_WIND));
        wind::synthesize(
            &ph,
            v,
            sigma,
            site.turbulence_length_scale,
            t.radius(),
            site.coherence_decay,
            site.coherence_scale,
        )
    } else {
        wind::WindSeries {
            hub: vec![0.0; n],
            rotor: vec![0.0; n],
        }
    };

    // Rotor force, with the rotor-speed schedule and the 1P/3P harmonics in production.
    let q_air = 0.5 * site.air_density * t.area();
    let mut rotor_force = vec![0.0; n];
    match params.mode {
        Mode::Production => {
            let mut r = rng(params.seed, STREAM_ROTOR);
            use rand::RngExt;
            let (p1, p3) = (2.0 * PI * r.random::<f64>(), 2.0 * PI * r.random::<f64>());
            let mut psi = 2.0 * PI * r.random::<f64>();
            let mut omega = t.rotor_speed(wind.rotor[0]);
            let alpha = dt / (t.rotor_speed_lag + dt);
            for (f, &u) in rotor_force.iter_mut().zip(&wind.rotor) {
                let harmonics =
                    1.0 + t.thrust_1p * (psi + p1).sin() + t.thrust_3p * (3.0 * psi + p3).sin();
                *f = q_air * t.ct(u) * u * u.abs() * harmonics;
                omega += alpha * (t.rotor_speed(u) - omega);
                psi += omega * dt;
            }
        }
        Mode::Idle => {
            for (f, &u) in rotor_force.iter_mut().zip(&wind.rotor) {
                *f = q_air * t.parked_drag_coefficient * u * u.abs();
            }
        }
    }

    // Tower drag from the hub-height wind.
    let drag = turbine::TowerDragProfile::new(t, site.shear_exponent, d, phi);
    let q_tower = 0.5 * site.air_density * t.tower_drag_coefficient;

    // Waves.
    let waves = if params.wave_height > 0.0 {
        let ph = synth::Phases::draw(n, dt, &mut rng(params.seed, STREAM_WAVES));
        let sea = waves::SeaState {
            hs: params.wave_height,
            tp: params.wave_period,
            gamma: params.wave_gamma(),
            f_max: site.wave_max_frequency,
            depth: d,
            diameter: site.pile_diameter,
            cm: site.inertia_coefficient,
            cd: site.drag_coefficient,
            rho: site.water_density,
            g: site.gravity,
        };
        waves::synthesize(&ph, &sea, phi)
    } else {
        waves::WaveLoads {
            elevation: vec![0.0; n],
            shear: vec![0.0; n],
            moment: vec![0.0; n],
            modal: vec![0.0; n],
        }
    };
    let mis = params.misalignment.to_radians();
    let proj = [mis.cos(), mis.sin()];

    // External loads per axis, optionally ramped.
    let ramp = |j: usize| {
        let tj = j as f64 * dt;
        if params.ramp > 0.0 && tj < params.ramp {
            0.5 * (1.0 - (PI * tj / params.ramp).cos())
        } else {
            1.0
        }
    };
    let mut shear = [vec![0.0; n], vec![0.0; n]];
    let mut moment = [vec![0.0; n], vec![0.0; n]];
    let mut modal = [vec![0.0; n], vec![0.0; n]];
    for j in 0..n {
        let r = ramp(j);
        let uh = wind.hub[j];
        let td = q_tower * uh * uh.abs();
        for a in 0..2 {
            let (mut s, mut m, mut g) = (
                proj[a] * waves.shear[j],
                proj[a] * waves.moment[j],
                proj[a] * waves.modal[j],
            );
            if a == 0 {
                s += rotor_force[j] + td * drag.shear;
                m += rotor_force[j] * lever + td * drag.moment;
                g += rotor_force[j] + td * drag.modal;
            }
            shear[a][j] = r * s;
            moment[a][j] = r * m;
            modal[a][j] = r * g;
        }
    }

    // Tower mode per axis; subtract its inertia force at the hub (d'Alembert).
    let zeta = match params.mode {
        Mode::Production => [
            t.damping_structural + t.damping_aero_fore_aft,
            t.damping_structural + t.damping_aero_side_side,
        ],
        Mode::Idle => [t.damping_structural, t.damping_structural],
    };
    let mut tower_acc = [vec![0.0; n], vec![0.0; n]];
    for a in 0..2 {
        let sdof = turbine::Sdof::new(t.tower_modal_mass, t.tower_frequency, zeta[a]);
        let start = if params.ramp > 0.0 {
            sdof.state(0.0, 0.0, modal[a][0])
        } else {
            // Periodic forcing: one pre-roll period from static equilibrium brings the mode to
            // its stationary state (the transient decays by exp(−2π ζ f T), e.g. e⁻⁸ for
            // ζ = 0.01 and T = 500 s), so the record starts mid-weather, not from a jolt.
            let s0 = sdof.state(modal[a][0] / sdof.k, 0.0, modal[a][0]);
            let mut scratch = vec![0.0; n];
            let mut forcing = modal[a].clone();
            forcing.push(modal[a][0]);
            scratch.push(0.0);
            let end = sdof.run(&mut scratch, &forcing, dt, s0);
            sdof.state(end.q, end.v, modal[a][0])
        };
        sdof.run(&mut tower_acc[a], &modal[a], dt, start);
        for j in 0..n {
            shear[a][j] -= sdof.m * tower_acc[a][j];
            moment[a][j] -= sdof.m * tower_acc[a][j] * lever;
        }
    }

    Ok(LoadParts {
        wind_hub: wind.hub,
        wind_rotor: wind.rotor,
        rotor_force,
        wave_elevation: waves.elevation,
        wave_shear: waves.shear,
        wave_moment: waves.moment,
        tower_acc,
        shear,
        moment,
    })
}

/// Reads a load history from any supported file: our CSV (`time,fx,fy,mx,my`), or OpenFAST
/// text output (`.out`, default channels `ReactFXss … ReactMYss`, see [`openfast`]).
/// Dispatches on the extension (`.csv`, `.out`); for other names on the content (a first
/// non-comment line with commas is CSV).
pub fn read_any(path: &Path) -> Result<LoadHistory> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "csv" => LoadHistory::read_csv(path),
        "out" => read_openfast(path, &OpenFastImport::default()),
        "outb" => Err(Error::parse(
            path,
            0,
            "binary OpenFAST output (.outb) is not supported; set OutFileFmt = 1 (text) in the \
             .fst file or convert with openfast_toolbox",
        )),
        _ => {
            let first = crate::io::first_content_line(path)?;
            match first.as_deref() {
                Some(l) if l.contains(',') => LoadHistory::read_csv(path),
                _ => read_openfast(path, &OpenFastImport::default()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loads::synth::mean_std;

    #[test]
    fn the_record_of_an_excite_case_names_the_recipe_and_no_other_version_is_accepted() {
        let excite = CaseParams {
            kind: LoadKind::Excite,
            ..Default::default()
        };
        let rec = excite.resolved();
        assert_eq!(rec.recipe, Some(excite::RECIPE_VERSION));
        rec.validate().unwrap();
        // A record read back equals the resolved parameters (what the dataset compares); one
        // written by the previous recipe, without the field, does not.
        let json = serde_json::to_string(&rec).unwrap();
        assert!(json.contains("\"recipe\":2"), "{json}");
        assert_eq!(serde_json::from_str::<CaseParams>(&json).unwrap(), rec);
        let old: CaseParams = serde_json::from_str(&json.replace(",\"recipe\":2", "")).unwrap();
        assert_ne!(old, rec);
        // Physical cases record none, so their files are as before.
        let physical = CaseParams::default().resolved();
        assert_eq!(physical.recipe, None);
        assert!(!serde_json::to_string(&physical).unwrap().contains("recipe"));
        for bad in [
            CaseParams {
                recipe: Some(1),
                ..excite.clone()
            },
            CaseParams {
                recipe: Some(excite::RECIPE_VERSION),
                ..CaseParams::default()
            },
        ] {
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains("recipe"), "{e}");
        }
    }

    fn short(p: CaseParams) -> CaseParams {
        CaseParams {
            duration: 100.0,
            ..p
        }
    }

    #[test]
    fn near_rated_mean_mudline_moment_is_150_to_250_mn_m() {
        // A ~15 MW turbine near rated wind puts 150–250 MN·m on the mudline.
        let p = CaseParams::default();
        let parts = generate_parts(&p).unwrap();
        let h = generate(&p).unwrap();
        let n = p.period_samples();
        let (my, _) = mean_std(&h.my[..n]);
        assert!((150e6..250e6).contains(&my), "mean my = {my}");
        // Closed form: the quasi-steady thrust at the mean speed times the lever arm,
        // ½ρA C_T(V) V² (h + d). The thrust curve peaks at rated, so turbulence lowers the
        // mean of C_T(u) u² (Jensen); allow 15 %.
        let t = &p.turbine;
        let lever = t.hub_height + p.site.water_depth;
        let qs = 0.5 * 1.225 * t.area() * t.ct(11.0) * 121.0 * lever;
        assert!(my < qs && my > 0.85 * qs, "{my} vs quasi-steady {qs}");
        // Second computation: the mean of the generated rotor force times the lever arm plus
        // the tower drag; waves and the tower-mode inertia average out over the period. The
        // tower drag is below 2 % of the total, the bound.
        let (rf, _) = mean_std(&parts.rotor_force);
        assert!(
            (my / (rf * lever) - 1.0).abs() < 0.02,
            "{my} vs {}",
            rf * lever
        );
        // Wind along +x and aligned waves: no side-side load at all.
        assert!(h.mx.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn loads_rotate_with_the_wind_direction() {
        // Wind along +y: +fy and −mx (the convention), same magnitudes as along +x.
        let p = short(CaseParams::default());
        let hx = generate(&p).unwrap();
        let hy = generate(&CaseParams {
            wind_direction: 90.0,
            ..p.clone()
        })
        .unwrap();
        for j in (0..hx.len()).step_by(97) {
            assert!((hy.fy[j] - hx.fx[j]).abs() < 1e-6 * hx.fx[j].abs().max(1.0));
            assert!((hy.mx[j] + hx.my[j]).abs() < 1e-6 * hx.my[j].abs().max(1.0));
        }
    }

    #[test]
    fn idle_tower_response_peaks_at_the_tower_frequency() {
        // In an idle case the inertia force m q̈ of the tower mode is the forcing filtered by
        // the SDOF: its spectrum must peak within the half-power band of f_t (±ζ f_t, with ζ =
        // 0.01 here) of the tower frequency — checked on a smoothed periodogram.
        let p = CaseParams {
            mode: Mode::Idle,
            wind_speed: 30.0,
            wave_height: 6.0,
            wave_period: 11.0,
            misalignment: 45.0,
            duration: 400.0,
            ..CaseParams::default()
        };
        let parts = generate_parts(&p).unwrap();
        for a in 0..2 {
            let per = synth::periodogram(&parts.tower_acc[a]);
            let df = 1.0 / p.duration;
            let sm: Vec<f64> = (0..per.len())
                .map(|k| {
                    per[k.saturating_sub(1)..(k + 2).min(per.len())]
                        .iter()
                        .sum::<f64>()
                })
                .collect();
            let k = sm
                .iter()
                .enumerate()
                .max_by(|x, y| x.1.total_cmp(y.1))
                .map(|(k, _)| k)
                .unwrap();
            let f = k as f64 * df;
            assert!(
                (f - 0.25).abs() <= 0.01 * 0.25 + df,
                "axis {a}: peak at {f} Hz"
            );
        }
    }

    #[test]
    fn same_seed_same_history_different_seed_different() {
        let p = short(CaseParams::default());
        let a = generate(&p).unwrap();
        let b = generate(&p).unwrap();
        assert_eq!(a, b);
        let c = generate(&CaseParams { seed: 2, ..p }).unwrap();
        assert_ne!(a.fx, c.fx);
        let diff = a.fx.iter().zip(&c.fx).filter(|(x, y)| x != y).count();
        assert!(diff > a.len() / 2);
    }

    #[test]
    fn steady_wind_thrust_carries_the_1p_and_3p_harmonics() {
        // Closed form: with no turbulence the rotor turns at the scheduled speed Ω(V) and the
        // thrust is T₀ (1 + a₁ sin(ψ + φ₁) + a₃ sin(3ψ + φ₃)). Demodulating at 1P and 3P must
        // return a₁ T₀ and a₃ T₀; over ~80 and ~250 cycles the leakage of a non-integer number
        // of cycles (of the other harmonic; the mean is removed first) is below 1 %, the bound.
        let p = CaseParams {
            turbulence_intensity: Some(0.0),
            wave_height: 0.0,
            ..CaseParams::default()
        };
        let parts = generate_parts(&p).unwrap();
        let t = &p.turbine;
        let t0 = 0.5 * p.site.air_density * t.area() * t.ct(11.0) * 121.0;
        let omega = t.rotor_speed(11.0);
        let (mean, _) = mean_std(&parts.rotor_force);
        assert!((mean / t0 - 1.0).abs() < 1e-3);
        for (h, a) in [(1.0, t.thrust_1p), (3.0, t.thrust_3p)] {
            let (mut c, mut s) = (0.0, 0.0);
            for (j, f) in parts.rotor_force.iter().map(|f| f - mean).enumerate() {
                let ph = h * omega * j as f64 * p.dt;
                c += f * ph.cos();
                s += f * ph.sin();
            }
            let n = parts.rotor_force.len() as f64;
            let amp = 2.0 * (c * c + s * s).sqrt() / n;
            assert!(
                (amp / (a * t0) - 1.0).abs() < 0.01,
                "{h}P: {amp} vs {}",
                a * t0
            );
        }
    }

    #[test]
    fn ramp_starts_from_zero() {
        let p = short(CaseParams {
            ramp: 20.0,
            ..CaseParams::default()
        });
        let h = generate(&p).unwrap();
        assert_eq!(h.sample(0), [0.0; 4]);
        assert!(h.my[2000] > 50e6);
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let cases = [
            (
                CaseParams {
                    wave_height: -1.0,
                    ..Default::default()
                },
                "wave_height",
            ),
            (
                CaseParams {
                    dt: 600.0,
                    ..Default::default()
                },
                "dt",
            ),
            (
                CaseParams {
                    dt: 1.0,
                    duration: 1.0,
                    ..Default::default()
                },
                "dt",
            ),
            (
                CaseParams {
                    wind_speed: 27.0,
                    ..Default::default()
                },
                "thrust curve",
            ),
            (
                CaseParams {
                    wind_speed: 2.0,
                    ..Default::default()
                },
                "thrust curve",
            ),
            (
                CaseParams {
                    turbulence_intensity: Some(-0.1),
                    ..Default::default()
                },
                "turbulence_intensity",
            ),
            (
                CaseParams {
                    wave_period: 0.0,
                    ..Default::default()
                },
                "wave_period",
            ),
            (
                CaseParams {
                    ramp: 900.0,
                    ..Default::default()
                },
                "ramp",
            ),
        ];
        for (p, want) in cases {
            let e = generate(&p).unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        let e: std::result::Result<CaseParams, _> = toml::from_str("wind_sped = 3.0");
        assert!(e.unwrap_err().to_string().contains("wind_sped"));
        let t = Turbine {
            hub_height: -1.0,
            ..Default::default()
        };
        let e = CaseParams {
            turbine: t,
            ..Default::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("turbine.hub_height"), "{e}");
    }
}
