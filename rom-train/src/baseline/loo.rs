//! Leave-one-out over the load presets, for the baselines: each preset in turn is left out,
//! the baselines are refitted on every other training case (the other presets, `prod-13`
//! included when it is not the one left out, and the generated histories), and the left-out
//! preset is scored on the evaluation windows. The pieces ([`pool`], [`fold_training`],
//! [`fit_fold`]) are public so that the ROM's leave-one-out ([`crate::loo`]), which retrains
//! the whole model per fold, uses the same training sets and the same baseline fits.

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

/// The training pool of a leave-one-out over the cases of `ds` named in `folds`: every
/// training case and every held-out case named in `folds`; held-out cases not in `folds` (the
/// out-of-distribution set) are never fitted on. A fold trains on this pool minus its case
/// ([`fold_training`]).
pub fn pool<'a>(ds: &'a Dataset, folds: &[&str]) -> Vec<&'a Case> {
    ds.train
        .iter()
        .chain(ds.test.iter().filter(|c| folds.contains(&c.name.as_str())))
        .collect()
}

/// The training cases of the fold that leaves out `left_out`: `pool` without it.
pub fn fold_training(pool: &[&Case], left_out: &str) -> Vec<Case> {
    pool.iter()
        .filter(|c| c.name != left_out)
        .map(|c| (*c).clone())
        .collect()
}

/// The cases of `ds` named in `folds`, in that order, each checked against the windows.
///
/// # Errors
/// [`Error::Data`] naming a fold missing from the dataset, or a case too short for the
/// windows.
pub fn fold_cases<'a>(
    ds: &'a Dataset,
    folds: &[&str],
    eval: &EvalConfig,
) -> Result<Vec<&'a Case>, Error> {
    folds
        .iter()
        .map(|name| {
            let c = ds
                .train
                .iter()
                .chain(&ds.test)
                .find(|c| c.name == *name)
                .ok_or_else(|| {
                    Error::Data(format!(
                        "leave-one-out: case `{name}` is not in the dataset"
                    ))
                })?;
            check_windows(c, eval)?;
            Ok(c)
        })
        .collect()
}

/// One fold's baselines: fitted on `train` (which must not hold `left_out`) and scored on
/// `left_out`.
///
/// # Errors
/// The baselines' fitting and prediction errors.
pub fn fit_fold(
    train: &[Case],
    left_out: &Case,
    config: &BaselineConfig,
    eval: &EvalConfig,
) -> Result<Fold, Error> {
    let baselines = fit_all(train, config, None)?;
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
}

/// Leave-one-out over the cases of `ds` named in `folds` (each must be in the dataset): the
/// training set of a fold is the [`pool`] minus the fold's case.
///
/// # Errors
/// As [`fold_cases`] and [`fit_fold`].
pub fn leave_one_out(
    ds: &Dataset,
    folds: &[&str],
    config: &BaselineConfig,
    eval: &EvalConfig,
) -> Result<Vec<Fold>, Error> {
    let fold_cases = fold_cases(ds, folds, eval)?;
    let pool = pool(ds, folds);
    fold_cases
        .iter()
        .map(|left_out| {
            let train = fold_training(&pool, &left_out.name);
            fit_fold(&train, left_out, config, eval)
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
        let by_hand = fit_all(&others, &cfg, None).unwrap();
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

    #[test]
    fn the_left_out_case_is_never_in_its_training_set() {
        let spec = SyntheticSpec {
            nodes: 3,
            cases: 5,
            duration_s: 4.0,
            dt_s: 0.02,
        };
        let mut ds = dataset(&spec, 6);
        ds.test.extend(ds.train.pop());
        // Folds: two training cases and the first held-out case; the second held-out case
        // (an out-of-distribution history) is not a fold.
        let names = [
            ds.train[0].name.as_str(),
            ds.train[2].name.as_str(),
            ds.test[0].name.as_str(),
        ];
        let ood = ds.test[1].name.as_str();
        let pool = pool(&ds, &names);
        let in_pool: Vec<&str> = pool.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(in_pool.len(), ds.train.len() + 1, "{in_pool:?}");
        assert!(in_pool.contains(&names[2]) && !in_pool.contains(&ood));
        for left in names {
            let train = fold_training(&pool, left);
            assert_eq!(train.len(), pool.len() - 1, "fold {left}");
            assert!(train.iter().all(|c| c.name != left && c.name != ood));
        }
    }
}
