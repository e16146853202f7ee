//! The training state both stages checkpoint after every epoch: weights, the best weights so
//! far, the optimiser, the loss history and the early-stopping bookkeeping.

use serde::{Deserialize, Serialize};

use crate::train::adam::Adam;

/// Everything needed to resume a training stage after any finished epoch.
///
/// `M` is the model (autoencoder or LSTM), `H` one epoch's entry in the loss history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainState<M, H> {
    /// Current weights.
    pub model: M,
    /// Weights of the best validation so far.
    pub best: M,
    /// Optimiser state.
    pub adam: Adam,
    /// Epochs finished.
    pub epoch: usize,
    /// Losses per finished epoch.
    pub history: Vec<H>,
    /// Best validation loss so far (∞ before the first validation).
    #[serde(with = "non_finite")]
    pub best_val: f64,
    /// Epoch (0-based) of `best`.
    pub best_epoch: usize,
    /// Validations since the best one.
    #[serde(default)]
    pub since_best: usize,
    /// True once early stopping (or the epoch limit) ended training.
    pub done: bool,
}

/// Serde for an `f64` that may be NaN or infinite, which JSON cannot hold: NaN is written as
/// `null` (as serde_json does by itself, but read back too), ±∞ as the strings `"inf"` and
/// `"-inf"`, so a checkpoint holding an unvalidated epoch or a blown-up free run resumes.
pub mod non_finite {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes a finite value as a number, NaN as `null`, ±∞ as `"inf"` / `"-inf"`.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else if v.is_nan() {
            s.serialize_none()
        } else if *v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Number(f64),
        Text(String),
    }

    /// Reads what [`serialize`] writes.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Option::<Repr>::deserialize(d)? {
            None => Ok(f64::NAN),
            Some(Repr::Number(v)) => Ok(v),
            Some(Repr::Text(t)) => match t.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                other => Err(serde::de::Error::custom(format!(
                    "expected a number, null, \"inf\" or \"-inf\", found \"{other}\""
                ))),
            },
        }
    }
}

impl<M: Clone, H> TrainState<M, H> {
    /// A fresh state: `model` is both the current and the best weights, `adam` its optimiser.
    pub fn start(model: M, adam: Adam) -> Self {
        Self {
            best: model.clone(),
            model,
            adam,
            epoch: 0,
            history: Vec::new(),
            best_val: f64::INFINITY,
            best_epoch: 0,
            since_best: 0,
            done: false,
        }
    }

    /// Records a finished epoch: the new weights and optimiser, its history entry, and its
    /// validation loss if it was validated. A loss below the best so far (never NaN or
    /// infinite) makes these weights the best; training is done after `epochs` epochs or
    /// `patience` validations without improvement.
    pub fn finish_epoch(
        &mut self,
        model: M,
        adam: Adam,
        entry: H,
        val: Option<f64>,
        epochs: usize,
        patience: usize,
    ) {
        self.model = model;
        self.adam = adam;
        self.history.push(entry);
        if let Some(val) = val {
            if val < self.best_val {
                self.best_val = val;
                self.best = self.model.clone();
                self.best_epoch = self.epoch;
                self.since_best = 0;
            } else {
                self.since_best += 1;
            }
        }
        self.epoch += 1;
        if self.epoch >= epochs || self.since_best >= patience {
            self.done = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::Tensor;

    fn state() -> TrainState<f64, f64> {
        TrainState::start(0.0, Adam::new(&[&Tensor::zeros(1, 1)]))
    }

    #[test]
    fn keeps_the_best_epoch_and_stops_on_patience() {
        let mut s = state();
        let adam = s.adam.clone();
        // Validation losses 3, 2, 2.5, 2.1, 2.2: best is epoch 1; patience 3 ends after 4.
        for (e, v) in [3.0, 2.0, 2.5, 2.1, 2.2].into_iter().enumerate() {
            assert!(!s.done, "done before epoch {e}");
            s.finish_epoch(e as f64, adam.clone(), v, Some(v), 10, 3);
        }
        assert!(s.done);
        assert_eq!((s.best_epoch, s.best, s.best_val), (1, 1.0, 2.0));
        assert_eq!((s.epoch, s.since_best, s.history.len()), (5, 3, 5));
    }

    #[test]
    fn non_finite_losses_survive_a_json_checkpoint() {
        // Before the first validation best_val is ∞; an unvalidated epoch's loss is NaN.
        #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        struct Entry {
            #[serde(with = "non_finite")]
            val: f64,
        }
        let mut s: TrainState<f64, Entry> =
            TrainState::start(0.0, Adam::new(&[&Tensor::zeros(1, 1)]));
        let adam = s.adam.clone();
        s.finish_epoch(1.0, adam.clone(), Entry { val: f64::NAN }, None, 10, 2);
        s.finish_epoch(
            2.0,
            adam,
            Entry {
                val: f64::NEG_INFINITY,
            },
            None,
            10,
            2,
        );
        let text = serde_json::to_string(&s).unwrap();
        let back: TrainState<f64, Entry> = serde_json::from_str(&text).unwrap();
        assert_eq!(back.best_val, f64::INFINITY);
        assert!(back.history[0].val.is_nan());
        assert_eq!(back.history[1].val, f64::NEG_INFINITY);
        assert_eq!((back.epoch, back.model), (2, 2.0));
        let bad = text.replace("\"inf\"", "\"big\"");
        let err = serde_json::from_str::<TrainState<f64, Entry>>(&bad).unwrap_err();
        assert!(err.to_string().contains("big"), "{err}");
    }

    #[test]
    fn unvalidated_epochs_and_non_finite_losses_never_become_best() {
        let mut s = state();
        let adam = s.adam.clone();
        s.finish_epoch(1.0, adam.clone(), 0.0, None, 10, 2);
        s.finish_epoch(2.0, adam.clone(), 0.0, Some(f64::NAN), 10, 2);
        assert_eq!(
            (s.best_val, s.since_best, s.done),
            (f64::INFINITY, 1, false)
        );
        s.finish_epoch(3.0, adam.clone(), 0.0, Some(1.0), 10, 2);
        assert_eq!((s.best, s.best_epoch), (3.0, 2));
        // The epoch limit ends training whatever the losses.
        s.finish_epoch(4.0, adam, 0.0, Some(0.5), 4, 2);
        assert!(s.done);
    }
}
