//! The best latent of one snapshot through a fixed decoder: projected Levenberg–Marquardt on
//! the decoder's analytic Jacobian, inside the bottleneck range `[−1, 1]ⁿ`.
//!
//! For a snapshot `x` and per-output weights `w_j` it minimises
//! `f(z) = Σ_j w_j (decode(z)_j − x_j)² + α ‖z − a‖²` over `z ∈ [−1, 1]ⁿ`, where `decode`
//! is the autoencoder's decoder, either in its normalised output space (the autoencoder's
//! training loss, [`DecoderFit::normalised`]) or mapped to physical units by the output
//! scaling ([`DecoderFit::physical`]), and the optional anchor term (weight `α`, latent `a`)
//! pulls the result toward a given latent. Each step solves the damped normal equations
//! `(JᵀJ + α I + λ diag(JᵀJ + α I)) s = −(Jᵀ r + α (z − a))` and clamps `z + s` into the box;
//! only steps that lower `f` are accepted, so the result is never worse than the (clamped)
//! start. It is a local search.
//!
//! Two stages use it: the decoder-refined latent targets of the LSTM
//! ([`crate::train::latent_targets`]) and the decoder bound of the evaluation
//! ([`crate::evaluate::decoder_bound`]).

use crate::model::activation::tanh_slice;
use crate::model::autoencoder::Autoencoder;

/// Levenberg–Marquardt iterations per start, at most.
const MAX_ITERATIONS: usize = 40;
/// Damping trials per iteration before the start is declared converged.
const MAX_TRIALS: usize = 12;
/// Stop when a step lowers the objective by less than this fraction.
const REL_TOL: f64 = 1e-12;

/// A pull of the searched latent toward `latent` with weight `weight` (the term
/// `weight · ‖z − latent‖²`, raw bottleneck units, added to the objective).
#[derive(Clone, Copy, Debug)]
pub struct Anchor<'a> {
    /// The latent pulled toward (raw bottleneck units).
    pub latent: &'a [f64],
    /// The term's weight α ≥ 0, in units of the weighted output residual per squared latent
    /// unit.
    pub weight: f64,
}

/// The output map of a [`DecoderFit`]: normalised, or to physical units.
#[derive(Clone, Copy, Debug)]
enum Output<'a> {
    /// The decoder's own (normalised) output.
    Normalised,
    /// `decode(z) ⊙ scale + offset`.
    Physical { scale: &'a [f64], offset: &'a [f64] },
}

/// The decoder of a trained autoencoder with the output map and weights of one search.
#[derive(Clone, Debug)]
pub struct DecoderFit<'a> {
    latent: usize,
    hidden: usize,
    dofs: usize,
    /// `hidden × latent`, column-major.
    w1: &'a [f64],
    b1: &'a [f64],
    /// `dofs × hidden`, column-major.
    w2: &'a [f64],
    b2: &'a [f64],
    output: Output<'a>,
    /// `√w_j` (0 leaves output `j` out).
    sqrt_w: Vec<f64>,
}

/// Scratch of one search (one per thread).
#[derive(Clone, Debug)]
pub struct Work {
    d: Vec<f64>,
    /// Unweighted residual `decode(z) − x`.
    raw: Vec<f64>,
    /// Weighted Jacobian, `dofs × latent`, column-major.
    jac: Vec<f64>,
    /// `(1 − d²) ⊙ W1[:, l]` for one `l`.
    dw: Vec<f64>,
}

impl Work {
    /// Scratch sized for `fit`.
    pub fn new(fit: &DecoderFit<'_>) -> Self {
        Self {
            d: vec![0.0; fit.hidden],
            raw: vec![0.0; fit.dofs],
            jac: vec![0.0; fit.dofs * fit.latent],
            dw: vec![0.0; fit.hidden],
        }
    }
}

impl<'a> DecoderFit<'a> {
    /// The decoder in its normalised output space with unit weights: `f` is the squared
    /// reconstruction error the autoencoder was trained on (summed over the outputs).
    pub fn normalised(ae: &'a Autoencoder) -> Self {
        Self::with_output(ae, Output::Normalised, &vec![1.0; ae.dofs()])
    }

