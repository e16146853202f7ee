//! Leave-one-out over the load presets, for the baselines: each preset in turn is left out,
//! the baselines are refitted on every other training case (the other presets, `prod-13`
//! included when it is not the one left out, and the generated histories), and the left-out
//! preset is scored on the evaluation windows. The ROM is not retrained per fold (each fold
//! would cost a full training); its leave-one-out figures are not part of this.

use serde::{Deserialize, Serialize};

use super::{fit_all, BaselineConfig};
use crate::config::EvalConfig;
use crate::data::case::Case;
use crate::data::dataset::Dataset;
use crate::error::Error;
use crate::evaluate::predictor::Predictor;
use crate::evaluate::score::{score, ModelScore};
use crate::evaluate::windows::check_windows;

/// One fold: the case left out and every baseline's NMSE on it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// The preset left out of the fit and scored.
    pub case: String,
    /// Number of training cases the baselines were fitted on in this fold.
    pub train_cases: usize,
    /// The baselines on the left-out case.
    pub baselines: Vec<ModelScore>,
}

/// Leave-one-out over the cases of `ds` named in `folds` (each must be in the dataset):
/// training set of a fold = every training case and every held-out case named in `folds`,
/// minus the fold's case; held-out cases not in `folds` (the out-of-distribution set) are
/// never fitted on.
///
/// # Errors
/// [`Error::Data`] naming a fold missing from the dataset, or a case too short for the
/// windows; the baselines' fitting errors.
pub fn leave_one_out(
    ds: &Dataset,
    folds: &[&str],
    config: &BaselineConfig,
    eval: &EvalConfig,
) -> Result<Vec<Fold>, Error> {
    let find =
        |name: &str| -> Option<&Case> { ds.train.iter().chain(&ds.test).find(|c| c.name == name) };
    let mut fold_cases = Vec::new();
    for name in folds {
        let c = find(name).ok_or_else(|| {
            Error::Data(format!(
                "leave-one-out: case `{name}` is not in the dataset"
            ))
        })?;
        check_windows(c, eval)?;
        fold_cases.push(c);
    }
    let pool: Vec<&Case> = ds
        .train
        .iter()
        .chain(ds.test.iter().filter(|c| folds.contains(&c.name.as_str())))
        .collect();
    fold_cases
        .iter()
        .map(|left_out| {
            let train: Vec<Case> = pool
                .iter()
                .filter(|c| c.name != left_out.name)
                .map(|c| (*c).clone())
                .collect();
            let baselines = fit_all(&train, config)?;
            let scores = baselines
                .iter()
                .map(|b| {
                    Ok(ModelScore {
                        model: b.label(),
                        nmse: score(b, left_out, eval)?.nmse,
                    })
                })
                .collect::<Result<_, Error>>()?;
            Ok(Fold {
                case: left_out.name.clone(),
                train_cases: train.len(),
                baselines: scores,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::synthetic::{dataset, SyntheticSpec};

    #[test]
    fn each_fold_refits_without_its_case_and_scores_it() {
        let spec = SyntheticSpec {
            nodes: 3,
            cases: 4,
            duration_s: 30.0,
            dt_s: 0.02,
        };
        let ds = dataset(&spec, 5);
        let eval = EvalConfig {
            steady_from_s: 10.0,
            transient_to_s: 5.0,
            onset_s: 1.0,
            plot_window_s: 5.0,
        };
        let cfg = BaselineConfig {
            arx: super::super::ArxConfig {
                components: 4,
                ..Default::default()
            },
            ..Default::default()
        };
        let names: Vec<&str> = ds
            .train
            .iter()
            .chain(&ds.test)
            .map(|c| c.name.as_str())
            .collect();
        let folds = leave_one_out(&ds, &names, &cfg, &eval).unwrap();
        assert_eq!(folds.len(), 4);
        // Second implementation of one fold: fit on the other three by hand and score.
        let left = &ds.train[1];
        let others: Vec<Case> = ds
            .train
            .iter()
            .chain(&ds.test)
            .filter(|c| c.name != left.name)
            .cloned()
            .collect();
        let by_hand = fit_all(&others, &cfg).unwrap();
        for (b, got) in by_hand.iter().zip(&folds[1].baselines) {
            assert_eq!(got.model, b.label());
            assert_eq!(got.nmse, score(b, left, &eval).unwrap().nmse);
        }
        assert_eq!(
            (folds[1].case.as_str(), folds[1].train_cases),
            (left.name.as_str(), 3)
        );
        let e = leave_one_out(&ds, &["nope"], &cfg, &eval).unwrap_err();
        assert!(e.to_string().contains("`nope`"), "{e}");
    }
}
