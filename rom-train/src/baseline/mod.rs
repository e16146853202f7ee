//! Baselines the ROM must beat, fitted on the same training cases and scored on the same
//! windows by [`crate::eval::nmse`]:
//!
//! - [`StaticPoly`] — a polynomial of the current loads (degree 3: 35 terms for 4 channels),
//!   without memory; optionally with [`play`]-operator inputs, a rate-independent hysteretic
//!   map;
//! - [`Arx`] — a linear dynamic model on the leading principal components of the
//!   displacements, free-running from rest.
//!
//! Both are linear least-squares fits ([`lstsq`], QR on faer) and predict displacements from
//! loads with the shapes and units of [`Rom::predict`]; the [`Predictor`] trait lets an
//! evaluation treat ROM and baselines alike, and [`Baseline`] is the serialisable union that
//! [`Baseline::save`] / [`Baseline::load`] write and read as JSON.
//!
//! ```
//! use rom_train::baseline::{Baseline, PolyConfig, Predictor, StaticPoly};
//! use rom_train::synthetic::{dataset, SyntheticSpec};
//!
//! let spec = SyntheticSpec { nodes: 4, cases: 3, duration_s: 20.0, dt_s: 0.02 };
//! let ds = dataset(&spec, 1);
//! let poly = StaticPoly::fit(&ds.train, &PolyConfig::default())?;
//! let x = poly.predict(&ds.test[0].loads); // metres, dofs × steps
//! assert_eq!((x.rows(), x.cols()), (8, ds.test[0].steps()));
//! let n = rom_train::nmse(&ds.test[0].response, &x, 0, x.cols());
//! assert!(n.mean_percent.is_finite());
//! let as_any = Baseline::StaticPoly(poly);
//! assert_eq!(as_any.name(), "static cubic");
//! # Ok::<(), rom_train::Error>(())
//! ```

pub mod arx;
pub mod lstsq;
pub mod play;
pub mod poly;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use arx::{Arx, ArxConfig};
pub use play::PlayBank;
pub use poly::{PlayConfig, PolyConfig, StaticPoly};

use crate::data::Case;
use crate::rom::Rom;
use crate::tensor::Tensor;
use crate::Error;

/// A model that maps a load history to a displacement history, as the ROM does.
pub trait Predictor {
    /// A short label for tables ("ROM", "static cubic", …).
    fn name(&self) -> String;
    /// Sample period the model expects its loads at (s).
    fn dt_s(&self) -> f64;
    /// Output DOF names (`x1..xN, y1..yN`).
    fn dof_names(&self) -> &[String];
    /// Displacements (`dofs × steps`, m) for loads (`4 × steps`, N and N·m), from rest.
    fn predict(&self, loads: &Tensor) -> Tensor;
}

impl Predictor for Rom {
    fn name(&self) -> String {
        "ROM".into()
    }

    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    fn dof_names(&self) -> &[String] {
        &self.dof_names
    }

    fn predict(&self, loads: &Tensor) -> Tensor {
        Rom::predict(self, loads)
    }
}

/// File format tag of a saved baseline (JSON).
pub const BASELINE_FORMAT: &str = "ssi-rom-baseline";

/// Any baseline, as saved to and read from a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Baseline {
    /// The static polynomial map (with or without play inputs).
    StaticPoly(StaticPoly),
    /// The linear dynamic model.
    Arx(Arx),
}

/// The JSON envelope of a saved baseline.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    model: Baseline,
}

impl Baseline {
    /// Writes the model as JSON (atomically).
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        let file = File {
            format: BASELINE_FORMAT.into(),
            model: self.clone(),
        };
        let text = serde_json::to_string(&file).map_err(|e| Error::Model(e.to_string()))?;
        crate::checkpoint::write_atomic(path, text.as_bytes())
    }

    /// Reads a model written by [`Baseline::save`]; fails naming the file on anything else.
    pub fn load(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let file: File = serde_json::from_str(&text)
            .map_err(|e| Error::Model(format!("{}: {e}", path.display())))?;
        if file.format != BASELINE_FORMAT {
            return Err(Error::Model(format!(
                "{}: format `{}`, expected `{BASELINE_FORMAT}`",
                path.display(),
                file.format
            )));
        }
        Ok(file.model)
    }

    fn inner(&self) -> &dyn Predictor {
        match self {
            Baseline::StaticPoly(m) => m,
            Baseline::Arx(m) => m,
        }
    }
}

