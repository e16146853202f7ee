//! The turbine above the mudline: rotor thrust from the thrust-coefficient curve, the
//! rotor-speed schedule with its 1P/3P thrust harmonics, parked-rotor and tower drag, and the
//! single-degree-of-freedom tower mode per direction that turns these forces into dynamic
//! mudline shear and moment.
//!
//! - Production thrust: `T = ½ ρ A C_T(u_r) u_r |u_r|` (quasi-steady, rotor-effective wind
//!   `u_r`), times `1 + a₁ sin(ψ + φ₁) + a₃ sin(3ψ + φ₃)` with rotor azimuth `ψ = ∫Ω dt`.
//! - Rotor speed: `Ω = clamp(λ u/R, Ω_min, Ω_rated)` of the rotor wind low-passed with time
//!   constant `τ` (rotor inertia and controller).
//! - Idle: a parked, feathered rotor: `T = ½ ρ A c_parked u_r |u_r|`, no harmonics.
//! - Tower drag: `½ ρ C_d D(z) u(z)²` from the tower base to the hub, power-law shear
//!   `u(z) = u_hub (z/z_hub)^α`, the hub turbulence taken fully correlated over the height.
//! - Tower mode: `m q̈ + c q̇ + k q = F_gen(t)`, `k = m (2π f_t)²`, `c = 2 ζ m 2π f_t`, with
//!   the effective mass lumped at the hub; the mudline loads are the external loads minus the
//!   inertia force `m q̈` at the lever `z_hub + d` (d'Alembert). ζ is structural damping plus
//!   aerodynamic damping in production (large fore-aft, small side-side).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Operating mode of a load case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Power production: thrust from the C_T curve, rotor turning, aerodynamic damping.
    #[default]
    Production,
    /// Parked/idling rotor: drag only, little damping.
    Idle,
}

/// An 8 MW-class offshore turbine. Every field has the documented default and can be
/// overridden in a case's `[turbine]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Turbine {
    /// Rotor diameter (m). Default 167.
    pub rotor_diameter: f64,
    /// Hub height above the mean sea level (m). Default 110.
    pub hub_height: f64,
    /// Thrust-coefficient curve: `[wind speed (m/s), C_T]` rows, increasing speed, from
    /// cut-in (3 m/s) to cut-out (25 m/s); rated ≈ 11 m/s. Linear interpolation; production
    /// cases must have their mean wind inside this range.
    pub ct_curve: Vec<[f64; 2]>,
    /// Optimal tip-speed ratio of the below-rated schedule. Default 8.
    pub tip_speed_ratio: f64,
    /// Minimum rotor speed (rpm). Default 5.
    pub min_rotor_speed_rpm: f64,
    /// Rated rotor speed (rpm). Default 10.
    pub rated_rotor_speed_rpm: f64,
    /// Time constant of the rotor-speed response to the wind (s). Default 5.
    pub rotor_speed_lag: f64,
    /// 1P thrust harmonic (rotor imbalance), fraction of the thrust. Default 0.005.
    pub thrust_1p: f64,
    /// 3P thrust harmonic (tower shadow, shear), fraction of the thrust. Default 0.02.
    pub thrust_3p: f64,
    /// Drag coefficient of the parked rotor on the swept area. Default 0.05.
    pub parked_drag_coefficient: f64,
    /// Tower base height above the mean sea level (m). Default 15.
    pub tower_base_height: f64,
    /// Tower diameter at the base (m). Default 7.5.
    pub tower_base_diameter: f64,
    /// Tower diameter at the top (m). Default 5.
    pub tower_top_diameter: f64,
    /// Tower drag coefficient. Default 0.6.
    pub tower_drag_coefficient: f64,
    /// First fore-aft/side-side frequency of tower and foundation (Hz). Default 0.25.
    pub tower_frequency: f64,
    /// Effective modal mass lumped at the hub (kg). Default 650 000 (RNA plus a share of the
    /// tower).
    pub tower_modal_mass: f64,
    /// Structural (plus soil and hydrodynamic) damping ratio, both directions. Default 0.01.
    pub damping_structural: f64,
    /// Aerodynamic damping ratio fore-aft in production. Default 0.06.
    pub damping_aero_fore_aft: f64,
    /// Aerodynamic damping ratio side-side in production. Default 0.005.
    pub damping_aero_side_side: f64,
}

