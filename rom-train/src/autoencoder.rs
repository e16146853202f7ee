//! The autoencoder: `x̂ → tanh → tanh (latent) → tanh → linear → x̂`, trained with Adam on
//! normalised displacement snapshots, early-stopped on a validation split.
//!
//! Its encoder gives the latent trajectories the LSTM learns (see [`crate::sequence`]); its
//! decoder is half of the exported model (docs/rom-math.md, step 6).

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::layers::{Activation, Dense, DenseGrad};
use crate::optim::{Adam, AdamConfig};
use crate::state::TrainState;
use crate::tensor::Tensor;
use crate::Error;

/// Autoencoder hyperparameters (TOML section `[autoencoder]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AeConfig {
    /// Width of the encoder's and decoder's hidden tanh layer (study: 62).
    pub hidden: usize,
    /// Latent size, the bottleneck (study: 4).
    pub latent: usize,
    /// Maximum number of epochs (default 60).
    pub epochs: usize,
    /// Mini-batch size (default 64: on the fom-sim presets, validated on `prod-11` with
    /// `prod-13` left out entirely, 64 reached a 3–4× lower reconstruction NMSE than 256 for
    /// 20 % more time; 240 epochs at 256 did as well for 4× the time).
    pub batch_size: usize,
    /// Adam step size at epoch 0 (default 3e-3).
    pub lr: f64,
    /// Step size follows a half cosine down to `lr · lr_final_factor` at the last epoch
    /// (default 0.03).
    pub lr_final_factor: f64,
    /// Stop when the validation loss has not improved for this many epochs (default 8).
    pub patience: usize,
    /// Fraction of the snapshots held out for validation (default 0.1).
    pub validation_fraction: f64,
    /// Use every `stride`-th snapshot of each case (default 2: at 50 Hz neighbouring
    /// snapshots are nearly identical, so halving them costs no accuracy and half the time).
    pub stride: usize,
}

impl Default for AeConfig {
    fn default() -> Self {
        Self {
            hidden: 62,
            latent: 4,
            epochs: 60,
            batch_size: 64,
            lr: 3e-3,
            lr_final_factor: 0.03,
            patience: 8,
            validation_fraction: 0.1,
            stride: 2,
        }
    }
}

impl AeConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |m: &str| Err(Error::Config(format!("autoencoder: {m}")));
        if self.hidden == 0 || self.latent == 0 {
            return bad("hidden and latent must be ≥ 1");
        }
        if self.batch_size == 0 || self.stride == 0 || self.patience == 0 {
            return bad("batch_size, stride and patience must be ≥ 1");
        }
        if !(0.0..1.0).contains(&self.validation_fraction) {
            return bad("validation_fraction must be in [0, 1)");
        }
        if !(self.lr > 0.0 && self.lr_final_factor > 0.0) {
            return bad("lr and lr_final_factor must be > 0");
        }
        Ok(())
    }
}

/// The four dense layers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Autoencoder {
    /// `dofs → hidden`, tanh.
    pub enc1: Dense,
    /// `hidden → latent`, tanh (the bottleneck).
    pub enc2: Dense,
    /// `latent → hidden`, tanh.
    pub dec1: Dense,
    /// `hidden → dofs`, linear.
    pub dec2: Dense,
}

/// Gradients of an [`Autoencoder`].
#[derive(Clone, Debug)]
pub struct AeGrad {
    layers: [DenseGrad; 4],
}

impl AeGrad {
    fn tensors(&self) -> Vec<&Tensor> {
        self.layers.iter().flat_map(|g| [&g.w, &g.b]).collect()
    }
    fn zero(&mut self) {
        for g in &mut self.layers {
            g.w.fill_zero();
            g.b.fill_zero();
        }
    }
}

/// Rows processed per chunk when encoding or decoding long histories (bounds memory).
const CHUNK: usize = 4096;

impl Autoencoder {
    /// Random initialisation (Glorot uniform, zero biases).
    pub fn new(dofs: usize, hidden: usize, latent: usize, rng: &mut ChaCha8Rng) -> Self {
        Self {
            enc1: Dense::new(dofs, hidden, Activation::Tanh, rng),
            enc2: Dense::new(hidden, latent, Activation::Tanh, rng),
            dec1: Dense::new(latent, hidden, Activation::Tanh, rng),
            dec2: Dense::new(hidden, dofs, Activation::Linear, rng),
        }
    }

    /// Number of output DOFs.
    pub fn dofs(&self) -> usize {
        self.enc1.n_in()
    }

    /// Latent size.
    pub fn latent(&self) -> usize {
        self.enc2.n_out()
    }

    fn layers(&self) -> [&Dense; 4] {
        [&self.enc1, &self.enc2, &self.dec1, &self.dec2]
    }

    /// Parameters in optimiser order.
    pub fn params(&self) -> Vec<&Tensor> {
        self.layers()
            .into_iter()
            .flat_map(|l| [&l.w, &l.b])
            .collect()
    }

    /// Parameters in optimiser order, mutable.
    pub fn params_mut(&mut self) -> Vec<&mut Tensor> {
        [
            &mut self.enc1,
            &mut self.enc2,
            &mut self.dec1,
            &mut self.dec2,
        ]
        .into_iter()
        .flat_map(|l| [&mut l.w, &mut l.b])
        .collect()
    }

