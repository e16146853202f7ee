//! The autoencoder's training loop: Adam on shuffled mini-batches of normalised snapshots,
//! a cosine step size, early stopping on a random validation split, resumable after any
//! epoch.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::AeConfig;
use crate::error::Error;
use crate::model::autoencoder::Autoencoder;
use crate::model::params::Params;
use crate::tensor::Tensor;
use crate::train::adam::{Adam, AdamConfig};
use crate::train::schedule::cosine_lr;
use crate::train::state::TrainState;

/// Train and validation loss of one epoch (mean squared error on normalised DOFs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpochLoss {
    /// Mean training loss over the epoch's batches.
    pub train: f64,
    /// Validation loss after the epoch.
    pub val: f64,
}

/// Everything needed to resume autoencoder training after any finished epoch.
pub type AeState = TrainState<Autoencoder, EpochLoss>;

impl AeState {
    /// A fresh state with randomly initialised weights from `seed`.
    pub fn new(cfg: &AeConfig, dofs: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let model = Autoencoder::new(dofs, cfg.hidden, cfg.latent, &mut rng);
        TrainState::start(model.clone(), Adam::for_model(&model))
    }
}

/// Gathers the given columns of `x` into a contiguous buffer.
fn gather(out: &mut Vec<f64>, x: &Tensor, cols: &[usize]) {
    out.clear();
    for &j in cols {
        out.extend_from_slice(x.col(j));
    }
}

/// Trains (or resumes) the autoencoder on normalised snapshots `x` (`dofs × n`).
///
/// The split into training and validation snapshots and each epoch's shuffle are drawn from
/// `seed` (the epoch's shuffle from `seed` and the epoch number), so a resumed run makes the
/// same updates as an uninterrupted one. `on_epoch` runs after every finished epoch (write a
/// checkpoint, advance a progress bar); its error aborts training.
///
/// # Errors
/// [`Error::Diverged`] when a batch loss is not finite: `state` then still holds the last
/// finished epoch, which `on_epoch` has already seen.
pub fn train(
    cfg: &AeConfig,
    seed: u64,
    x: &Tensor,
    state: &mut AeState,
    on_epoch: &mut dyn FnMut(&AeState) -> Result<(), Error>,
) -> Result<(), Error> {
    cfg.validate()?;
    let n = x.cols();
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x05ee_da11));
    let n_val = ((n as f64 * cfg.validation_fraction).round() as usize).min(n.saturating_sub(1));
    let (val_idx, train_idx) = idx.split_at(n_val);
    if train_idx.is_empty() {
        return Err(Error::Data("autoencoder: no training snapshots".into()));
    }
    let mut buf = Vec::new();
    gather(&mut buf, x, val_idx);
    let x_val = Tensor::from_fn(x.rows(), val_idx.len(), |i, j| buf[j * x.rows() + i]);
    let x_val = if val_idx.is_empty() {
        None
    } else {
        Some(x_val)
    };
    let adam_cfg = AdamConfig::default();
    let mut grad = state.model.zeros_like();
    let mut order = train_idx.to_vec();
    while !state.done && state.epoch < cfg.epochs {
        let e = state.epoch;
        let lr = cosine_lr(cfg.lr, cfg.lr_final_factor, e, cfg.epochs);
        order.copy_from_slice(train_idx);
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(
            seed.wrapping_add(1 + e as u64),
        ));
        let mut model = state.model.clone();
        let mut adam = state.adam.clone();
        let (mut sum, mut batches) = (0.0, 0usize);
        for batch in order.chunks(cfg.batch_size) {
            gather(&mut buf, x, batch);
            grad.fill_zero();
            let loss = model.loss_grad(&mut grad, &buf);
            if !loss.is_finite() {
                return Err(Error::Diverged(format!(
                    "autoencoder loss is {loss} in epoch {} (batch {batches}); \
                     the last good state is epoch {e}: lower autoencoder.lr",
                    e + 1
                )));
            }
            sum += loss;
            batches += 1;
            adam.update(&adam_cfg, lr, &mut model, &grad);
        }
        let train_loss = sum / batches as f64;
        let val = x_val.as_ref().map_or(train_loss, |v| model.loss(v));
        if !val.is_finite() {
            return Err(Error::Diverged(format!(
                "autoencoder validation loss is {val} after epoch {}",
                e + 1
            )));
        }
        let entry = EpochLoss {
            train: train_loss,
            val,
        };
        state.finish_epoch(model, adam, entry, Some(val), cfg.epochs, cfg.patience);
        on_epoch(state)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn learns_a_two_dimensional_manifold_and_resumes_identically() {
        // Snapshots on a smooth 2-D manifold in R^6: a 2-latent autoencoder must reconstruct
        // them far better than the variance (loss 1 for normalised data).
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let x = Tensor::from_fn(6, 1200, |_, _| 0.0);
        let mut x = x;
        for j in 0..1200 {
            let (a, b): (f64, f64) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let v = [a, b, a * b, a.sin() + b, (a - b).tanh(), 0.5 * a - b * b];
            x.col_mut(j).copy_from_slice(&v);
        }
        let x = crate::data::scaling::Scaling::fit(&[&x]).normalise(&x);
        let cfg = AeConfig {
            hidden: 16,
            latent: 2,
            epochs: 100,
            batch_size: 32,
            patience: 100,
            stride: 1,
            ..AeConfig::default()
        };
        let mut state = AeState::new(&cfg, 6, 7);
        let mut saved = None;
        train(&cfg, 7, &x, &mut state, &mut |s| {
            if s.epoch == 10 {
                saved = Some(s.clone());
            }
            Ok(())
        })
        .unwrap();
        assert!(state.best_val < 0.05, "validation loss {}", state.best_val);
        // Resume from the epoch-10 checkpoint: identical final weights.
        let mut resumed = saved.unwrap();
        train(&cfg, 7, &x, &mut resumed, &mut |_| Ok(())).unwrap();
        assert_eq!(resumed, state);
    }
}
