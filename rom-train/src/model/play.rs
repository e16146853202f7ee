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
//! A [`PlayBank`] holds a few thresholds per play input. A play input is either a channel of
//! the signal itself or, in a *mixed* bank, a fixed linear combination `w · u` of its channels
//! ([`PlayBank::mix`]). Mixing matters for soil springs: in one bending plane the spring at a
//! node moves with a combination of the mudline shear and moment that depends on its depth,
//! and it reverses when that combination reverses, not when the shear or the moment does.
//! [`plane_directions`] gives the combinations of the four mudline loads that span each
//! bending plane. Every operator starts at rest: its state is its input at the signal's rest
//! value (the loads of the structure at rest), which is a valid state (`|u − y| ≤ r`) for
//! every threshold.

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

/// Play operators on the play inputs of a `channels × steps` signal: `thresholds[i]` on play
/// input `i`, all starting at that input's value at rest. Without [`mix`](Self::mix) play
/// input `i` is channel `i`; with it, `mix[i] · u`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlayBank {
    /// Thresholds per play input, in the input's units, each ≥ 0 and finite.
    pub thresholds: Vec<Vec<f64>>,
    /// Value of each *channel* at rest; the operators start at their input's value there.
    pub rest: Vec<f64>,
    /// Weights of each play input over the channels (`thresholds.len()` rows of
    /// `rest.len()`), or `None`: one play input per channel, the channel itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mix: Option<Vec<Vec<f64>>>,
}

