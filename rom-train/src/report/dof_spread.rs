//! How a model's steady-state error spreads over the DOFs of one case.
//!
//! The study's NMSE is the mean over the DOFs of each DOF's squared error over its own
//! variance. A DOF that hardly moves (the node near the pile's pivot, whose standard deviation
//! can be a thousandth of the head's) then weighs as much as the pile head, and a few
//! micrometres of error there can set the mean. Beside the mean, the report gives the median
//! over the DOFs, the pooled NMSE (every DOF's squared error over every DOF's variance, i.e.
//! weighted by variance) and the worst DOF with its standard deviation and RMS error in metres,
//! so that a large mean can be read for what it is. The mean stays the headline metric. Given
//! the model's mean error per DOF, it also gives the share of the mean that a constant offset
//! accounts for: per DOF the NMSE is exactly `100 · (offset² + variance of the error) / σ²`.

use crate::evaluate::nmse::Nmse;

/// The DOF with the largest NMSE.
#[derive(Clone, Debug, PartialEq)]
pub struct WorstDof {
    /// Its index in the model's DOF order.
    pub index: usize,
    /// Its NMSE (%).
    pub nmse_percent: f64,
    /// Its true standard deviation over the window (m).
    pub std_m: f64,
    /// That standard deviation over the largest DOF's.
    pub std_ratio: f64,
    /// The model's RMS error on it (m): `σ · √(NMSE / 100)`.
    pub rms_error_m: f64,
}

/// A model's NMSE on one case summarised over the DOFs.
#[derive(Clone, Debug, PartialEq)]
pub struct DofSpread {
    /// Mean over the DOFs (%): the headline metric.
    pub mean_percent: f64,
    /// Median over the DOFs (%; the mean of the two middle ones for an even count).
    pub median_percent: f64,
    /// `100 · Σ_j SE_j / (N Σ_j σ_j²)` (%): the squared error of all DOFs over their variance.
    pub pooled_percent: f64,
    /// The DOF with the largest NMSE.
    pub worst: WorstDof,
    /// The part of the mean (%) that each DOF's constant offset accounts for,
    /// `100 · mean_j(offset_j² / σ_j²)`, when the offsets are known: the rest is the error's
    /// variation about its mean.
    pub offset_percent: Option<f64>,
}

