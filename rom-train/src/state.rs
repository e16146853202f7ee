//! The training state both stages checkpoint after every epoch: weights, the best weights so
//! far, the optimiser, the loss history and the early-stopping bookkeeping.

use serde::{Deserialize, Serialize};

use crate::optim::Adam;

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
    /// Best validation loss so far.
    pub best_val: f64,
    /// Epoch (0-based) of `best`.
    pub best_epoch: usize,
    /// Validations since the best one.
    #[serde(default)]
    pub since_best: usize,
    /// True once early stopping (or the epoch limit) ended training.
    pub done: bool,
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
