//! Import of OpenFAST text output (`.out`) as a mudline load history.
//!
//! Format: free text lines, then a channel-name row starting with `Time`, a unit row with
//! every unit in parentheses, then one tab-separated (or space-separated) row per sample.
//! By default the SubDyn base-reaction channels `ReactFXss`, `ReactFYss`, `ReactMXss`,
//! `ReactMYss` are read; any other four channels can be named instead.
//!
//! Conversion:
//! - Units come from the unit row: forces `N`, `kN`, `MN`; moments `N-m`, `kN-m`, `MN-m`
//!   (also written `Nm`, `N*m`, `N·m`); everything becomes N and N·m.
//! - Signs: SubDyn's `React*` channels are the reactions of the seabed on the structure, the
//!   negative of the loads the structure puts on the foundation (FAST 7's tower-base loads
//!   map to them as `ReactFXss = −TwrBsFxt`), while fom-sim's loads act *on* the pile head.
//!   So [`Sign::Reaction`] channels are negated. Channels that OpenFAST already negated
//!   (header `-ReactFXss`, from `"-ReactFXss"` in the OutList) are negated once more, i.e.
//!   taken as they are. Other channel names default to [`Sign::Load`] (taken as they are).
//!   Both sides use right-handed axes with z up, so no axis is swapped.
//! - Times are shifted so the record starts at t = 0 (fom-sim applies the loads from t = 0).

use std::path::Path;

use crate::error::{Error, Result};
use crate::io::{excerpt, BoundedLines, LoadHistory};

/// The sign convention of a channel, from its name without a leading `-`: the SubDyn
/// base reactions (`ReactFXss` …, OpenFAST) and the HydroDyn/platform reaction families
/// are reactions on the structure; everything else (ElastoDyn/FAST 7 tower-base loads
/// `TwrBsFxt` …, `YawBr*`, user channels) are loads on the foundation.
pub fn sign_of(channel: &str) -> Sign {
    let base = channel.trim().trim_start_matches('-').to_ascii_lowercase();
    if base.starts_with("react") {
        Sign::Reaction
    } else {
        Sign::Load
    }
}

/// Decimal places of a number as written (`30.0125` → 4, `3.0125E+01` → 3).
fn decimal_places(text: &str) -> usize {
    let (mantissa, exp) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i64>().unwrap_or(0)),
        None => (text, 0),
    };
    let frac = mantissa.split_once('.').map_or(0, |(_, f)| f.len()) as i64;
    (frac - exp).clamp(0, 17) as usize
}

/// `x` rounded to `decimals` places: the double nearest to the decimal so written.
fn round_to_decimals(x: f64, decimals: usize) -> f64 {
    format!("{x:.decimals$}").parse().unwrap_or(x)
}

/// What a channel holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    /// Reactions on the structure (negated on import).
    Reaction,
    /// Loads on the foundation (taken as they are).
    Load,
}

/// How to read an OpenFAST file: which channels are `fx, fy, mx, my`, and their sign.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenFastImport {
    /// The time channel. Default `Time`.
    pub time: String,
    /// The channels holding `fx, fy, mx, my`. Default `ReactFXss, ReactFYss, ReactMXss,
    /// ReactMYss`.
    pub channels: [String; 4],
    /// The sign convention of the channels; `None` = [`Sign::Reaction`] for names starting
    /// with `React`, else [`Sign::Load`].
    pub sign: Option<Sign>,
}

impl Default for OpenFastImport {
    fn default() -> Self {
        OpenFastImport {
            time: "Time".into(),
            channels: ["ReactFXss", "ReactFYss", "ReactMXss", "ReactMYss"].map(String::from),
            sign: None,
        }
    }
}

impl OpenFastImport {
    /// Parses `fx=NAME,fy=NAME,mx=NAME,my=NAME` (any subset; the rest keep their defaults).
    pub fn with_channels(mut self, spec: &str) -> Result<Self> {
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (key, name) = item.split_once('=').ok_or_else(|| {
                Error::invalid("channels", format!("`{item}` is not of the form fx=NAME"))
            })?;
            let idx = match key.trim() {
                "fx" => 0,
                "fy" => 1,
                "mx" => 2,
                "my" => 3,
                "time" => {
                    self.time = name.trim().to_string();
                    continue;
                }
                other => {
                    return Err(Error::invalid(
                        "channels",
                        format!("unknown key `{other}` (use time, fx, fy, mx, my)"),
                    ))
                }
            };
            self.channels[idx] = name.trim().to_string();
        }
        Ok(self)
    }
}

