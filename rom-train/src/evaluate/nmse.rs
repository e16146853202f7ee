//! The study's fidelity metric: the normalised mean squared error, per DOF and averaged over
//! the DOFs, of any prediction against the truth over a window of steps.
//!
//! `NMSE_j = 100 · Σ_t (x_j − x̂_j)² / (N · σ_j²)` over a window of N steps, with `σ_j²` the
//! variance of the true `x_j` over that same window; the headline is the mean over DOFs.

use serde::{Deserialize, Serialize};

use crate::tensor::Tensor;

/// NMSE of one window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nmse {
    /// Mean over the DOFs with non-zero variance, percent.
    pub mean_percent: f64,
    /// Per DOF, percent (`None` where the true signal is constant over the window).
    pub per_dof_percent: Vec<Option<f64>>,
    /// First step of the window.
    pub start: usize,
    /// One past the last step.
    pub end: usize,
}

/// NMSE of `pred` against `truth` (`dofs × steps`) over steps `start..end`.
///
/// A DOF whose true variance over the window is zero has no defined NMSE: it is reported as
/// `None` and left out of the mean (a fixed node would otherwise make the mean infinite).
///
/// # Panics
/// If the shapes differ or the window is empty or out of range.
pub fn nmse(truth: &Tensor, pred: &Tensor, start: usize, end: usize) -> Nmse {
    assert_eq!(truth.rows(), pred.rows(), "DOF count");
    assert!(
        start < end && end <= truth.cols() && end <= pred.cols(),
        "window"
    );
    let n = (end - start) as f64;
    let per: Vec<Option<f64>> = window_variance(truth, start, end)
        .into_iter()
        .enumerate()
        .map(|(j, var)| {
            let se: f64 = (start..end)
                .map(|k| (truth.get(j, k) - pred.get(j, k)).powi(2))
                .sum();
            (var > 0.0).then(|| 100.0 * se / (n * var))
        })
        .collect();
    let valid: Vec<f64> = per.iter().flatten().copied().collect();
    let mean_percent = if valid.is_empty() {
        f64::NAN
    } else {
        valid.iter().sum::<f64>() / valid.len() as f64
    };
    Nmse {
        mean_percent,
        per_dof_percent: per,
        start,
        end,
    }
}

/// Variance σ_j² of every row of `truth` over steps `start..end` (population variance, the
/// NMSE's normaliser).
pub fn window_variance(truth: &Tensor, start: usize, end: usize) -> Vec<f64> {
    let n = (end - start) as f64;
    (0..truth.rows())
        .map(|j| {
            let mean = (start..end).map(|k| truth.get(j, k)).sum::<f64>() / n;
            (start..end)
                .map(|k| (truth.get(j, k) - mean).powi(2))
                .sum::<f64>()
                / n
        })
        .collect()
}

/// Standard deviation σ_j of every row of `truth` over steps `start..end`: the square root of
/// [`window_variance`].
pub fn window_std(truth: &Tensor, start: usize, end: usize) -> Vec<f64> {
    window_variance(truth, start, end)
        .into_iter()
        .map(f64::sqrt)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nmse_matches_closed_form() {
        // truth = sin, pred = 0.9·sin: error² = 0.01·sin², so NMSE = 100·0.01·Σsin²/(N·var)
        // and with zero-mean full periods Σsin²/N = var, giving exactly 1 %.
        let n = 400;
        let truth = Tensor::from_fn(2, n, |j, k| {
            let s = (2.0 * std::f64::consts::PI * k as f64 / 100.0).sin();
            if j == 0 {
                s
            } else {
                3.0
            }
        });
        let pred = Tensor::from_fn(2, n, |j, k| 0.9 * truth.get(j, k) + 0.3 * j as f64);
        let r = nmse(&truth, &pred, 0, n);
        assert!((r.per_dof_percent[0].unwrap() - 1.0).abs() < 1e-9);
        assert_eq!(r.per_dof_percent[1], None);
        assert!((r.mean_percent - 1.0).abs() < 1e-9);
    }
}
