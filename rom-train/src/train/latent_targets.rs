//! The latents the LSTM is trained to reproduce, between the autoencoder stage and the
//! LSTM stage.
//!
//! With [`LatentTargets::Encoder`] (the study's choice) the target of snapshot `x̂_k` (the
//! normalised displacements) is the encoder's latent `e_k = encode(x̂_k)`, so the LSTM cannot
//! do better than the autoencoder's own reconstruction. With [`LatentTargets::Decoder`] it is
//! the latent the decoder reproduces `x̂_k` best from, searched near `e_k`:
//!
//! `t_k = argmin_{z ∈ [−1, 1]ⁿ} ‖decode(z) − x̂_k‖² + α ‖z − e_k‖²`
//!
//! (the autoencoder's own normalised output space and loss; `α` is `[lstm] target_anchor`),
//! by the projected Levenberg–Marquardt search of [`crate::train::latent_search`]. Snapshot `k`
//! starts from `t_{k−1}` (a warm start, so that neighbouring targets stay in the same basin of
//! the objective); when that ends above the objective at `e_k`, the search is repeated from
//! `e_k` and the lower result kept. So `t_k` never has a higher reconstruction error than
//! `e_k`, lies in the box, and is a deterministic function of the autoencoder and the data.
//! The rest latent `z_init` is refined the same way from the encoder's latent of zero
//! displacement, so the LSTM's first fed-back latent and its targets are of one kind.

use serde::{Deserialize, Serialize};

use crate::config::LatentTargets;
use crate::model::autoencoder::Autoencoder;
use crate::tensor::Tensor;
use crate::train::latent_search::{Anchor, DecoderFit, Work};

/// How the targets compare with the encoder's latents over the training snapshots.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TargetStats {
    /// Which targets these are.
    pub targets: LatentTargets,
    /// Snapshots (every step of every training case).
    pub snapshots: usize,
    /// Mean squared reconstruction error of the encoder's latents, `‖decode(e_k) − x̂_k‖²`
    /// over outputs and snapshots (normalised units², the autoencoder's loss).
    pub encoded_error: f64,
    /// The same for the targets, `‖decode(t_k) − x̂_k‖²`.
    pub target_error: f64,
    /// Roughness of the encoder's latents: mean `‖e_{k+1} − 2 e_k + e_{k−1}‖²` (raw latent
    /// units²) over each case's interior steps.
    pub encoded_roughness: f64,
    /// The same for the targets.
    pub target_roughness: f64,
    /// Root mean square of `‖t_k − e_k‖` (raw latent units).
    pub rms_shift: f64,
    /// Share of snapshots whose warm start from the previous target was kept.
    pub warm_kept: f64,
}

/// Sums of one case, added up into [`TargetStats`].
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    snapshots: usize,
    encoded_error: f64,
    target_error: f64,
    interior: usize,
    encoded_roughness: f64,
    target_roughness: f64,
    shift: f64,
    warm_kept: usize,
}

impl Sums {
    fn add(&mut self, o: &Sums) {
        self.snapshots += o.snapshots;
        self.encoded_error += o.encoded_error;
        self.target_error += o.target_error;
        self.interior += o.interior;
        self.encoded_roughness += o.encoded_roughness;
        self.target_roughness += o.target_roughness;
        self.shift += o.shift;
        self.warm_kept += o.warm_kept;
    }
}

/// The targets of `kind` for every case: `encoded[c]` (`latent × steps`) the encoder's latents
/// of the normalised snapshots `normalised[c]` (`dofs × steps`), `anchor` the weight `α` of
/// the pull toward them (≥ 0; used by [`LatentTargets::Decoder`] only). The cases are refined
/// in parallel on up to `threads` threads (results do not depend on it).
///
/// # Panics
/// If the shapes disagree with the autoencoder or with each other.
pub fn targets(
    kind: LatentTargets,
    anchor: f64,
    ae: &Autoencoder,
    normalised: &[Tensor],
    encoded: &[Tensor],
    threads: usize,
) -> (Vec<Tensor>, TargetStats) {
    assert_eq!(normalised.len(), encoded.len(), "cases");
    let (out, sums): (Vec<Tensor>, Vec<Sums>) = match kind {
        LatentTargets::Encoder => normalised
            .iter()
            .zip(encoded)
            .map(|(x, e)| {
                let sums = compare(ae, x, e, e, 0);
                (e.clone(), sums)
            })
            .unzip(),
        LatentTargets::Decoder => {
            let threads = threads.clamp(1, normalised.len().max(1));
            let mut results: Vec<Option<(Tensor, Sums)>> = vec![None; normalised.len()];
            std::thread::scope(|s| {
                let chunk = normalised.len().div_ceil(threads).max(1);
                for ((xs, es), rs) in normalised
                    .chunks(chunk)
                    .zip(encoded.chunks(chunk))
                    .zip(results.chunks_mut(chunk))
                {
                    s.spawn(move || {
                        for ((x, e), r) in xs.iter().zip(es).zip(rs) {
                            *r = Some(refine_case(ae, x, e, anchor));
                        }
                    });
                }
            });
            results.into_iter().flatten().unzip()
        }
    };
    let mut total = Sums::default();
    for s in &sums {
        total.add(s);
    }
    let per = |v: f64, n: usize| if n > 0 { v / n as f64 } else { 0.0 };
    let outputs = ae.dofs().max(1);
    let stats = TargetStats {
        targets: kind,
        snapshots: total.snapshots,
        encoded_error: per(total.encoded_error, total.snapshots * outputs),
        target_error: per(total.target_error, total.snapshots * outputs),
        encoded_roughness: per(total.encoded_roughness, total.interior),
        target_roughness: per(total.target_roughness, total.interior),
        rms_shift: per(total.shift, total.snapshots).sqrt(),
        warm_kept: per(total.warm_kept as f64, total.snapshots),
    };
    (out, stats)
}

