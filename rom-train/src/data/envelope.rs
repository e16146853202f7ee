//! The training envelope of the forcing: where in load space the model has seen data, so that
//! a prediction for loads outside it can be flagged as an extrapolation.
//!
//! The envelope is fitted on the *scaled* loads of the training cases (the model's own units,
//! docs/rom-math.md) and has two parts, both of which a sample must satisfy to be inside:
//!
//! - an ellipsoid: the Mahalanobis distance `d = √((s − μ)ᵀ Σ⁻¹ (s − μ))` of the sample from the
//!   training mean `μ`, with the training covariance `Σ`, at most `limit`, the largest distance
//!   of any training sample (so every training sample is inside, and a sample is outside only
//!   if it lies farther from the training cloud, in the cloud's own metric, than all of it);
//! - a box: every channel within the training minimum and maximum of that channel.
//!
//! The ellipsoid catches loads that leave the slice of load space the training loads span
//! (channels combined in proportions never seen); the box catches a channel beyond its range.
//! On the turbine the check costs one `F × F` product per step (16 multiply-adds for four
//! channels).

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::tensor::Tensor;

/// Ridge added to the covariance's diagonal, relative to its mean diagonal, so that training
/// loads confined to a lower-dimensional slice still give an invertible matrix (the slice's
/// thin directions then get a very small variance and large distances, as they should).
const RIDGE: f64 = 1e-9;

/// Where the training forcing lies, in scaled load units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// Training mean `μ` per channel.
    pub mean: Vec<f64>,
    /// Inverse covariance `Σ⁻¹`, `channels × channels`, row-major (symmetric).
    pub inv_cov: Vec<f64>,
    /// Largest Mahalanobis distance inside (the training maximum).
    pub limit: f64,
    /// Training minimum per channel.
    pub min: Vec<f64>,
    /// Training maximum per channel.
    pub max: Vec<f64>,
}

impl Envelope {
    /// The envelope of `data` (every tensor `channels × steps`, scaled loads).
    ///
    /// # Errors
    /// [`Error::Data`] on no samples, differing channel counts, non-finite values, or a
    /// covariance that cannot be inverted even with the ridge (a channel that never varies and
    /// a zero diagonal).
    pub fn fit(data: &[&Tensor]) -> Result<Self, Error> {
        let first = data
            .first()
            .ok_or_else(|| Error::Data("envelope: no training loads".into()))?;
        let nf = first.rows();
        let mut n = 0usize;
        let mut mean = vec![0.0; nf];
        let mut min = vec![f64::INFINITY; nf];
        let mut max = vec![f64::NEG_INFINITY; nf];
        for t in data {
            if t.rows() != nf {
                return Err(Error::Data(format!(
                    "envelope: loads with {nf} and {} channels",
                    t.rows()
                )));
            }
            for k in 0..t.cols() {
                for (c, v) in t.col(k).iter().enumerate() {
                    if !v.is_finite() {
                        return Err(Error::Data(format!(
                            "envelope: load channel {c} is {v} at step {k}"
                        )));
                    }
                    mean[c] += v;
                    min[c] = min[c].min(*v);
                    max[c] = max[c].max(*v);
                }
                n += 1;
            }
        }
        if n < 2 {
            return Err(Error::Data(format!(
                "envelope: {n} training samples, at least 2 needed"
            )));
        }
        for m in &mut mean {
            *m /= n as f64;
        }
        let mut cov = vec![0.0; nf * nf];
        for t in data {
            for k in 0..t.cols() {
                let col = t.col(k);
                for i in 0..nf {
                    let di = col[i] - mean[i];
                    for j in 0..nf {
                        cov[i * nf + j] += di * (col[j] - mean[j]);
                    }
                }
            }
        }
        for v in &mut cov {
            *v /= (n - 1) as f64;
        }
        let diag = (0..nf).map(|i| cov[i * nf + i]).sum::<f64>() / nf as f64;
        for i in 0..nf {
            cov[i * nf + i] += RIDGE * diag;
        }
        let inv_cov = invert_spd(&cov, nf).ok_or_else(|| {
            Error::Data("envelope: the training loads' covariance is singular".into())
        })?;
        let mut env = Self {
            mean,
            inv_cov,
            limit: 0.0,
            min,
            max,
        };
        let mut limit: f64 = 0.0;
        for t in data {
            for k in 0..t.cols() {
                limit = limit.max(env.distance(t.col(k)));
            }
        }
        env.limit = limit;
        Ok(env)
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.mean.len()
    }

    /// Mahalanobis distance of the scaled sample `s` from the training mean.
    ///
    /// # Panics
    /// If `s` has another length than [`channels`](Self::channels).
    pub fn distance(&self, s: &[f64]) -> f64 {
        let nf = self.channels();
        assert_eq!(s.len(), nf, "envelope channels");
        let mut q = 0.0;
        for i in 0..nf {
            let di = s[i] - self.mean[i];
            let row: f64 = (0..nf)
                .map(|j| self.inv_cov[i * nf + j] * (s[j] - self.mean[j]))
                .sum();
            q += di * row;
        }
        q.max(0.0).sqrt()
    }