/// Force (`false`) or moment (`true`) unit → factor to SI.
fn unit_factor(unit: &str) -> Option<(f64, bool)> {
    let u = unit
        .trim()
        .trim_start_matches('(')
        .trim_end_matches(')')
        .trim();
    let norm: String = u
        .chars()
        .filter(|c| !matches!(c, '-' | '*' | '·' | '.' | ' ' | '_'))
        .collect::<String>()
        .to_ascii_lowercase();
    Some(match norm.as_str() {
        "n" => (1.0, false),
        "kn" => (1e3, false),
        "mn" => (1e6, false),
        "nm" => (1.0, true),
        "knm" => (1e3, true),
        "mnm" => (1e6, true),
        _ => return None,
    })
}

fn split_row(line: &str) -> Vec<&str> {
    if line.contains('\t') {
        line.split('\t')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// Reads the four channels of `import` from an OpenFAST text output file; see the module
/// docs for the unit and sign conversion.
pub fn read_openfast(path: &Path, import: &OpenFastImport) -> Result<LoadHistory> {
    // Line by line within the size limits; FAST v7/v8 write `kN·m` in Latin-1, which
    // `decode_line` reads as such.
    let mut reader = BoundedLines::open(path)?;
    let mut owned: Vec<String> = Vec::new();
    while let Some((_, line)) = reader.next_line()? {
        owned.push(line.into_owned());
    }
    let lines: Vec<&str> = owned.iter().map(String::as_str).collect();
    // The channel-name row starts with the time channel and is followed by a unit row of
    // the same width (a description line may also start with "Time"): every unit in
    // parentheses (OpenFAST, FAST) or bare (the SubDyn driver), but never a number.
    let is_units = |l: &str, width: usize| {
        let u = split_row(l);
        u.len() == width
            && (u.iter().all(|t| t.starts_with('(') && t.ends_with(')'))
                || u.iter().all(|t| t.parse::<f64>().is_err()))
    };
    let starts_with_time = |l: &&str| {
        split_row(l)
            .first()
            .is_some_and(|t| t.eq_ignore_ascii_case(&import.time))
    };
    let candidates: Vec<usize> = (0..lines.len())
        .filter(|&i| starts_with_time(&lines[i]))
        .collect();
    let header = candidates
        .iter()
        .copied()
        .find(|&i| {
            lines
                .get(i + 1)
                .is_some_and(|u| is_units(u, split_row(lines[i]).len()))
        })
        .or(candidates.first().copied())
        .ok_or_else(|| {
            Error::parse(
                path,
                0,
                format!(
                    "no channel-name row starting with `{}`: not OpenFAST text output",
                    import.time
                ),
            )
        })?;
    let names = split_row(lines[header]);
    let units_line = header + 1;
    let units = lines
        .get(units_line)
        .map(|l| split_row(l))
        .unwrap_or_default();
    if !lines
        .get(units_line)
        .is_some_and(|l| is_units(l, names.len()))
    {
        return Err(Error::parse(
            path,
            units_line + 1,
            format!(
                "expected a unit row with {} entries (in parentheses or bare) after the channel names",
                names.len()
            ),
        ));
    }

    // A channel is found by its name without a leading `-` (the OutList's negation), however
    // the user spells it: `TwrBsFxt` and `-TwrBsFxt` select the same column. The header's
    // `-` then says the column holds the negated quantity. So one physical quantity gets
    // one sign whatever the spelling (see `sign_of` and fom-sim/LOADS.md).
    let find = |want: &str| -> Option<(usize, bool)> {
        let base = want.trim().trim_start_matches('-');
        let same = |n: &&str| n.trim_start_matches('-').eq_ignore_ascii_case(base);
        let exact = names
            .iter()
            .position(|n| n.eq_ignore_ascii_case(want.trim()));
        let i = exact
            .filter(|&i| same(&names[i]))
            .or_else(|| names.iter().position(same))?;
        Some((i, names[i].starts_with('-')))
    };
    let missing = |want: &str| {
        Error::parse(
            path,
            header + 1,
            format!(
                "missing channel `{}` (file has: {})",
                excerpt(want),
                excerpt(&names.join(", "))
            ),
        )
    };
    let (t_idx, _) = find(&import.time).ok_or_else(|| missing(&import.time))?;
    let t_unit = units[t_idx]
        .trim_start_matches('(')
        .trim_end_matches(')')
        .to_ascii_lowercase();
    if t_unit != "s" && t_unit != "sec" {
        return Err(Error::parse(
            path,
            units_line + 1,
            format!("time channel unit {} is not (s)", units[t_idx]),
        ));
    }
    let mut cols = Vec::with_capacity(4);
    for (i, want) in import.channels.iter().enumerate() {
        let (idx, negated) = find(want).ok_or_else(|| missing(want))?;
        let (factor, is_moment) = unit_factor(units[idx]).ok_or_else(|| {
            Error::parse(
                path,
                units_line + 1,
                format!("channel `{}`: unknown unit {}", names[idx], units[idx]),
            )
        })?;
        if is_moment != (i >= 2) {
            return Err(Error::parse(
                path,
                units_line + 1,
                format!(
                    "channel `{}` for {} has unit {}, expected a {}",
                    names[idx],
                    crate::io::LOAD_CHANNELS[i],
                    units[idx],
                    if i >= 2 {
                        "moment (N-m, kN-m)"
                    } else {
                        "force (N, kN)"
                    }
                ),
            ));
        }
        let sign = import.sign.unwrap_or_else(|| sign_of(want));
        let mut s = factor;
        if sign == Sign::Reaction {
            s = -s;
        }
        if negated {
            s = -s;
        }
        cols.push((idx, s));
    }

    let mut time = Vec::new();
    let mut data: [Vec<f64>; 4] = Default::default();
    // Decimal places of the time column as written, so the shift to t = 0 can be rounded to
    // them: 30.012 − 30.0 is 0.012, not 0.012000000000000455.
    let mut decimals = 0usize;
    let mut last_row_line = units_line + 1;
    for (k, line) in lines.iter().enumerate().skip(units_line + 1) {
        let lineno = k + 1;
        let row = split_row(line);
        if row.is_empty() {
            continue;
        }
        if row.len() != names.len() {
            return Err(Error::parse(
                path,
                lineno,
                format!("{} fields, but the header has {}", row.len(), names.len()),
            ));
        }
        let num = |j: usize| -> Result<f64> {
            let v: f64 = row[j].parse().map_err(|_| {
                Error::parse(
                    path,
                    lineno,
                    format!(
                        "channel `{}`: `{}` is not a number",
                        excerpt(names[j]),
                        excerpt(row[j])
                    ),
                )
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(Error::parse(
                    path,
                    lineno,
                    format!(
                        "channel `{}`: `{}` is not finite",
                        excerpt(names[j]),
                        excerpt(row[j])
                    ),
                ))
            }
        };
        let t = num(t_idx)?;
        decimals = decimals.max(decimal_places(row[t_idx]));
        last_row_line = lineno;
        if let Some(&prev) = time.last() {
            if t <= prev {
                return Err(Error::parse(
                    path,
                    lineno,
                    format!("time {t} does not increase (previous {prev})"),
                ));
            }
        }
        time.push(t);
        for (c, &(idx, s)) in cols.iter().enumerate() {
            data[c].push(s * num(idx)?);
        }
    }
    if time.len() < 2 {
        return Err(Error::parse(
            path,
            last_row_line,
            format!(
                "{} data rows after the unit row on line {}; at least 2 needed",
                time.len(),
                units_line + 1
            ),
        ));
    }
    let t0 = time[0];
    if t0 != 0.0 {
        for t in time.iter_mut() {
            *t = round_to_decimals(*t - t0, decimals);
        }
    }
    let [fx, fy, mx, my] = data;
    LoadHistory::new(time, fx, fy, mx, my).map_err(|e| Error::parse(path, 0, e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "\
Predictions were generated on 13-Dec-2026 at 10:00:00 using OpenFAST, compiled as a 64-bit application
linked with NWTC Subroutine Library

Description from the FAST input file: 8 MW monopile, DLC 1.2
Time series of the mudline reactions follow

Time\tWind1VelX\tReactFXss\tReactFYss\tReactFZss\tReactMXss\tReactMYss\tReactMZss
(s)\t(m/s)\t(kN)\t(kN)\t(kN)\t(kN-m)\t(kN-m)\t(kN-m)
30.0000\t1.100E+01\t-1.250E+03\t2.000E+01\t-9.000E+03\t3.000E+03\t-1.800E+05\t1.000E+00
30.0250\t1.120E+01\t-1.300E+03\t2.500E+01\t-9.000E+03\t3.500E+03\t-1.850E+05\t1.000E+00
30.0500\t1.080E+01\t-1.200E+03\t1.500E+01\t-9.000E+03\t2.500E+03\t-1.750E+05\t1.000E+00
";

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn reads_subdyn_reactions_with_unit_and_sign_conversion() {
        // Hand values: kN → N (×1000) and reaction → load (×−1); time shifted to 0.
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "run.out", SAMPLE);
        let h = read_openfast(&p, &OpenFastImport::default()).unwrap();
        assert_eq!(h.len(), 3);
        assert_eq!(h.time[0], 0.0);
        assert!((h.time[1] - 0.025).abs() < 1e-12);
        assert_eq!(h.fx[0], 1.25e6);
        assert_eq!(h.fy[1], -2.5e4);
        assert_eq!(h.mx[2], -2.5e6);
        assert_eq!(h.my[0], 1.8e8);
        // A thrust along +x gives +fx and +my after conversion, as fom-sim wants.
        assert!(h.fx[0] > 0.0 && h.my[0] > 0.0);
        // The dispatcher reads the same thing.
        assert_eq!(crate::loads::read_any(&p).unwrap(), h);
    }

    #[test]
    fn negated_channels_and_user_named_columns_in_newtons() {
        let text = "\
OpenFAST output, space separated
Time   -ReactFXss  -ReactFYss  -ReactMXss  -ReactMYss  TwrBsFxt TwrBsFyt TwrBsMxt TwrBsMyt
(s)    (N)         (N)         (N-m)       (N-m)       (kN)     (kN)     (kN-m)   (kN-m)
0.0    1.0E6       2.0         3.0         4.0E8       1.0      2.0      3.0      4.0
0.1    1.1E6       2.0         3.0         4.1E8       1.5      2.0      3.0      4.0
";
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "neg.out", text);
        // Already negated by OpenFAST: taken as they are.
        let h = read_openfast(&p, &OpenFastImport::default()).unwrap();
        assert_eq!(h.fx, vec![1.0e6, 1.1e6]);
        assert_eq!(h.my, vec![4.0e8, 4.1e8]);
        // User-named tower-base loads: loads, kN → N.
        let imp = OpenFastImport::default()
            .with_channels("fx=TwrBsFxt, fy=TwrBsFyt, mx=TwrBsMxt, my=TwrBsMyt")
            .unwrap();
        let h = read_openfast(&p, &imp).unwrap();
        assert_eq!(h.fx, vec![1000.0, 1500.0]);
        assert_eq!(h.my, vec![4000.0, 4000.0]);
        // An explicit sign overrides the name rule.
        let imp = OpenFastImport {
            sign: Some(Sign::Reaction),
            ..imp
        };
        assert_eq!(read_openfast(&p, &imp).unwrap().fx, vec![-1000.0, -1500.0]);
    }

    #[test]
    fn missing_channels_and_bad_units_are_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "m.out", &SAMPLE.replace("ReactMYss", "ReactXXss"));
        let e = read_openfast(&p, &OpenFastImport::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.out:7") && e.contains("missing channel `ReactMYss`"),
            "{e}"
        );
        let p = write(
            &dir,
            "u.out",
            &SAMPLE.replace("(kN-m)\t(kN-m)\t(kN-m)", "(kN)\t(kN-m)\t(kN-m)"),
        );
        let e = read_openfast(&p, &OpenFastImport::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected a moment"), "{e}");
        let p = write(&dir, "n.out", &SAMPLE.replace("-1.300E+03", "abc"));
        let e = read_openfast(&p, &OpenFastImport::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("n.out:10") && e.contains("not a number"), "{e}");
        let p = write(&dir, "x.out", "just text\n1 2 3\n");
        let e = read_openfast(&p, &OpenFastImport::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not OpenFAST"), "{e}");
        let e = OpenFastImport::default()
            .with_channels("fz=X")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fz"), "{e}");
    }
}
