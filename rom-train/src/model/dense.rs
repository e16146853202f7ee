//! The dense layer `y = act(W x + b)` (tanh or linear) of the autoencoder and the LSTM's head.
//!
//! It works on batches (`features × batch`, one sample per column) so that training is
//! matrix–matrix. `forward` has a paired `backward` written from the activations the forward
//! stored; the tests at the bottom check it against central finite differences.

use faer::Accum;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::model::activation::tanh_slice;
use crate::model::params::params;
use crate::tensor::{add_bias, add_row_sums, gemm, view, Tensor};

/// Activation of a dense layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Activation {
    /// `y = tanh(a)`.
    Tanh,
    /// `y = a`.
    Linear,
}

/// A dense layer `y = act(W x + b)`, `W` of shape `[out][in]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Dense {
    /// Weights, `out × in`.
    pub w: Tensor,
    /// Bias, `out × 1`.
    pub b: Tensor,
    /// Activation.
    pub act: Activation,
}

params!(Dense { w, b });

impl Dense {
    /// A layer with Glorot-uniform weights and zero bias.
    pub fn new(n_in: usize, n_out: usize, act: Activation, rng: &mut ChaCha8Rng) -> Self {
        let a = (6.0 / (n_in + n_out) as f64).sqrt();
        Self {
            w: Tensor::from_fn(n_out, n_in, |_, _| rng.random_range(-a..a)),
            b: Tensor::zeros(n_out, 1),
            act,
        }
    }

    /// Input width.
    pub fn n_in(&self) -> usize {
        self.w.cols()
    }

    /// Output width.
    pub fn n_out(&self) -> usize {
        self.w.rows()
    }

    /// `y = act(W x + b)` for a batch.
    ///
    /// # Panics
    /// If `x` is not `n_in × n` or `y` is not `n_out × n`.
    pub fn forward(&self, y: &mut [f64], x: &[f64]) {
        let n = x.len() / self.n_in();
        assert_eq!(x.len(), n * self.n_in(), "input shape");
        assert_eq!(y.len(), n * self.n_out(), "output shape");
        gemm(
            faer::MatMut::from_column_major_slice_mut(y, self.n_out(), n),
            Accum::Replace,
            self.w.mat(),
            view(x, self.n_in()),
        );
        add_bias(y, self.b.data());
        if self.act == Activation::Tanh {
            tanh_slice(y);
        }
    }

    /// Backward pass from the stored input `x` and output `y`.
    ///
    /// `dy` is d loss / d `y`; it is overwritten with d loss / d `a` (the pre-activation).
    /// Parameter gradients are *added* to `grad` (a gradient buffer shaped like this layer,
    /// [`Params::zeros_like`](crate::model::params::Params::zeros_like)). If `dx` is given it
    /// receives d loss / d `x`.
    ///
    /// # Panics
    /// If the shapes do not match the forward pass.
    pub fn backward(
        &self,
        grad: &mut Dense,
        dx: Option<&mut [f64]>,
        x: &[f64],
        y: &[f64],
        dy: &mut [f64],
    ) {
        let n = x.len() / self.n_in();
        assert_eq!(y.len(), n * self.n_out(), "output shape");
        assert_eq!(dy.len(), y.len(), "gradient shape");
        if self.act == Activation::Tanh {
            for (d, v) in dy.iter_mut().zip(y) {
                *d *= 1.0 - v * v;
            }
        }
        let delta = view(dy, self.n_out());
        gemm(
            grad.w.mat_mut(),
            Accum::Add,
            delta,
            view(x, self.n_in()).transpose(),
        );
        add_row_sums(grad.b.data_mut(), dy);
        if let Some(dx) = dx {
            assert_eq!(dx.len(), x.len(), "input gradient shape");
            gemm(
                faer::MatMut::from_column_major_slice_mut(dx, self.n_in(), n),
                Accum::Replace,
                self.w.mat().transpose(),
                view(dy, self.n_out()),
            );
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops mirror the finite-difference formulas
mod tests {
    use super::*;
    use crate::model::gradient_check::{central_diff, rand_vec, rel_err};
    use crate::model::params::Params;
    use rand::SeedableRng;

    /// Loss `Σ r ⊙ y` with fixed random `r`, so that d loss / d y = r.
    fn dense_loss(layer: &Dense, x: &[f64], r: &[f64]) -> f64 {
        let mut y = vec![0.0; r.len()];
        layer.forward(&mut y, x);
        y.iter().zip(r).map(|(a, b)| a * b).sum()
    }

    #[test]
    fn dense_backward_matches_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for act in [Activation::Tanh, Activation::Linear] {
            let (n_in, n_out, n) = (5, 3, 4);
            let mut layer = Dense::new(n_in, n_out, act, &mut rng);
            layer.b = Tensor::from_fn(n_out, 1, |i, _| 0.1 * i as f64);
            let mut x = rand_vec(&mut rng, n_in * n, 1.0);
            let r = rand_vec(&mut rng, n_out * n, 1.0);
            let mut y = vec![0.0; n_out * n];
            layer.forward(&mut y, &x);
            let mut grad = layer.zeros_like();
            let mut dy = r.clone();
            let mut dx = vec![0.0; x.len()];
            layer.backward(&mut grad, Some(&mut dx), &x, &y, &mut dy);
            for k in 0..layer.w.data().len() {
                let mut p = layer.w.data().to_vec();
                let fd = central_diff(&mut p, k, |p| {
                    let mut l = layer.clone();
                    l.w.data_mut().copy_from_slice(p);
                    dense_loss(&l, &x, &r)
                });
                assert!(rel_err(fd, grad.w.data()[k]) <= 1e-6, "w[{k}]");
            }
            for k in 0..n_out {
                let mut p = layer.b.data().to_vec();
                let fd = central_diff(&mut p, k, |p| {
                    let mut l = layer.clone();
                    l.b.data_mut().copy_from_slice(p);
                    dense_loss(&l, &x, &r)
                });
                assert!(rel_err(fd, grad.b.data()[k]) <= 1e-6, "b[{k}]");
            }
            for k in 0..x.len() {
                let fd = central_diff(&mut x, k, |x| dense_loss(&layer, x, &r));
                assert!(rel_err(fd, dx[k]) <= 1e-6, "x[{k}]");
            }
        }
    }
}
