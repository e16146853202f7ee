//! The latent skip: a static polynomial map of the LSTM's forcing input added to the head's
//! output (docs/rom-math.md, "Latent skip"). With it the LSTM learns only what the current
//! loads (and, with play operators, their reversal history) do not already say about the
//! latent, the dynamic remainder; the map itself is fitted by least squares on the training
//! latents before the LSTM trains and is not changed by it.
//!
//! A term is a product of at most [`MAX_DEGREE`] entries of the forcing input
//! `[s_k ; y]` (scaled loads, then the play outputs), given by its exponents over those
//! entries, in the order of [`crate::baseline::poly::monomials`]. The constant term (all
//! exponents zero) is allowed.

use serde::{Deserialize, Serialize};

use crate::baseline::poly::eval_monomials;
use crate::tensor::Tensor;

/// Largest total degree of a term: rom-infer evaluates each term as at most three factors.
pub const MAX_DEGREE: usize = 3;

/// The latent skip (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatentSkip {
    /// Exponents of each term over the forcing input's entries (`terms × inputs`), total
    /// degree ≤ [`MAX_DEGREE`].
    pub exponents: Vec<Vec<u8>>,
    /// Weights `latent × terms` (`[out][in]`), mapping terms to the normalised latent `ẑ`.
    pub w: Tensor,
}

impl LatentSkip {
    /// A skip of the given terms with zero weights for `latent` latent variables.
    ///
    /// # Panics
    /// If the terms are empty, have differing lengths or a degree above [`MAX_DEGREE`].
    pub fn zeros(exponents: Vec<Vec<u8>>, latent: usize) -> Self {
        assert!(!exponents.is_empty(), "a skip needs at least one term");
        let n = exponents[0].len();
        for e in &exponents {
            assert_eq!(e.len(), n, "every term has one exponent per input");
            assert!(
                degree(e) <= MAX_DEGREE,
                "term {e:?} above degree {MAX_DEGREE}"
            );
        }
        let terms = exponents.len();
        Self {
            exponents,
            w: Tensor::zeros(latent, terms),
        }
    }

    /// Number of terms.
    pub fn terms(&self) -> usize {
        self.exponents.len()
    }

    /// Latent variables it adds to.
    pub fn latent(&self) -> usize {
        self.w.rows()
    }

    /// Entries of the forcing input the terms are polynomials of.
    pub fn inputs(&self) -> usize {
        self.exponents.first().map_or(0, Vec::len)
    }

    /// The terms of one forcing input column `v` (`inputs()` long) into `out` (`terms()`).
    ///
    /// # Panics
    /// If the lengths differ from `inputs()` and `terms()`.
    pub fn features(&self, v: &[f64], out: &mut [f64]) {
        assert_eq!(v.len(), self.inputs(), "forcing input length");
        assert_eq!(out.len(), self.terms(), "terms");
        let mut pows = vec![vec![0.0; MAX_DEGREE + 1]; v.len()];
        eval_monomials(out, &self.exponents, v, &mut pows);
    }

    /// The terms of every column of `forcing` (`inputs() × cols`, column-major):
    /// `terms() × cols`, column-major.
    pub fn features_all(&self, forcing: &[f64]) -> Vec<f64> {
        let (n, t) = (self.inputs(), self.terms());
        assert_eq!(forcing.len() % n.max(1), 0, "forcing is inputs × cols");
        let cols = forcing.len().checked_div(n).unwrap_or(0);
        let mut out = vec![0.0; t * cols];
        let mut pows = vec![vec![0.0; MAX_DEGREE + 1]; n];
        for (v, o) in forcing.chunks_exact(n).zip(out.chunks_exact_mut(t)) {
            eval_monomials(o, &self.exponents, v, &mut pows);
        }
        out
    }

    /// Adds `w · m(v)` for one forcing input column `v` to `z` (`latent()` long).
    pub fn add_to(&self, v: &[f64], z: &mut [f64]) {
        let mut m = vec![0.0; self.terms()];
        self.features(v, &mut m);
        crate::model::lstm_cell::matvec_add(z, &self.w, &m);
    }

