//! Checks of a host model ([`Rom`], `model-host.json`) as thorough as rom-infer's checks of
//! a `.rom` file: every shape and count, finite values, positive scales, the rest latent
//! inside the bottleneck's [−1, 1], the DOF names, the optional play operators and training
//! envelope, and the LSTM's forcing width. A model that passes cannot make the engines
//! (`predict`, `evaluate`, the export) index out of bounds or divide by a zero scale.
//!
//! The rest latent must lie in the closed range [−1, 1], as rom-infer requires of `z_init`:
//! the bottleneck is a tanh, whose f64 value is exactly ±1 once saturated (|x| > 19), so a
//! trained model may legitimately sit on the bound.
//!
//! [`Rom::from_json`] calls [`validate`] on every load and [`Rom::save`] refuses a model
//! that fails it, so no unusable model file is ever written.

use crate::data::scaling::Scaling;
use crate::model::dense::Dense;
use crate::model::rom::{Rom, HOST_FORMAT};
use crate::tensor::Tensor;

/// One defect of a host model; the first one found is reported. `field` is the JSON path of
/// the offending entry (e.g. `autoencoder.enc1.w`, `forcing.scale[2]`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Defect {
    /// The `format` tag is not [`HOST_FORMAT`].
    #[error("`format` is `{0}`, expected `{HOST_FORMAT}`")]
    Format(String),
    /// A tensor's buffer does not hold `rows × cols` values.
    #[error("`{field}`: {rows} × {cols} needs {} values, the file has {len}", .rows * .cols)]
    TensorLength {
        /// The tensor.
        field: String,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
        /// Values present.
        len: usize,
    },
    /// A matrix or vector has the wrong size for the layers around it.
    #[error("`{field}` is {got}, expected {expected}")]
    Shape {
        /// The entry.
        field: String,
        /// The size it must have (e.g. `8 × 62`).
        expected: String,
        /// The size it has.
        got: String,
    },
    /// A value is NaN or infinite.
    #[error("`{field}[{index}]` = {value} is not finite")]
    NotFinite {
        /// The entry.
        field: String,
        /// Index of the value in the entry.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A scale (or the sample period) is zero or negative.
    #[error("`{field}[{index}]` = {value} must be positive")]
    NotPositive {
        /// The entry.
        field: String,
        /// Index of the value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The rest latent lies outside the bottleneck's range [−1, 1].
    #[error("`z_init[{index}]` = {value} is outside [-1, 1], the range of the tanh bottleneck")]
    LatentStart {
        /// Latent component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The DOF names do not match the output or are malformed.
    #[error("`dof_names`: {0}")]
    DofNames(String),
    /// The play operators are inconsistent.
    #[error("`play`: {0}")]
    Play(String),
    /// The training envelope is inconsistent.
    #[error("`envelope`: {0}")]
    Envelope(String),
    /// The latent skip is inconsistent.
    #[error("`lstm.skip`: {0}")]
    Skip(String),
}

/// The latent skip's terms are polynomials of degree ≤ 3 in the `forcing` entries of the
/// LSTM's forcing input, and its weights map them to the `latent` variables.
fn check_skip(
    skip: &crate::model::skip::LatentSkip,
    forcing: usize,
    latent: usize,
) -> Result<(), Defect> {
    use crate::model::skip::{degree, MAX_DEGREE};
    if skip.exponents.is_empty() {
        return Err(Defect::Skip("no terms".into()));
    }
    for (t, e) in skip.exponents.iter().enumerate() {
        if e.len() != forcing {
            return Err(Defect::Skip(format!(
                "term {t} has {} exponents, the LSTM's forcing input has {forcing} entries",
                e.len()
            )));
        }
        if degree(e) > MAX_DEGREE {
            return Err(Defect::Skip(format!(
                "term {t} has degree {}, at most {MAX_DEGREE} is supported",
                degree(e)
            )));
        }
    }
    tensor("lstm.skip.w", &skip.w)?;
    shape("lstm.skip.w", &skip.w, latent, skip.terms())?;
    finite("lstm.skip.w", skip.w.data())
}

/// Longest accepted DOF name (bytes).
pub const MAX_DOF_NAME: usize = 64;

/// Checks `rom`; `Err` carries the first defect found.
pub fn validate(rom: &Rom) -> Result<(), Defect> {
    if rom.format != HOST_FORMAT {
        return Err(Defect::Format(rom.format.clone()));
    }
    positive_values("dt_s", &[rom.dt_s])?;
    // Tensors first: every later shape check reads rows() / cols() of them.
    let ae = &rom.autoencoder;
    for (name, d) in [
        ("autoencoder.enc1", &ae.enc1),
        ("autoencoder.enc2", &ae.enc2),
        ("autoencoder.dec1", &ae.dec1),
        ("autoencoder.dec2", &ae.dec2),
        ("lstm.head", &rom.lstm.head),
    ] {
        dense(name, d)?;
    }
    let cell = &rom.lstm.cell;
    tensor("lstm.cell.w_ih", &cell.w_ih)?;
    tensor("lstm.cell.w_hh", &cell.w_hh)?;
    tensor("lstm.cell.b", &cell.b)?;

    let dofs = ae.enc1.n_in();
    let enc_hidden = ae.enc1.n_out();
    let latent = ae.enc2.n_out();
    let dec_hidden = ae.dec1.n_out();
    if dofs == 0 || enc_hidden == 0 || latent == 0 || dec_hidden == 0 {
        return Err(Defect::Shape {
            field: "autoencoder".into(),
            expected: "non-empty layers".into(),
            got: format!("{dofs} → {enc_hidden} → {latent} → {dec_hidden} → {dofs}"),
        });
    }
    shape("autoencoder.enc2.w", &ae.enc2.w, latent, enc_hidden)?;
    shape("autoencoder.dec1.w", &ae.dec1.w, dec_hidden, latent)?;
    shape("autoencoder.dec2.w", &ae.dec2.w, dofs, dec_hidden)?;

    if rom.dof_names.len() != dofs {
        return Err(Defect::DofNames(format!(
            "{} names for the autoencoder's {dofs} outputs",
            rom.dof_names.len()
        )));
    }
    let mut seen = std::collections::HashSet::new();
    for (i, n) in rom.dof_names.iter().enumerate() {
        if n.is_empty() || n.len() > MAX_DOF_NAME || !n.bytes().all(|c| c.is_ascii_graphic()) {
            return Err(Defect::DofNames(format!(
                "name {i} `{}` must be 1 to {MAX_DOF_NAME} printable ASCII characters without spaces",
                n.chars().take(MAX_DOF_NAME).collect::<String>()
            )));
        }
        if !seen.insert(n.as_str()) {
            return Err(Defect::DofNames(format!("`{n}` appears twice")));
        }
    }

    let loads = rom.load_scaling.len();
    if loads == 0 {
        return Err(Defect::Shape {
            field: "forcing.scale".into(),
            expected: "at least one load channel".into(),
            got: "0".into(),
        });
    }
    scaling("forcing", &rom.load_scaling, loads)?;
    scaling("output", &rom.output, dofs)?;
    scaling("lstm.latent_scaling", &rom.lstm.latent_scaling, latent)?;

    // Play operators: P thresholds on every play input (a load channel, or with a mix a
    // combination of them), their outputs after the loads.
    let operators = match &rom.play {
        None => 0,
        Some(bank) => {
            let inputs = match &bank.mix {
                None => loads,
                Some(m) => {
                    for (i, w) in m.iter().enumerate() {
                        if w.len() != loads {
                            return Err(Defect::Play(format!(
                                "mixed input {i} has {} weights, the model has {loads} load channels",
                                w.len()
                            )));
                        }
                        finite(&format!("play.mix[{i}]"), w)?;
                    }
                    m.len()
                }
            };
            if bank.thresholds.len() != inputs || bank.rest.len() != loads {
                return Err(Defect::Play(format!(
                    "thresholds for {} and rest inputs for {} channels, the model has {loads} load channels and {inputs} play inputs",
                    bank.thresholds.len(),
                    bank.rest.len()
                )));
            }
            let p = bank.thresholds.first().map_or(0, Vec::len);
            for (c, t) in bank.thresholds.iter().enumerate() {
                if t.len() != p {
                    return Err(Defect::Play(format!(
                        "channel {c} has {} thresholds, channel 0 has {p}",
                        t.len()
                    )));
                }
                finite(&format!("play.thresholds[{c}]"), t)?;
                if let Some(i) = t.iter().position(|&r| r < 0.0) {
                    return Err(Defect::Play(format!(
                        "threshold {i} of channel {c} is {}, must be ≥ 0",
                        t[i]
                    )));
                }
            }
            finite("play.rest", &bank.rest)?;
            inputs * p
        }
    };
    let forcing = loads + operators;
    let hidden = cell.w_hh.cols();
    if hidden == 0 {
        return Err(Defect::Shape {
            field: "lstm.cell.w_hh".into(),
            expected: "at least one cell".into(),
            got: "0 columns".into(),
        });
    }
    shape("lstm.cell.w_ih", &cell.w_ih, 4 * hidden, forcing + latent)?;
    shape("lstm.cell.w_hh", &cell.w_hh, 4 * hidden, hidden)?;
    shape("lstm.cell.b", &cell.b, 4 * hidden, 1)?;
    shape("lstm.head.w", &rom.lstm.head.w, latent, hidden)?;
    if let Some(skip) = &rom.lstm.skip {
        check_skip(skip, forcing, latent)?;
    }

    if rom.z_init.len() != latent {
        return Err(Defect::Shape {
            field: "z_init".into(),
            expected: latent.to_string(),
            got: rom.z_init.len().to_string(),
        });
    }
    finite("z_init", &rom.z_init)?;
    if let Some(i) = rom.z_init.iter().position(|z| !(-1.0..=1.0).contains(z)) {
        return Err(Defect::LatentStart {
            index: i,
            value: rom.z_init[i],
        });
    }

    if let Some(inertia) = &rom.inertia {
        shape("inertia.g", &inertia.g, rom.dofs(), loads)?;
        finite("inertia.g", inertia.g.data())?;
    }

    if let Some(env) = &rom.envelope {
        let c = loads;
        for (name, v, n) in [
            ("mean", &env.mean, c),
            ("min", &env.min, c),
            ("max", &env.max, c),
            ("inv_cov", &env.inv_cov, c * c),
        ] {
            if v.len() != n {
                return Err(Defect::Envelope(format!(
                    "`{name}` has {} values, expected {n} for {c} load channels",
                    v.len()
                )));
            }
            finite(&format!("envelope.{name}"), v)?;
        }
        if !(env.limit.is_finite() && env.limit >= 0.0) {
            return Err(Defect::Envelope(format!(
                "`limit` = {} must be finite and ≥ 0",
                env.limit
            )));
        }
        if let Some(i) = (0..c).find(|&i| env.min[i] > env.max[i]) {
            return Err(Defect::Envelope(format!(
                "channel {i}: min {} exceeds max {}",
                env.min[i], env.max[i]
            )));
        }
    }
    Ok(())
}

fn tensor(field: &str, t: &Tensor) -> Result<(), Defect> {
    let len = t.data().len();
    if t.rows().checked_mul(t.cols()) != Some(len) {
        return Err(Defect::TensorLength {
            field: field.into(),
            rows: t.rows(),
            cols: t.cols(),
            len,
        });
    }
    finite(field, t.data())
}

fn dense(field: &str, d: &Dense) -> Result<(), Defect> {
    tensor(&format!("{field}.w"), &d.w)?;
    tensor(&format!("{field}.b"), &d.b)?;
    shape(&format!("{field}.b"), &d.b, d.w.rows(), 1)
}

fn shape(field: &str, t: &Tensor, rows: usize, cols: usize) -> Result<(), Defect> {
    if t.rows() == rows && t.cols() == cols {
        Ok(())
    } else {
        Err(Defect::Shape {
            field: field.into(),
            expected: format!("{rows} × {cols}"),
            got: format!("{} × {}", t.rows(), t.cols()),
        })
    }
}

fn scaling(field: &str, s: &Scaling, n: usize) -> Result<(), Defect> {
    for (name, v) in [("offset", &s.offset), ("scale", &s.scale)] {
        if v.len() != n {
            return Err(Defect::Shape {
                field: format!("{field}.{name}"),
                expected: n.to_string(),
                got: v.len().to_string(),
            });
        }
    }
    finite(&format!("{field}.offset"), &s.offset)?;
    positive_values(&format!("{field}.scale"), &s.scale)
}

fn finite(field: &str, v: &[f64]) -> Result<(), Defect> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Defect::NotFinite {
            field: field.into(),
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

fn positive_values(field: &str, v: &[f64]) -> Result<(), Defect> {
    finite(field, v)?;
    match v.iter().position(|x| *x <= 0.0) {
        Some(index) => Err(Defect::NotPositive {
            field: field.into(),
            index,
            value: v[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::envelope::Envelope;
    use crate::model::play::PlayBank;
    use crate::model::rom::tests::random_rom;

    fn good() -> Rom {
        random_rom(7, 4, 2, 5, 6)
    }

    /// A JSON edit of a good model's file: `f` changes the parsed value.
    fn edited(f: impl FnOnce(&mut serde_json::Value)) -> Rom {
        let mut v = serde_json::to_value(good()).unwrap();
        f(&mut v);
        serde_json::from_value(v).unwrap()
    }

    fn defect(rom: &Rom) -> String {
        validate(rom).unwrap_err().to_string()
    }

    #[test]
    fn a_good_model_passes_with_and_without_play_and_envelope() {
        let mut rom = good();
        validate(&rom).unwrap();
        let bank = PlayBank::new(vec![vec![0.1, 0.3]; 4], vec![0.0; 4]).unwrap();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        rom.lstm = crate::model::latent_lstm::LatentLstm::new(
            4 * 3,
            rom.lstm.latent_scaling.clone(),
            5,
            &mut rng,
        );
        rom.play = Some(bank);
        rom.envelope = Some(Envelope {
            mean: vec![0.0; 4],
            inv_cov: vec![1.0; 16],
            limit: 3.0,
            min: vec![-1.0; 4],
            max: vec![1.0; 4],
        });
        validate(&rom).unwrap();
        // Without the play bank the LSTM's input is 3 times too wide.
        rom.play = None;
        assert!(defect(&rom).contains("lstm.cell.w_ih"), "{}", defect(&rom));
    }

    #[test]
    fn a_latent_skip_must_fit_the_forcing_input_and_the_latent() {
        use crate::baseline::poly::monomials;
        use crate::model::skip::LatentSkip;
        let mut rom = good();
        let (f, l) = (rom.lstm.load_channels(), rom.lstm.latent());
        rom.lstm.skip = Some(LatentSkip::zeros(monomials(f, 3, f, 0), l));
        validate(&rom).unwrap();
        let mut wide = rom.clone();
        wide.lstm.skip = Some(LatentSkip::zeros(monomials(f + 1, 3, f + 1, 0), l));
        assert!(
            defect(&wide).contains("forcing input has"),
            "{}",
            defect(&wide)
        );
        let mut quartic = rom.clone();
        quartic.lstm.skip.as_mut().unwrap().exponents[0][0] = 4;
        assert!(
            defect(&quartic).contains("degree 4"),
            "{}",
            defect(&quartic)
        );
        let mut nan = rom.clone();
        nan.lstm.skip.as_mut().unwrap().w.set(0, 1, f64::NAN);
        assert!(defect(&nan).contains("lstm.skip.w"), "{}", defect(&nan));
        let mut short = rom;
        short.lstm.skip.as_mut().unwrap().w = Tensor::zeros(l + 1, 35);
        assert!(defect(&short).contains("lstm.skip.w"), "{}", defect(&short));
    }

    #[test]
    fn every_defect_names_its_field() {
        let cases: Vec<(Rom, &str)> = vec![
            (
                edited(|v| {
                    v["autoencoder"]["dec2"]["w"]["data"]
                        .as_array_mut()
                        .unwrap()
                        .pop();
                }),
                "`autoencoder.dec2.w`: 6 × 6 needs 36 values, the file has 35",
            ),
            (
                edited(|v| v["autoencoder"]["dec1"]["w"]["rows"] = 7.into()),
                "autoencoder.dec1.w",
            ),
            (
                edited(|v| {
                    v["dof_names"].as_array_mut().unwrap().pop();
                }),
                "`dof_names`: 5 names for the autoencoder's 6 outputs",
            ),
            (
                edited(|v| v["dof_names"][1] = "x 1".into()),
                "`dof_names`: name 1",
            ),
            (
                edited(|v| v["dof_names"][1] = "x1".into()),
                "`x1` appears twice",
            ),
            (
                edited(|v| v["forcing"]["scale"][2] = 0.0.into()),
                "`forcing.scale[2]` = 0 must be positive",
            ),
            (
                edited(|v| v["forcing"]["scale"][1] = (-1.0).into()),
                "`forcing.scale[1]` = -1 must be positive",
            ),
            (
                edited(|v| {
                    v["output"]["offset"].as_array_mut().unwrap().pop();
                }),
                "`output.offset` is 5, expected 6",
            ),
            (
                edited(|v| v["z_init"][1] = 1.5.into()),
                "`z_init[1]` = 1.5 is outside [-1, 1]",
            ),
            (
                edited(|v| v["z_init"][0] = (-1.0001).into()),
                "`z_init[0]` = -1.0001 is outside",
            ),
            (
                edited(|v| v["dt_s"] = 0.0.into()),
                "`dt_s[0]` = 0 must be positive",
            ),
            (
                edited(|v| {
                    v["play"] = serde_json::json!({
                        "thresholds": [[0.1], [0.1, 0.2], [0.1], [0.1]],
                        "rest": [0.0, 0.0, 0.0, 0.0]
                    })
                }),
                "`play`: channel 1 has 2 thresholds",
            ),
            (
                edited(|v| {
                    v["play"] = serde_json::json!({
                        "thresholds": [[-0.1], [0.1], [0.1], [0.1]],
                        "rest": [0.0, 0.0, 0.0, 0.0]
                    })
                }),
                "must be ≥ 0",
            ),
            (
                edited(|v| {
                    v["envelope"] = serde_json::json!({
                        "mean": [0.0, 0.0, 0.0, 0.0], "inv_cov": vec![1.0; 16], "limit": 1.0,
                        "min": [0.0, 2.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0, 1.0]
                    })
                }),
                "`envelope`: channel 1: min 2 exceeds max 1",
            ),
            (
                edited(|v| {
                    v["envelope"] = serde_json::json!({
                        "mean": [0.0, 0.0, 0.0], "inv_cov": vec![1.0; 16], "limit": 1.0,
                        "min": vec![0.0; 4], "max": vec![1.0; 4]
                    })
                }),
                "`mean` has 3 values, expected 4",
            ),
            (
                edited(|v| {
                    v["envelope"] = serde_json::json!({
                        "mean": vec![0.0; 4], "inv_cov": vec![1.0; 16], "limit": -1.0,
                        "min": vec![0.0; 4], "max": vec![1.0; 4]
                    })
                }),
                "`limit` = -1",
            ),
            (
                edited(|v| v["format"] = "ssi-rom".into()),
                "`format` is `ssi-rom`",
            ),
        ];
        for (rom, want) in cases {
            let e = defect(&rom);
            assert!(e.contains(want), "{e} lacks {want}");
        }
        // Non-finite values cannot be written as JSON numbers, but a model built in memory
        // can hold them.
        let mut rom = good();
        rom.lstm.head.b.data_mut()[1] = f64::NAN;
        assert!(defect(&rom).contains("`lstm.head.b[1]` = NaN is not finite"));
    }

    #[test]
    fn loading_checks_saving_refuses_and_rom_files_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model-host.json");
        let mut rom = good();
        rom.load_scaling.scale[0] = f64::INFINITY;
        let e = rom.save(&path).unwrap_err().to_string();
        assert!(
            e.contains("refusing to write") && e.contains("forcing.scale[0]"),
            "{e}"
        );
        assert!(!path.exists(), "no model file when the model is unusable");
        let bad = edited(|v| v["forcing"]["scale"][3] = 0.0.into());
        let text = serde_json::to_vec(&bad).unwrap();
        let e = Rom::from_json(&text, &path).unwrap_err().to_string();
        assert!(
            e.contains("model-host.json") && e.contains("forcing.scale[3]"),
            "{e}"
        );
        let mut rom_file = rom_infer::format::MAGIC.to_vec();
        rom_file.extend_from_slice(&[0xff, 0x00, 0x13]);
        let e = Rom::from_json(&rom_file, &path).unwrap_err().to_string();
        assert!(
            e.contains("rom-infer model file") && e.contains("model-host.json"),
            "{e}"
        );
    }
}
