//! The latent skip on the host side: its wire form (factor indices, weights in every
//! precision), its fixed-point folding into the head rows, and the way back for `decode`.
//!
//! Fixed point (FORMAT.md, "Latent skip (version 4)"): the engine's terms are products of its
//! Q15 inputs `s_q ≈ 2¹⁵ · s / R` (play outputs in their operator's unit: their channel's
//! `R_c`, or with a play mix the operator's own `R_o`), so a term of factors
//! `q₁ q₂ q₃` is `m / (R_{q₁} R_{q₂} R_{q₃})` in Q15. Head row `l` computes
//! `z = latent_scale_l · ẑ + latent_offset_l`, so the folded skip weight is
//! `latent_scale_l · w[l][t] · Π R`, quantised per row with the row's own exponent (the skip's
//! sum is i64 in the engine, so only the integer width limits it).

use std::vec::Vec;

use super::{ModelSpec, SkipSpec};
use crate::error::Error;
use crate::format::{SKIP_FACTORS, SKIP_NO_FACTOR};
use crate::load::{SkipView, SkipWeights};

/// `T × 3` u16 LE indices, [`SKIP_NO_FACTOR`] after each term's factors (lengths and indices
/// checked by `ModelSpec::check_lengths`).
pub(super) fn factor_bytes(skip: &SkipSpec) -> Vec<u8> {
    let mut out = Vec::with_capacity(2 * SKIP_FACTORS * skip.terms());
    for f in &skip.factors {
        for i in 0..SKIP_FACTORS {
            let q = f.get(i).map_or(SKIP_NO_FACTOR, |&q| {
                u16::try_from(q).unwrap_or(SKIP_NO_FACTOR)
            });
            out.extend_from_slice(&q.to_le_bytes());
        }
    }
    out
}

/// The factor lists back from the wire's `T × 3` indices.
pub(super) fn factors_from(view: &SkipView<'_>) -> Vec<Vec<usize>> {
    view.factors
        .chunks_exact(SKIP_FACTORS)
        .map(|t| {
            t.iter()
                .take_while(|&&q| q != SKIP_NO_FACTOR)
                .map(|&q| usize::from(q))
                .collect()
        })
        .collect()
}

/// `Π R` over a term's factors: the range of each factor's entry of the forcing input
/// (`input_ranges`: `R_j` for the scaled forcing, then each play operator's `R_o`).
fn range_product(factors: &[usize], input_ranges: &[f64]) -> f64 {
    factors
        .iter()
        .map(|&q| input_ranges.get(q).copied().unwrap_or(1.0))
        .product()
}

/// Round half away from zero.
fn round_half_away(x: f64) -> f64 {
    if x >= 0.0 {
        (x + 0.5).floor()
    } else {
        -((-x + 0.5).floor())
    }
}

/// The fixed-point skip: folded weights `[latent][terms]` as i32 of magnitude ≤ `qmax`
/// (2²⁴ − 1)
/// and one exponent per row, the smallest `e ≥ −31` with every `|round(w / 2^e)| ≤ qmax`;
/// [`Error::Encode`] if that needs `e > 0`.
pub(super) fn quantise(
    spec: &ModelSpec,
    skip: &SkipSpec,
    qmax: i32,
    input_ranges: &[f64],
) -> Result<(Vec<i32>, Vec<i8>), Error> {
    let l = spec.dims.latent as usize;
    let t = skip.terms();
    let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
    let fold: Vec<f64> = skip
        .factors
        .iter()
        .map(|fs| range_product(fs, input_ranges))
        .collect();
    let (mut q, mut exps) = (Vec::with_capacity(l * t), Vec::with_capacity(l));
    for r in 0..l {
        let ls = g(&spec.latent_scale, r);
        let w: Vec<f64> = fold
            .iter()
            .enumerate()
            .map(|(k, fk)| g(&skip.w, r * t + k) * ls * fk)
            .collect();
        let m = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut e = if m > 0.0 {
            ((m / f64::from(qmax)).log2().ceil() as i32).max(-31)
        } else {
            -31
        };
        // log2 rounding can leave one entry a step above qmax: one more exponent at most.
        if w.iter()
            .any(|v| round_half_away(v / 2f64.powi(e)).abs() > f64::from(qmax))
        {
            e += 1;
        }
        if e > 0 {
            return Err(Error::Encode(
                "w_skip: folded weights too large for the fixed-point format",
            ));
        }
        let step = 2f64.powi(e);
        q.extend(w.iter().map(|v| round_half_away(v / step) as i32));
        exps.push(e as i8);
    }
    Ok((q, exps))
}

/// What unfolding a fixed-point file's skip needs: the file's `latent_scale` and the range of
/// every entry of the forcing input (`R_j`, then each play operator's `R_o`).
pub(super) type FixedUnfold<'a> = (&'a [f32], &'a [f64]);

/// The skip weights a file computes with, in the spec's units (normalised latent per term):
/// f32 as stored, int8 `scale · q`, fixed point `q · 2^e / (latent_scale · Π R)`.
pub(super) fn weights_from(
    view: &SkipView<'_>,
    latent: usize,
    fixed: Option<FixedUnfold<'_>>,
) -> Vec<f32> {
    let t = view.terms;
    match (view.w, fixed) {
        (SkipWeights::Float(m), _) => m.dequantised(t),
        (SkipWeights::Fixed { w: q, e }, Some((latent_scale, input_ranges))) => {
            let g = |v: &[f32], i: usize| v.get(i).map_or(0.0, |&x| f64::from(x));
            let factors = factors_from(view);
            let mut w = Vec::with_capacity(latent * t);
            for r in 0..latent {
                let step = 2f64.powi(e.get(r).map_or(0, |&v| i32::from(v)));
                let ls = g(latent_scale, r);
                for (k, fs) in factors.iter().enumerate() {
                    let qv = q.get(r * t + k).map_or(0.0, |&v| f64::from(v));
                    w.push((qv * step / (ls * range_product(fs, input_ranges))) as f32);
                }
            }
            w
        }
        (SkipWeights::Fixed { .. }, None) => Vec::new(),
    }
}