/// The rest latent of `kind`: the encoder's latent `e` of the normalised zero-displacement
/// snapshot `rest`, refined like every other target for [`LatentTargets::Decoder`].
///
/// # Panics
/// If the shapes disagree with the autoencoder.
pub fn rest_target(
    kind: LatentTargets,
    anchor: f64,
    ae: &Autoencoder,
    rest: &[f64],
    e: &[f64],
) -> Vec<f64> {
    match kind {
        LatentTargets::Encoder => e.to_vec(),
        LatentTargets::Decoder => {
            let fit = DecoderFit::normalised(ae);
            let mut work = Work::new(&fit);
            refine_snapshot(&fit, rest, e, None, anchor, &mut work).0
        }
    }
}

/// One snapshot `x` with encoder latent `e`, warm start `warm`: the target, and whether the
/// warm start's result was kept.
fn refine_snapshot(
    fit: &DecoderFit<'_>,
    x: &[f64],
    e: &[f64],
    warm: Option<&[f64]>,
    anchor: f64,
    work: &mut Work,
) -> (Vec<f64>, bool) {
    let anchor = Anchor {
        latent: e,
        weight: anchor,
    };
    let anchor = (anchor.weight > 0.0).then_some(&anchor);
    let clamped: Vec<f64> = e.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
    let f_e = fit.objective(&clamped, x, anchor, work);
    if let Some(w) = warm {
        let (f_w, z_w) = fit.minimise(x, w, anchor, work);
        if f_w <= f_e {
            return (z_w, true);
        }
    }
    (fit.minimise(x, e, anchor, work).1, false)
}

/// The decoder targets of one case and their sums.
fn refine_case(ae: &Autoencoder, x: &Tensor, e: &Tensor, anchor: f64) -> (Tensor, Sums) {
    assert_eq!(x.rows(), ae.dofs(), "snapshot size");
    assert_eq!(e.rows(), ae.latent(), "latent size");
    assert_eq!(x.cols(), e.cols(), "steps");
    let fit = DecoderFit::normalised(ae);
    let mut work = Work::new(&fit);
    let mut t = Tensor::zeros(e.rows(), e.cols());
    let mut warm_kept = 0;
    for k in 0..e.cols() {
        let warm = (k > 0).then(|| t.col(k - 1).to_vec());
        let (z, kept) =
            refine_snapshot(&fit, x.col(k), e.col(k), warm.as_deref(), anchor, &mut work);
        warm_kept += usize::from(kept);
        t.col_mut(k).copy_from_slice(&z);
    }
    let sums = compare(ae, x, e, &t, warm_kept);
    (t, sums)
}

