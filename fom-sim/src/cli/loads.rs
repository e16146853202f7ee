//! `fom-sim loads`: one synthetic load case (from a preset, a TOML file and/or flags), or a
//! conversion of OpenFAST/CSV output into fom-sim's loads CSV.

use std::path::PathBuf;

use anyhow::Context;
use fom_sim::loads::openfast::{OpenFastImport, Sign};
use fom_sim::loads::{self, CaseParams, LoadKind, Mode};

/// Arguments of `fom-sim loads`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output CSV (time,fx,fy,mx,my in s, N, N, N·m, N·m).
    #[arg(long)]
    out: PathBuf,
    /// Start from a named preset (see `fom-sim cases`).
    #[arg(long, conflicts_with_all = ["config", "from"])]
    case: Option<String>,
    /// Start from a case file (TOML, the keys of a `[[case]]` without name).
    #[arg(long, conflicts_with = "from")]
    config: Option<PathBuf>,
    /// Convert a file instead of generating: OpenFAST text output (.out) or a loads CSV.
    #[arg(long)]
    from: Option<PathBuf>,
    /// With --from: channels to read, e.g. `fx=TwrBsFxt,fy=TwrBsFyt,mx=TwrBsMxt,my=TwrBsMyt`
    /// (default ReactFXss, ReactFYss, ReactMXss, ReactMYss).
    #[arg(long, requires = "from")]
    channels: Option<String>,
    /// With --from: `reaction` (negate: loads on the structure from the seabed) or `load`
    /// (as is); default by name: React* channels are reactions.
    #[arg(long, requires = "from", value_parser = ["reaction", "load"])]
    sign: Option<String>,
    /// Family of the history: `physical` (wind, waves, turbine), `excite` (the training
    /// recipe) or an out-of-distribution family (`sweep`, `steps`, `rotate`, `bimodal`,
    /// `pink`); see LOADS.md. Presets `gen-NNN` and `ood-…` set it already.
    #[arg(long, value_parser = ["physical", "excite", "sweep", "steps", "rotate", "bimodal", "pink"])]
    kind: Option<String>,
    /// `production` or `idle`.
    #[arg(long, value_parser = ["production", "idle"])]
    mode: Option<String>,
    /// Hub-height 10-min mean wind speed (m/s).
    #[arg(long, allow_negative_numbers = true)]
    wind_speed: Option<f64>,
    /// Turbulence intensity σ/V (default IEC NTM class B).
    #[arg(long, allow_negative_numbers = true)]
    turbulence_intensity: Option<f64>,
    /// Significant wave height Hs (m).
    #[arg(long, allow_negative_numbers = true)]
    wave_height: Option<f64>,
    /// Peak period Tp (s).
    #[arg(long, allow_negative_numbers = true)]
    wave_period: Option<f64>,
    /// JONSWAP γ (default from the DNV Tp/√Hs rule).
    #[arg(long, allow_negative_numbers = true)]
    wave_gamma: Option<f64>,
    /// Direction the wind blows towards (deg from +x towards +y).
    #[arg(long, allow_negative_numbers = true)]
    wind_direction: Option<f64>,
    /// Wave direction relative to the wind (deg).
    #[arg(long, allow_negative_numbers = true)]
    misalignment: Option<f64>,
    /// Record length (s).
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Sample interval (s).
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// Seed of the random phases.
    #[arg(long)]
    seed: Option<u64>,
    /// Cosine ramp length (s); 0 = loads in full from t = 0.
    #[arg(long, allow_negative_numbers = true)]
    ramp: Option<f64>,
}

impl Args {
    fn has_generation_flags(&self) -> bool {
        self.mode.is_some()
            || self.kind.is_some()
            || self.wind_speed.is_some()
            || self.turbulence_intensity.is_some()
            || self.wave_height.is_some()
            || self.wave_period.is_some()
            || self.wave_gamma.is_some()
            || self.wind_direction.is_some()
            || self.misalignment.is_some()
            || self.duration.is_some()
            || self.dt.is_some()
            || self.seed.is_some()
            || self.ramp.is_some()
    }

    /// The case: preset or file or defaults, then the flags on top.
    fn params(&self) -> anyhow::Result<CaseParams> {
        let mut p = if let Some(name) = &self.case {
            loads::find_preset(name)?.params
        } else if let Some(path) = &self.config {
            CaseParams::load(path)?
        } else {
            CaseParams::default()
        };
        if let Some(k) = &self.kind {
            p.kind = toml::Value::String(k.clone()).try_into::<LoadKind>()?;
        }
        if let Some(m) = &self.mode {
            p.mode = if m == "idle" {
                Mode::Idle
            } else {
                Mode::Production
            };
        }
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        set(&mut p.wind_speed, self.wind_speed);
        set(&mut p.wave_height, self.wave_height);
        set(&mut p.wave_period, self.wave_period);
        set(&mut p.wind_direction, self.wind_direction);
        set(&mut p.misalignment, self.misalignment);
        set(&mut p.duration, self.duration);
        set(&mut p.dt, self.dt);
        set(&mut p.ramp, self.ramp);
        if self.turbulence_intensity.is_some() {
            p.turbulence_intensity = self.turbulence_intensity;
        }
        if self.wave_gamma.is_some() {
            p.wave_gamma = self.wave_gamma;
        }
        if let Some(s) = self.seed {
            p.seed = s;
        }
        p.validate()?;
        Ok(p)
    }
}

/// Generates or converts, then writes the CSV atomically.
pub fn run(args: Args) -> anyhow::Result<()> {
    let history = if let Some(from) = &args.from {
        super::refuse_overwriting_input(&args.out, &[from.as_path()])?;
        anyhow::ensure!(
            !args.has_generation_flags(),
            "--from converts a file; generation flags (--wind-speed, …) do not apply"
        );
        let is_csv = from
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
        if args.channels.is_some() || args.sign.is_some() || !is_csv {
            let mut import = OpenFastImport::default();
            if let Some(c) = &args.channels {
                import = import.with_channels(c)?;
            }
            import.sign = args.sign.as_deref().map(|s| {
                if s == "reaction" {
                    Sign::Reaction
                } else {
                    Sign::Load
                }
            });
            if args.channels.is_none() && args.sign.is_none() {
                fom_sim::read_any(from)?
            } else {
                loads::read_openfast(from, &import)?
            }
        } else {
            fom_sim::read_any(from)?
        }
    } else {
        let p = args.params()?;
        loads::generate(&p).context("generating the load case")?
    };
    history.write_csv(&args.out)?;
    eprintln!(
        "fom-sim: wrote {} samples ({} s) to {}",
        history.len(),
        history.duration(),
        args.out.display()
    );
    Ok(())
}