impl Default for Turbine {
    fn default() -> Self {
        Turbine {
            rotor_diameter: 167.0,
            hub_height: 110.0,
            ct_curve: vec![
                [3.0, 0.85],
                [4.0, 0.82],
                [5.0, 0.80],
                [6.0, 0.80],
                [7.0, 0.80],
                [8.0, 0.80],
                [9.0, 0.79],
                [10.0, 0.78],
                [11.0, 0.76],
                [12.0, 0.63],
                [13.0, 0.50],
                [14.0, 0.40],
                [15.0, 0.33],
                [16.0, 0.275],
                [17.0, 0.232],
                [18.0, 0.198],
                [19.0, 0.17],
                [20.0, 0.148],
                [21.0, 0.13],
                [22.0, 0.115],
                [23.0, 0.102],
                [24.0, 0.091],
                [25.0, 0.082],
            ],
            tip_speed_ratio: 8.0,
            min_rotor_speed_rpm: 5.0,
            rated_rotor_speed_rpm: 10.0,
            rotor_speed_lag: 5.0,
            thrust_1p: 0.005,
            thrust_3p: 0.02,
            parked_drag_coefficient: 0.05,
            tower_base_height: 15.0,
            tower_base_diameter: 7.5,
            tower_top_diameter: 5.0,
            tower_drag_coefficient: 0.6,
            tower_frequency: 0.25,
            tower_modal_mass: 6.5e5,
            damping_structural: 0.01,
            damping_aero_fore_aft: 0.06,
            damping_aero_side_side: 0.005,
        }
    }
}

impl Turbine {
    /// Rotor radius (m).
    pub fn radius(&self) -> f64 {
        0.5 * self.rotor_diameter
    }

    /// Swept area (m²).
    pub fn area(&self) -> f64 {
        std::f64::consts::PI * self.radius() * self.radius()
    }

    /// The wind-speed range of the C_T curve (m/s).
    pub fn ct_range(&self) -> (f64, f64) {
        let first = self.ct_curve.first().map(|r| r[0]).unwrap_or(0.0);
        let last = self.ct_curve.last().map(|r| r[0]).unwrap_or(0.0);
        (first, last)
    }

    /// C_T at wind speed `v` by linear interpolation, held constant beyond the curve's ends
    /// (instantaneous turbulent speeds can leave the range; the mean may not).
    pub fn ct(&self, v: f64) -> f64 {
        let c = &self.ct_curve;
        if c.is_empty() {
            return 0.0;
        }
        if v <= c[0][0] {
            return c[0][1];
        }
        let j = c.partition_point(|r| r[0] <= v);
        if j >= c.len() {
            return c[c.len() - 1][1];
        }
        let (a, b) = (c[j - 1], c[j]);
        a[1] + (v - a[0]) / (b[0] - a[0]) * (b[1] - a[1])
    }

    /// Scheduled rotor speed (rad/s) at wind speed `v`.
    pub fn rotor_speed(&self, v: f64) -> f64 {
        let rpm = std::f64::consts::PI / 30.0;
        (self.tip_speed_ratio * v / self.radius()).clamp(
            self.min_rotor_speed_rpm * rpm,
            self.rated_rotor_speed_rpm * rpm,
        )
    }

    /// Checks every field; the error names the field as `turbine.<name>`.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("rotor_diameter", self.rotor_diameter),
            ("hub_height", self.hub_height),
            ("tip_speed_ratio", self.tip_speed_ratio),
            ("min_rotor_speed_rpm", self.min_rotor_speed_rpm),
            ("rated_rotor_speed_rpm", self.rated_rotor_speed_rpm),
            ("rotor_speed_lag", self.rotor_speed_lag),
            ("tower_base_diameter", self.tower_base_diameter),
            ("tower_top_diameter", self.tower_top_diameter),
            ("tower_frequency", self.tower_frequency),
            ("tower_modal_mass", self.tower_modal_mass),
        ];
        for (name, v) in positive {
            crate::error::positive(&format!("turbine.{name}"), v)?;
        }
        let non_negative = [
            ("thrust_1p", self.thrust_1p),
            ("thrust_3p", self.thrust_3p),
            ("parked_drag_coefficient", self.parked_drag_coefficient),
            ("tower_base_height", self.tower_base_height),
            ("tower_drag_coefficient", self.tower_drag_coefficient),
            ("damping_structural", self.damping_structural),
            ("damping_aero_fore_aft", self.damping_aero_fore_aft),
            ("damping_aero_side_side", self.damping_aero_side_side),
        ];
        for (name, v) in non_negative {
            crate::error::non_negative(&format!("turbine.{name}"), v)?;
        }
        if self.min_rotor_speed_rpm > self.rated_rotor_speed_rpm {
            return Err(Error::invalid(
                "turbine.min_rotor_speed_rpm",
                "exceeds rated_rotor_speed_rpm",
            ));
        }
        if self.tower_base_height >= self.hub_height {
            return Err(Error::invalid(
                "turbine.tower_base_height",
                "must be below the hub",
            ));
        }
        if self.radius() >= self.hub_height {
            return Err(Error::invalid(
                "turbine.rotor_diameter",
                "the blade tips would reach the sea (radius ≥ hub height)",
            ));
        }
        if self.ct_curve.len() < 2 {
            return Err(Error::invalid(
                "turbine.ct_curve",
                "needs at least two rows",
            ));
        }
        for (i, r) in self.ct_curve.iter().enumerate() {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] >= 0.0 && r[1] >= 0.0) {
                return Err(Error::invalid(
                    "turbine.ct_curve",
                    format!("row {i} {r:?}: speeds and C_T must be finite and ≥ 0"),
                ));
            }
            if i > 0 && r[0] <= self.ct_curve[i - 1][0] {
                return Err(Error::invalid(
                    "turbine.ct_curve",
                    format!("row {i}: wind speeds must increase"),
                ));
            }
        }
        Ok(())
    }
}

