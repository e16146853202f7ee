//! Baselines the ROM must beat, fitted on the same training cases and scored on the same
//! windows by [`crate::evaluate::nmse`]:
//!
//! - [`StaticPoly`] — a polynomial of the current loads (degree 3: 35 terms for 4 channels),
//!   without memory; optionally with play-operator inputs ([`crate::model::play`]), a rate-independent hysteretic
//!   map;
//! - [`Arx`] — a linear dynamic model on the leading principal components of the
//!   displacements, free-running from rest.
//!
//! Both are linear least-squares fits ([`lstsq`], QR on faer) and predict displacements from
//! loads with the shapes and units of [`crate::Rom::predict`]; both implement the evaluation's
//! [`Predictor`], so an evaluation treats ROM and baselines alike, and [`Baseline`] is the serialisable union that
//! [`Baseline::save`] / [`Baseline::load`] write and read as JSON; [`loo`] refits them
//! leaving one preset out at a time.
//!
//! ```
//! use rom_train::baseline::{Baseline, PolyConfig, StaticPoly};
//! use rom_train::data::synthetic::{dataset, SyntheticSpec};
//! use rom_train::Predictor;
//!
//! let spec = SyntheticSpec { nodes: 4, cases: 3, duration_s: 20.0, dt_s: 0.02 };
//! let ds = dataset(&spec, 1);
//! let poly = StaticPoly::fit(&ds.train, &PolyConfig::default())?;
//! let x = Predictor::predict(&poly, &ds.test[0].loads)?; // metres, dofs × steps
//! assert_eq!((x.rows(), x.cols()), (8, ds.test[0].steps()));
//! let n = rom_train::nmse(&ds.test[0].response, &x, 0, x.cols());
//! assert!(n.mean_percent.is_finite());
//! let as_any = Baseline::StaticPoly(poly);
//! assert_eq!(as_any.label(), "static cubic");
//! # Ok::<(), rom_train::Error>(())
//! ```

pub mod arx;
pub mod loo;
pub mod lstsq;
pub mod poly;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use crate::model::play::{self, PlayBank};
pub use arx::{Arx, ArxConfig};
pub use poly::{PlayConfig, PolyConfig, StaticPoly};

use crate::data::case::Case;
use crate::error::Error;
use crate::evaluate::predictor::Predictor;
use crate::io::write_atomic;
use crate::model::inertia::Inertia;
use crate::tensor::Tensor;

/// Hyperparameters of the baselines (TOML section `[baselines]`, with `[baselines.poly]` and
/// `[baselines.arx]`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BaselineConfig {
    /// The static polynomial map (default: cubic, no play inputs).
    pub poly: PolyConfig,
    /// The ARX model (default: 8 principal components, 2 output and 2 input lags).
    pub arx: ArxConfig,
}

/// Fits every baseline of `config` on `cases`: the static map first, then the ARX model,
/// then, for a ROM with an `inertia` correction, the static map with the same correction
/// ([`StaticPoly::fit_with_inertia`]).
///
/// # Errors
/// As [`StaticPoly::fit`] and [`Arx::fit`].
pub fn fit_all(
    cases: &[Case],
    config: &BaselineConfig,
    inertia: Option<&Inertia>,
) -> Result<Vec<Baseline>, Error> {
    let mut all = vec![
        Baseline::StaticPoly(StaticPoly::fit(cases, &config.poly)?),
        Baseline::Arx(Arx::fit(cases, &config.arx)?),
    ];
    if let Some(i) = inertia {
        all.push(Baseline::StaticPoly(StaticPoly::fit_with_inertia(
            cases,
            &config.poly,
            i,
        )?));
    }
    Ok(all)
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
        write_atomic(path, text.as_bytes())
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

    /// The file name the pipeline saves this baseline under (`baseline-static.json`,
    /// `baseline-arx.json`, `baseline-static-inertia.json`).
    pub fn file_name(&self) -> &'static str {
        match self {
            Baseline::StaticPoly(m) if m.inertia.is_some() => "baseline-static-inertia.json",
            Baseline::StaticPoly(_) => "baseline-static.json",
            Baseline::Arx(_) => "baseline-arx.json",
        }
    }

    /// Sample period the model expects its loads at (s).
    pub fn dt_s(&self) -> f64 {
        match self {
            Baseline::StaticPoly(m) => m.dt_s,
            Baseline::Arx(m) => m.dt_s,
        }
    }

    /// Output DOF names (`x1..xN, y1..yN`).
    pub fn dof_names(&self) -> &[String] {
        match self {
            Baseline::StaticPoly(m) => &m.dof_names,
            Baseline::Arx(m) => &m.dof_names,
        }
    }

    fn inner(&self) -> &dyn Predictor {
        match self {
            Baseline::StaticPoly(m) => m,
            Baseline::Arx(m) => m,
        }
    }
}

impl Predictor for Baseline {
    fn label(&self) -> String {
        self.inner().label()
    }

    fn predict(&self, loads: &Tensor) -> Result<Tensor, Error> {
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
    use crate::data::synthetic::{dataset, SyntheticSpec};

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
            assert_eq!(back.predict(l).unwrap(), m.predict(l).unwrap());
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