    /// The decoder mapped to physical units, `decode(z) ⊙ scale + offset`, with weights
    /// `weight` (e.g. `1/σ_j²` of a window: then `f` is a snapshot's share of the window's
    /// NMSE sum).
    ///
    /// # Panics
    /// If `scale`, `offset` or `weight` is not as long as the autoencoder's output.
    pub fn physical(
        ae: &'a Autoencoder,
        scale: &'a [f64],
        offset: &'a [f64],
        weight: &[f64],
    ) -> Self {
        assert_eq!(scale.len(), ae.dofs(), "output scale");
        assert_eq!(offset.len(), ae.dofs(), "output offset");
        Self::with_output(ae, Output::Physical { scale, offset }, weight)
    }

    fn with_output(ae: &'a Autoencoder, output: Output<'a>, weight: &[f64]) -> Self {
        assert_eq!(weight.len(), ae.dofs(), "weights");
        Self {
            latent: ae.latent(),
            hidden: ae.dec1.n_out(),
            dofs: ae.dofs(),
            w1: ae.dec1.w.data(),
            b1: ae.dec1.b.data(),
            w2: ae.dec2.w.data(),
            b2: ae.dec2.b.data(),
            output,
            sqrt_w: weight.iter().map(|w| w.sqrt()).collect(),
        }
    }

    /// Latent size.
    pub fn latent(&self) -> usize {
        self.latent
    }

    /// Output size.
    pub fn dofs(&self) -> usize {
        self.dofs
    }

    /// The decoder's output for latent `z` into `out` (with this fit's output map); the
    /// hidden layer is left in `work`.
    ///
    /// # Panics
    /// If `z` or `out` has the wrong length.
    pub fn decode_into(&self, z: &[f64], out: &mut [f64], work: &mut Work) {
        assert_eq!(z.len(), self.latent, "latent size");
        assert_eq!(out.len(), self.dofs, "output size");
        work.d.copy_from_slice(self.b1);
        for (col, &zl) in self.w1.chunks_exact(self.hidden).zip(z) {
            for (d, w) in work.d.iter_mut().zip(col) {
                *d += w * zl;
            }
        }
        // The model's own tanh (`Autoencoder::decode` uses it too).
        tanh_slice(&mut work.d);
        out.copy_from_slice(self.b2);
        for (col, &dh) in self.w2.chunks_exact(self.dofs).zip(&work.d) {
            for (r, w) in out.iter_mut().zip(col) {
                *r += w * dh;
            }
        }
        if let Output::Physical { scale, offset } = self.output {
            for (r, (s, o)) in out.iter_mut().zip(scale.iter().zip(offset)) {
                *r = *r * s + o;
            }
        }
    }

    /// The weighted reconstruction error `Σ_j w_j (decode(z)_j − x_j)²` (no anchor term).
    ///
    /// # Panics
    /// If `z` or `x` has the wrong length.
    pub fn error(&self, z: &[f64], x: &[f64], work: &mut Work) -> f64 {
        assert_eq!(x.len(), self.dofs, "snapshot size");
        self.residual(z, x, work)
    }

    /// Fills `work.d` and the residual `work.raw = decode(z) − x`; returns the weighted
    /// reconstruction error.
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

    /// The objective [`Self::minimise`] lowers: the weighted reconstruction error of
    /// [`Self::error`] plus the anchor term `α ‖z − a‖²`.
    ///
    /// # Panics
    /// If `z` or `x` has the wrong length.
    pub fn objective(
        &self,
        z: &[f64],
        x: &[f64],
        anchor: Option<&Anchor<'_>>,
        work: &mut Work,
    ) -> f64 {
        assert_eq!(x.len(), self.dofs, "snapshot size");
        let f = self.residual(z, x, work);
        match anchor {
            Some(a) => f + a.weight * squared_distance(z, a.latent),
            None => f,
        }
    }