/// Integrals of the tower drag profile: per unit `½ ρ C_d u_hub²`, the shear `∫D(z)(z/h)^{2α}dz`
/// (m²), its mudline moment (m³) with lever `z + d` and its generalised force on the tower
/// mode (m²).
#[derive(Debug, Clone, Copy)]
pub struct TowerDragProfile {
    /// Shear integral (m²).
    pub shear: f64,
    /// Moment integral (m³).
    pub moment: f64,
    /// Generalised-force integral (m²).
    pub modal: f64,
}

impl TowerDragProfile {
    /// Integrates the drag profile of `t` for shear exponent `alpha`, water depth `d` and mode
    /// shape `phi(z)`.
    pub fn new(t: &Turbine, alpha: f64, d: f64, phi: impl Fn(f64) -> f64) -> Self {
        let gl = super::quad::GaussLegendre::new(24);
        let (z0, z1) = (t.tower_base_height, t.hub_height);
        let mut p = TowerDragProfile {
            shear: 0.0,
            moment: 0.0,
            modal: 0.0,
        };
        for (z, w) in gl.on(z0, z1) {
            let dia = t.tower_base_diameter
                + (t.tower_top_diameter - t.tower_base_diameter) * (z - z0) / (z1 - z0);
            let q = w * dia * (z / z1).powf(2.0 * alpha);
            p.shear += q;
            p.moment += q * (z + d);
            p.modal += q * phi(z);
        }
        p
    }
}

/// A linear single-degree-of-freedom oscillator `m q̈ + c q̇ + k q = F`, integrated by the
/// Newmark average-acceleration rule (unconditionally stable, no numerical damping, period
/// error `(ω dt)²/12`: 8·10⁻⁵ at 0.25 Hz and dt = 0.02 s).
#[derive(Debug, Clone, Copy)]
pub struct Sdof {
    /// Mass (kg).
    pub m: f64,
    /// Damping (N·s/m).
    pub c: f64,
    /// Stiffness (N/m).
    pub k: f64,
}

/// State of an [`Sdof`]: displacement (m), velocity (m/s), acceleration (m/s²).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SdofState {
    /// Displacement (m).
    pub q: f64,
    /// Velocity (m/s).
    pub v: f64,
    /// Acceleration (m/s²).
    pub a: f64,
}

impl Sdof {
    /// The oscillator of frequency `f` (Hz), mass `m` (kg) and damping ratio `zeta`.
    pub fn new(m: f64, f: f64, zeta: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * f;
        Sdof {
            m,
            c: 2.0 * zeta * m * w,
            k: m * w * w,
        }
    }

    /// The state at rest under force `f` plus displacement `q` and velocity `v`.
    pub fn state(&self, q: f64, v: f64, f: f64) -> SdofState {
        SdofState {
            q,
            v,
            a: (f - self.c * v - self.k * q) / self.m,
        }
    }