/// Mudline-load combinations that span the two bending planes, for loads ordered
/// `(fx, fy, mx, my)`: `k` directions per plane at angles `θ_j = j · 180° / k`, first the x–z
/// plane's `cos θ_j · fx + sin θ_j · my` for every `j`, then the y–z plane's
/// `cos θ_j · fy − sin θ_j · mx` (the pairs a thrust couples: its moment about y goes with
/// its x shear, its moment about x against its y shear). With uncoupled soil springs each
/// plane's springs move only with that plane's shear and moment, each spring with its own
/// combination of the two; `k = 2` is the loads themselves (with `mx` negated).
///
/// ```
/// let m = rom_train::model::play::plane_directions(2);
/// assert_eq!(m.len(), 4);
/// assert!((m[1][3] - 1.0).abs() < 1e-15 && m[1][0].abs() < 1e-15); // my
/// assert!((m[3][2] + 1.0).abs() < 1e-15); // −mx
/// ```
pub fn plane_directions(k: usize) -> Vec<Vec<f64>> {
    let angle = |j: usize| std::f64::consts::PI * j as f64 / k as f64;
    let x = (0..k).map(|j| {
        let t = angle(j);
        vec![t.cos(), 0.0, 0.0, t.sin()]
    });
    let y = (0..k).map(|j| {
        let t = angle(j);
        vec![0.0, t.cos(), -t.sin(), 0.0]
    });
    x.chain(y).collect()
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
        Self::checked(thresholds, rest, None)
    }

    /// A mixed bank: play input `i` is `mix[i] · u`, with thresholds `thresholds[i]`; `rest`
    /// holds the channels' values at rest. Fails as [`new`](Self::new) does, and on a mix row
    /// count other than the thresholds' or a row length other than the channels', or a
    /// weight that is not finite.
    pub fn mixed(
        mix: Vec<Vec<f64>>,
        thresholds: Vec<Vec<f64>>,
        rest: Vec<f64>,
    ) -> Result<Self, Error> {
        if mix.len() != thresholds.len() {
            return Err(Error::Config(format!(
                "play operators: {} mixed inputs, thresholds for {}",
                mix.len(),
                thresholds.len()
            )));
        }
        for (i, w) in mix.iter().enumerate() {
            if w.len() != rest.len() {
                return Err(Error::Config(format!(
                    "play operators: mixed input {i} has {} weights, the signal has {} channels",
                    w.len(),
                    rest.len()
                )));
            }
            if let Some(v) = w.iter().find(|v| !v.is_finite()) {
                return Err(Error::Config(format!(
                    "play operators: weight {v} of mixed input {i} is not finite"
                )));
            }
        }
        Self::checked(thresholds, rest, Some(mix))
    }

    fn checked(
        thresholds: Vec<Vec<f64>>,
        rest: Vec<f64>,
        mix: Option<Vec<Vec<f64>>>,
    ) -> Result<Self, Error> {
        for (c, rs) in thresholds.iter().enumerate() {
            if let Some(r) = rs.iter().find(|r| !(r.is_finite() && **r >= 0.0)) {
                return Err(Error::Config(format!(
                    "play operators: threshold {r} on channel {c} is not a finite value ≥ 0"
                )));
            }
        }
        if let Some((c, u0)) = rest.iter().enumerate().find(|(_, u0)| !u0.is_finite()) {
            return Err(Error::Config(format!(
                "play operators: rest input {u0} on channel {c} is not finite"
            )));
        }
        Ok(Self {
            thresholds,
            rest,
            mix,
        })
    }

    /// Thresholds `fractions[i] · (max − min) / 2` of each channel's range over `data` (every
    /// tensor `channels × steps`): operators whose dead bands span a fixed share of the
    /// training loads' swing, so the same fractions suit every channel whatever its units.
    ///
    /// Fails on empty data, differing channel counts, or a fraction that is negative or not
    /// finite.
    pub fn from_range(data: &[&Tensor], rest: &[f64], fractions: &[f64]) -> Result<Self, Error> {
        Self::from_range_of(data, rest, fractions, None)
    }

    /// As [`from_range`](Self::from_range) for the mixed inputs `mix[i] · u` (or, with `None`,
    /// the channels): thresholds `fractions[j] · (max − min) / 2` of each input's range over
    /// `data`. Fails also as [`mixed`](Self::mixed) does.
    pub fn from_range_of(
        data: &[&Tensor],
        rest: &[f64],
        fractions: &[f64],
        mix: Option<Vec<Vec<f64>>>,
    ) -> Result<Self, Error> {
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
        if let Some(w) = mix
            .as_ref()
            .and_then(|m| m.iter().find(|w| w.len() != channels))
        {
            return Err(Error::Config(format!(
                "play operators: a mixed input has {} weights, the data has {channels} channels",
                w.len()
            )));
        }
        let inputs = mix.as_ref().map_or(channels, Vec::len);
        let mut lo = vec![f64::INFINITY; inputs];
        let mut hi = vec![f64::NEG_INFINITY; inputs];
        for t in data {
            for k in 0..t.cols() {
                let u = t.col(k);
                for i in 0..inputs {
                    let v = input(mix.as_deref(), i, u);
                    lo[i] = lo[i].min(v);
                    hi[i] = hi[i].max(v);
                }
            }
        }
        let thresholds = (0..inputs)
            .map(|i| {
                let half = if hi[i] >= lo[i] {
                    0.5 * (hi[i] - lo[i])
                } else {
                    0.0
                };
                fractions.iter().map(|f| f * half).collect()
            })
            .collect();
        match mix {
            None => Self::new(thresholds, rest.to_vec()),
            Some(m) => Self::mixed(m, thresholds, rest.to_vec()),
        }
    }

    /// The bank a configuration asks for: with `directions = 0` one play input per channel
    /// ([`from_range`](Self::from_range)); with `directions = k ≥ 1` the `2k` combinations of
    /// [`plane_directions`]`(k)`, which needs the four mudline loads `(fx, fy, mx, my)`.
    pub fn from_config(
        data: &[&Tensor],
        rest: &[f64],
        fractions: &[f64],
        directions: usize,
    ) -> Result<Self, Error> {
        if directions == 0 {
            return Self::from_range(data, rest, fractions);
        }
        if rest.len() != 4 {
            return Err(Error::Config(format!(
                "play operators: directions = {directions} combines the four mudline loads \
                 (fx, fy, mx, my), the data has {} channels",
                rest.len()
            )));
        }
        Self::from_range_of(data, rest, fractions, Some(plane_directions(directions)))
    }

    /// Number of channels of the signal.
    pub fn channels(&self) -> usize {
        self.rest.len()
    }

    /// Number of play inputs (the channels themselves, or the mixed combinations).
    pub fn inputs(&self) -> usize {
        self.thresholds.len()
    }

    /// True if the play inputs are combinations of the channels ([`mix`](Self::mix)).
    pub fn is_mixed(&self) -> bool {
        self.mix.is_some()
    }

    /// Operators per play input if every input has the same number, else `None`.
    pub fn per_input(&self) -> Option<usize> {
        let p = self.thresholds.first().map_or(0, Vec::len);
        self.thresholds.iter().all(|t| t.len() == p).then_some(p)
    }

    /// Value of play input `i` for the channel values `u`.
    pub fn input(&self, i: usize, u: &[f64]) -> f64 {
        input(self.mix.as_deref(), i, u)
    }

    /// Total number of operators (= outputs, = state values).
    pub fn operators(&self) -> usize {
        self.thresholds.iter().map(Vec::len).sum()
    }

    /// The state at rest: every operator at its input's value at rest (input-major order,
    /// the order of the outputs).
    pub fn rest_state(&self) -> Vec<f64> {
        self.thresholds
            .iter()
            .enumerate()
            .flat_map(|(i, rs)| {
                let u0 = self.input(i, &self.rest);
                rs.iter().map(move |_| u0)
            })
            .collect()
    }

    /// Advances every operator by one input sample `u` (length [`channels`](Self::channels));
    /// `state` (length [`operators`](Self::operators)) becomes the outputs, play input by play
    /// input in threshold order.
    ///
    /// # Panics
    /// If the lengths differ from the bank's.
    pub fn step(&self, state: &mut [f64], u: &[f64]) {
        assert!(
            u.len() == self.channels() && state.len() == self.operators(),
            "play bank sizes"
        );
        let mut o = 0;
        for (i, rs) in self.thresholds.iter().enumerate() {
            let ui = self.input(i, u);
            for r in rs {
                state[o] = play(state[o], ui, *r);
                o += 1;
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

/// Play input `i` of the channel values `u`: `mix[i] · u`, or channel `i` without a mix.
fn input(mix: Option<&[Vec<f64>]>, i: usize, u: &[f64]) -> f64 {
    match mix {
        None => u[i],
        Some(m) => m[i].iter().zip(u).map(|(w, v)| w * v).sum(),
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

    #[test]
    fn a_mixed_bank_runs_the_operators_of_its_combinations() {
        // A mixed bank on x equals a plain bank on the pre-mixed signal m · x, operator for
        // operator, rest state included; thresholds from the range of each combination.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let x = Tensor::from_fn(4, 400, |c, k| {
            (0.03 * k as f64 * (c as f64 + 1.0)).sin() + 0.3 * rng.random_range(-1.0..1.0)
        });
        let rest = vec![0.1, -0.2, 0.05, 0.3];
        let mix = plane_directions(3);
        let fractions = [0.0, 0.1, 0.6];
        let bank = PlayBank::from_range_of(&[&x], &rest, &fractions, Some(mix.clone())).unwrap();
        assert!(bank.is_mixed());
        assert_eq!(
            (bank.channels(), bank.inputs(), bank.per_input()),
            (4, 6, Some(3))
        );
        let dot = |w: &[f64], u: &[f64]| w.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        let mixed_x = Tensor::from_fn(6, x.cols(), |i, k| dot(&mix[i], x.col(k)));
        let rest_mixed: Vec<f64> = mix.iter().map(|w| dot(w, &rest)).collect();
        let plain = PlayBank::from_range(&[&mixed_x], &rest_mixed, &fractions).unwrap();
        assert_eq!(bank.thresholds, plain.thresholds);
        assert_eq!(bank.rest_state(), plain.rest_state());
        assert_eq!(bank.transform(&x), plain.transform(&mixed_x));
        // Bad mixes are refused by name.
        let err = PlayBank::mixed(vec![vec![1.0; 3]], vec![vec![0.1]], rest.clone())
            .unwrap_err()
            .to_string();
        assert!(err.contains("mixed input 0 has 3 weights"), "{err}");
        let err = PlayBank::mixed(vec![vec![f64::NAN; 4]], vec![vec![0.1]], rest.clone())
            .unwrap_err()
            .to_string();
        assert!(err.contains("not finite"), "{err}");
        assert!(PlayBank::mixed(vec![vec![0.0; 4]; 2], vec![vec![0.1]], rest).is_err());
    }

    #[test]
    fn two_plane_directions_are_the_loads_themselves() {
        // k = 2: fx, my, fy, −mx; so a mixed bank of them is the plain bank on those channels.
        let m = plane_directions(2);
        let want = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 0.0],
        ];
        for (row, w) in m.iter().zip(want) {
            for (a, b) in row.iter().zip(w) {
                assert!((a - b).abs() < 1e-15, "{m:?}");
            }
        }
        // Every direction has unit length, and the k directions of a plane are θ = j·180°/k.
        let m = plane_directions(6);
        assert_eq!(m.len(), 12);
        for (j, w) in m.iter().enumerate() {
            assert!((w.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-15);
            let t = std::f64::consts::PI * (j % 6) as f64 / 6.0;
            let (a, b) = if j < 6 { (w[0], w[3]) } else { (w[1], -w[2]) };
            assert!((a - t.cos()).abs() < 1e-15 && (b - t.sin()).abs() < 1e-15);
        }
    }
}