    /// Weighted Jacobian of the residual at the `work.d` of the last [`Self::residual`].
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
            match self.output {
                Output::Physical { scale, .. } => {
                    for (j, (s, sw)) in jl.iter_mut().zip(scale.iter().zip(&self.sqrt_w)) {
                        *j *= s * sw;
                    }
                }
                Output::Normalised => {
                    for (j, sw) in jl.iter_mut().zip(&self.sqrt_w) {
                        *j *= sw;
                    }
                }
            }
        }
    }

    /// Projected Levenberg–Marquardt for snapshot `x` from `z0` (clamped into the box
    /// first), with an optional anchor term; returns the best objective and latent found,
    /// never worse than the clamped start. Deterministic: the same inputs give the same bits.
    ///
    /// # Panics
    /// If `x`, `z0` or the anchor's latent has the wrong length.
    pub fn minimise(
        &self,
        x: &[f64],
        z0: &[f64],
        anchor: Option<&Anchor<'_>>,
        work: &mut Work,
    ) -> (f64, Vec<f64>) {
        let nl = self.latent;
        assert_eq!(x.len(), self.dofs, "snapshot size");
        assert_eq!(z0.len(), nl, "latent size");
        if let Some(a) = anchor {
            assert_eq!(a.latent.len(), nl, "anchor latent size");
        }
        let mut z: Vec<f64> = z0.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        let mut f = self.objective(&z, x, anchor, work);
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
            if let Some(an) = anchor {
                for p in 0..nl {
                    g[p] += an.weight * (z[p] - an.latent[p]);
                    a[p * nl + p] += an.weight;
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
                    let ft = self.objective(&zt, x, anchor, work);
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
        let f = self.objective(&z, x, anchor, work);
        (f, z)
    }
}

/// `‖a − b‖²`.
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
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
    use crate::model::rom::Rom;
    use crate::tensor::Tensor;

    fn rom(seed: u64) -> Rom {
        crate::model::rom::tests::random_rom(seed, 4, 4, 8, 10)
    }

    #[test]
    fn jacobian_matches_finite_differences_in_both_output_maps() {
        let rom = rom(3);
        let weight: Vec<f64> = (0..rom.dofs()).map(|j| 1.0 + j as f64).collect();
        let ae = &rom.autoencoder;
        for fit in [
            DecoderFit::physical(ae, &rom.output.scale, &rom.output.offset, &weight),
            DecoderFit::normalised(ae),
        ] {
            let mut work = Work::new(&fit);
            let x: Vec<f64> = (0..rom.dofs()).map(|j| 0.01 * j as f64).collect();
            let z = [0.3, -0.2, 0.5, 0.1];
            fit.residual(&z, &x, &mut work);
            fit.jacobian(&mut work);
            let jac = work.jac.clone();
            let h = 1e-6;
            for l in 0..4 {
                let (mut zp, mut zm) = (z, z);
                zp[l] += h;
                zm[l] -= h;
                fit.residual(&zp, &x, &mut work);
                let rp: Vec<f64> = work.raw.clone();
                fit.residual(&zm, &x, &mut work);
                for j in 0..rom.dofs() {
                    let fd = fit.sqrt_w[j] * (rp[j] - work.raw[j]) / (2.0 * h);
                    let an = jac[l * rom.dofs() + j];
                    assert!(
                        (fd - an).abs() <= 1e-6 * an.abs().max(1e-3),
                        "J[{j}][{l}]: {an} vs {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_normalised_fit_is_the_autoencoders_decoder() {
        // Second implementation: `Autoencoder::decode` (matrix products) against the search's
        // own loops, to rounding.
        let rom = rom(4);
        let ae = &rom.autoencoder;
        let fit = DecoderFit::normalised(ae);
        let mut work = Work::new(&fit);
        let z = Tensor::from_fn(4, 1, |l, _| 0.2 * l as f64 - 0.3);
        let want = ae.decode(&z);
        let mut got = vec![0.0; ae.dofs()];
        fit.decode_into(z.col(0), &mut got, &mut work);
        for (g, w) in got.iter().zip(want.col(0)) {
            assert!((g - w).abs() <= 1e-14 * w.abs().max(1.0), "{g} vs {w}");
        }
    }

    #[test]
    fn an_anchor_pulls_the_result_toward_its_latent() {
        // A snapshot whose unanchored optimum is `z_true`; a heavy anchor at `a` must land
        // nearer `a`, a zero-weight anchor where the unanchored search lands.
        let rom = rom(6);
        let ae = &rom.autoencoder;
        let fit = DecoderFit::normalised(ae);
        let mut work = Work::new(&fit);
        let z_true = [0.4, -0.3, 0.2, 0.5];
        let mut x = vec![0.0; ae.dofs()];
        fit.decode_into(&z_true, &mut x, &mut work);
        let a = [-0.2, 0.1, -0.4, 0.0];
        let z0 = [0.0; 4];
        let (_, free) = fit.minimise(&x, &z0, None, &mut work);
        let zero = Anchor {
            latent: &a,
            weight: 0.0,
        };
        let (_, z_zero) = fit.minimise(&x, &z0, Some(&zero), &mut work);
        assert_eq!(free, z_zero);
        let heavy = Anchor {
            latent: &a,
            weight: 1e6,
        };
        let (_, z_heavy) = fit.minimise(&x, &z0, Some(&heavy), &mut work);
        assert!(squared_distance(&free, &z_true) < 1e-12, "{free:?}");
        assert!(squared_distance(&z_heavy, &a) < 1e-6, "{z_heavy:?}");
    }

    #[test]
    fn stays_in_the_bottleneck_range() {
        // A snapshot the decoder produces only from a latent outside [−1, 1]⁴: the search
        // must stop on the box's edge, although the unconstrained optimum lies beyond it.
        let rom = rom(7);
        let z_beyond = [1.8, -1.6, 1.5, 0.2];
        let x = rom.decode(&Tensor::from_fn(4, 1, |l, _| z_beyond[l]));
        let weight = vec![1.0; rom.dofs()];
        let fit = DecoderFit::physical(
            &rom.autoencoder,
            &rom.output.scale,
            &rom.output.offset,
            &weight,
        );
        let mut work = Work::new(&fit);
        let f_beyond = fit.residual(&z_beyond, x.col(0), &mut work);
        let (f, z) = fit.minimise(x.col(0), &[0.0; 4], None, &mut work);
        assert!(z.iter().all(|v| (-1.0..=1.0).contains(v)), "{z:?}");
        assert!(
            z.iter().any(|v| v.abs() == 1.0),
            "no component on the edge: {z:?}"
        );
        assert!(f_beyond < 1e-20 && f > f_beyond, "{f} vs {f_beyond}");
        // A start outside the box is clamped into it first.
        let (_, z) = fit.minimise(x.col(0), &[5.0, -5.0, 5.0, 5.0], None, &mut work);
        assert!(z.iter().all(|v| (-1.0..=1.0).contains(v)), "{z:?}");
    }

    #[test]
    fn never_ends_above_its_start() {
        // Random snapshots and starts: the objective at the result is ≤ the one at the
        // clamped start (the search accepts improving steps only).
        let rom = rom(8);
        let fit = DecoderFit::normalised(&rom.autoencoder);
        let mut work = Work::new(&fit);
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..200 {
            let x: Vec<f64> = (0..rom.dofs())
                .map(|_| rng.random_range(-2.0..2.0))
                .collect();
            let z0: Vec<f64> = (0..4).map(|_| rng.random_range(-1.5..1.5)).collect();
            let clamped: Vec<f64> = z0.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
            let f0 = fit.error(&clamped, &x, &mut work);
            let (f, z) = fit.minimise(&x, &z0, None, &mut work);
            assert!(f <= f0, "{f} > {f0}");
            assert_eq!(f, fit.error(&z, &x, &mut work));
        }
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