    /// Integrates over the force samples `force` (every `dt`) from `start` (the state at
    /// sample 0, which must be consistent with `force[0]`), writing the acceleration of every
    /// sample into `acc`; returns the state after the last sample.
    ///
    /// # Panics
    /// If `acc.len() != force.len()`.
    pub fn run(&self, acc: &mut [f64], force: &[f64], dt: f64, start: SdofState) -> SdofState {
        assert_eq!(acc.len(), force.len(), "output length");
        let (b, g) = (0.25, 0.5);
        let keff = self.k + g / (b * dt) * self.c + self.m / (b * dt * dt);
        let mut s = start;
        if let Some(first) = acc.first_mut() {
            *first = s.a;
        }
        for j in 1..force.len() {
            // Effective load of the incremental-free (total) form of Newmark's method.
            let rhs = force[j]
                + self.m * (s.q / (b * dt * dt) + s.v / (b * dt) + (0.5 / b - 1.0) * s.a)
                + self.c
                    * (g / (b * dt) * s.q + (g / b - 1.0) * s.v + dt * (g / (2.0 * b) - 1.0) * s.a);
            let q = rhs / keff;
            let a = (q - s.q) / (b * dt * dt) - s.v / (b * dt) - (0.5 / b - 1.0) * s.a;
            let v = s.v + dt * ((1.0 - g) * s.a + g * a);
            s = SdofState { q, v, a };
            acc[j] = a;
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn ct_interpolates_and_holds_at_the_ends() {
        let t = Turbine::default();
        assert_eq!(t.ct(11.0), 0.76);
        assert!((t.ct(11.5) - 0.5 * (0.76 + 0.63)).abs() < 1e-15);
        assert_eq!(t.ct(1.0), 0.85);
        assert_eq!(t.ct(40.0), 0.082);
        assert_eq!(t.ct_range(), (3.0, 25.0));
        t.validate().unwrap();
    }

    #[test]
    fn rated_thrust_is_that_of_an_8_mw_class_rotor() {
        // ½ρA C_T V² at 11 m/s: 1.2–1.4 MN for an 8 MW-class 167 m rotor.
        let t = Turbine::default();
        let thrust = 0.5 * 1.225 * t.area() * t.ct(11.0) * 121.0;
        assert!((1.2e6..1.4e6).contains(&thrust), "{thrust}");
        // 1P at rated lies below the tower frequency, 3P above (soft-stiff design).
        let f1p = t.rotor_speed(11.0) / (2.0 * PI);
        assert!(
            f1p < t.tower_frequency && 3.0 * f1p > t.tower_frequency,
            "{f1p}"
        );
    }

    /// Steady-state amplitude of q under F = sin(2π f t), from the last two periods.
    fn steady_amplitude(s: &Sdof, f: f64, dt: f64) -> f64 {
        let n = (200.0 / dt) as usize;
        let force: Vec<f64> = (0..n)
            .map(|j| (2.0 * PI * f * j as f64 * dt).sin())
            .collect();
        let mut acc = vec![0.0; n];
        s.run(&mut acc, &force, dt, s.state(0.0, 0.0, 0.0));
        // Displacement from acceleration in steady state: q = −a/ω_f².
        let w = 2.0 * PI * f;
        let tail = (2.0 / f / dt) as usize;
        acc[n - tail..].iter().fold(0.0_f64, |m, a| m.max(a.abs())) / (w * w)
    }

    #[test]
    fn tower_response_peaks_at_its_frequency() {
        // Closed form for a SDOF: |q/F| = 1/k /√((1−r²)² + (2ζr)²), largest at
        // r = √(1 − 2ζ²) with the value 1/(2ζ√(1−ζ²) k). Sweep the integrator.
        let (f_t, zeta, dt) = (0.25, 0.02, 0.02);
        let s = Sdof::new(6.5e5, f_t, zeta);
        let freqs: Vec<f64> = (0..81).map(|i| 0.21 + 0.001 * i as f64).collect();
        let amps: Vec<f64> = freqs.iter().map(|&f| steady_amplitude(&s, f, dt)).collect();
        let i = amps
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap();
        let f_peak = f_t * (1.0 - 2.0 * zeta * zeta).sqrt();
        assert!(
            (freqs[i] - f_peak).abs() <= 0.001,
            "peak at {} Hz",
            freqs[i]
        );
        let want = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt() * s.k);
        // Sampling the sweep at 1 mHz and the sine at 50 Hz bounds the error to ~1 %.
        assert!((amps[i] / want - 1.0).abs() < 0.01, "{} vs {want}", amps[i]);
    }

    #[test]
    fn tower_drag_integrals_match_a_uniform_tower() {
        // Closed form for α = 0 and a uniform diameter D: shear D·L, moment D·L·(z̄ + d).
        let t = Turbine {
            tower_top_diameter: 7.5,
            ..Turbine::default()
        };
        let p = TowerDragProfile::new(&t, 0.0, 30.0, |_| 1.0);
        let l = t.hub_height - t.tower_base_height;
        assert!((p.shear - 7.5 * l).abs() < 1e-9);
        assert!((p.moment - 7.5 * l * (0.5 * (110.0 + 15.0) + 30.0)).abs() < 1e-7);
        assert!((p.modal - p.shear).abs() < 1e-9);
    }
}
