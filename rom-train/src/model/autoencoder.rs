//! The autoencoder: `x̂ → tanh → tanh (latent) → tanh → linear → x̂` on normalised
//! displacement snapshots; architecture, forward and backward (its training loop is
//! `train::autoencoder`).
//!
//! Its encoder gives the latent trajectories the LSTM learns (see
//! [`crate::model::latent_lstm`]); its decoder is half of the exported model
//! (docs/rom-math.md, step 6).

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::model::dense::{Activation, Dense};
use crate::model::params::params;
use crate::tensor::Tensor;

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

params!(Autoencoder {
    enc1.w,
    enc1.b,
    enc2.w,
    enc2.b,
    dec1.w,
    dec1.b,
    dec2.w,
    dec2.b,
});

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
    /// and its gradient added to `grad` (a gradient buffer shaped like this model,
    /// [`Params::zeros_like`](crate::model::params::Params::zeros_like)).
    pub fn loss_grad(&self, grad: &mut Autoencoder, x: &[f64]) -> f64 {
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
        let Autoencoder {
            enc1: g1,
            enc2: g2,
            dec1: g3,
            dec2: g4,
        } = grad;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::gradient_check::{central_diff, rel_err};
    use crate::model::params::Params;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn loss_gradient_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let ae = Autoencoder::new(5, 4, 2, &mut rng);
        let x: Vec<f64> = (0..5 * 3).map(|_| rng.random_range(-1.5..1.5)).collect();
        let mut grad = ae.zeros_like();
        ae.loss_grad(&mut grad, &x);
        let g = grad.tensors();
        for (t, gt) in g.iter().enumerate() {
            let mut p = ae.tensors()[t].data().to_vec();
            for k in 0..p.len() {
                let fd = central_diff(&mut p, k, |p| {
                    let mut m = ae.clone();
                    m.tensors_mut()[t].data_mut().copy_from_slice(p);
                    m.loss_grad(&mut m.zeros_like(), &x)
                });
                assert!(rel_err(fd, gt.data()[k]) <= 1e-6, "tensor {t} entry {k}");
            }
        }
    }
}
