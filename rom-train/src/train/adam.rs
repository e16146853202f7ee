//! Adam (Kingma & Ba, 2014) over a model's parameter tensors.
//!
//! A model lists its tensors once ([`Params`]); parameters and gradients are values of the
//! same type, so [`Adam::update`] walks both in that one order, and the optimiser keeps one
//! pair of moment buffers per tensor. Its state is serialisable so a checkpoint resumes
//! exactly.

use serde::{Deserialize, Serialize};

use crate::model::params::Params;
use crate::tensor::Tensor;

/// Adam hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdamConfig {
    /// Step size.
    pub lr: f64,
    /// Decay of the first moment.
    pub beta1: f64,
    /// Decay of the second moment.
    pub beta2: f64,
    /// Denominator guard.
    pub eps: f64,
}

impl Default for AdamConfig {
    /// Keras' defaults: `lr = 1e-3`, `β1 = 0.9`, `β2 = 0.999`, `ε = 1e-7`.
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-7,
        }
    }
}

/// Adam state: step count and per-tensor moments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// Number of steps taken.
    pub t: u64,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
}

impl Adam {
    /// Fresh state for parameters of the given shapes.
    pub fn new(params: &[&Tensor]) -> Self {
        let zeros = |p: &&Tensor| Tensor::zeros(p.rows(), p.cols());
        Self {
            t: 0,
            m: params.iter().map(zeros).collect(),
            v: params.iter().map(zeros).collect(),
        }
    }

    /// Fresh state for the tensors of `model`.
    pub fn for_model<P: Params>(model: &P) -> Self {
        Self::new(&model.tensors())
    }

    /// [`Adam::step`] on every tensor of `model` with the same tensor of `grad`.
    ///
    /// # Panics
    /// If `model` is not shaped like the model the state was created for.
    pub fn update<P: Params>(&mut self, cfg: &AdamConfig, lr: f64, model: &mut P, grad: &P) {
        self.step(cfg, lr, &mut model.tensors_mut(), &grad.tensors());
    }

    /// One update `p ← p − lr · m̂ / (√v̂ + ε)` with bias-corrected moments.
    ///
    /// # Panics
    /// If `params` and `grads` do not match the shapes the state was created for.
    pub fn step(
        &mut self,
        cfg: &AdamConfig,
        lr: f64,
        params: &mut [&mut Tensor],
        grads: &[&Tensor],
    ) {
        assert_eq!(params.len(), self.m.len(), "parameter count");
        assert_eq!(grads.len(), self.m.len(), "gradient count");
        self.t += 1;
        let bc1 = 1.0 - cfg.beta1.powi(self.t as i32);
        let bc2 = 1.0 - cfg.beta2.powi(self.t as i32);
        for (k, (p, g)) in params.iter_mut().zip(grads).enumerate() {
            let (m, v) = (self.m[k].data_mut(), self.v[k].data_mut());
            assert_eq!(p.data().len(), m.len(), "parameter shape");
            for (((p, g), m), v) in p.data_mut().iter_mut().zip(g.data()).zip(m).zip(v) {
                *m = cfg.beta1 * *m + (1.0 - cfg.beta1) * g;
                *v = cfg.beta2 * *v + (1.0 - cfg.beta2) * g * g;
                *p -= lr * (*m / bc1) / ((*v / bc2).sqrt() + cfg.eps);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_entry_by_lr() {
        // Closed form: after one step m̂ = g and v̂ = g², so Δp = −lr·g/(|g| + ε) ≈ −lr·sign(g).
        let mut p = Tensor::from_fn(2, 1, |i, _| i as f64);
        let g = Tensor::from_fn(2, 1, |i, _| if i == 0 { 3.0 } else { -0.5 });
        let cfg = AdamConfig::default();
        let mut adam = Adam::new(&[&p]);
        adam.step(&cfg, 0.01, &mut [&mut p], &[&g]);
        assert!((p.get(0, 0) - (0.0 - 0.01 * 3.0 / (3.0 + 1e-7))).abs() < 1e-15);
        assert!((p.get(1, 0) - (1.0 + 0.01 * 0.5 / (0.5 + 1e-7))).abs() < 1e-15);
    }

    #[test]
    fn minimises_a_quadratic() {
        // f(p) = Σ (p_i − i)²; Adam with lr 0.05 reaches the minimiser p_i = i.
        let mut p = Tensor::zeros(3, 1);
        let cfg = AdamConfig::default();
        let mut adam = Adam::new(&[&p]);
        for _ in 0..2000 {
            let g = Tensor::from_fn(3, 1, |i, _| 2.0 * (p.get(i, 0) - i as f64));
            adam.step(&cfg, 0.05, &mut [&mut p], &[&g]);
        }
        for i in 0..3 {
            assert!(
                (p.get(i, 0) - i as f64).abs() < 1e-3,
                "p[{i}] = {}",
                p.get(i, 0)
            );
        }
    }
}