    /// `w · m(v)` of every column `v` of `forcing` (`inputs() × cols`, column-major):
    /// `latent() × cols`, column-major. This is what the skip adds to the head's output at
    /// each step; the terms are formed from their factor lists ([`LatentSkip::factors`]), at
    /// most three products each, rather than as powers of every input, which matters with
    /// play inputs (hundreds of terms over 36 entries).
    ///
    /// # Panics
    /// If `forcing` is not a whole number of columns.
    pub fn latent_all(&self, forcing: &[f64]) -> Vec<f64> {
        let (n, t, nl) = (self.inputs(), self.terms(), self.latent());
        assert_eq!(forcing.len() % n.max(1), 0, "forcing is inputs × cols");
        let cols = forcing.len().checked_div(n).unwrap_or(0);
        let factors = self.factors();
        let mut m = vec![0.0; t];
        let mut out = vec![0.0; nl * cols];
        for (v, z) in forcing.chunks_exact(n).zip(out.chunks_exact_mut(nl)) {
            for (mt, f) in m.iter_mut().zip(&factors) {
                *mt = f.iter().map(|&i| v[i]).product();
            }
            crate::model::lstm_cell::matvec_add(z, &self.w, &m);
        }
        out
    }

    /// Each term as the indices of its factors into the forcing input, in ascending order
    /// (an index repeats for a power; a constant term has none): what rom-infer stores.
    pub fn factors(&self) -> Vec<Vec<usize>> {
        self.exponents
            .iter()
            .map(|e| {
                e.iter()
                    .enumerate()
                    .flat_map(|(i, &k)| std::iter::repeat_n(i, usize::from(k)))
                    .collect()
            })
            .collect()
    }
}

/// Total degree of a term.
pub fn degree(exponents: &[u8]) -> usize {
    exponents.iter().map(|&k| usize::from(k)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baseline::poly::monomials;

    #[test]
    fn terms_are_the_products_their_factors_name() {
        // Cubic in 2 loads plus 2 play outputs entering linearly: the layout the trainer uses.
        let skip = LatentSkip::zeros(monomials(4, 3, 2, 1), 3);
        let v = [0.3, -1.2, 0.7, 2.0];
        let mut m = vec![0.0; skip.terms()];
        skip.features(&v, &mut m);
        for (t, f) in skip.factors().iter().enumerate() {
            assert!(f.len() <= MAX_DEGREE);
            assert!(f.windows(2).all(|p| p[0] <= p[1]));
            let direct: f64 = f.iter().map(|&i| v[i]).product();
            assert!(
                (m[t] - direct).abs() <= 1e-15 * direct.abs().max(1.0),
                "term {t}"
            );
        }
        // Columns of features_all equal features of each column.
        let cols = [v, [1.0, 0.5, -0.25, 0.0]].concat();
        let all = skip.features_all(&cols);
        assert_eq!(&all[..skip.terms()], &m[..]);
    }

    #[test]
    fn add_to_is_the_weighted_sum_of_the_terms() {
        let mut skip = LatentSkip::zeros(monomials(2, 2, 2, 0), 2);
        for t in 0..skip.terms() {
            skip.w.set(0, t, t as f64 + 1.0);
            skip.w.set(1, t, -0.5);
        }
        let v = [2.0, 3.0];
        // Terms: 1, x, y, x², xy, y² = 1, 2, 3, 4, 6, 9.
        let m = [1.0, 2.0, 3.0, 4.0, 6.0, 9.0];
        let mut z = [10.0, 0.0];
        skip.add_to(&v, &mut z);
        let z0: f64 = m
            .iter()
            .enumerate()
            .map(|(t, x)| (t as f64 + 1.0) * x)
            .sum();
        assert_eq!(z, [10.0 + z0, -0.5 * m.iter().sum::<f64>()]);
        // latent_all (factor lists) against add_to (powers), column by column.
        let cols = [2.0, 3.0, -0.5, 1.5, 0.0, 0.0];
        let all = skip.latent_all(&cols);
        for (v, got) in cols.chunks(2).zip(all.chunks(2)) {
            let mut z = [0.0, 0.0];
            skip.add_to(v, &mut z);
            for (a, b) in got.iter().zip(&z) {
                assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }
}
