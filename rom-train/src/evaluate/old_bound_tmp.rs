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
//! `z*_k` is searched by projected Levenberg–Marquardt on the decoder's analytic Jacobian,
//! started from each supplied latent (the encoder's and the ROM's) and accepting only steps that
//! lower the objective. So for every snapshot the result is at most the objective of every start:
//! the reported NMSE is ≤ that of the autoencoder and of the ROM by construction (to rounding:
//! the search evaluates the decoder with its own loops, summed in another order than the
//! model's matrix products). It is a local search, so it is an upper estimate of the true
//! minimum over the box; it concerns the f64 decoder, not the int8 one.

use crate::evaluate::nmse::{nmse, window_variance, Nmse};
use crate::model::activation::tanh_slice;
use crate::model::rom::Rom;
use crate::tensor::Tensor;

/// Levenberg–Marquardt iterations per start, at most.
const MAX_ITERATIONS: usize = 40;
/// Damping trials per iteration before the start is declared converged.
const MAX_TRIALS: usize = 12;
/// Stop when a step lowers the objective by less than this fraction.
const REL_TOL: f64 = 1e-12;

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
    let dec = Decoder::new(rom, &weight);
    let mut best_x = Tensor::zeros(dofs, end);
    let mut work = Work::new(&dec);
    for k in start..end {
        let x = truth.col(k);
        let mut best: Option<(f64, Vec<f64>)> = None;
        for s in starts {
            assert_eq!(s.rows(), dec.latent, "latent size");
            let (f, z) = dec.minimise(x, s.col(k), &mut work);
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

/// The decoder in physical units with the window's weights folded in.
struct Decoder<'a> {
    latent: usize,
    hidden: usize,
    dofs: usize,
    /// `hidden × latent`, column-major.
    w1: &'a [f64],
    b1: &'a [f64],
    /// `dofs × hidden`, column-major.
    w2: &'a [f64],
    b2: &'a [f64],
    /// Output scale and offset (normalised → m).
    scale: &'a [f64],
    offset: &'a [f64],
    /// √(1/σ_j²), 0 for constant DOFs.
    sqrt_w: Vec<f64>,
}

/// Scratch for one snapshot.
struct Work {
    d: Vec<f64>,
    /// Unweighted residual `decode(z) − x` (m).
    raw: Vec<f64>,
    /// Weighted Jacobian, `dofs × latent`, column-major.
    jac: Vec<f64>,
    /// `(1 − d²) ⊙ W1[:, l]` for one `l`.
    dw: Vec<f64>,
}

impl Work {
    fn new(dec: &Decoder<'_>) -> Self {
        Self {
            d: vec![0.0; dec.hidden],
            raw: vec![0.0; dec.dofs],
            jac: vec![0.0; dec.dofs * dec.latent],
            dw: vec![0.0; dec.hidden],
        }
    }
}

impl<'a> Decoder<'a> {
    fn new(rom: &'a Rom, weight: &[f64]) -> Self {
        let ae = &rom.autoencoder;
        Self {
            latent: ae.latent(),
            hidden: ae.dec1.n_out(),
            dofs: ae.dofs(),
            w1: ae.dec1.w.data(),
            b1: ae.dec1.b.data(),
            w2: ae.dec2.w.data(),
            b2: ae.dec2.b.data(),
            scale: &rom.output.scale,
            offset: &rom.output.offset,
            sqrt_w: weight.iter().map(|w| w.sqrt()).collect(),
        }
    }

    /// Physical displacements of latent `z` into `out`; the hidden layer is left in `work.d`.
    fn decode_into(&self, z: &[f64], out: &mut [f64], work: &mut Work) {
        work.d.copy_from_slice(self.b1);
        for (col, &zl) in self.w1.chunks_exact(self.hidden).zip(z) {
            for (d, w) in work.d.iter_mut().zip(col) {
                *d += w * zl;
            }
        }
        // The model's own tanh (`Rom::decode` uses it too).
        tanh_slice(&mut work.d);
        out.copy_from_slice(self.b2);
        for (col, &dh) in self.w2.chunks_exact(self.dofs).zip(&work.d) {
            for (r, w) in out.iter_mut().zip(col) {
                *r += w * dh;
            }
        }
        for (r, (s, o)) in out.iter_mut().zip(self.scale.iter().zip(self.offset)) {
            *r = *r * s + o;
        }
    }

    /// Fills `work.d` and the residual `work.raw = decode(z) − x`; returns the weighted
    /// objective.
    fn residual(&self, z: &[f64], x: &[f64], work: &mut Work) -> f64 {
        let mut raw = std::mem::take(&mut work.raw);
        self.decode_into(z, &mut raw, work);
        let mut f = 0.0;
        for ((r, &xj), sw) in raw.iter_mut().zip(x).zip(&self.sqrt_w) {
            *r -= xj;
            f += (sw * *r).powi(2);
        }
        work.raw = raw;
        f
    }

    /// Weighted Jacobian of the residual at the `work.d` of the last [`Decoder::residual`].
    fn jacobian(&self, work: &mut Work) {
        for l in 0..self.latent {
            let w1l = &self.w1[l * self.hidden..(l + 1) * self.hidden];
            for ((dw, d), w) in work.dw.iter_mut().zip(&work.d).zip(w1l) {
                *dw = (1.0 - d * d) * w;
            }
            let jl = &mut work.jac[l * self.dofs..(l + 1) * self.dofs];
            jl.fill(0.0);
            for (col, &g) in self.w2.chunks_exact(self.dofs).zip(&work.dw) {
                for (j, w) in jl.iter_mut().zip(col) {
                    *j += w * g;
                }
            }
            for (j, (s, sw)) in jl.iter_mut().zip(self.scale.iter().zip(&self.sqrt_w)) {
                *j *= s * sw;
            }
        }
    }

    /// Projected Levenberg–Marquardt from `z0` (clamped into the box first); returns the best
    /// objective and latent found, never worse than the clamped start.
    fn minimise(&self, x: &[f64], z0: &[f64], work: &mut Work) -> (f64, Vec<f64>) {
        let nl = self.latent;
        let mut z: Vec<f64> = z0.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        let mut f = self.residual(&z, x, work);
        let mut lambda = 1e-3;
        let (mut a, mut g) = (vec![0.0; nl * nl], vec![0.0; nl]);
        for _ in 0..MAX_ITERATIONS {
            // The residual of `z` is in `work` (the last accepted evaluation).
            self.jacobian(work);
            for p in 0..nl {
                let jp = &work.jac[p * self.dofs..(p + 1) * self.dofs];
                g[p] = jp
                    .iter()
                    .zip(&work.raw)
                    .zip(&self.sqrt_w)
                    .map(|((j, r), sw)| j * r * sw)
                    .sum();
                for q in 0..=p {
                    let jq = &work.jac[q * self.dofs..(q + 1) * self.dofs];
                    let v: f64 = jp.iter().zip(jq).map(|(a, b)| a * b).sum();
                    a[p * nl + q] = v;
                    a[q * nl + p] = v;
                }
            }
            let mut accepted = false;
            for _ in 0..MAX_TRIALS {
                let mut m = a.clone();
                for p in 0..nl {
                    m[p * nl + p] += lambda * a[p * nl + p] + 1e-300;
                }
                let rhs: Vec<f64> = g.iter().map(|v| -v).collect();
                let trial: Option<Vec<f64>> = solve_spd(&mut m, rhs, nl).map(|step| {
                    z.iter()
                        .zip(&step)
                        .map(|(zl, s)| (zl + s).clamp(-1.0, 1.0))
                        .collect()
                });
                if let Some(zt) = trial {
                    let ft = self.residual(&zt, x, work);
                    if ft < f {
                        let gain = (f - ft) / f.max(f64::MIN_POSITIVE);
                        z = zt;
                        f = ft;
                        lambda = (lambda * 0.3).max(1e-12);
                        accepted = gain > REL_TOL;
                        break;
                    }
                }
                lambda *= 10.0;
            }
            if !accepted {
                break;
            }
        }
        // Leave the residual of the returned latent in `work`.
        let f = self.residual(&z, x, work);
        (f, z)
    }
}

/// Solves `m · s = rhs` for a symmetric positive (semi)definite `n × n` matrix by Cholesky;
/// `None` if a pivot is not positive.
fn solve_spd(m: &mut [f64], mut rhs: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    for c in 0..n {
        let mut d = m[c * n + c];
        for k in 0..c {
            d -= m[c * n + k] * m[c * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        m[c * n + c] = d;
        for r in c + 1..n {
            let mut v = m[r * n + c];
            for k in 0..c {
                v -= m[r * n + k] * m[c * n + k];
            }
            m[r * n + c] = v / d;
        }
    }
    for r in 0..n {
        let mut v = rhs[r];
        for k in 0..r {
            v -= m[r * n + k] * rhs[k];
        }
        rhs[r] = v / m[r * n + r];
    }
    for r in (0..n).rev() {
        let mut v = rhs[r];
        for k in r + 1..n {
            v -= m[k * n + r] * rhs[k];
        }
        rhs[r] = v / m[r * n + r];
    }
    Some(rhs)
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
    fn jacobian_matches_finite_differences() {
        let rom = rom(3);
        let weight: Vec<f64> = (0..rom.dofs()).map(|j| 1.0 + j as f64).collect();
        let dec = Decoder::new(&rom, &weight);
        let mut work = Work::new(&dec);
        let x: Vec<f64> = (0..rom.dofs()).map(|j| 0.01 * j as f64).collect();
        let z = [0.3, -0.2, 0.5, 0.1];
        dec.residual(&z, &x, &mut work);
        dec.jacobian(&mut work);
        let jac = work.jac.clone();
        let h = 1e-6;
        for l in 0..4 {
            let (mut zp, mut zm) = (z, z);
            zp[l] += h;
            zm[l] -= h;
            dec.residual(&zp, &x, &mut work);
            let rp: Vec<f64> = work.raw.clone();
            dec.residual(&zm, &x, &mut work);
            for j in 0..rom.dofs() {
                let fd = dec.sqrt_w[j] * (rp[j] - work.raw[j]) / (2.0 * h);
                let an = jac[l * rom.dofs() + j];
                assert!(
                    (fd - an).abs() <= 1e-6 * an.abs().max(1e-3),
                    "J[{j}][{l}]: {an} vs {fd}"
                );
            }
        }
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
    fn stays_in_the_bottleneck_range() {
        // A snapshot the decoder produces only from a latent outside [−1, 1]⁴: the search
        // must stop on the box's edge, although the unconstrained optimum lies beyond it.
        let rom = rom(7);
        let z_beyond = [1.8, -1.6, 1.5, 0.2];
        let x = rom.decode(&Tensor::from_fn(4, 1, |l, _| z_beyond[l]));
        let weight = vec![1.0; rom.dofs()];
        let dec = Decoder::new(&rom, &weight);
        let mut work = Work::new(&dec);
        let f_beyond = dec.residual(&z_beyond, x.col(0), &mut work);
        let (f, z) = dec.minimise(x.col(0), &[0.0; 4], &mut work);
        assert!(z.iter().all(|v| (-1.0..=1.0).contains(v)), "{z:?}");
        assert!(
            z.iter().any(|v| v.abs() == 1.0),
            "no component on the edge: {z:?}"
        );
        assert!(f_beyond < 1e-20 && f > f_beyond, "{f} vs {f_beyond}");
        // A start outside the box is clamped into it first.
        let (_, z) = dec.minimise(x.col(0), &[5.0, -5.0, 5.0, 5.0], &mut work);
        assert!(z.iter().all(|v| (-1.0..=1.0).contains(v)), "{z:?}");
    }

    #[test]
    fn cholesky_solves_a_known_system() {
        let mut m = vec![4.0, 2.0, 2.0, 3.0];
        let s = solve_spd(&mut m, vec![2.0, 1.0], 2).unwrap();
        // [4 2; 2 3] · [0.5, 0] = [2, 1].
        assert!((s[0] - 0.5).abs() < 1e-15 && s[1].abs() < 1e-15);
        let mut bad = vec![1.0, 2.0, 2.0, 1.0];
        assert!(solve_spd(&mut bad, vec![1.0, 1.0], 2).is_none());
    }
}