    /// Zero gradients.
    pub fn zero_grad(&self) -> AeGrad {
        AeGrad {
            layers: self.layers().map(|l| l.zero_grad()),
        }
    }

    fn apply(layers: &[&Dense], x: &Tensor) -> Tensor {
        let out = layers.last().map_or(x.rows(), |l| l.n_out());
        let mut y = Tensor::zeros(out, x.cols());
        for start in (0..x.cols()).step_by(CHUNK) {
            let end = (start + CHUNK).min(x.cols());
            let mut cur = x.cols_slice(start, end).to_vec();
            for l in layers {
                let mut next = vec![0.0; l.n_out() * (end - start)];
                l.forward(&mut next, &cur);
                cur = next;
            }
            y.cols_slice_mut(start, end).copy_from_slice(&cur);
        }
        y
    }

    /// Latents `z` (`latent × n`) of normalised snapshots `x̂` (`dofs × n`).
    pub fn encode(&self, x: &Tensor) -> Tensor {
        Self::apply(&[&self.enc1, &self.enc2], x)
    }

    /// Normalised snapshots `x̂` of latents `z`.
    pub fn decode(&self, z: &Tensor) -> Tensor {
        Self::apply(&[&self.dec1, &self.dec2], z)
    }

    /// `decode(encode(x̂))`.
    pub fn reconstruct(&self, x: &Tensor) -> Tensor {
        Self::apply(&self.layers(), x)
    }

    /// Mean squared reconstruction error of a batch `x` (`dofs × n`, contiguous columns),
    /// and its gradient added to `grad`.
    pub fn loss_grad(&self, grad: &mut AeGrad, x: &[f64]) -> f64 {
        let d = self.dofs();
        let n = x.len() / d;
        let [l1, l2, l3, l4] = self.layers();
        let mut h1 = vec![0.0; l1.n_out() * n];
        l1.forward(&mut h1, x);
        let mut z = vec![0.0; l2.n_out() * n];
        l2.forward(&mut z, &h1);
        let mut h2 = vec![0.0; l3.n_out() * n];
        l3.forward(&mut h2, &z);
        let mut y = vec![0.0; d * n];
        l4.forward(&mut y, &h2);
        let norm = 1.0 / (d * n) as f64;
        let mut loss = 0.0;
        let mut dy: Vec<f64> = y
            .iter()
            .zip(x)
            .map(|(y, x)| {
                loss += (y - x) * (y - x);
                2.0 * (y - x) * norm
            })
            .collect();
        let [g1, g2, g3, g4] = &mut grad.layers;
        let mut dh2 = vec![0.0; h2.len()];
        l4.backward(g4, Some(&mut dh2), &h2, &y, &mut dy);
        let mut dz = vec![0.0; z.len()];
        l3.backward(g3, Some(&mut dz), &z, &h2, &mut dh2);
        let mut dh1 = vec![0.0; h1.len()];
        l2.backward(g2, Some(&mut dh1), &h1, &z, &mut dz);
        l1.backward(g1, None, x, &h1, &mut dh1);
        loss * norm
    }

    /// Mean squared reconstruction error (no gradient).
    pub fn loss(&self, x: &Tensor) -> f64 {
        let y = self.reconstruct(x);
        let s: f64 = y
            .data()
            .iter()
            .zip(x.data())
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        s / x.data().len().max(1) as f64
    }
}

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
        TrainState::start(model.clone(), Adam::new(&model.params()))
    }
}

/// Gathers the given columns of `x` into a contiguous buffer.
fn gather(out: &mut Vec<f64>, x: &Tensor, cols: &[usize]) {
    out.clear();
    for &j in cols {
        out.extend_from_slice(x.col(j));
    }
}

/// Cosine decay from `lr` to `lr · final_factor` over `epochs`.
pub(crate) fn cosine_lr(lr: f64, final_factor: f64, epoch: usize, epochs: usize) -> f64 {
    let p = if epochs <= 1 {
        0.0
    } else {
        epoch as f64 / (epochs - 1) as f64
    };
    let f = final_factor + (1.0 - final_factor) * 0.5 * (1.0 + (std::f64::consts::PI * p).cos());
    lr * f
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
    let mut grad = state.model.zero_grad();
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
            grad.zero();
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
            adam.step(&adam_cfg, lr, &mut model.params_mut(), &grad.tensors());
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
    use crate::layers::tests::{central_diff, rel_err};
    use rand::RngExt;

    #[test]
    fn loss_gradient_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let ae = Autoencoder::new(5, 4, 2, &mut rng);
        let x: Vec<f64> = (0..5 * 3).map(|_| rng.random_range(-1.5..1.5)).collect();
        let mut grad = ae.zero_grad();
        ae.loss_grad(&mut grad, &x);
        let g = grad.tensors();
        for (t, gt) in g.iter().enumerate() {
            let mut p = ae.params()[t].data().to_vec();
            for k in 0..p.len() {
                let fd = central_diff(&mut p, k, |p| {
                    let mut m = ae.clone();
                    m.params_mut()[t].data_mut().copy_from_slice(p);
                    m.loss_grad(&mut m.zero_grad(), &x)
                });
                assert!(rel_err(fd, gt.data()[k]) <= 1e-6, "tensor {t} entry {k}");
            }
        }
    }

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
        let x = crate::scaling::Scaling::fit(&[&x]).normalise(&x);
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
