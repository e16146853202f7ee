//! The decoder bound: the lowest NMSE a latent trajectory reaches through the trained decoder,
//! searched snapshot by snapshot.
//!
//! The ROM's output is `decode(z_k)` for the latent `z_k` its LSTM predicts, clamped to the
//! bottleneck range `[−1, 1]`. Whatever predicts the latent, its NMSE over a window cannot be
//! lower than that of the best latent per snapshot,
//! `z*_k = argmin_{z ∈ [−1, 1]ⁿ} Σ_j (x_jk − decode(z)_j)² / σ_j²`
//! (σ_j² the variance of the true `x_j` over the window), because that objective *is* the
//! snapshot's share of the window's NMSE sum. The autoencoder's reconstruction is one such
//! latent (the encoder's), so it is not a bound on the ROM: an encoder that inverts the decoder
//! poorly scores above a ROM whose latents land nearer `z*`.
//!
//! `z*_k` is searched by projected Levenberg–Marquardt on the decoder's analytic Jacobian
//! ([`crate::train::latent_search`], in physical units with the window's weights),
//! started from each supplied latent (the encoder's and the ROM's) and accepting only steps that
//! lower the objective. So for every snapshot the result is at most the objective of every start:
//! the reported NMSE is ≤ that of the autoencoder and of the ROM by construction (to rounding:
//! the search evaluates the decoder with its own loops, summed in another order than the
//! model's matrix products). It is a local search, so it is an upper estimate of the true
//! minimum over the box; it concerns the f64 decoder, not the int8 one.

use crate::evaluate::nmse::{nmse, window_variance, Nmse};
use crate::model::rom::Rom;
use crate::tensor::Tensor;
use crate::train::latent_search::{DecoderFit, Work};

/// The decoder bound over steps `start..end` of `truth` (`dofs × steps`, m).
///
/// `starts` are latent trajectories in raw bottleneck units (`latent × steps`, as
/// [`Rom::predict_latent`] and [`Rom::encode`] return them). Returns the NMSE of the best
/// latent per snapshot, per DOF and averaged like [`crate::evaluate::nmse::nmse`] (DOFs with zero
/// variance over the window are left out). The mean is the window sum of the per-snapshot
/// objective times `100 / (N · DOFs)`, so it is ≤ the mean NMSE of every start.
///
/// # Panics
/// If the shapes disagree with the model or the window is empty or out of range.
pub fn decoder_bound(
    rom: &Rom,
    truth: &Tensor,
    starts: &[&Tensor],
    start: usize,
    end: usize,
) -> Nmse {
    let dofs = rom.dofs();
    assert_eq!(truth.rows(), dofs, "DOF count");
    assert!(start < end && end <= truth.cols(), "window");
    let weight: Vec<f64> = window_variance(truth, start, end)
        .iter()
        .map(|&v| if v > 0.0 { 1.0 / v } else { 0.0 })
        .collect();
    let dec = DecoderFit::physical(
        &rom.autoencoder,
        &rom.output.scale,
        &rom.output.offset,
        &weight,
    );
    let mut best_x = Tensor::zeros(dofs, end);
    let mut work = Work::new(&dec);
    for k in start..end {
        let x = truth.col(k);
        let mut best: Option<(f64, Vec<f64>)> = None;
        for s in starts {
            assert_eq!(s.rows(), dec.latent(), "latent size");
            let (f, z) = dec.minimise(x, s.col(k), None, &mut work);
            // A NaN start (a poisoned free run) never beats a finite one.
            if best.as_ref().is_none_or(|(bf, _)| f < *bf || bf.is_nan()) {
                best = Some((f, z));
            }
        }
        let Some((_, z)) = best else {
            panic!("decoder_bound needs at least one start");
        };
        dec.decode_into(&z, best_x.col_mut(k), &mut work);
    }
    nmse(truth, &best_x, start, end)
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    fn rom(seed: u64) -> Rom {
        crate::model::rom::tests::random_rom(seed, 4, 4, 8, 10)
    }

    #[test]
    fn recovers_latents_the_decoder_produced_and_never_exceeds_its_starts() {
        // Truth = decode(z_true) for random interior latents: the bound must find them
        // (NMSE ≈ 0), starting from perturbed latents, and never score above either start.
        let rom = rom(5);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let steps = 300;
        let z_true = Tensor::from_fn(4, steps, |l, k| {
            0.6 * (0.05 * k as f64 + l as f64).sin() + rng.random_range(-0.1..0.1)
        });
        let x = rom.decode(&z_true);
        let near = Tensor::from_fn(4, steps, |l, k| {
            z_true.get(l, k) + rng.random_range(-0.05..0.05)
        });
        let far = Tensor::from_fn(4, steps, |_, _| rng.random_range(-1.0..1.0));
        let b = decoder_bound(&rom, &x, &[&near, &far], 0, steps);
        assert!(b.mean_percent < 1e-8, "bound {}", b.mean_percent);
        for s in [&near, &far] {
            let direct = nmse(&x, &rom.decode(s), 0, steps);
            let only = decoder_bound(&rom, &x, &[s], 0, steps);
            // Per snapshot the weighted sum can only fall (single DOFs may rise).
            assert!(only.mean_percent <= direct.mean_percent);
        }
    }

    #[test]
    fn same_figures_as_the_implementation_before_the_search_was_shared() {
        // Reference: the mean NMSE of the decoder bound's own Levenberg–Marquardt code before
        // it moved to `train::latent_search` (commit 33b1680 compared both bit for bit on these
        // fixtures). Off-manifold snapshots (decoded latents beyond the box plus a ripple) and
        // random starts, so the search runs many iterations and ends on the box's edges.
        let reference = [
            (3u64, 1.8136356224027117),
            (5, 6.717178585570023e-1),
            (11, 6.851522249747283e-1),
        ];
        for (seed, want) in reference {
            let rom = rom(seed);
            let mut rng = ChaCha8Rng::seed_from_u64(seed + 100);
            let steps = 200;
            let z_true = Tensor::from_fn(4, steps, |l, k| {
                1.3 * (0.03 * k as f64 + l as f64).sin() + rng.random_range(-0.2..0.2)
            });
            let x = rom.decode(&z_true);
            let x = Tensor::from_fn(x.rows(), steps, |j, k| {
                x.get(j, k) + 0.05 * (0.1 * (j * k) as f64).cos()
            });
            let a = Tensor::from_fn(4, steps, |_, _| rng.random_range(-1.0..1.0));
            let b = Tensor::from_fn(4, steps, |_, _| rng.random_range(-1.0..1.0));
            let got = decoder_bound(&rom, &x, &[&a, &b], 10, steps).mean_percent;
            // The same operations in the same order give the same bits; the 1e-12 relative
            // margin is rounding room only, far below any change of the search.
            assert!(
                (got - want).abs() <= 1e-12 * want,
                "seed {seed}: {got:e} vs {want:e}"
            );
        }
    }
}