/// Errors, roughness and shift of targets `t` against encoder latents `e` on snapshots `x`.
fn compare(ae: &Autoencoder, x: &Tensor, e: &Tensor, t: &Tensor, warm_kept: usize) -> Sums {
    let fit = DecoderFit::normalised(ae);
    let mut work = Work::new(&fit);
    let mut s = Sums {
        snapshots: x.cols(),
        warm_kept,
        ..Sums::default()
    };
    let rough = |z: &Tensor, k: usize| -> f64 {
        (0..z.rows())
            .map(|l| (z.get(l, k + 1) - 2.0 * z.get(l, k) + z.get(l, k - 1)).powi(2))
            .sum()
    };
    for k in 0..x.cols() {
        s.encoded_error += fit.error(e.col(k), x.col(k), &mut work);
        s.target_error += fit.error(t.col(k), x.col(k), &mut work);
        s.shift += e
            .col(k)
            .iter()
            .zip(t.col(k))
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>();
        if k > 0 && k + 1 < x.cols() {
            s.interior += 1;
            s.encoded_roughness += rough(e, k);
            s.target_roughness += rough(t, k);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;

    /// A small autoencoder (10 outputs, 6 hidden, 4 latent) and snapshots near its decoder's
    /// range: decoded smooth latent paths plus noise, so the encoder's latents are not the
    /// decoder's best.
    fn fixture(seed: u64, cases: usize, steps: usize) -> (Autoencoder, Vec<Tensor>, Vec<Tensor>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let ae = Autoencoder::new(10, 6, 4, &mut rng);
        let xs: Vec<Tensor> = (0..cases)
            .map(|c| {
                let z = Tensor::from_fn(4, steps, |l, k| {
                    0.7 * (0.02 * k as f64 + l as f64 + c as f64).sin()
                });
                let x = ae.decode(&z);
                Tensor::from_fn(10, steps, |j, k| {
                    x.get(j, k) + rng.random_range(-0.05..0.05)
                })
            })
            .collect();
        let es = xs.iter().map(|x| ae.encode(x)).collect();
        (ae, xs, es)
    }

    #[test]
    fn decoder_targets_never_reconstruct_worse_than_the_encoders_and_stay_in_the_box() {
        let (ae, xs, es) = fixture(1, 3, 150);
        for anchor in [0.0, 1e-2] {
            let (ts, stats) = targets(LatentTargets::Decoder, anchor, &ae, &xs, &es, 2);
            let fit = DecoderFit::normalised(&ae);
            let mut work = Work::new(&fit);
            for ((x, e), t) in xs.iter().zip(&es).zip(&ts) {
                for k in 0..x.cols() {
                    let fe = fit.error(e.col(k), x.col(k), &mut work);
                    let ft = fit.error(t.col(k), x.col(k), &mut work);
                    assert!(ft <= fe, "anchor {anchor}, step {k}: {ft} > {fe}");
                    assert!(t.col(k).iter().all(|v| (-1.0..=1.0).contains(v)));
                }
            }
            // The encoder of an untrained autoencoder inverts its decoder poorly: the search
            // must lower the mean error by a wide margin, not just to rounding.
            assert!(
                stats.target_error < 0.5 * stats.encoded_error,
                "anchor {anchor}: {stats:?}"
            );
            assert_eq!(stats.snapshots, 450);
        }
    }

    #[test]
    fn decoder_targets_are_deterministic_and_independent_of_the_threads() {
        let (ae, xs, es) = fixture(2, 3, 80);
        let (a, sa) = targets(LatentTargets::Decoder, 0.0, &ae, &xs, &es, 1);
        let (b, sb) = targets(LatentTargets::Decoder, 0.0, &ae, &xs, &es, 3);
        assert_eq!(a, b);
        assert_eq!(sa, sb);
    }

    #[test]
    fn encoder_targets_are_the_encoders_latents() {
        let (ae, xs, es) = fixture(3, 2, 50);
        let (ts, stats) = targets(LatentTargets::Encoder, 0.0, &ae, &xs, &es, 1);
        assert_eq!(ts, es);
        assert_eq!(stats.encoded_error, stats.target_error);
        assert_eq!(stats.encoded_roughness, stats.target_roughness);
        assert_eq!(stats.rms_shift, 0.0);
        // The mean error is the autoencoder's own loss on these snapshots (second
        // implementation: `Autoencoder::loss`), to rounding.
        let all = Tensor::from_fn(10, 100, |j, k| xs[k / 50].get(j, k % 50));
        let loss = ae.loss(&all);
        assert!(
            (stats.encoded_error - loss).abs() <= 1e-12 * loss,
            "{stats:?} vs {loss}"
        );
    }

    #[test]
    fn a_heavier_anchor_keeps_the_targets_nearer_the_encoders() {
        let (ae, xs, es) = fixture(4, 2, 100);
        let (_, free) = targets(LatentTargets::Decoder, 0.0, &ae, &xs, &es, 1);
        let (_, pulled) = targets(LatentTargets::Decoder, 1.0, &ae, &xs, &es, 1);
        assert!(pulled.rms_shift < free.rms_shift, "{pulled:?} vs {free:?}");
        assert!(
            pulled.target_error >= free.target_error,
            "{pulled:?} vs {free:?}"
        );
        assert!(pulled.target_error <= pulled.encoded_error);
    }

    #[test]
    fn the_rest_target_is_refined_like_the_others() {
        let (ae, _, _) = fixture(5, 1, 1);
        let rest = vec![0.3; 10];
        let e = ae.encode(&Tensor::from_fn(10, 1, |j, _| rest[j]));
        let enc = rest_target(LatentTargets::Encoder, 0.0, &ae, &rest, e.col(0));
        assert_eq!(enc, e.col(0));
        let dec = rest_target(LatentTargets::Decoder, 0.0, &ae, &rest, e.col(0));
        let fit = DecoderFit::normalised(&ae);
        let mut work = Work::new(&fit);
        assert!(fit.error(&dec, &rest, &mut work) <= fit.error(e.col(0), &rest, &mut work));
        // The same as a one-snapshot case.
        let x = Tensor::from_fn(10, 1, |j, _| rest[j]);
        let (ts, _) = targets(LatentTargets::Decoder, 0.0, &ae, &[x], &[e], 1);
        assert_eq!(ts[0].col(0), &dec[..]);
    }
}
