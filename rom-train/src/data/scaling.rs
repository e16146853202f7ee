//! Per-channel affine normalisation `ŝ = (s − offset) / scale` (docs/rom-math.md, Scalings):
//! the step from a dataset's physical loads and displacements to the scaled tensors the
//! model trains on.

use serde::{Deserialize, Serialize};

use crate::tensor::Tensor;

/// Offsets and scales of a set of channels; every scale is > 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// Subtracted first.
    pub offset: Vec<f64>,
    /// Divided by second (> 0).
    pub scale: Vec<f64>,
}

impl Scaling {
    /// Mean and standard deviation of each row over the columns of all `data` tensors.
    ///
    /// A channel whose standard deviation is below `1e-12 · (1 + |mean|)` (constant, e.g. a
    /// clamped DOF) gets scale 1, so normalising it cannot divide by ~0.
    ///
    /// # Panics
    /// If `data` is empty or the tensors have different row counts.
    pub fn fit(data: &[&Tensor]) -> Self {
        let rows = data[0].rows();
        let mut sum = vec![0.0; rows];
        let mut n = 0usize;
        for t in data {
            assert_eq!(t.rows(), rows, "channel count");
            for j in 0..t.cols() {
                for (s, x) in sum.iter_mut().zip(t.col(j)) {
                    *s += x;
                }
            }
            n += t.cols();
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / n as f64).collect();
        let mut var = vec![0.0; rows];
        for t in data {
            for j in 0..t.cols() {
                for ((v, x), m) in var.iter_mut().zip(t.col(j)).zip(&mean) {
                    *v += (x - m) * (x - m);
                }
            }
        }
        let scale = var
            .iter()
            .zip(&mean)
            .map(|(v, m)| {
                let s = (v / n as f64).sqrt();
                if s > 1e-12 * (1.0 + m.abs()) {
                    s
                } else {
                    1.0
                }
            })
            .collect();
        Self {
            offset: mean,
            scale,
        }
    }

    /// The identity scaling of `n` channels.
    pub fn identity(n: usize) -> Self {
        Self {
            offset: vec![0.0; n],
            scale: vec![1.0; n],
        }
    }

    /// Number of channels.
    pub fn len(&self) -> usize {
        self.offset.len()
    }

    /// True for zero channels.
    pub fn is_empty(&self) -> bool {
        self.offset.is_empty()
    }

    /// `(x − offset) / scale`, column by column.
    pub fn normalise(&self, x: &Tensor) -> Tensor {
        Tensor::from_fn(x.rows(), x.cols(), |i, j| {
            (x.get(i, j) - self.offset[i]) / self.scale[i]
        })
    }

    /// `x̂ · scale + offset`, column by column.
    pub fn denormalise(&self, x: &Tensor) -> Tensor {
        Tensor::from_fn(x.rows(), x.cols(), |i, j| {
            x.get(i, j) * self.scale[i] + self.offset[i]
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_gives_zero_mean_unit_variance_and_round_trips() {
        let x = Tensor::from_fn(2, 5, |i, j| (j as f64) * (i as f64 + 1.0) + 3.0);
        let s = Scaling::fit(&[&x]);
        let n = s.normalise(&x);
        for i in 0..2 {
            let row: Vec<f64> = (0..5).map(|j| n.get(i, j)).collect();
            let mean = row.iter().sum::<f64>() / 5.0;
            let var = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / 5.0;
            assert!(mean.abs() < 1e-14 && (var - 1.0).abs() < 1e-14);
        }
        let back = s.denormalise(&n);
        for (a, b) in back.data().iter().zip(x.data()) {
            assert!((a - b).abs() < 1e-12);
        }
        // A constant channel keeps scale 1.
        let c = Tensor::from_fn(1, 4, |_, _| 2.5);
        assert_eq!(Scaling::fit(&[&c]).scale, vec![1.0]);
    }
}
