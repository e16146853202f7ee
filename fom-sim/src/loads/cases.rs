//! The twelve named load-case presets (normal to extreme, production and idle; one held out
//! for testing) and the `cases.toml` format of a case table.
//!
//! `cases.toml`:
//! ```toml
//! [defaults]            # optional: applied to every case (any CaseParams key)
//! duration = 200.0
//!
//! [[case]]
//! name = "prod-11"      # required: folder name in the dataset ([A-Za-z0-9._-])
//! preset = "prod-11"    # optional: start from a preset's parameters
//!
//! [[case]]
//! name = "gusty"
//! held_out = true       # optional, default false
//! wind_speed = 14.0     # any CaseParams key; [case.turbine] / [case.site] tables too
//! turbulence_intensity = 0.2
//! ```
//! Precedence: preset < `[defaults]` < the case's own keys (tables merge key by key).

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::turbine::Mode;
use super::CaseParams;
use crate::error::{Error, Result};

/// One named case of a table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseSpec {
    /// Name, also the case's folder in a dataset.
    pub name: String,
    /// Reserved for testing the trained ROM, not for training.
    pub held_out: bool,
    /// The load-case parameters.
    pub params: CaseParams,
}

/// An ordered table of cases (the order of `cases.toml`, or of the presets).
#[derive(Debug, Clone, PartialEq)]
pub struct CaseTable {
    /// The cases, in order.
    pub cases: Vec<CaseSpec>,
}

/// `(name, mode, V, TI or None = NTM, Hs, Tp, wind direction, misalignment, held out)`.
type Row = (
    &'static str,
    Mode,
    f64,
    Option<f64>,
    f64,
    f64,
    f64,
    f64,
    bool,
);

const P: Mode = Mode::Production;
const I: Mode = Mode::Idle;

/// The preset rows. Sea states follow the wind (Hs, Tp growing with V). ETM is IEC 61400-1's
/// extreme turbulence model for class IB at 11 m/s,
/// `σ = c I_ref (0.072 (V_ave/c + 3)(V/c − 4) + 10)` with c = 2 m/s, V_ave = 10 m/s:
/// TI = 0.277. The storm is the class I 50-year 10-minute wind (V_ref = 50 m/s, EWM TI 0.11)
/// with a 50-year sea for 30 m of water.
const ROWS: [Row; 12] = [
    ("prod-05", P, 5.0, None, 1.0, 5.5, 0.0, 0.0, false),
    ("prod-07", P, 7.0, None, 1.2, 6.0, 30.0, 10.0, false),
    ("prod-09", P, 9.0, None, 1.5, 6.5, 0.0, 0.0, false),
    ("prod-11", P, 11.0, None, 2.0, 7.0, 0.0, 0.0, false),
    ("prod-13", P, 13.0, None, 2.5, 7.5, 20.0, 15.0, true),
    ("prod-15", P, 15.0, None, 3.0, 8.0, 60.0, 30.0, false),
    ("prod-19", P, 19.0, None, 4.0, 9.0, 0.0, -20.0, false),
    ("prod-24", P, 24.0, None, 5.5, 10.0, 45.0, 0.0, false),
    (
        "prod-etm-11",
        P,
        11.0,
        Some(0.277),
        2.5,
        7.5,
        0.0,
        0.0,
        false,
    ),
    ("idle-15", I, 15.0, None, 3.0, 8.0, 90.0, 60.0, false),
    ("idle-30", I, 30.0, None, 7.0, 11.5, 30.0, 30.0, false),
    (
        "storm-50y",
        I,
        50.0,
        Some(0.11),
        9.5,
        14.0,
        30.0,
        10.0,
        false,
    ),
];

/// The twelve presets, in order; exactly one (`prod-13`, mid-range production) is held out.
pub fn presets() -> CaseTable {
    let cases = ROWS
        .iter()
        .enumerate()
        .map(
            |(i, &(name, mode, v, ti, hs, tp, dir, mis, held_out))| CaseSpec {
                name: name.to_string(),
                held_out,
                params: CaseParams {
                    mode,
                    wind_speed: v,
                    turbulence_intensity: ti,
                    wave_height: hs,
                    wave_period: tp,
                    wind_direction: dir,
                    misalignment: mis,
                    seed: 101 + i as u64,
                    ..CaseParams::default()
                },
            },
        )
        .collect();
    CaseTable { cases }
}