/// The spread of `nmse` (one window of one model on one case) given the true standard
/// deviation of every DOF over the same window (`std_m`, m) and, optionally, the model's mean
/// error of every DOF there (`offset_m`, m; ignored unless it has one value per DOF). `None`
/// when `std_m` disagrees in length or no DOF has a finite NMSE (a `metrics.json` written
/// before the standard deviations were recorded has none). DOFs without an NMSE (constant
/// truth) are left out, as in the mean.
pub fn spread(nmse: &Nmse, std_m: &[f64], offset_m: &[f64]) -> Option<DofSpread> {
    if std_m.len() != nmse.per_dof_percent.len() {
        return None;
    }
    let valid: Vec<(usize, f64)> = nmse
        .per_dof_percent
        .iter()
        .enumerate()
        .filter_map(|(j, v)| v.filter(|v| v.is_finite()).map(|v| (j, v)))
        .collect();
    if valid.is_empty() {
        return None;
    }
    let mut sorted: Vec<f64> = valid.iter().map(|&(_, v)| v).collect();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let median_percent = if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    };
    let (error, variance) = valid.iter().fold((0.0, 0.0), |(e, v), &(j, p)| {
        let var = std_m[j] * std_m[j];
        (e + p * var, v + var)
    });
    let (index, nmse_percent) = valid
        .iter()
        .copied()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("non-empty");
    let largest = std_m.iter().copied().fold(0.0, f64::max);
    let offset_percent = (offset_m.len() == std_m.len()).then(|| {
        100.0
            * valid
                .iter()
                .map(|&(j, _)| (offset_m[j] / std_m[j]).powi(2))
                .sum::<f64>()
            / valid.len() as f64
    });
    let std = std_m[index];
    Some(DofSpread {
        mean_percent: nmse.mean_percent,
        median_percent,
        pooled_percent: error / variance,
        worst: WorstDof {
            index,
            nmse_percent,
            std_m: std,
            std_ratio: std / largest,
            rms_error_m: std * (nmse_percent / 100.0).sqrt(),
        },
        offset_percent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::nmse::{nmse, window_std};
    use crate::tensor::Tensor;

    #[test]
    fn the_pooled_nmse_is_the_squared_error_of_all_dofs_over_their_variance() {
        // Three DOFs: a large sine, a small one, a constant; errors of different sizes.
        let steps = 400;
        let truth = Tensor::from_fn(3, steps, |i, k| {
            let s = (0.05 * k as f64).sin();
            [1e-3 * s, 5e-6 * s + 2e-4, 0.0][i]
        });
        let pred = Tensor::from_fn(3, steps, |i, k| {
            let e = [2e-6 * (0.3 * k as f64).cos(), 3e-6, 1e-6][i];
            truth.get(i, k) + e
        });
        let n = nmse(&truth, &pred, 0, steps);
        let std = window_std(&truth, 0, steps);
        let s = spread(&n, &std, &[]).unwrap();
        assert_eq!(s.offset_percent, None);
        // Direct: every DOF with variance, squared errors summed over their variances.
        let (mut se, mut var) = (0.0, 0.0);
        for (j, sd) in std.iter().enumerate().take(2) {
            se += (0..steps)
                .map(|k| (truth.get(j, k) - pred.get(j, k)).powi(2))
                .sum::<f64>();
            var += steps as f64 * sd * sd;
        }
        assert!((s.pooled_percent - 100.0 * se / var).abs() < 1e-9 * s.pooled_percent);
        // The small DOF has the large NMSE and 3 µm of RMS error, 1/200 of the large DOF's σ.
        assert_eq!(s.worst.index, 1);
        assert!((s.worst.rms_error_m - 3e-6).abs() < 1e-12, "{:?}", s.worst);
        assert!((s.worst.std_ratio - 5e-3).abs() < 1e-9, "{:?}", s.worst);
        // Two DOFs with an NMSE: the median is their mean, as is the headline mean.
        assert!((s.median_percent - n.mean_percent).abs() < 1e-12);
        // The pooled figure follows the large DOF, far below the mean the small one sets.
        assert!(s.pooled_percent < 0.01 * s.mean_percent, "{s:?}");
    }

    #[test]
    fn the_median_of_an_odd_count_is_the_middle_value_and_mismatches_give_none() {
        let n = Nmse {
            mean_percent: 4.0,
            per_dof_percent: vec![Some(9.0), Some(1.0), None, Some(2.0)],
            start: 0,
            end: 10,
        };
        let s = spread(&n, &[1.0, 2.0, 0.0, 4.0], &[]).unwrap();
        assert_eq!(s.median_percent, 2.0);
        assert_eq!((s.worst.index, s.worst.std_ratio), (0, 0.25));
        assert!((s.pooled_percent - (9.0 + 4.0 + 32.0) / 21.0).abs() < 1e-12);
        assert_eq!(spread(&n, &[1.0, 2.0], &[]), None);
        let none = Nmse {
            per_dof_percent: vec![None, None],
            ..n
        };
        assert_eq!(spread(&none, &[0.0, 0.0], &[]), None);
    }

    #[test]
    fn the_offset_share_is_the_nmse_of_the_mean_error_alone() {
        // A prediction off by a constant plus a wiggle: the NMSE splits exactly into the
        // offset's share and the wiggle's.
        let steps = 1000;
        let truth = Tensor::from_fn(2, steps, |i, k| [3e-3, 4e-5][i] * (0.02 * k as f64).sin());
        let offset = [2e-4, -1e-5];
        let wiggle = |i: usize, k: usize| [1e-4, 2e-6][i] * (0.7 * k as f64).sin();
        let pred = Tensor::from_fn(2, steps, |i, k| truth.get(i, k) + offset[i] + wiggle(i, k));
        let n = nmse(&truth, &pred, 0, steps);
        let std = window_std(&truth, 0, steps);
        let mean_error: Vec<f64> = (0..2)
            .map(|i| {
                (0..steps)
                    .map(|k| pred.get(i, k) - truth.get(i, k))
                    .sum::<f64>()
                    / steps as f64
            })
            .collect();
        let s = spread(&n, &std, &mean_error).unwrap();
        let offset_only = Tensor::from_fn(2, steps, |i, k| truth.get(i, k) + mean_error[i]);
        let expected = nmse(&truth, &offset_only, 0, steps).mean_percent;
        let got = s.offset_percent.unwrap();
        assert!((got - expected).abs() < 1e-9 * expected, "{got} {expected}");
        // The offset dominates here, and never exceeds the whole.
        assert!(got > 0.5 * s.mean_percent && got <= s.mean_percent, "{s:?}");
        // Offsets of the wrong length are ignored.
        assert_eq!(spread(&n, &std, &[1.0]).unwrap().offset_percent, None);
    }
}