    /// Whether the scaled sample `s` lies inside both the ellipsoid and the box.
    pub fn contains(&self, s: &[f64]) -> bool {
        self.distance(s) <= self.limit
            && s.iter()
                .zip(self.min.iter().zip(&self.max))
                .all(|(v, (lo, hi))| lo <= v && v <= hi)
    }

    /// Fraction of the columns of `scaled` (`channels × steps`) outside the envelope, in
    /// [0, 1]; 0 for no columns.
    pub fn outside_fraction(&self, scaled: &Tensor) -> f64 {
        if scaled.cols() == 0 {
            return 0.0;
        }
        let outside = (0..scaled.cols())
            .filter(|&k| !self.contains(scaled.col(k)))
            .count();
        outside as f64 / scaled.cols() as f64
    }
}

/// Inverse of a symmetric positive definite `n × n` matrix (row-major) by Cholesky, or `None`
/// if a pivot is not positive.
fn invert_spd(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum();
            if i == j {
                let d = a[i * n + i] - s;
                if d.is_nan() || d <= 0.0 {
                    return None;
                }
                l[i * n + i] = d.sqrt();
            } else {
                l[i * n + j] = (a[i * n + j] - s) / l[j * n + j];
            }
        }
    }
    // Solve L Lᵀ X = I column by column.
    let mut inv = vec![0.0; n * n];
    for c in 0..n {
        let mut y = vec![0.0; n];
        for i in 0..n {
            let rhs = if i == c { 1.0 } else { 0.0 };
            let s: f64 = (0..i).map(|k| l[i * n + k] * y[k]).sum();
            y[i] = (rhs - s) / l[i * n + i];
        }
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|k| l[k * n + i] * inv[k * n + c]).sum();
            inv[i * n + c] = (y[i] - s) / l[i * n + i];
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(seed: u64, steps: usize) -> Tensor {
        // Correlated channels: c1 = c0 + small noise, c2, c3 independent.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut t = Tensor::zeros(4, steps);
        for k in 0..steps {
            let a: f64 = rng.random_range(-1.0..1.0);
            let col = t.col_mut(k);
            col[0] = a;
            col[1] = a + 0.05 * rng.random_range(-1.0..1.0);
            col[2] = rng.random_range(-2.0..2.0);
            col[3] = 0.5 + rng.random_range(-0.1..0.1);
        }
        t
    }

    #[test]
    fn the_inverse_times_the_matrix_is_the_identity() {
        let t = cloud(1, 500);
        let env = Envelope::fit(&[&t]).unwrap();
        // Rebuild the covariance independently and multiply.
        let n = 4;
        let m: Vec<f64> = (0..n)
            .map(|c| (0..t.cols()).map(|k| t.col(k)[c]).sum::<f64>() / t.cols() as f64)
            .collect();
        for (c, mc) in m.iter().enumerate() {
            assert!((env.mean[c] - mc).abs() < 1e-12);
        }
        let mut cov = vec![0.0; n * n];
        for k in 0..t.cols() {
            for i in 0..n {
                for j in 0..n {
                    cov[i * n + j] +=
                        (t.col(k)[i] - m[i]) * (t.col(k)[j] - m[j]) / (t.cols() - 1) as f64;
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                let p: f64 = (0..n)
                    .map(|k| cov[i * n + k] * env.inv_cov[k * n + j])
                    .sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((p - want).abs() < 1e-6, "({i},{j}) {p}");
            }
        }
    }

    #[test]
    fn training_samples_are_inside_and_samples_off_the_slice_are_outside() {
        let t = cloud(2, 2000);
        let env = Envelope::fit(&[&t]).unwrap();
        assert_eq!(env.outside_fraction(&t), 0.0);
        // Within every channel's range, but c1 far from c0: off the training slice.
        assert!(!env.contains(&[0.5, -0.5, 0.0, 0.5]));
        assert!(env.distance(&[0.5, -0.5, 0.0, 0.5]) > 3.0 * env.limit);
        // On the slice, near the mean: inside.
        assert!(env.contains(&[0.1, 0.1, 0.0, 0.5]));
        // On the slice but beyond channel 2's range: outside by the box alone.
        let beyond = [0.0, 0.0, env.max[2] + 1e-3, 0.5];
        assert!(
            env.distance(&beyond) <= env.limit,
            "the ellipsoid alone admits it"
        );
        assert!(!env.contains(&beyond));
        // Distance 0 at the mean.
        assert!(env.distance(&env.mean.clone()) < 1e-12);
    }

    #[test]
    fn bad_training_loads_are_refused() {
        assert!(Envelope::fit(&[]).is_err());
        let mut t = cloud(3, 10);
        t.col_mut(4)[2] = f64::NAN;
        let e = Envelope::fit(&[&t]).unwrap_err().to_string();
        assert!(e.contains("channel 2") && e.contains("step 4"), "{e}");
        let one = Tensor::zeros(4, 1);
        assert!(Envelope::fit(&[&one]).is_err());
        let a = Tensor::zeros(4, 5);
        let b = Tensor::zeros(3, 5);
        assert!(Envelope::fit(&[&a, &b]).is_err());
    }
}