/// The preset called `name` (one of the twelve, an out-of-distribution case `ood-…` of
/// [`super::ood_cases`], or a generated case `gen-NNN` of [`super::find_generated`]), or an
/// error listing the valid names.
pub fn find_preset(name: &str) -> Result<CaseSpec> {
    if let Some(spec) = super::find_ood(name).or_else(|| super::find_generated(name)) {
        return Ok(spec);
    }
    let table = presets();
    let names: Vec<&str> = table.cases.iter().map(|c| c.name.as_str()).collect();
    let list = names.join(", ");
    let ood = super::ood_cases()
        .into_iter()
        .map(|c| c.name)
        .collect::<Vec<_>>()
        .join(", ");
    table
        .cases
        .into_iter()
        .find(|c| c.name == name)
        .ok_or_else(|| {
            Error::invalid(
                "case",
                format!(
                    "unknown case `{name}`; presets are: {list}; out-of-distribution cases: \
                     {ood}; generated cases: gen-001, gen-002, …"
                ),
            )
        })
}

/// Merges `over` into `base` key by key, one table level deep (for `[turbine]`, `[site]`).
fn merge(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

fn to_table(p: &CaseParams) -> Result<toml::Table> {
    toml::Table::try_from(p).map_err(|e| Error::invalid("case", e.to_string()))
}

impl CaseTable {
    /// Reads a `cases.toml` (see the module docs) and validates every case.
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::io::read_text(path, crate::io::MAX_TOML_BYTES)?;
        Self::parse(&text, path)
    }

    /// Parses the text of a `cases.toml`; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self> {
        let err = |message: String| Error::Toml {
            path: path.to_path_buf(),
            message,
        };
        let mut root: toml::Table = toml::from_str(text).map_err(|e| err(e.to_string()))?;
        let defaults = match root.remove("defaults") {
            None => toml::Table::new(),
            Some(toml::Value::Table(t)) => t,
            Some(_) => return Err(err("`defaults` must be a table".into())),
        };
        let list = match root.remove("case") {
            Some(toml::Value::Array(a)) => a,
            None => return Err(err("no [[case]] entries".into())),
            Some(_) => return Err(err("`case` must be an array of tables ([[case]])".into())),
        };
        if let Some(k) = root.keys().next() {
            return Err(err(format!(
                "unknown top-level key `{k}` (expected [defaults], [[case]])"
            )));
        }
        let mut cases = Vec::with_capacity(list.len());
        for (i, entry) in list.into_iter().enumerate() {
            let toml::Value::Table(mut t) = entry else {
                return Err(err(format!("case {}: not a table", i + 1)));
            };
            let name = match t.remove("name") {
                Some(toml::Value::String(s)) => s,
                _ => return Err(err(format!("case {}: missing string `name`", i + 1))),
            };
            let ctx = |m: String| err(format!("case `{name}`: {m}"));
            let held_out = match t.remove("held_out") {
                None => false,
                Some(toml::Value::Boolean(b)) => b,
                Some(_) => return Err(ctx("`held_out` must be true or false".into())),
            };
            let mut params = match t.remove("preset") {
                None => toml::Table::new(),
                Some(toml::Value::String(p)) => {
                    let spec = find_preset(&p).map_err(|e| ctx(e.to_string()))?;
                    to_table(&spec.params)?
                }
                Some(_) => return Err(ctx("`preset` must be a string".into())),
            };
            merge(&mut params, &defaults);
            merge(&mut params, &t);
            let params: CaseParams = toml::Value::Table(params)
                .try_into()
                .map_err(|e: toml::de::Error| ctx(e.to_string()))?;
            params.validate().map_err(|e| ctx(e.to_string()))?;
            cases.push(CaseSpec {
                name,
                held_out,
                params,
            });
        }
        let table = CaseTable { cases };
        table.check_names().map_err(|e| err(e.to_string()))?;
        Ok(table)
    }

    /// Checks that names are unique, non-empty and safe as folder names.
    pub fn check_names(&self) -> Result<()> {
        if self.cases.is_empty() {
            return Err(Error::invalid("case", "the table has no cases"));
        }
        let mut seen = std::collections::HashSet::new();
        for c in &self.cases {
            let ok = !c.name.is_empty()
                && !c.name.starts_with('.')
                && c.name
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '-' | '_' | '.'));
            if !ok {
                return Err(Error::invalid(
                    "case.name",
                    format!(
                        "`{}`: use letters, digits, '-', '_', '.' (not leading)",
                        c.name
                    ),
                ));
            }
            if !seen.insert(c.name.as_str()) {
                return Err(Error::invalid(
                    "case.name",
                    format!("`{}` appears twice", c.name),
                ));
            }
        }
        Ok(())
    }

    /// A plain-text table of the cases (for `fom-sim cases`).
    pub fn describe(&self) -> String {
        let mut s = format!(
            "{:<12} {:<10} {:>6} {:>6} {:>6} {:>6} {:>5} {:>6} {:>6} {:>5} {:>5} {}\n",
            "name",
            "mode",
            "V m/s",
            "TI",
            "Hs m",
            "Tp s",
            "γ",
            "dir °",
            "mis °",
            "T s",
            "seed",
            "held-out"
        );
        for c in &self.cases {
            let p = &c.params;
            s.push_str(&format!(
                "{:<12} {:<10} {:>6.1} {:>6.3} {:>6.1} {:>6.1} {:>5.2} {:>6.0} {:>6.0} {:>5.0} {:>5} {}\n",
                c.name,
                match (p.kind.is_physical(), p.mode) {
                    (false, _) => p.kind.name(),
                    (true, Mode::Production) => "production",
                    (true, Mode::Idle) => "idle",
                },
                p.wind_speed,
                p.turbulence_intensity(),
                p.wave_height,
                p.wave_period,
                p.wave_gamma(),
                p.wind_direction,
                p.misalignment,
                p.duration,
                p.seed,
                if c.held_out { "yes" } else { "" }
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_twelve_valid_cases_with_one_held_out_production_case() {
        let t = presets();
        assert_eq!(t.cases.len(), 12);
        t.check_names().unwrap();
        for c in &t.cases {
            c.params.validate().unwrap();
        }
        let held: Vec<_> = t.cases.iter().filter(|c| c.held_out).collect();
        assert_eq!(held.len(), 1);
        assert_eq!(held[0].params.mode, Mode::Production);
        let idle = t
            .cases
            .iter()
            .filter(|c| c.params.mode == Mode::Idle)
            .count();
        assert!(idle >= 2);
    }

    #[test]
    fn table_merges_preset_defaults_and_case_keys() {
        let text = r#"
[defaults]
duration = 20.0

[[case]]
name = "a"
preset = "storm-50y"
seed = 7

[[case]]
name = "b"
held_out = true
wind_speed = 14.0
[case.turbine]
tower_frequency = 0.3
"#;
        let t = CaseTable::parse(text, Path::new("cases.toml")).unwrap();
        let a = &t.cases[0].params;
        assert_eq!(
            (a.mode, a.wind_speed, a.duration, a.seed),
            (Mode::Idle, 50.0, 20.0, 7)
        );
        let b = &t.cases[1];
        assert!(b.held_out);
        assert_eq!(b.params.turbine.tower_frequency, 0.3);
        assert_eq!(b.params.turbine.hub_height, 110.0);
        assert_eq!(b.params.duration, 20.0);
    }

    #[test]
    fn bad_tables_are_clear_errors() {
        let p = Path::new("c.toml");
        let e = CaseTable::parse("[[case]]\nname = \"x\"\npreset = \"nope\"\n", p).unwrap_err();
        assert!(e.to_string().contains("unknown case `nope`"), "{e}");
        let e = CaseTable::parse("[[case]]\nname = \"x\"\nwave_height = -2.0\n", p).unwrap_err();
        assert!(
            e.to_string().contains("case `x`") && e.to_string().contains("wave_height"),
            "{e}"
        );
        let e = CaseTable::parse("[[case]]\nname = \"x\"\nwindspeed = 2.0\n", p).unwrap_err();
        assert!(e.to_string().contains("windspeed"), "{e}");
        let e =
            CaseTable::parse("[[case]]\nname = \"x\"\n[[case]]\nname = \"x\"\n", p).unwrap_err();
        assert!(e.to_string().contains("twice"), "{e}");
        let e = CaseTable::parse("[[case]]\nname = \"../x\"\n", p).unwrap_err();
        assert!(e.to_string().contains("../x"), "{e}");
        assert!(find_preset("prod-99")
            .unwrap_err()
            .to_string()
            .contains("prod-11"));
    }
}
