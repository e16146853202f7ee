//! The play (backlash) operator of Prandtl–Ishlinskii hysteresis models, as a feature
//! transform of load histories: rate-independent memory at the cost of two comparisons per
//! operator and step.
//!
//! One operator of threshold `r ≥ 0` maps an input sequence `u_k` to
//!
//! ```text
//! y_k = max(u_k − r, min(u_k + r, y_{k−1}))
//! ```
//!
//! so the output follows the input with a dead band of half-width `r`: it moves only when
//! the input pushes it, and it stays where it was after a reversal until the input has come
//! back by `2r`. `r = 0` is the identity. The state is the one number `y_{k−1}`. The output
//! depends on the values the input passed through, not on how fast (rate independence), and a
//! return to a past extremum erases every smaller reversal since (wiping out): the memory a
//! Masing-type soil has of its load reversals. A weighted sum of play operators is a
//! Prandtl–Ishlinskii model; here their outputs are inputs of a model (the static polynomial
//! map in [`crate::baseline::StaticPoly`], or the LSTM's forcing).
//!
//! A [`PlayBank`] holds a few thresholds per channel. Every operator starts at rest: its state
//! is the channel's rest input (the loads of the structure at rest), which is a valid state
//! (`|u − y| ≤ r`) for every threshold.

use serde::{Deserialize, Serialize};

use crate::error::Error;
use crate::tensor::Tensor;

/// One step of a play operator of threshold `r`: the new state (= output) from the previous
/// state `y_prev` and the input `u`.
///
/// ```
/// use rom_train::model::play::play;
/// assert_eq!(play(0.0, 0.5, 1.0), 0.0); // inside the dead band: no motion
/// assert_eq!(play(0.0, 1.5, 1.0), 0.5); // pushed from below: y = u − r
/// assert_eq!(play(0.0, -3.0, 1.0), -2.0); // pushed from above: y = u + r
/// ```
#[inline]
pub fn play(y_prev: f64, u: f64, r: f64) -> f64 {
    (u - r).max((u + r).min(y_prev))
}

/// Play operators on every channel of a `channels × steps` signal: `thresholds[c]` on
/// channel `c`, all starting at the rest input `rest[c]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlayBank {
    /// Thresholds per channel, in the channel's units, each ≥ 0 and finite.
    pub thresholds: Vec<Vec<f64>>,
    /// Input of each channel at rest, the operators' initial state.
    pub rest: Vec<f64>,
}

impl PlayBank {
    /// A bank with the given thresholds and rest inputs; fails on a negative or non-finite
    /// threshold or rest value, or a length mismatch.
    pub fn new(thresholds: Vec<Vec<f64>>, rest: Vec<f64>) -> Result<Self, Error> {
        if thresholds.len() != rest.len() {
            return Err(Error::Config(format!(
                "play operators: thresholds for {} channels, rest inputs for {}",
                thresholds.len(),
                rest.len()
            )));
        }
        for (c, rs) in thresholds.iter().enumerate() {
            if let Some(r) = rs.iter().find(|r| !(r.is_finite() && **r >= 0.0)) {
                return Err(Error::Config(format!(
                    "play operators: threshold {r} on channel {c} is not a finite value ≥ 0"
                )));
            }
            if !rest[c].is_finite() {
                return Err(Error::Config(format!(
                    "play operators: rest input {} on channel {c} is not finite",
                    rest[c]
                )));
            }
        }
        Ok(Self { thresholds, rest })
    }

    /// Thresholds `fractions[i] · (max − min) / 2` of each channel's range over `data` (every
    /// tensor `channels × steps`): operators whose dead bands span a fixed share of the
    /// training loads' swing, so the same fractions suit every channel whatever its units.
    ///
    /// Fails on empty data, differing channel counts, or a fraction that is negative or not
    /// finite.
    pub fn from_range(data: &[&Tensor], rest: &[f64], fractions: &[f64]) -> Result<Self, Error> {
        let first = data
            .first()
            .ok_or_else(|| Error::Data("play operators: no data to take the range of".into()))?;
        let channels = first.rows();
        if let Some(t) = data.iter().find(|t| t.rows() != channels) {
            return Err(Error::Data(format!(
                "play operators: data with {} and {} channels",
                channels,
                t.rows()
            )));
        }
        if let Some(f) = fractions.iter().find(|f| !(f.is_finite() && **f >= 0.0)) {
            return Err(Error::Config(format!(
                "play operators: fraction {f} is not a finite value ≥ 0"
            )));
        }
        let mut lo = vec![f64::INFINITY; channels];
        let mut hi = vec![f64::NEG_INFINITY; channels];
        for t in data {
            for k in 0..t.cols() {
                for (c, v) in t.col(k).iter().enumerate() {
                    lo[c] = lo[c].min(*v);
                    hi[c] = hi[c].max(*v);
                }
            }
        }
        let thresholds = (0..channels)
            .map(|c| {
                let half = if hi[c] >= lo[c] {
                    0.5 * (hi[c] - lo[c])
                } else {
                    0.0
                };
                fractions.iter().map(|f| f * half).collect()
            })
            .collect();
        Self::new(thresholds, rest.to_vec())
    }

