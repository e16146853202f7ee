//! Test support: the central finite difference and relative error every backward pass is
//! checked with.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// Relative error used by every gradient check: `|a − b| / max(|a|, |b|, floor)`.
/// The floor keeps entries whose true derivative is ~0 from dividing round-off by zero;
/// 1e-7 is far below the size of any gradient entry that matters (losses are O(1)).
pub(crate) fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-7)
}

/// Central finite difference of `f` w.r.t. entry `k` of `params`; step 1e-5 balances
/// truncation (O(h²) ≈ 1e-10) against round-off (≈ 1e-16 / h ≈ 1e-11) for O(1) losses.
pub(crate) fn central_diff(params: &mut [f64], k: usize, mut f: impl FnMut(&[f64]) -> f64) -> f64 {
    let h = 1e-5;
    let x0 = params[k];
    params[k] = x0 + h;
    let fp = f(params);
    params[k] = x0 - h;
    let fm = f(params);
    params[k] = x0;
    (fp - fm) / (2.0 * h)
}

/// `n` uniform samples in `(−a, a)`.
pub(crate) fn rand_vec(rng: &mut ChaCha8Rng, n: usize, a: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-a..a)).collect()
}