impl Predictor for Baseline {
    fn name(&self) -> String {
        self.inner().name()
    }

    fn dt_s(&self) -> f64 {
        self.inner().dt_s()
    }

    fn dof_names(&self) -> &[String] {
        self.inner().dof_names()
    }

    fn predict(&self, loads: &Tensor) -> Tensor {
        self.inner().predict(loads)
    }
}

/// Checks the training cases of a baseline (each valid, at least one, all with the DOFs and
/// dt of the first) and returns those DOF names and that dt.
fn check_cases(cases: &[Case]) -> Result<(Vec<String>, f64), Error> {
    let first = cases
        .first()
        .ok_or_else(|| Error::Data("baseline: no training cases".into()))?;
    for c in cases {
        c.validate()?;
        if c.dof_names != first.dof_names {
            return Err(Error::Data(format!(
                "baseline: case `{}` has {} DOFs, case `{}` has {}",
                c.name,
                c.dof_names.len(),
                first.name,
                first.dof_names.len()
            )));
        }
        if (c.dt - first.dt).abs() > 1e-9 * first.dt {
            return Err(Error::Data(format!(
                "baseline: case `{}` has dt {} s, case `{}` has {} s",
                c.name, c.dt, first.name, first.dt
            )));
        }
    }
    Ok((first.dof_names.clone(), first.dt))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{dataset, SyntheticSpec};

    #[test]
    fn save_load_round_trip_and_refusals() {
        let spec = SyntheticSpec {
            nodes: 3,
            cases: 3,
            duration_s: 10.0,
            dt_s: 0.02,
        };
        let ds = dataset(&spec, 2);
        let dir = tempfile::tempdir().unwrap();
        let models = [
            Baseline::StaticPoly(StaticPoly::fit(&ds.train, &PolyConfig::default()).unwrap()),
            Baseline::Arx(
                Arx::fit(
                    &ds.train,
                    &ArxConfig {
                        components: 4,
                        ..ArxConfig::default()
                    },
                )
                .unwrap(),
            ),
        ];
        for (i, m) in models.iter().enumerate() {
            let p = dir.path().join(format!("b{i}.json"));
            m.save(&p).unwrap();
            let back = Baseline::load(&p).unwrap();
            assert_eq!(&back, m);
            // Bit-identical predictions after the round trip (serde_json float_roundtrip).
            let l = &ds.test[0].loads;
            assert_eq!(back.predict(l), m.predict(l));
            assert_eq!(back.dof_names(), ds.test[0].dof_names.as_slice());
            assert_eq!(back.dt_s(), 0.02);
        }
        let wrong = dir.path().join("wrong.json");
        let text = std::fs::read_to_string(dir.path().join("b0.json")).unwrap();
        std::fs::write(&wrong, text.replacen(BASELINE_FORMAT, "other", 1)).unwrap();
        let err = Baseline::load(&wrong).unwrap_err().to_string();
        assert!(
            err.contains("wrong.json") && err.contains("`other`"),
            "{err}"
        );
        std::fs::write(&wrong, &text[..text.len() / 2]).unwrap();
        let err = Baseline::load(&wrong).unwrap_err().to_string();
        assert!(err.contains("wrong.json"), "{err}");
        let missing = dir.path().join("missing.json");
        assert!(Baseline::load(&missing)
            .unwrap_err()
            .to_string()
            .contains("missing.json"));
    }

    #[test]
    fn inconsistent_cases_are_refused_by_name() {
        let spec = SyntheticSpec {
            nodes: 3,
            cases: 3,
            duration_s: 4.0,
            dt_s: 0.02,
        };
        let mut ds = dataset(&spec, 3);
        ds.train[1].dt = 0.01;
        let err = check_cases(&ds.train).unwrap_err().to_string();
        assert!(
            err.contains(&ds.train[1].name) && err.contains("dt"),
            "{err}"
        );
        assert!(check_cases(&[]).is_err());
    }
}