    /// Number of input channels.
    pub fn channels(&self) -> usize {
        self.rest.len()
    }

    /// Total number of operators (= outputs, = state values).
    pub fn operators(&self) -> usize {
        self.thresholds.iter().map(Vec::len).sum()
    }

    /// The state at rest: every operator at its channel's rest input (channel-major order,
    /// the order of the outputs).
    pub fn rest_state(&self) -> Vec<f64> {
        self.thresholds
            .iter()
            .zip(&self.rest)
            .flat_map(|(rs, u0)| rs.iter().map(move |_| *u0))
            .collect()
    }

    /// Advances every operator by one input sample `u` (length [`channels`](Self::channels));
    /// `state` (length [`operators`](Self::operators)) becomes the outputs, channel by channel
    /// in threshold order.
    ///
    /// # Panics
    /// If the lengths differ from the bank's.
    pub fn step(&self, state: &mut [f64], u: &[f64]) {
        assert!(
            u.len() == self.channels() && state.len() == self.operators(),
            "play bank sizes"
        );
        let mut i = 0;
        for (rs, uc) in self.thresholds.iter().zip(u) {
            for r in rs {
                state[i] = play(state[i], *uc, *r);
                i += 1;
            }
        }
    }

    /// Outputs (`operators × steps`) for the input `x` (`channels × steps`), from rest.
    ///
    /// # Panics
    /// If `x` has another number of channels than the bank.
    pub fn transform(&self, x: &Tensor) -> Tensor {
        assert_eq!(x.rows(), self.channels(), "play bank channels");
        let mut state = self.rest_state();
        let mut out = Tensor::zeros(self.operators(), x.cols());
        for k in 0..x.cols() {
            self.step(&mut state, x.col(k));
            out.col_mut(k).copy_from_slice(&state);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The play output of a triangle wave 0 → A → −A → A → … (unit slope) in closed form, as a
    /// function of the path length `s` travelled by the input, for `r < A`, from y = 0.
    ///
    /// First rise: y = max(u − r, 0). On a fall from +A (u = A − d after distance d): the output
    /// holds A − r until d = 2r, then y = u + r. On a rise from −A: the mirror image.
    fn triangle_closed_form(s: f64, a: f64, r: f64) -> (f64, f64) {
        if s <= a {
            return (s, (s - r).max(0.0));
        }
        let t = s - a; // distance since the first peak
        let leg = (t / (2.0 * a)).floor();
        let d = t - leg * 2.0 * a; // distance into the current leg
        if leg as i64 % 2 == 0 {
            // falling from +A
            let u = a - d;
            (u, if d <= 2.0 * r { a - r } else { u + r })
        } else {
            let u = -a + d;
            (u, if d <= 2.0 * r { -a + r } else { u - r })
        }
    }

    #[test]
    fn triangle_wave_matches_closed_form() {
        let (a, h) = (2.0, 0.01);
        for r in [0.0, 0.3, 1.0, 1.9] {
            let bank = PlayBank::new(vec![vec![r]], vec![0.0]).unwrap();
            let steps = 4000; // path length 40: the first rise and 9.5 legs of length 2A
            let s: Vec<f64> = (0..steps).map(|k| k as f64 * h).collect();
            let u = Tensor::from_fn(1, steps, |_, k| triangle_closed_form(s[k], a, r).0);
            let y = bank.transform(&u);
            for (k, sk) in s.iter().enumerate() {
                let want = triangle_closed_form(*sk, a, r).1;
                // Exact up to the rounding of u itself (a few ulp of A).
                assert!(
                    (y.get(0, k) - want).abs() < 1e-12,
                    "r {r} step {k}: {} vs {want}",
                    y.get(0, k)
                );
            }
            // The loop's width: at the first zero crossing on the way down the output is r.
            if r > 0.0 && r < a / 2.0 {
                let down = triangle_closed_form(2.0 * a, a, r);
                assert!(down.0.abs() < 1e-12 && (down.1 - r).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn rate_independent_under_time_reparametrisation() {
        // The same input path sampled on two monotone time grids through the same vertices:
        // at every shared sample the outputs agree bit for bit, and holding a value (repeated
        // samples) changes nothing.
        let vertices = [0.0, 1.5, -0.7, 0.9, -2.0, 0.4, 0.1, 1.2];
        let path = |n_per_leg: &dyn Fn(usize) -> usize| {
            let mut u = vec![vertices[0]];
            for (i, w) in vertices.windows(2).enumerate() {
                let n = n_per_leg(i);
                for j in 1..=n {
                    // a non-uniform, monotone reparametrisation of the leg
                    let t = j as f64 / n as f64;
                    let s = t * t * (3.0 - 2.0 * t);
                    u.push(if j == n {
                        w[1]
                    } else {
                        w[0] + (w[1] - w[0]) * s
                    });
                }
            }
            u
        };
        let coarse = path(&|_| 10);
        let fine = path(&|i| 10 * (i + 2));
        let bank = PlayBank::new(vec![vec![0.0, 0.2, 0.5, 1.1]], vec![0.0]).unwrap();
        let run = |u: &[f64]| bank.transform(&Tensor::from_fn(1, u.len(), |_, k| u[k]));
        let (yc, yf) = (run(&coarse), run(&fine));
        // vertex v is at index 10·v on the coarse grid and Σ_{i<v} 10(i + 2) on the fine one
        let mut kf = 0;
        for v in 0..vertices.len() {
            if v > 0 {
                kf += 10 * (v - 1 + 2);
            }
            assert_eq!(yc.col(10 * v), yf.col(kf), "vertex {v}");
        }
        let held: Vec<f64> = coarse.iter().flat_map(|u| [*u, *u, *u]).collect();
        let yh = run(&held);
        for k in 0..coarse.len() {
            assert_eq!(yh.col(3 * k + 2), yc.col(k));
        }
    }

    #[test]
    fn return_to_an_extremum_wipes_out_smaller_reversals() {
        // Two histories from rest reach the same maximum A, then wander differently inside
        // (−A, A), then return to A and share their tail: from that return on the outputs
        // of every operator agree exactly, because y ≤ max past input − r forces y = A − r.
        let a = 3.0;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let bank = PlayBank::new(vec![vec![0.0, 0.4, 1.3, 2.5, 4.0]], vec![0.0]).unwrap();
        let tail: Vec<f64> = (0..300).map(|k| a * (0.05 * k as f64).cos()).collect();
        let mut outs = Vec::new();
        for wander in [150, 400] {
            let mut u: Vec<f64> = (0..=30).map(|k| a * k as f64 / 30.0).collect();
            u.extend((0..wander).map(|_| rng.random_range(-0.99 * a..0.99 * a)));
            let back = u.len();
            u.extend(&tail);
            let y = bank.transform(&Tensor::from_fn(1, u.len(), |_, k| u[k]));
            outs.push((back, y));
        }
        let (b0, y0) = &outs[0];
        let (b1, y1) = &outs[1];
        for k in 0..tail.len() {
            assert_eq!(y0.col(b0 + k), y1.col(b1 + k), "tail step {k}");
        }
        // ... while before the return they differed (the memory was really there).
        assert_ne!(y0.col(b0 - 1), y1.col(b1 - 1));
    }

    #[test]
    fn bank_thresholds_from_range_and_bad_input() {
        let x = Tensor::from_fn(2, 5, |c, k| (k as f64 - 1.0) * (c as f64 + 1.0));
        // channel 0 spans [−1, 3], channel 1 spans [−2, 6]
        let bank = PlayBank::from_range(&[&x], &[0.0, 0.0], &[0.25, 0.5]).unwrap();
        assert_eq!(bank.thresholds, vec![vec![0.5, 1.0], vec![1.0, 2.0]]);
        assert_eq!(bank.operators(), 4);
        assert_eq!(bank.transform(&x).rows(), 4);
        let err = PlayBank::from_range(&[&x], &[0.0, 0.0], &[-0.1])
            .unwrap_err()
            .to_string();
        assert!(err.contains("fraction -0.1"), "{err}");
        let err = PlayBank::new(vec![vec![f64::NAN]], vec![0.0])
            .unwrap_err()
            .to_string();
        assert!(err.contains("channel 0"), "{err}");
        assert!(PlayBank::new(vec![vec![1.0]], vec![0.0, 1.0]).is_err());
    }
}
